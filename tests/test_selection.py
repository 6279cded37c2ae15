"""Forward and stepwise selection (issue 29) beside backward elimination, on Table 9."""
import pytest

from analysis.stats.reduction import backward_elimination, forward_selection, stepwise_selection
from analysis.stats.rsm import fit_response_surface
from seedcal.data import load_table
from seedcal.errors import InputError


@pytest.fixture(scope="module")
def fit():
    return fit_response_surface(load_table("table9_bbd_angles"), "angle_deg", ["E", "F", "G"])


def test_forward_and_stepwise_reach_backwards_model(fit):
    back = backward_elimination(fit)
    fwd = forward_selection(fit)
    step = stepwise_selection(fit)
    assert fwd.final_terms == back.final_terms == step.final_terms
    assert fwd.final_terms == ["Intercept", "E", "F", "G", "E*G", "F*G", "F^2", "G^2"]
    assert fwd.added[0]["term"] == "F"  # the largest effect enters first


def test_forward_enters_terms_by_their_partial_p(fit):
    """Each entry's p is its partial p in the model it entered, below alpha in; every term left out
    has p >= alpha in when added to the final model."""
    fwd = forward_selection(fit, alpha_in=0.1)
    names = [r["term"] for r in fwd.added]
    for k, r in enumerate(fwd.added):
        have = set()
        for prev in fwd.added[: k + 1]:
            have |= {prev["term"], *prev.get("with_parents", [])}
        m = fit.refit(sorted(have, key=fit.terms.index))
        assert r["p"] == pytest.approx(float(m.anova.set_index("source").loc[r["term"], "p"]))
        assert r["p"] < 0.1
    for t in ("E*F", "E^2"):
        assert t not in names
        m = fwd.fit.refit(fwd.fit.terms[1:] + [t])
        assert float(m.anova.set_index("source").loc[t, "p"]) >= 0.1
    g2 = next(r for r in fwd.added if r["term"] == "G^2")
    assert g2["with_parents"] == ["G"]  # hierarchy: G^2 brings G in


def test_strict_alpha_in_stops_early(fit):
    fwd = forward_selection(fit, alpha_in=0.001)
    assert fwd.final_terms == ["Intercept", "F"]
    assert "not entered" in fwd.summary()


def test_bad_alphas_refused(fit):
    with pytest.raises(InputError, match="alpha_in"):
        forward_selection(fit, alpha_in=0)
    with pytest.raises(InputError, match="alpha_out"):
        stepwise_selection(fit, alpha_out=1.5)
