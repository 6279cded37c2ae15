"""Issue 29, defects 1 and 2: the factors are the ones named, and bad inputs are refused (exit 2,
one line naming the cell or option) rather than fitted wrongly."""
import json

import pytest

from analysis.stats.fit_summary import fit_summary
from analysis.stats.rsm import fit_response_surface
from seedcal.data import load_table

from cli_util import run_cli as run


@pytest.fixture
def table9():
    return load_table("table9_bbd_angles")


def _csv(tmp_path, frame, name="data.csv"):
    p = tmp_path / name
    frame.to_csv(p, index=False)
    return p


def _rows(d):
    return {r["source"]: r for r in d["anova"]}


def test_named_factors_leave_an_extra_column_out(table9, tmp_path, capsys):
    """A replicate id beside E, F, G: named factors keep Lack of Fit and Pure Error (4 df from the
    5 centre points), and the left-out column is noted. Unnamed, it is a factor (with a note)."""
    p = _csv(tmp_path, table9.assign(rep=range(1, 18)))
    rc, out, err = run(["fit", p, "--response", "angle_deg", "--factor", "E", "--factor", "F=0.3:0.5",
                        "--factor", "G", "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out)
    assert list(d["factors"]) == ["E", "F", "G"]
    ref = fit_response_surface(table9, "angle_deg", ["E", "F", "G"])
    assert _rows(d)["Pure Error"]["df"] == 4 and _rows(d)["Lack of Fit"]["df"] == 3
    assert _rows(d)["Lack of Fit"]["ss"] == pytest.approx(ref.anova.set_index("source").loc["Lack of Fit", "ss"])
    assert any("not used" in n and "rep" in n for n in d["notes"])
    rc, out, _ = run(["fit", p, "--response", "angle_deg", "--json"], capsys)
    d = json.loads(out)
    assert rc == 0 and "rep" in list(d["factors"])
    assert any("factors not given" in n and "--factor NAME" in n for n in d["notes"])


def test_api_named_factors_note_the_rest(table9):
    fit = fit_response_surface(table9.assign(note="x", rep=range(17)), "angle_deg", factors=["E", "F", "G"])
    assert [f.name for f in fit.factors] == ["E", "F", "G"]
    assert "Pure Error" in set(fit.anova["source"])
    assert any("not used" in n and "note, rep" in n for n in fit.notes)


def test_fit_summary_with_named_factors_not_aliased(table9, tmp_path, capsys):
    p = _csv(tmp_path, table9.assign(rep=range(1, 18)))
    rc, out, err = run(["fit", p, "--response", "angle_deg", "--factor", "E", "--factor", "F", "--factor", "G",
                        "--fit-summary"], capsys)
    assert rc == 0, err
    assert "Suggested: Quadratic" in out
    fs = fit_summary(table9.assign(rep=range(17)), "angle_deg", factors=["E", "F", "G"])
    assert "Suggested: Quadratic" in fs.summary()


def test_capitalised_block_and_design_expert_columns_are_not_factors(table9, tmp_path, capsys):
    blocked = table9.assign(Block=[1] * 9 + [2] * 8)
    fit = fit_response_surface(blocked, "angle_deg")
    assert [f.name for f in fit.factors] == ["E", "F", "G"]
    assert any("'Block' holds 2 blocks" in n for n in fit.notes)
    # Design-Expert's export: Std, Run, Block, Space Type and lettered factor headers
    de = table9.rename(columns={"run": "Run", "E": "Factor 1 A:E", "F": "B:F", "G": "Factor 3 C:G",
                                "angle_deg": "Response 1 R1:angle_deg"})
    de.insert(0, "Std", range(1, 18))
    de.insert(2, "Space Type", ["Edge"] * 17)
    rc, out, err = run(["fit", _csv(tmp_path, de, "de.csv"), "--response", "angle_deg", "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out)
    assert list(d["factors"]) == ["E", "F", "G"] and d["n_runs"] == 17
    ref = fit_response_surface(table9, "angle_deg").to_dict()
    assert d["coefficients"]["coded"] == pytest.approx(ref["coefficients"]["coded"])


@pytest.mark.parametrize("argv, fragment", [
    (["--factor", "E", "--factor", "E=0.01:0.03"], "--factor 'E' given twice"),
    (["--factor", "nosuch"], "--factor 'nosuch': no such factor column"),
])
def test_fit_option_errors(table9_csv, capsys, argv, fragment):
    rc, out, err = run(["fit", table9_csv, "--response", "angle_deg", *argv], capsys)
    assert rc == 2 and out == "" and err.count("\n") == 1 and fragment in err


def test_overflowing_response_is_exit_2_naming_the_cell(table9, tmp_path, capsys):
    p = _csv(tmp_path, table9.assign(angle_deg=table9.angle_deg.where(table9.run != 4, 1e200)))
    rc, out, err = run(["fit", p, "--response", "angle_deg", "--json"], capsys)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "row 4, column 'angle_deg'" in err and "too large" in err


def test_duplicated_header_refused(tmp_path, capsys):
    text = (tmp_path / "x").parent / "dup.csv"
    load_table("table9_bbd_angles").to_csv(text, index=False)
    text.write_text(text.read_text().replace("run,E,F,G", "run,E,F,E", 1))
    rc, out, err = run(["fit", text, "--response", "angle_deg"], capsys)
    assert rc == 2 and "column 'E' appears twice in the header (columns 2 and 4)" in err


def test_invert_named_factors_give_the_curve(table9, tmp_path, capsys):
    """With a replicate-id column, naming E, F, G and fixing G leaves a curve in (E, F), not a
    surface in (E, F, rep)."""
    p = _csv(tmp_path, table9.assign(rep=range(1, 18)))
    rc, out, err = run(["invert", p, "--response", "angle_deg", "--target", "45", "--fix", "G=0.02",
                        "--factor", "E", "--factor", "F", "--factor", "G", "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out)
    assert d["free"] == ["E", "F"] and d["set_dimension"] == 1
    assert any("not used" in n and "rep" in n for n in d["notes"])


@pytest.mark.parametrize("argv, fragment", [
    (["--fix", "G=0.02", "--fix", "G=0.03"], "--fix 'G' given twice"),
    (["--factor", "E", "--factor", "E"], "--factor 'E' given twice"),
])
def test_invert_repeated_options_refused(table9_csv, capsys, argv, fragment):
    rc, out, err = run(["invert", table9_csv, "--response", "angle_deg", "--target", "45", *argv], capsys)
    assert rc == 2 and out == "" and fragment in err


def test_repeated_fix_refused_by_the_shared_parser():
    from analysis.cli._common import number_assignments
    from seedcal.errors import InputError
    with pytest.raises(InputError, match="--fix 'E' given twice"):
        number_assignments(["E=1", "E=2"], "--fix")


@pytest.mark.parametrize("argv, fragment", [
    (["--run-column", "nosuch"], "--run-column 'nosuch': no such column"),
    (["--corrections", "-3"], "--corrections -3: must be 0 or more"),
])
def test_audit_options_refused(table9_csv, tmp_path, capsys, argv, fragment):
    pub = tmp_path / "pub.json"
    pub.write_text(json.dumps({"fit": {"r2": "0.9860"}}))
    rc, out, err = run(["audit", table9_csv, "--response", "angle_deg", "--published", pub, *argv], capsys)
    assert rc == 2 and out == "" and fragment in err


def test_cli_says_plainly_when_the_surface_predicts_worse_than_the_mean(table9, tmp_path, capsys):
    """Pure noise on the Box-Behnken: predicted R2 < 0, said in words at the top, and in --json."""
    import numpy as np
    noise = table9.assign(angle_deg=40 + np.random.default_rng(0).normal(0, 1, len(table9)))  # seed 0: pred. R2 -2.8
    p = _csv(tmp_path, noise)
    rc, out, _ = run(["fit", p, "--response", "angle_deg", "--factor", "E", "--factor", "F", "--factor", "G"], capsys)
    fit = fit_response_surface(noise, "angle_deg", ["E", "F", "G"])
    assert fit.fit_statistics["pred_r2"] < 0
    head = "\n".join(out.splitlines()[:8])
    assert rc == 0 and "NOT ADEQUATE" in head and "WORSE THAN THE MEAN" in head
    rc, out, _ = run(["fit", p, "--response", "angle_deg", "--factor", "E", "--factor", "F", "--factor", "G",
                      "--json"], capsys)
    a = json.loads(out)["adequacy"]
    assert a["adequate"] is False
    assert {c["check"]: c["passed"] for c in a["checks"]}["pred_r2_non_negative"] is False


def test_adequacy_follows_design_experts_rules(table9):
    """Table 9's quadratic passes every rule; its linear model fails lack of fit (p = 0.0156 < 0.05)."""
    quad = fit_response_surface(table9, "angle_deg", ["E", "F", "G"])
    assert quad.adequacy["adequate"] is True
    lin = quad.refit("linear")
    checks = {c["check"]: c for c in lin.adequacy["checks"]}
    lof_p = lin.anova.set_index("source").loc["Lack of Fit", "p"]
    assert lof_p < 0.05 and checks["lack_of_fit_not_significant"]["passed"] is False
    assert lin.adequacy["adequate"] is False and "lack of fit is SIGNIFICANT" in lin.adequacy["verdict"]
    ap = lin.fit_statistics["adeq_precision"]
    assert checks["adeq_precision"]["passed"] is (ap > 4)


def test_terms_alone_do_not_narrow_but_say_so(table9, tmp_path, capsys):
    """--terms choose the model, not the factors: a column in no term still separates design
    points (pure error), and the note says how to leave it out (--factor)."""
    p = _csv(tmp_path, table9.assign(rep=range(1, 18)))
    rc, out, _ = run(["fit", p, "--response", "angle_deg", "--terms", "E,F,G,F^2,G^2", "--json"], capsys)
    d = json.loads(out)
    assert rc == 0 and "Pure Error" not in _rows(d)  # rep makes every run its own point
    assert any("rep in no model term" in n for n in d["notes"])
    rc, out, _ = run(["fit", p, "--response", "angle_deg", "--terms", "E,F,G,F^2,G^2", "--factor", "E",
                      "--factor", "F", "--factor", "G", "--json"], capsys)
    assert rc == 0 and _rows(json.loads(out))["Pure Error"]["df"] == 4
