"""analysis.convergence: the discretisation error of each state from its two
rows (the dataset's and the finer re-solve) in a convergence table."""
import numpy as np
import pandas as pd
import pytest

from capscale.analysis.convergence import resolution_changes, select, worst_by_group


def rows(C, Ca, label, Lc, converged=True):
    return dict(law="skalak", C=C, Ca=Ca, resolution=label, Lc=Lc, converged=converged)


def test_changes_pair_the_rows_of_each_state():
    t = pd.DataFrame([rows(1.0, 1.0, "dataset", 2.0), rows(1.0, 1.0, "fine", 2.002),
                      rows(1.0, 2.0, "dataset", 3.0), rows(1.0, 2.0, "fine", 2.97),
                      rows(5.0, 2.0, "dataset", 3.0)])
    d = resolution_changes(t, ["Lc"])
    assert list(d.Ca) == [1.0, 2.0]                # the unpaired C = 5 state is left out
    np.testing.assert_allclose(d.Lc_err, [0.002, 0.03])
    np.testing.assert_allclose(d.Lc_rel, [0.002 / 2.002, 0.03 / 2.97])
    assert len(select(d, "skalak", 1.0, (1.5, 3))) == 1
    with pytest.raises(ValueError, match="C=5.0"):
        resolution_changes(t, ["Lc"], strict=True)


def test_a_failed_fine_solve_is_no_measurement():
    t = pd.DataFrame([rows(1.0, 1.0, "dataset", 2.0),
                      rows(1.0, 1.0, "fine", np.nan, converged=False)])
    assert resolution_changes(t, ["Lc"]).empty
    with pytest.raises(ValueError, match="converged"):
        resolution_changes(t, ["Lc"], strict=True)


def test_the_fine_label_must_be_unambiguous():
    t = pd.DataFrame([rows(1.0, 1.0, "dataset", 2.0), rows(1.0, 1.0, "a", 2.0),
                      rows(1.0, 1.0, "b", 2.0)])
    with pytest.raises(ValueError, match="say which"):
        resolution_changes(t, ["Lc"])
    assert resolution_changes(t, ["Lc"], fine="b").Lc_rel.iloc[0] == 0.0


def test_worst_by_group_takes_the_largest_change_of_each_group():
    t = pd.DataFrame([dict(rows(1.0, 1.0, "dataset", 2.0), Wc=1.0),
                      dict(rows(1.0, 1.0, "fine", 2.002), Wc=1.0),
                      dict(rows(1.0, 2.0, "dataset", 3.0), Wc=0.5),
                      dict(rows(1.0, 2.0, "fine", 3.0), Wc=0.4)])
    d = resolution_changes(t, ["Lc", "Wc"])
    w = worst_by_group(d, {"length": ("Lc",), "both": ("Lc", "Wc")})
    assert w["length"] == pytest.approx(0.002 / 2.002)
    assert w["both"] == pytest.approx(0.25)
