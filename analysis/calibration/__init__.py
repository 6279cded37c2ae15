"""The calibration workflow (the study's section 4.3) and its stages: `workflow.calibrate`
sequences screening, narrowing, the design and its fit, the inversion and the validation
(`workflow.reload` reads a saved folder back); `adaptive` (a sequential design on a Gaussian
process), `multifidelity` (cheap and expensive runs in one co-kriging), `wall_rolling` (4.3.6)
and `joint` (several drum conditions at once). `files` holds a calibration folder's layout and
result file, `defaults` the one set of defaults the API and the command line share."""
