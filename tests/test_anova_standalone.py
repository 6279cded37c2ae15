"""analysis.stats.anova.anova_table used on its own (a model matrix and a response, no data frame)."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.stats.anova import aliased_columns, anova_table
from seedcal.errors import InputError

HERE = Path(__file__).parent / "textbook"


def test_standalone_matches_published_bbd():
    d = pd.read_csv(HERE / "myers_montgomery_ex7_5_bbd.csv", comment="#")
    A, B, C = (d[c].to_numpy(float) for c in "ABC")
    X = np.column_stack([np.ones(len(d)), A, B, C, A * B, A * C, B * C, A * A, B * B, C * C])
    names = ["Intercept", "A", "B", "C", "AB", "AC", "BC", "A^2", "B^2", "C^2"]
    res = anova_table(X, d["y"].to_numpy(float), list(range(10)), names)
    t = res.table.set_index("source")
    # Myers & Montgomery (2002) Example 7.5 (reliawiki transcription): Model 882.48 F 9.57 p 0.0114;
    # AC 484.00 F 47.22; Residual 51.25 (5); Lack of Fit 33.25 (3) F 1.23 p 0.4774; Pure error 18 (2)
    assert t.loc["Model", "ss"] == pytest.approx(882.48, abs=0.005) and t.loc["Model", "f"] == pytest.approx(9.57, abs=0.005)
    assert t.loc["AC", "f"] == pytest.approx(47.22, abs=0.005)
    assert (t.loc["Residual", "ss"], t.loc["Residual", "df"]) == (pytest.approx(51.25, abs=0.005), 5)
    assert t.loc["Lack of Fit", "p"] == pytest.approx(0.4774, abs=0.00005)
    assert (t.loc["Pure Error", "ss"], t.loc["Pure Error", "df"]) == (pytest.approx(18.0), 2)
    assert res.mse == pytest.approx(10.25) and res.df_resid == 5
    # strict-JSON rows, inapplicable cells None
    rows = res.to_dict()
    assert rows[-1] == {"source": "Cor Total", "ss": pytest.approx(933.7333, abs=1e-4), "df": 14, "ms": None,
                        "f": None, "p": None}


def test_rank_deficiency_and_bad_arguments():
    X = np.column_stack([np.ones(6), [-1, 1, -1, 1, 0, 0], [-1, 1, -1, 1, 0, 0]])
    assert aliased_columns(X) == [2]
    with pytest.raises(InputError):
        anova_table(X, np.arange(6.0), [0, 1, 2], ["Intercept", "a", "b"])
    with pytest.raises(InputError):
        anova_table(X[:, :2], np.arange(6.0), [0, 1], ["Intercept", "a"], ss_type=2)
    with pytest.raises(InputError):
        anova_table(X[:5, :2], np.arange(6.0), [0, 1], ["Intercept", "a"])
