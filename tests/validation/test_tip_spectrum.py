"""The spectrum where the tip goes slack (data/tip_spectrum.parquet, ``make
tip-spectrum``, studies/tip_spectrum.py; book/limits.md).

A membrane without bending under a compressive tension tau < 0 has modes that
grow at |tau| k / (4 mu), fastest at the shortest wavelength the mesh carries.
Where the C = 0.5 tip goes slack (tau_W_x < 0) its states should therefore turn
unstable, with a rate that follows the mesh, while states whose tip is in
tension stay stable."""
import numpy as np
import pandas as pd
import pytest

import capscale
from capscale.analysis.measure import measure
from capscale.dataset import data_dir
from capscale.stability_table import file_hash

TABLE = data_dir() / "tip_spectrum.parquet"
pytestmark = pytest.mark.skipif(not TABLE.is_file(), reason="no data/tip_spectrum.parquet yet")
FOUR_RINGS = "auto_curvature=fit,refine_start=1"
FINER = "auto_12,0.5,30,rim=3,rim_resolve=4,curvature=fit"


@pytest.fixture(scope="module")
def table():
    return pd.read_parquet(TABLE)


def c05_four_rings(table):
    """The C = 0.5 rows on the sweep's resolution (the dataset's states, the
    slack-onset run's and the four-ring end run's), by Ca."""
    t = table[(table.branch == "skalak_C0.5") & ~table.file.str.contains(FINER, regex=False)]
    return t.sort_values("Ca")


def test_each_row_is_its_state_file(table):
    """Every row names a state file with the content it was computed on, and
    its measurements are that state's."""
    root = data_dir().parent
    for r in table.itertuples():
        path = root / r.file
        assert path.is_file(), r.file
        assert file_hash(path) == r.hash, r.file
        st = capscale.load(path)
        assert st.Ca == pytest.approx(r.Ca, rel=1e-12) and st.C == pytest.approx(r.C)
        m = measure(st)
        # tau_W_x near the slack onset is a small difference of large tensions, and
        # its last digits are rounding, which differs between machines (C = 1, Ca 8.5,
        # four rings: tau_L^y = 145, tau_W_x = -0.0032, 3.8e-12 off on another machine)
        assert m.tau_W_x == pytest.approx(r.tau_W_x, rel=1e-9, abs=1e-9), r.file
        assert st.x.shape[0] == r.nodes


def test_the_stages_agree_on_the_verdict(table):
    """P (without the shape derivative of the Stokes operator), the seed stage
    and, where it was run, the exact products give the same sign of the
    rightmost eigenvalue; an exact stage reached its tolerance (against the
    largest |eigenvalue|, the iteration's own test) before its product cap."""
    later = table[table.stage != "P"]
    assert len(later) >= 1
    for r in later.itertuples():
        stages = ["P_re", "seed_re"] + (["exact_re"] if r.stage == "exact" else [])
        signs = {np.sign(max(getattr(r, s))) for s in stages}
        assert len(signs) == 1, (r.file, [getattr(r, s) for s in stages])
        if r.stage == "exact":
            assert r.exact_products < r.max_products, r.file


def test_c05_turns_unstable_once_its_tip_goes_slack(table):
    """Along C = 0.5 on one resolution, ordered by Ca, the verdict changes
    once: every state whose tip is in tension is stable, every state from the
    first unstable one on is slack and unstable, and the rate grows as the tip
    grows more slack.  (A tip only just slack may still be stable: at C = 0.5,
    Ca = 8.71875, tau_W_x = -1.4e-4 and P finds the state stable.)  The
    verdicts are the best stage each row has (rightmost_re)."""
    t = c05_four_rings(table)
    tensed = t[t.tau_W_x > 0]
    assert len(tensed) >= 1 and (tensed.rightmost_re < 0).all(), \
        tensed[["Ca", "tau_W_x", "rightmost_re"]]
    unstable = t.rightmost_re.to_numpy() > 0
    assert unstable.any()
    first = int(np.argmax(unstable))
    after = t.iloc[first:]
    assert unstable[first:].all() and (after.tau_W_x < 0).all(), \
        t[["Ca", "tau_W_x", "rightmost_re"]]
    assert tensed.Ca.max() < after.Ca.min()
    assert (np.diff(after.rightmost_re.to_numpy()) > 0).all()
    assert (np.diff(after.tau_W_x.to_numpy()) < 0).all()


def test_tensed_controls_are_stable(table):
    """C = 1 and 5, whose tips stay in tension (or only touch zero), are stable."""
    c = table[table.branch != "skalak_C0.5"]
    assert len(c) >= 1
    assert (c.rightmost_re < 0).all(), c[["branch", "Ca", "tau_W_x", "rightmost_re"]]


def test_the_growing_mode_sits_at_the_tip(table):
    """The rightmost mode of a slack state has most of its norm within 0.05 a
    of the +x tip."""
    slack = table[(table.tau_W_x < 0) & (table.rightmost_re > 0)]
    assert len(slack) >= 1
    assert (slack.P_mode_share_near_tip > 0.5).all(), slack[["file", "P_mode_share_near_tip"]]


def test_the_rate_follows_the_mesh(table):
    """sigma = |tau| k / (4 mu) with k the mesh's shortest wave, k ~ 1/h: at one
    Ca on two resolutions, sigma / |tau_W_x| scales like 1/h (h the smallest node
    spacing), to 15 % (the tension is not uniform over the mode; a rate set by
    the continuum would give a ratio of 1).  Only where the tip is well slack
    (tau_W_x < -0.01, from Ca = 9 on: wavelengths of 4.6-5.9 node spacings); at
    the onset the mode is longer (22 spacings at 8.75), and the finer run's
    8.71875 state, barely slack, is stable by P as on four rings."""
    c = table[(table.branch == "skalak_C0.5") & (table.tau_W_x < -0.01)]
    finer = c[c.file.str.contains(FINER, regex=False)]
    assert len(finer) >= 1
    for r in finer.itertuples():
        four = c[np.isclose(c.Ca, r.Ca) & ~c.file.str.contains(FINER, regex=False)]
        assert len(four) == 1, r.Ca
        q = four.iloc[0]
        # the same stage on both (P), so that the ratio is the mesh's alone
        rate_ratio = (max(r.P_re) / -r.tau_W_x) / (max(q.P_re) / -q.tau_W_x)
        spacing_ratio = q.node_spacing / r.node_spacing
        assert rate_ratio == pytest.approx(spacing_ratio, rel=0.15), (rate_ratio, spacing_ratio)


@pytest.mark.slow
def test_a_row_recomputed(table):
    """The smallest state's P stage, recomputed: the same rightmost eigenvalues
    (the dense decomposition is deterministic up to round-off)."""
    from tests.helpers import import_study

    study = import_study("tip_spectrum")
    r = table.sort_values("nodes").iloc[0]
    st = capscale.load(data_dir().parent / r.file)
    stage, out = next(study.spectrum(st, int(r.k), int(r.modes), float(r.tol),
                                     int(r.max_products), until="P"))
    assert stage == "P"
    np.testing.assert_allclose(out["P"].real, r.P_re, rtol=1e-6,
                               atol=1e-8 * np.abs(r.P_re).max())
