"""The measured offsets of the presets from `reference` (dem_core/preset_offsets.json): read back
only while both presets are the ones measured, and carried into the DEM evaluator's fidelity
statement (the calibration report's banner)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from committed_baselines import BASELINE_SETS, BASELINE_SETS_SMOKE
from dem_core import presets as P

ROOT = Path(__file__).resolve().parents[1]


def _record(smoke_hash, ref_hash):
    return {"measured": {"command": "benchmarks/bench_presets.py --offsets x.json", "date": "2026-12-12"},
            "reference": {"angle_deg": 35.0, "se_deg": None, "seeds": [1], "angles_deg": [35.0],
                          "regimes": ["slipping"], "config_hash": ref_hash, "hash_seed": 1, "files": ["r.json"]},
            "offsets": {"smoke": {"angle_deg": 33.5, "se_deg": 0.3, "seeds": [1, 2, 3], "angles_deg": [33, 33.5, 34],
                                  "regimes": ["slipping"] * 3, "config_hash": smoke_hash, "hash_seed": 1,
                                  "files": ["s.json"], "minus_reference_deg": -1.5, "minus_reference_se_deg": None}}}


@pytest.fixture
def offsets_file(tmp_path, monkeypatch):
    path = tmp_path / "preset_offsets.json"
    monkeypatch.setattr(P, "_offsets_file", lambda: path)
    return path


def test_offset_is_read_only_for_the_presets_measured(offsets_file):
    smoke, ref = P.load_config("smoke", seed=1).config_hash(), P.load_config("reference", seed=1).config_hash()
    assert P.measured_offset("smoke") is None                     # no file: not measured
    offsets_file.write_text(json.dumps(_record(smoke, ref)))
    rec = P.measured_offset("smoke")
    assert rec["minus_reference_deg"] == -1.5 and rec["reference"]["angle_deg"] == 35.0
    assert P.measured_offset("quick") is None                     # not in the record
    offsets_file.write_text(json.dumps(_record("0" * 16, ref)))    # smoke changed since
    assert P.measured_offset("smoke") is None
    offsets_file.write_text(json.dumps(_record(smoke, "0" * 16)))  # reference changed since
    assert P.measured_offset("smoke") is None


def test_dem_evaluator_states_the_offset(offsets_file):
    from analysis.evaluators.dem import DrumEvaluator
    offsets_file.write_text(json.dumps(_record(P.load_config("smoke", seed=1).config_hash(),
                                               P.load_config("reference", seed=1).config_hash())))
    ev = DrumEvaluator("smoke")
    assert ev.offset_vs_reference_deg == -1.5 == ev.fidelity["offset_vs_reference_deg"]
    assert "-1.50 deg" in ev.fidelity["offset_detail"] and "reference: 1 packing(s), slipping" in ev.fidelity["offset_detail"]
    assert "(no SE: reference has one packing)" in ev.fidelity["offset_detail"]
    changed = DrumEvaluator("smoke", settings={"drum.rpm": 15})   # another drum: the baseline offset is not its
    assert changed.offset_vs_reference_deg is None and "not known for these settings" in changed.fidelity["offset_detail"]
    assert DrumEvaluator("reference").offset_vs_reference_deg == 0.0



def test_committed_baselines_are_runs_of_the_liggghts_law(tmp_path):
    # benchmarks/results/*_baseline*.json were run before the default tangential law became
    # coulomb_capped: each is exactly its preset under the LIGGGHTS law (the one key apart), so
    # bench_presets sets every one aside, the shipped offsets are not read back for the presets as
    # they are now, and the DEM evaluator says the offset is not known, until they are run again
    results = sorted((ROOT / "benchmarks" / "results").glob("*_baseline*.json"))
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_presets.py"), "--offsets",
                          *map(str, results), "--write", str(tmp_path / "offsets.json")],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode != 0 and "no current reference run" in out.stderr
    assert out.stdout.count("set aside") >= 1 and not (tmp_path / "offsets.json").exists()
    shipped = json.loads((ROOT / "dem_core" / "preset_offsets.json").read_text())
    smoke = json.loads((ROOT / "benchmarks" / "results" / "smoke_baseline.json").read_text())
    angles = [r["angle_deg"] for r in smoke["runs"]]
    assert shipped["offsets"]["smoke"]["angle_deg"] == pytest.approx(sum(angles) / len(angles), abs=1e-12)
    from analysis.evaluators.dem import DrumEvaluator
    for name, rec in [("reference", shipped["reference"]), *shipped["offsets"].items()]:
        seed = rec["hash_seed"]
        then = BASELINE_SETS_SMOKE if name == "smoke" else BASELINE_SETS
        assert P.load_config(name, seed=seed, sets=then).config_hash() == rec["config_hash"]
        assert P.load_config(name, seed=seed).config_hash() != rec["config_hash"]
        if name != "reference":
            assert P.measured_offset(name) is None
            assert "not known" in DrumEvaluator(name).fidelity["offset_detail"]


def test_a_run_that_differs_only_in_output_settings_counts_as_the_presets(tmp_path):
    # paper is run in parts with checkpoints every 0.25 s (--set output.checkpoint_every_s): its
    # config hash is not the preset's, but output.* writes files and never moves the trajectory,
    # so the run counts as the preset's (under the preset's hash); a physics --set does not
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import bench_presets as B
    finally:
        sys.path.pop(0)
    d = json.loads((ROOT / "benchmarks" / "results" / "reference_baseline.json").read_text())
    # that run's record, as a run of the preset as it is now (the committed one ran the old law)
    cfg = P.load_config("reference", seed=1)
    now = cfg.config_hash()
    d["params"]["config"] = json.loads(json.dumps(cfg.to_dict()))
    d["params"]["config_hash"] = now
    assert P.config_hash(P._flatten(d["params"]["config"], "reference")) == now
    files = {}
    for name, section, key, value in (("out", "output", "checkpoint_every_s", 0.25), ("rpm", "drum", "rpm", 15)):
        e = json.loads(json.dumps(d))
        e["params"]["config"][section][key] = value
        e["params"]["config_hash"] = P.config_hash(P._flatten(e["params"]["config"], name))
        assert e["params"]["config_hash"] != now
        files[name] = tmp_path / f"{name}.json"
        files[name].write_text(json.dumps(e))
    kept, aside = B.committed_runs([files["out"], files["rpm"]])
    assert [(k["file"], k["config_hash"]) for k in kept] == [(str(files["out"]), now)]
    assert kept[0]["run_config_hash"] != now and kept[0]["angle_deg"] == d["angle_deg"]
    assert [(a[0], a[1]) for a in aside] == [(str(files["rpm"]), "reference")]
