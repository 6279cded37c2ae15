"""The HTML reports (`writer`: a calibration's, the study reproduced) and the figures they and
the command line draw (`plots`)."""
