"""Validation of the pseudo-arclength continuation (solver/arclength.py) on
the fold of the neo-Hookean branch, at order 6 (seconds per point).

At this order the neo-Hookean branch turns back at Ca* = 0.4110 (Lc = 3.7):
beyond it, Ca falls while the capsule keeps lengthening.  The discrete branch
is smooth only between changes of the quadrature plan's tiers, which move Ca
by up to ~1.3e-4 at this order, so the checks allow that much.  The branch is
traced with secant directions (the default); the exact tangents are checked
against it in a slow test.
"""
import numpy as np
import pytest

from capscale.solver.arclength import trace_branch
from capscale.solver.steady import solve


@pytest.fixture(scope="module")
def start():
    st = solve("neo-hookean", 0.0, 0.3, resolution=6)
    assert st.converged
    return st


@pytest.fixture(scope="module")
def branch(start):
    return trace_branch(start, ds=0.1, max_points=7, after_fold=2)


def test_the_branch_passes_a_fold_and_lengthens_beyond_it(branch):
    assert len(branch.folds) == 1
    fold = branch.folds[0]
    assert fold.kind == "maximum"
    df = branch.table()
    # Ca rises to the fold and falls after it; Lc grows all along the branch
    before, after = df[df.s <= fold.point.s], df[df.s >= fold.point.s]
    assert np.all(np.diff(before.Ca) > -2e-4) and np.all(np.diff(after.Ca) < 0)
    assert after.Ca.iloc[-1] < fold.Ca - 1e-4
    assert np.all(np.diff(df.Lc) > 0)
    # no point beyond Ca*: the points away from the fold are solved to max|u| 1e-6,
    # which leaves their Ca uncertain by ~1e-5 relative (see FOLD_TOL)
    assert df.Ca.max() <= fold.Ca + max(fold.Ca_error, 1e-5 * fold.Ca)
    assert fold.Ca_error < 1e-5 * fold.Ca
    # every point solved (the start's residual is measured with a plan made at its
    # shape, not with the one its own solve froze: 3e-6 at this order)
    assert df.residual.iloc[1:].max() <= 1e-6
    # the point nearest the fold is where the tangent turns: dCa/ds ~ 0
    assert abs(fold.point.dCa_ds) < 0.01 * abs(branch.points[0].dCa_ds)


@pytest.mark.slow
def test_the_jacobian_is_nearly_singular_at_the_fold(start):
    """Second witness: the smallest singular value of the Jacobian (dense, at
    this order) at the fold point is a small fraction of its value at the
    start of the branch and at the points that bracketed the fold (measured:
    0.029 at Ca = 0.3, 9e-6 and 2.9e-5 at the bracket, 1.9e-7 at the fold;
    4-5 minutes: four dense Jacobians)."""
    branch = trace_branch(start, ds=0.1, max_points=8, witness="dense", stop_at_fold=True)
    fold = branch.folds[0]
    w = fold.witness
    at_fold = w[fold.point.Ca]
    assert at_fold < 0.1 * w[branch.points[0].Ca]
    assert at_fold < min(v for k, v in w.items() if k != fold.point.Ca)


@pytest.mark.slow
def test_no_steady_state_beyond_the_fold_by_natural_continuation(branch):
    """Steps in Ca from the fold point cannot go beyond Ca* (+0.5 %), while the
    arclength solve to the same target reports the fold, at the same Ca*
    (slow: the natural solve that must fail took 466 s on a loaded machine)."""
    fold = branch.folds[0]
    near = branch.state(fold.point)
    target = fold.Ca * 1.005
    st = solve("neo-hookean", 0.0, target, resolution=6, initial=near)
    assert not st.converged
    arc = solve("neo-hookean", 0.0, target, resolution=6, initial=branch.state(branch.points[1]),
                continuation="arclength")
    assert not arc.converged and "fold at Ca*" in arc.reason
    other = float(arc.reason.split("Ca* = ")[1].split()[0])
    assert other == pytest.approx(fold.Ca, abs=3e-4)


def test_arclength_solve_below_the_fold_equals_the_natural_one(start):
    a = solve("neo-hookean", 0.0, 0.39, resolution=6, initial=start, continuation="arclength")
    n = solve("neo-hookean", 0.0, 0.39, resolution=6, initial=start)
    assert a.converged and n.converged
    assert np.abs(a.x - n.x).max() < 1e-4


@pytest.mark.slow
def test_exact_tangents_find_the_same_fold(start, branch):
    """Tangents solved with the residual's rule (one accurate linear solve per
    point, folds bracketed by dCa/ds and located by regula falsi) find the
    fold of the secant tracing, within the quadrature plan's jumps of Ca
    (1.3e-4).  Near a fold Lc - Lc* ~ k (Ca* - Ca)^(1/2), k ~ 3 on this branch,
    so such a jump moves the length of the point nearest the fold by ~1 %.
    (Measured under load: Ca* 0.4109902 secant, 0.4109829 exact; 152 s
    against 284 s, 697 against 1308 GMRES products.)"""
    exact = trace_branch(start, ds=0.1, max_points=8, tangents="exact", stop_at_fold=True)
    assert len(exact.folds) == 1 and exact.folds[0].kind == "maximum"
    assert exact.folds[0].Ca == pytest.approx(branch.folds[0].Ca, abs=1.5e-4)
    assert exact.folds[0].point.x[:, 0].max() == pytest.approx(
        branch.folds[0].point.x[:, 0].max(), rel=1e-2)
