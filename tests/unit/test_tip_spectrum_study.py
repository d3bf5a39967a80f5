"""studies/tip_spectrum.py on a small compressed state: C = 1 at Ca = 0.01
(order 10, 331 nodes), whose top is compressed (tau_W^y ~ -5 Ca), so that its
rightmost mode grows and sits at the top point (book/limits.md, Stability)."""
import numpy as np
import pandas as pd
import pytest

import capscale
from capscale.analysis.measure import measure
from capscale.dataset import data_dir
from tests.helpers import import_study

STATE = data_dir() / "small" / "skalak_C1" / "Ca_0.01000.npz"


@pytest.fixture(scope="module")
def stages():
    study = import_study("tip_spectrum")
    st = capscale.load(STATE)
    return study, st, {stage: dict(out) for stage, out in study.spectrum(st, 2, 1, 1e-4, 60)}


def test_three_stages_find_the_same_growing_mode(stages):
    _, st, s = stages
    P, seed, exact = (np.max(s[k][k].real) for k in ("P", "seed", "exact"))
    assert measure(st).tau_W_y < 0
    assert P > 0 and seed > 0 and exact > 0
    # the seed adds the Stokes shape derivative (on the Newton rule): close to
    # the exact products, closer than P
    assert abs(seed - exact) <= abs(P - exact)
    assert s["exact"]["exact_residuals"].max() <= 1e-4
    assert s["exact"]["exact_products"] < 60
    # P's rightmost mode peaks on the y axis, at the compressed top
    peak = np.asarray(s["P"]["P_mode_peak"])
    assert abs(peak[1]) > 0.9 and abs(peak[0]) < 1e-9 and abs(peak[2]) < 1e-9


def test_a_row_carries_its_stages_and_provenance(stages, tmp_path):
    study, st, s = stages
    m = measure(st)
    settings = dict(k=2, modes=1, tol=1e-4, max_products=60)
    row = study.row_of("x.npz", "h", st, m, s["exact"], "exact", settings)
    assert row["stage"] == "exact" and row["version"] == capscale.__version__
    assert row["rightmost_re"] == pytest.approx(np.max(s["exact"]["exact"].real))
    assert row["growth_rate_G"] == pytest.approx(row["rightmost_re"] / st.Ca)
    assert len(row["P_re"]) == 2 and len(row["exact_re"]) == 1
    partial = study.row_of("x.npz", "h", st, m, s["P"], "P", settings)
    assert "seed_re" not in partial and partial["rightmost_re"] == pytest.approx(
        np.max(s["P"]["P"].real))
    t = pd.DataFrame([row])
    assert study.done(t, "x.npz", "h", settings, "exact")
    assert not study.done(t, "x.npz", "other", settings, "P")
    assert not study.done(t, "x.npz", "h", dict(settings, k=4), "P")
