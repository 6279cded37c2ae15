"""Evaluators for campaigns, ``evaluator(params, seed) -> {response: value}``: the registry of
``KIND:ARG,k=v`` specifications (`registry.make_evaluator`), their shared options (`spec`), the
DEM drum (`dem`) and an invented analytic drum law for tests and demos (`synthetic`)."""
