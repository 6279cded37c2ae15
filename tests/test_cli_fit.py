"""`seedcal fit`: exit codes, strict JSON equal to the API's to_dict, atomic --out, one-line errors."""
import json

import pytest

from analysis.cli import main
from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor
from seedcal.data import load_table

from cli_util import run_cli as run

RANGES = ["--factor", "E=0.01:0.03", "--factor", "F=0.3:0.5", "--factor", "G=0.01:0.03"]


def test_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["fit", "--help"])
    assert e.value.code == 0
    assert "--response" in capsys.readouterr().out


def test_json_is_the_api_object(table9_csv, capsys):
    rc, out, err = run(["fit", table9_csv, "--response", "angle_deg", *RANGES, "--json"], capsys)
    assert rc == 0 and err == ""
    assert out.count("\n") == 1
    got = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    api = fit_response_surface(load_table("table9_bbd_angles"), "angle_deg",
                               [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)],
                               where=str(table9_csv)).to_dict()
    assert got == json.loads(json.dumps(api))
    assert got["model"] == "quadratic" and got["n_runs"] == 17


def test_terms_reduce_and_out(table9_csv, tmp_path, capsys):
    out_file = tmp_path / "fit.json"
    rc, out, _ = run(["fit", table9_csv, "--response", "angle_deg", *RANGES, "--terms", "E,F,G,E*G,F*G", "--terms", "F^2,G^2",
                      "--json", "--out", out_file], capsys)
    assert rc == 0
    d = json.loads(out)
    assert d["terms"] == ["Intercept", "E", "F", "G", "E*G", "F*G", "F^2", "G^2"] and d["model"] == "custom"
    assert json.loads(out_file.read_text()) == d
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left behind
    rc, out, _ = run(["fit", table9_csv, "--response", "angle_deg", *RANGES, "--reduce", "--json"], capsys)
    d = json.loads(out)
    assert rc == 0 and "E*F" not in d["terms"] and "G" in d["terms"]
    assert any("kept only for hierarchy: G" in n for n in d["notes"])


def test_text_mode(table9_csv, capsys):
    rc, out, _ = run(["fit", table9_csv, "--response", "angle_deg", *RANGES, "--fit-summary"], capsys)
    assert rc == 0 and "Lack of Fit" in out and "Suggested: Quadratic" in out and "Actual:" in out


@pytest.mark.parametrize("mutate, argv_extra, fragment", [
    (None, ["--response", "angle"], "no response column 'angle'"),
    (None, ["--response", "angle_deg", "--factor", "H=0:1"], "'H'"),
    (None, ["--response", "angle_deg", "--model", "quartic"], "quartic"),
    (lambda d: d.assign(angle_deg=d.angle_deg.where(d.run != 4)), ["--response", "angle_deg"], "row(s) 4"),
    (lambda d: d.astype({"F": object}).assign(F=["x"] + d.F.tolist()[1:]), ["--response", "angle_deg"], "row 1"),
    (lambda d: d.assign(angle_deg=40.0), ["--response", "angle_deg"], "constant"),
    (lambda d: d.head(6), ["--response", "angle_deg"], "6 runs for 10"),
    (None, ["--response", "angle_deg", "--terms", "E,E^3"], "aliased"),
])
def test_bad_input_exit_2(tmp_path, capsys, mutate, argv_extra, fragment):
    d = load_table("table9_bbd_angles")
    if mutate is not None:
        d = mutate(d)
    p = tmp_path / "bad.table9_csv"
    d.to_csv(p, index=False)
    rc, out, err = run(["fit", p, *argv_extra, "--json"], capsys)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err and fragment in err
    if mutate is not None or "angle" in argv_extra:  # data errors name the file (option errors the option)
        assert "bad.table9_csv" in err


def test_missing_file_and_unwritable_out(table9_csv, tmp_path, capsys):
    rc, _, err = run(["fit", tmp_path / "none.table9_csv", "--response", "y"], capsys)
    assert rc == 2 and "no such file" in err
    rc, _, err = run(["fit", table9_csv, "--response", "angle_deg", "--out", tmp_path / "no" / "x.json"], capsys)
    assert rc == 2 and "does not exist" in err
