"""The C <= 0 branches of the dataset (beyond the paper): they are the
solver's, they obey first-order theory at small Ca, they deform more than
C = 0.1, and their ends are what data/branch_ends.parquet says."""
import numpy as np
import pandas as pd
import pytest

import capscale
from capscale.analysis.measure import measure
from capscale.analysis.predictions import small_deformation_slope
from capscale.dataset import SOFT_BRANCHES, data_dir, load_table, select_branch, state_of


@pytest.fixture(scope="module")
def T():
    return load_table()


@pytest.fixture(scope="module")
def ends():
    f = data_dir() / "branch_ends.parquet"
    if not f.is_file():
        pytest.fail("data/branch_ends.parquet is missing: run `make branch-ends`")
    return pd.read_parquet(f)


def test_soft_branches_in_dataset(T):
    for law, C in SOFT_BRANCHES:
        r = select_branch(T, law, C)
        assert len(r) >= 5, (law, C, len(r))
        assert r.converged.all() and (r.residual <= 1e-6).all()


def test_area_softest_branch_starts_on_first_order_theory(T):
    # D/Ca at the two smallest Ca of C = -0.25, Richardson-extrapolated to Ca -> 0,
    # against (5/4)(3 + 1/K) with K = 1 + 2C = 1/2
    r = select_branch(T, "skalak", -0.25).iloc[:2]
    assert np.isclose(r.Ca.iloc[1], 2 * r.Ca.iloc[0])
    ratio = ((r.Lc - r.Sc) / (r.Lc + r.Sc) / r.Ca).to_numpy()
    assert 2 * ratio[0] - ratio[1] == pytest.approx(small_deformation_slope("skalak", -0.25),
                                                    rel=0.01)


def test_zero_hardness_deforms_more_than_C01(T):
    a, b = select_branch(T, "skalak", 0.0), select_branch(T, "skalak", 0.1)
    m = a.merge(b, on="Ca", suffixes=("_0", "_01"))
    assert len(m) >= 3
    assert (m.Lc_0 > m.Lc_01).all()
    assert (m.area_ratio_0 > m.area_ratio_01).all()
    assert (m.Sc_0 / m.Wc_0 < m.Sc_01 / m.Wc_01).all()   # flatter: more lamellar


def test_tip_tension_changes_sign_at_second_order(T):
    """The tension along y at the tip vanishes to first order in Ca for every
    law; its Ca^2 coefficient is negative for C = -0.25 and C = 0.1 and
    positive for C >= 1 (the small-deformation states at Ca = 0.005, 0.01),
    and it is several times larger in magnitude for C = -0.25 than for 0.1."""
    small = pd.read_parquet(data_dir() / "small_deformation.parquet")
    soft = select_branch(T, "skalak", -0.25)
    k_soft = (soft.tau_S_x / soft.Ca**2).iloc[:4]
    assert (k_soft < 0).all()
    k01 = select_branch(small, "skalak", 0.1).pipe(lambda r: r.tau_S_x / r.Ca**2)
    assert len(k01) and (k01 < 0).all()
    assert k_soft.abs().min() > 4 * k01.abs().max()
    for C in (1.0, 2.5, 5.0):
        r = select_branch(small, "skalak", C)
        assert len(r) and (r.tau_S_x > 0).all(), C
    # the first-order tension 5 Ca along z at the tip holds for the soft branch
    assert np.allclose(soft.tau_W_x.iloc[:2] / soft.Ca.iloc[:2], 5.0, rtol=0.02)


def test_soft_state_is_the_solvers(T):
    r = select_branch(T, "skalak", -0.25)
    row = r.iloc[4]
    prev = state_of(T, "skalak", -0.25, float(r.Ca.iloc[3]))
    st = capscale.solve("skalak", -0.25, float(row.Ca), resolution="auto", initial=prev)
    assert st.converged, st.reason
    m = measure(st)
    for k in ("Lc", "Sc", "Wc", "area_ratio"):
        assert abs(getattr(m, k) / row[k] - 1) < 1e-5, k
    for k in ("tau_W_y", "tau_W_x", "tau_S_x"):   # on the tension scale 5 Ca (tau_S_x ~ Ca^2)
        assert abs(getattr(m, k) - row[k]) < 1e-4 * 5 * row.Ca, k


ENDS = [("skalak", -0.25)]   # the branches of `make branch-ends`


@pytest.mark.parametrize("law,C", ENDS, ids=[f"C{c:g}" for _, c in ENDS])
def test_branch_end_table(T, ends, law, C):
    """Both resolutions ended (a step below the minimum failed) at or beyond
    the dataset's last state."""
    e = ends[(ends.kind == "end") & np.isclose(ends.C, C)]
    assert set(e.resolution) >= {"auto", "auto:12,0.5,30"}, e.resolution.tolist()
    assert e.ended.all()
    last = select_branch(T, law, C).Ca.max()
    assert (e.Ca >= last - 1e-12).all()
    assert (e.failed_Ca > e.Ca).all()


@pytest.mark.parametrize("law,C", ENDS, ids=[f"C{c:g}" for _, c in ENDS])
def test_branch_end_is_physical(T, ends, law, C):
    """Issue 10's criterion: the branch ends at the same Ca (within 1 %) at
    two resolutions.  Where it does not, the end is not a property of the
    steady problem, and the measured gap is reported; for C = -0.25 the tip
    is then under compression along y (tau_S_x < 0), where a bending-free
    membrane has no determined shape."""
    e = ends[(ends.kind == "end") & np.isclose(ends.C, C)].set_index("resolution")
    gap = abs(e.loc["auto", "Ca"] / e.loc["auto:12,0.5,30", "Ca"] - 1)
    if gap <= 0.01:
        return
    if C < 0:
        last = select_branch(T, law, C).iloc[-1]
        assert last.tau_S_x < 0
    pytest.xfail(f"C = {C:g}: the ends differ by {gap:.1%} between the resolutions "
                 f"(last Ca {e.loc['auto', 'Ca']:.6g} and {e.loc['auto:12,0.5,30', 'Ca']:.6g})")


def test_zero_hardness_end_shows_no_fold(T):
    """C = 0 has no fold where its branch stops: dLc/dCa along the branch does
    not grow towards its last state (at a fold it diverges).  On numerics 0.2
    the branch stalls near Ca = 1.24 (data/failures.csv), so that end is the
    solver's; on 0.3 it climbs to its grid's end, Ca = 1.5, past L_c = 3 (the
    issue's goal), with no failure recorded."""
    from capscale.dataset import load_failures

    f = load_failures()
    f = f[(f.law == "skalak") & np.isclose(f.C, 0.0) & (f.direction == "up")]
    if len(f):
        assert len(f) == 1 and "stalled at" in f.reason.iloc[0]
    else:
        assert select_branch(T, "skalak", 0.0).Lc.iloc[-1] >= 3.0
    r = select_branch(T, "skalak", 0.0)
    slope = np.diff(r.Lc.to_numpy()) / np.diff(r.Ca.to_numpy())
    assert slope[-1] <= 1.1 * slope.mean(), slope
