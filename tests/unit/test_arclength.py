"""Pseudo-arclength continuation (solver/arclength.py): the fold-location
arithmetic, the bordered residual and Jacobian, and the input checks."""
import math

import numpy as np
import pytest

from capscale.solver.arclength import (MIN_PARABOLIC_GAP, ArclengthCorrector, arc_weights,
                                       hermite_extremum, illinois_point,
                                       next_parabolic_abscissa, parabola_extremum,
                                       trace_branch)
from capscale.solver.newton import SolverOptions
from capscale.solver.problem import Problem
from capscale.solver.state import State
from capscale.solver.steady import solve


@pytest.mark.parametrize("s_star", [0.13, 0.5, 0.91])
def test_hermite_extremum_is_exact_for_a_parabola(s_star):
    """Ca(s) = 0.4 - 2 (s - s*)^2 near a fold is a cubic Hermite interpolant's
    own case: the extremum comes out exactly."""
    def f(s):
        return 0.4 - 2.0 * (s - s_star) ** 2

    def g(s):
        return -4.0 * (s - s_star)
    s, v = hermite_extremum(0.0, f(0.0), g(0.0), 1.0, f(1.0), g(1.0))
    assert s == pytest.approx(s_star, abs=1e-12)
    assert v == pytest.approx(0.4, abs=1e-12)


def test_hermite_extremum_of_a_cubic_and_a_minimum():
    """f = s^3 - 3 s on [0, 2]: minimum at s = 1, f = -2 (slopes -3 and 9)."""
    s, v = hermite_extremum(0.0, 0.0, -3.0, 2.0, 2.0, 9.0)
    assert (s, v) == pytest.approx((1.0, -2.0), abs=1e-12)
    with pytest.raises(ValueError, match="empty"):
        hermite_extremum(1.0, 0.0, 1.0, 1.0, 0.0, -1.0)


def test_illinois_point_is_the_secant_root_clamped_inside():
    assert illinois_point(0.0, 1.0, 1.0, -3.0, 0) == pytest.approx(0.25)
    # a root near an end is pulled to the inner 80 % of the bracket
    assert illinois_point(0.0, 1e-6, 1.0, -1.0, 0) == pytest.approx(0.1)
    # the end kept twice weighs half: the point moves towards it
    assert illinois_point(0.0, 1.0, 1.0, -1.0, -1) < 0.5 < illinois_point(0.0, 1.0, 1.0, -1.0, 1)


@pytest.mark.parametrize("s_star", [-0.4, 0.37, 2.5])
def test_parabola_extremum_recovers_the_vertex(s_star):
    """Three points of Ca = 0.41 - 3 (s - s*)^2 give back s*, 0.41 and the
    curvature, also when the vertex lies outside the points."""
    def f(s):
        return 0.41 - 3.0 * (s - s_star) ** 2
    pts = (0.0, 0.3, 1.1)
    s, v, c = parabola_extremum(*[q for p in pts for q in (p, f(p))])
    assert (s, v, c) == pytest.approx((s_star, 0.41, -3.0), abs=1e-12)
    with pytest.raises(ValueError, match="distinct"):
        parabola_extremum(0.0, 1.0, 0.0, 2.0, 1.0, 0.5)


def test_parabola_extremum_of_collinear_points_is_the_middle_one():
    assert parabola_extremum(0.0, 1.0, 1.0, 2.0, 2.0, 3.0) == (1.0, 2.0, 0.0)


def test_next_parabolic_abscissa_vertex_golden_and_midpoint():
    def g(s):
        return -(s - 0.3) ** 2
    pts = [(s, g(s)) for s in (0.0, 0.5, 1.0)]
    # the vertex of an exact parabola, well inside and away from the points
    assert next_parabolic_abscissa(pts, 1) == pytest.approx(0.3)
    # a vertex on a solved point: golden section of the wider interval instead
    pts = [(s, g(s)) for s in (0.0, 0.3, 1.0)]
    v = next_parabolic_abscissa(pts, 1)
    assert 0.3 < v < 1.0 and abs(v - 0.3) > MIN_PARABOLIC_GAP
    # the best point at an end: the bracket is not closed, bisect next to it
    assert next_parabolic_abscissa([(0.0, 1.0), (1.0, 0.0)], 0) == pytest.approx(0.5)
    assert next_parabolic_abscissa([(0.0, 0.0), (1.0, 0.5), (3.0, 1.0)], 2) == pytest.approx(2.0)


def test_arc_weights_measure_the_rms_shape_change_and_ca():
    w = arc_weights(4)
    dz = np.array([0.1, -0.1, 0.1, -0.1, 123.0, 0.5])   # m (index 4) is not measured
    assert math.sqrt(dz @ (w * dz)) == pytest.approx(math.sqrt(0.01 + 0.25))


@pytest.fixture(scope="module")
def nh_state():
    """A converged neo-Hookean state at order 5 (seconds)."""
    st = solve("neo-hookean", 0.0, 0.2, resolution=5, tol=1e-9)
    assert st.converged
    return st


def test_bordered_jacobian_matches_finite_differences_of_the_residual(nh_state):
    """The bordered Jacobian (shape block, exact dR/dCa column, arclength row)
    applied with the residual's own rule equals a central difference of the
    bordered residual, in a random direction and along Ca alone."""
    st = nh_state
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution)
    rng = np.random.default_rng(0)
    c = ArclengthCorrector(prob, st.x, st.Ca, None, None, SolverOptions())
    tangent = rng.standard_normal(c.nf + 2)
    c = ArclengthCorrector(prob, st.x, st.Ca, tangent, np.zeros(c.nf + 2), SolverOptions())
    z = c.pack(st.x, st.multiplier * st.Ca)
    plan = prob.plan(st.x)
    R, info = c.residual(z, plan)
    jv = c.jacobian_action(z, info, plan)
    for v in (rng.standard_normal(z.size), np.eye(z.size)[-1]):
        v = v / np.linalg.norm(v)
        h = 1e-6
        fd = (c.residual(z + h * v, plan, matrix=False)[0]
              - c.residual(z - h * v, plan, matrix=False)[0]) / (2 * h)
        assert np.abs(jv(v) - fd).max() < 1e-4 * np.abs(fd).max()


def test_tangent_at_a_steady_state_is_the_derivative_along_the_branch(nh_state):
    """The unit tangent's shape part over its Ca part is dx/dCa: compared with
    the central difference of two steady states at Ca +- 0.002."""
    st = nh_state
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution)
    c = ArclengthCorrector(prob, st.x, st.Ca, None, None, SolverOptions())
    t, _ = c.tangent_at(c.pack(st.x, st.multiplier * st.Ca), c.tangent)
    assert t[-1] > 0
    up, down = (solve(st.law, st.C, st.Ca + d, resolution=st.resolution, initial=st, tol=1e-10)
                for d in (0.002, -0.002))
    fd = (up.x - down.x).ravel()[prob.mesh.free.ravel()] / 0.004
    dxdCa = t[:-2] / t[-1]
    assert np.abs(dxdCa - fd).max() < 1e-3 * np.abs(fd).max()


def test_trace_branch_rejects_bad_input(nh_state):
    failed = State(**{**nh_state.__dict__, "converged": False, "reason": "test"})
    with pytest.raises(ValueError, match="converged start"):
        trace_branch(failed)
    for kw, msg in ((dict(ds=0.0), "ds must be"), (dict(ds=1.0, ds_max=0.5), "ds_min <= ds"),
                    (dict(max_points=0), "max_points"), (dict(Ca_min=1.0, Ca_max=0.5), "Ca_min"),
                    (dict(witness="svd"), "witness"), (dict(tangents="cheap"), "tangents")):
        with pytest.raises(ValueError, match=msg):
            trace_branch(nh_state, **kw)


def test_solve_rejects_an_unknown_continuation():
    with pytest.raises(ValueError, match="continuation must be one of"):
        solve("skalak", 1.0, 0.1, resolution=4, continuation="pseudo")
