"""The committed start-up study (data/startup.parquet, `make startup`,
studies/startup.py): start-up from the rest sphere on an order-6 mesh against
the Newton state and its rightmost eigenvalue on the same mesh."""
import numpy as np
import pytest

from capscale.dataset import DatasetError, load_startup
from tests.helpers import import_study


@pytest.fixture(scope="module")
def study():
    try:
        return load_startup()
    except DatasetError as exc:
        pytest.skip(str(exc))


def test_every_settled_start_up_ends_in_the_newton_state(study):
    """Where max|dx/dt| fell to 1e-7 G a (on a plan made at the shape), the
    lengths agree with the Newton state re-solved on its own plan to 1e-5 a
    (issue 15, item 3)."""
    cases, _ = study
    settled = cases[cases["steady"]]
    assert len(settled) >= 5
    for k in ("dLc", "dSc", "dWc"):
        assert settled[k].abs().max() <= 1e-5, settled[["C", "Ca", k]]


def test_the_tail_is_never_slower_than_the_rightmost_mode(study):
    """Linear theory about a stable steady state: the last approach decays at
    the rate of the slowest mode the start excites, so never more slowly than
    -Re(lambda_1) (5 % allowed for the fit over a finite window).  Every case
    here is a tensed state, and stable."""
    cases, _ = study
    fit = cases[cases["tail_points"] >= 5]
    assert len(fit) >= 5
    assert (cases["lambda_re"] < 0).all(), cases[["C", "Ca", "lambda_re"]]
    ratio = fit["tail_rate"] / -fit["lambda_re"]
    assert ratio.min() >= 0.95, fit.assign(ratio=ratio)[["law", "C", "Ca", "ratio"]]


def test_the_series_end_where_the_cases_say(study):
    cases, series = study
    for _, r in cases.iterrows():
        s = series[(series["law"] == r["law"]) & np.isclose(series["C"], r["C"])
                   & np.isclose(series["Ca"], r["Ca"])]
        assert s["Gt"].iloc[0] == 0.0 and s["Gt"].max() == pytest.approx(r["Gt_end"])
        assert s["D"].iloc[0] == pytest.approx(0.0, abs=1e-12)   # the rest sphere


def test_recompute_one_case_of_the_committed_study(study):
    """Skalak C = 5, Ca = 0.5 (the cheapest case) recomputed with the study's
    own function gives the committed row."""
    cases, _ = study
    row = cases[(cases["law"] == "skalak") & np.isclose(cases["C"], 5.0)
                & np.isclose(cases["Ca"], 0.5)]
    if row.empty:
        pytest.skip("C = 5, Ca = 0.5 is not in the study")
    row = row.iloc[0]
    run_case = import_study("startup").run_case
    new, _ = run_case("skalak", 5.0, 0.5, 6, row["t_end"], 2000, row["steady_tol"],
                      row["rtol"], 4, (row["tail_hi"], row["tail_lo"]))
    assert new["resolution"] == row["resolution"]
    for k in ("D", "Lc", "Sc", "Wc"):
        assert new[k] == pytest.approx(row[k], rel=1e-7), k
    for k in ("t_1pct", "t_01pct"):
        assert new[k] == pytest.approx(row[k], abs=0.26), k     # one output apart at most
    assert new["lambda_re"] == pytest.approx(row["lambda_re"], rel=1e-4)
    assert new["tail_rate"] == pytest.approx(row["tail_rate"], rel=2e-2)
