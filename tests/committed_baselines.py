"""The settings that set the committed preset baselines (benchmarks/results/*_baseline*.json)
apart from the presets as they are now: `--set` overrides that give a baseline's config hash."""

# the tangential law the committed baselines ran under (then every preset's default); the presets
# now default to coulomb_capped (dem_core/contact/hertz_mindlin.py)
# and the fill basis they ran under: the settled bulk volume (the presets now read the study's
# 30 % as the seeds' own volume, docs/drum-response.md)
BASELINE_LAW = "engine.tangential_limit=truncate_spring"
BASELINE_SETS = [BASELINE_LAW, "drum.fill_basis=bulk"]
# and smoke's step then (it now steps at safety 1.0), with the texts that said so
BASELINE_SETS_SMOKE = BASELINE_SETS + [
    "time.safety=0.5",
    "description=Under a minute on 2 cores, for tests, notebooks and demos: a 25 mm periodic slice, "
    "4-sphere seeds, 3 s turning.",
    "simplifies=Everything quick simplifies, plus a 25 mm slice (one seed, 21 mm, and a gap: a shorter "
    "period would let a seed meet its own image), 4 spheres per seed, one size, 0.5 s filling and 3 s "
    "turning (no steady state is expected)."]
