"""The steady-state driver: convergence, conservation, provenance, failures."""
import dataclasses
import json

import numpy as np
import pytest

import capscale
from capscale.solver.steady import Problem


@pytest.fixture(scope="module")
def state_c1():
    return capscale.solve("skalak", 1.0, 0.5, resolution=8)


def test_converged_state_is_at_rest(state_c1):
    st = state_c1
    assert st.converged and st.residual <= 1e-6 and st.volume_error <= 1e-6
    # recompute the velocity independently of the driver
    u = capscale.velocity("skalak", 1.0, 0.5, st.x, resolution=8)
    assert np.abs(u).max() <= 2e-6 * 0.5
    Lc, Sc, Wc = st.extents()
    assert Lc > 1.3 and Sc < 0.8 and Lc * Sc * Wc == pytest.approx(1.0, rel=0.3)


def test_steady_residual_is_the_solver_stopping_quantity(state_c1):
    """capscale.steady_residual recomputes max|u/Ca + m n| from the saved
    shape, with a quadrature plan made at that shape: within the tolerance of
    a converged state (the driver's last residuals use a plan frozen a few
    steps earlier, which differs by the plan's quadrature error, here 1.6e-7
    against 8.5e-7), and far larger once the shape is moved off it."""
    st = state_c1
    r = capscale.steady_residual(st)
    assert r <= 2e-6 and st.residual <= 1e-6
    moved = dataclasses.replace(st, x=st.x * np.array([1.001, 1.0, 1.0]))
    assert capscale.steady_residual(moved) > 100 * max(r, 1e-9)


def test_provenance_and_roundtrip(state_c1, tmp_path):
    st = state_c1
    s = st.summary()
    for key in ("law", "C", "Ca", "resolution", "residual", "volume_error", "version",
                "wall_time", "iterations"):
        assert key in s
    json.dumps(s)
    p = st.save(tmp_path / "s.npz")
    back = capscale.load(p)
    assert np.array_equal(back.x, st.x) and back.Ca == st.Ca and back.resolution == st.resolution
    from capscale.solver.numerics import NUMERICS
    assert st.numerics == NUMERICS and back.numerics == NUMERICS and s["numerics"] == NUMERICS
    # a file written before the field existed loads with the numerics unrecorded
    z = np.load(p)
    meta = json.loads(str(z["meta"]))
    del meta["numerics"]
    np.savez(tmp_path / "old.npz", x=z["x"], meta=np.array(json.dumps(meta)))
    assert capscale.load(tmp_path / "old.npz").numerics == ""
    vtk = st.to_vtk(tmp_path / "s.vtu")
    import meshio
    m = meshio.read(vtk)
    assert m.points.shape[0] > 8 * 0.8 * st.x.shape[0]


def test_continuation_is_cheaper_than_from_sphere(state_c1):
    from_sphere = capscale.solve("skalak", 1.0, 0.75, resolution=8)
    cont = capscale.solve("skalak", 1.0, 0.75, resolution=8, initial=state_c1)
    assert cont.converged and from_sphere.converged
    assert np.abs(cont.x - from_sphere.x).max() < 1e-5
    work = lambda s: s.iterations + s.linear_iterations  # velocity evaluations  # noqa: E731
    assert work(cont) < 0.5 * work(from_sphere)


def test_secant_predictor_uses_a_neighbour_on_another_mesh(state_c1):
    """``previous`` on another resolution than the target is resampled onto
    it for the secant with ``mesh_secant`` (a sweep adding tip rings): the first guess is much
    closer to the steady state than the plain continuation's, and the state
    is the same."""
    ini = capscale.solve("skalak", 1.0, 0.75, resolution=6, initial=state_c1)
    plain = capscale.solve("skalak", 1.0, 1.0, resolution=6, initial=ini)
    secant = capscale.solve("skalak", 1.0, 1.0, resolution=6, initial=ini, previous=state_c1,
                            mesh_secant=1)
    off = capscale.solve("skalak", 1.0, 1.0, resolution=6, initial=ini, previous=state_c1,
                         mesh_secant=0)
    assert state_c1.resolution != secant.resolution
    assert plain.converged and secant.converged
    assert secant.history[0] < 0.3 * plain.history[0]
    assert off.history[0] == plain.history[0]     # off: the 0.2 path, no secant
    assert np.abs(secant.x - plain.x).max() < 1e-5


def test_failure_is_reported_not_hidden():
    st = capscale.solve("skalak", 1.0, 0.5, resolution=6, max_newton=1, prestretch=1.0)
    assert not st.converged and st.reason and st.status == "failed"


@pytest.mark.parametrize("kwargs,match", [
    (dict(law="skalak", C=-0.7, Ca=1.0), "-0.5"),
    (dict(law="foo", C=1.0, Ca=1.0), "unknown membrane law"),
    (dict(law="skalak", C=1.0, Ca=-1.0), "Ca"),
    (dict(law="skalak", C=1.0, Ca=float("nan")), "Ca"),
])
def test_bad_parameters_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Problem.make(resolution=6, **kwargs)


def test_zero_ca_is_the_sphere():
    st = capscale.solve("skalak", 1.0, 0.0, resolution=6)
    assert st.converged and np.allclose(np.abs(st.x).max(axis=0), 1.0)


def test_no_branch_leaves_the_sphere_without_an_area_modulus():
    """Skalak C = -0.5 (Ga = Gs(1 + 2C) = 0): the sphere's first-order response
    is unbounded and an isotropic stretch is compressive at once, so the solve
    from the sphere fails at once with that reason (it used to climb for
    minutes); just above, C = -0.45, the isotropic tension is still positive."""
    from capscale.solver.laws import skalak_tensions

    st = capscale.solve("skalak", -0.5, 0.002, resolution=6)
    assert not st.converged and st.iterations == 0 and "1 + 2C = 0" in st.reason
    assert st.residual == pytest.approx(1.0, rel=1e-6)    # the sphere: u = u_inf
    lam = 1.01
    assert skalak_tensions(lam, lam, -0.5)[0] < 0 < skalak_tensions(lam, lam, -0.45)[0]


def test_quadrature_override_is_used_and_recorded(state_c1, tmp_path):
    """A finer single-layer rule moves the steady state by no more than the
    default rule's quadrature error, and is stored with the state."""
    fine = capscale.solve("skalak", 1.0, 0.5, resolution=state_c1.resolution, initial=state_c1,
                          quadrature=dict(q=24, q_up=24))
    assert fine.converged and fine.quadrature == dict(q=24, q_up=24)
    assert 0 < np.abs(fine.x - state_c1.x).max() < 1e-4
    back = capscale.load(fine.save(tmp_path / "f.npz"))
    assert back.quadrature == dict(q=24, q_up=24)
    assert state_c1.quadrature is None


@pytest.mark.parametrize("quad,match", [(dict(qq=3), "unknown quadrature"),
                                        (dict(q=1), "integer"),
                                        (dict(near=0.1, polar=0.3), "polar")])
def test_bad_quadrature_raises(quad, match):
    with pytest.raises(ValueError, match=match):
        Problem.make("skalak", 1.0, 1.0, 6, quadrature=quad)


def test_graded_mesh_solves_and_resamples():
    """A graded resolution is solved like any other, from the sphere and by
    continuation from a state resampled off a uniform mesh; both agree with
    the uniform mesh to its discretisation error."""
    uni = capscale.solve("skalak", 1.0, 0.3, resolution="6,2,1")
    gr = capscale.solve("skalak", 1.0, 0.3, resolution="6,2,1,2")
    via = capscale.solve("skalak", 1.0, 0.3, resolution="6,2,1,2", initial=uni)
    assert uni.converged and gr.converged and via.converged
    assert np.allclose(gr.extents(), uni.extents(), rtol=1e-4)
    assert np.allclose(via.extents(), gr.extents(), rtol=1e-6)


def _spoil_cheap_jacobian(monkeypatch, factor: float) -> list:
    """Scale every J v of the cheap shape derivative (JACOBIAN_RULE) by
    ``factor``; returns the list to which the rules of the other (accurate)
    products are appended as the solves run."""
    import capscale.solver.newton as newton
    from capscale.solver.quadrature import JACOBIAN_RULE

    exact = newton.Newton.jacobian_action
    accurate = []

    def spoiled(self, z, info, plan):
        jv = exact(self, z, info, plan)
        if plan.rule == JACOBIAN_RULE:
            return lambda v: factor * jv(v)
        accurate.append(plan.rule)
        return jv

    monkeypatch.setattr(newton.Newton, "jacobian_action", spoiled)
    return accurate


def test_slow_newton_switches_to_the_exact_shape_derivative(monkeypatch):
    """With ``slow_newton``, once a full Newton step gains less than that
    factor the Jacobian products take the shape derivative with the
    residual's own rule.  A cheap Jacobian made 4x too stiff (steps 4x too
    short, as the cheap rule's error at pointed tips does in effect) then
    still converges in a few steps; without the switch (and without
    ``cut_switch``) the same solve stagnates."""
    import capscale.solver.newton as newton

    start = capscale.solve("skalak", 1.0, 0.3, resolution=8)
    _spoil_cheap_jacobian(monkeypatch, 4.0)
    st = capscale.solve("skalak", 1.0, 0.4, resolution=8, initial=start, max_newton=30,
                        slow_newton=newton.RESCUE_SLOW_NEWTON)
    assert st.converged and st.iterations <= 6, (st.reason, st.history)
    st = capscale.solve("skalak", 1.0, 0.4, resolution=8, initial=start, max_newton=30,
                        slow_newton=0.0, cut_switch=0.0)
    assert not st.converged and "stagnated" in st.reason


def test_switch_below_keeps_the_cheap_rule_while_far_from_the_solution(monkeypatch):
    """``switch_below``: the slow-Newton switch waits until max|u| has come
    down to that level.  With the cheap Jacobian 4x too stiff (every step
    gains only a factor 4/3), the default switches after the first step; with
    switch_below at a fifth of the starting residual it takes cheap steps
    until then, switches below it, and reaches the same state."""
    import capscale.solver.newton as newton
    from capscale.solver.quadrature import JACOBIAN_RULE

    start = capscale.solve("skalak", 1.0, 0.3, resolution=8)
    exact = newton.Newton.jacobian_action
    at = []   # max|u| of each iterate at which an accurate product was set up

    def spoiled(self, z, info, plan):
        jv = exact(self, z, info, plan)
        if plan.rule == JACOBIAN_RULE:
            return lambda v: 4.0 * jv(v)
        at.append(self.history[-1])
        return jv

    monkeypatch.setattr(newton.Newton, "jacobian_action", spoiled)
    kw = dict(resolution=8, initial=start, max_newton=40, tol=1e-9, cut_switch=0.0,
              slow_newton=newton.RESCUE_SLOW_NEWTON)
    st0 = capscale.solve("skalak", 1.0, 0.4, **kw)
    assert st0.converged and at, st0.reason
    first = st0.history[0]
    assert at[0] == st0.history[1] > first / 5   # switched after the first slow step
    at.clear()
    st1 = capscale.solve("skalak", 1.0, 0.4, switch_below=first / 5, **kw)
    assert st1.converged and at, st1.reason
    assert at[0] <= first / 5 < st1.history[2]   # two or more cheap steps before it
    assert np.abs(st1.x - st0.x).max() < 1e-7
    with pytest.raises(ValueError, match="switch_below"):
        capscale.solve("skalak", 1.0, 0.4, switch_below=0.0, **kw)


def test_a_cheap_direction_without_descent_is_recomputed_with_the_exact_rule(monkeypatch):
    """With ``slow_newton`` on, a Newton direction of the cheap shape
    derivative that no short line search accepts is recomputed with the
    residual's rule instead of being given up: a cheap Jacobian of the wrong
    sign (no descent at all) still converges; without the option the solve
    fails in the line search."""
    import capscale.solver.newton as newton

    start = capscale.solve("skalak", 1.0, 0.3, resolution=8)
    _spoil_cheap_jacobian(monkeypatch, -1.0)
    trials = []

    def counted(self, *a, **kw):
        trials.append(a[-1] if len(a) > 6 else kw.get("halvings"))
        return search(self, *a, **kw)

    search = newton.Newton.line_search
    monkeypatch.setattr(newton.Newton, "line_search", counted)
    st = capscale.solve("skalak", 1.0, 0.4, resolution=8, initial=start, max_newton=30,
                        slow_newton=newton.RESCUE_SLOW_NEWTON)
    assert st.converged and st.iterations <= 6, (st.reason, st.history)
    assert trials[0] == newton.RESCUE_HALVINGS   # the cheap direction: a short search
    st = capscale.solve("skalak", 1.0, 0.4, resolution=8, initial=start, max_newton=30,
                        slow_newton=0.0, cut_switch=0.0)
    assert not st.converged and "line search failed" in st.reason


def test_switch_rule_takes_the_medium_rule_for_the_switched_shape_derivative(monkeypatch):
    """With ``switch_rule`` = 1 the switched (accurate) shape derivative is
    quadratured with SWITCH_RULE, capped by the residual's rule, instead of
    the residual's own plan, and the solve reaches the same state: the rule
    of J v moves the path, not the zero.  The switch is forced as in the test
    above, by a cheap Jacobian of the wrong sign."""
    import capscale.solver.newton as newton

    start = capscale.solve("skalak", 1.0, 0.3, resolution=8)
    rules = _spoil_cheap_jacobian(monkeypatch, -1.0)
    kw = dict(resolution=8, initial=start, max_newton=30, tol=1e-9,
              slow_newton=newton.RESCUE_SLOW_NEWTON)
    st0 = capscale.solve("skalak", 1.0, 0.4, switch_rule=0, **kw)
    switched0 = list(rules)
    rules.clear()
    st1 = capscale.solve("skalak", 1.0, 0.4, switch_rule=1, **kw)
    assert st0.converged and st1.converged, (st0.reason, st1.reason)
    residual_rule = Problem.make("skalak", 1.0, 0.4, st1.resolution).rule
    assert switched0 and all(r == residual_rule for r in switched0)
    n = st1.mesh.n
    assert rules and all(r.q == min(newton.SWITCH_RULE.q, residual_rule.polar_order(n))
                         and r.near == min(newton.SWITCH_RULE.near, residual_rule.near)
                         and r.aniso == residual_rule.aniso
                         and r.projection == residual_rule.projection for r in rules)
    assert rules[0] != residual_rule
    assert np.abs(st1.x - st0.x).max() < 1e-7


def test_cut_switch_takes_the_accurate_shape_derivative_after_a_cut_step(monkeypatch):
    """With ``cut_switch`` > 0, a step the line search had to cut (here every
    cheap direction is twice too long: the cheap J v halved) switches the
    shape derivative to the accurate rule, below the threshold; without it
    (and without ``slow_newton``) the cheap one is kept to the end.  Both
    reach the same state."""
    start = capscale.solve("skalak", 1.0, 0.3, resolution=8)
    accurate = _spoil_cheap_jacobian(monkeypatch, 0.5)
    kw = dict(resolution=8, initial=start, max_newton=40, tol=1e-9, slow_newton=0.0)
    st0 = capscale.solve("skalak", 1.0, 0.4, cut_switch=0.0, **kw)
    assert st0.converged and not accurate, st0.reason
    st1 = capscale.solve("skalak", 1.0, 0.4, cut_switch=1.0, **kw)
    assert st1.converged and accurate, st1.reason
    assert st1.iterations < st0.iterations
    assert np.abs(st1.x - st0.x).max() < 1e-7


def test_elastic_jacobian_by_element_blocks_is_the_assembled_product(state_c1):
    """The element-block product of ``elastic_jacobian`` equals A times the
    assembled sparse stiffness on the free rows and columns, for any A (a
    random one here), to round-off."""
    from capscale.solver import newton
    from capscale.solver.surface import membrane_stiffness

    st = state_c1
    prob = Problem.make("skalak", 1.0, st.Ca, st.resolution)
    N3 = 3 * prob.mesh.n_nodes
    A = np.random.default_rng(3).standard_normal((N3, N3))
    fr = prob.mesh.free.ravel()
    K = membrane_stiffness(prob.mesh, prob.ref, st.x, prob.law, prob.C)
    want = -(A[fr] @ K[:, fr].toarray()) / (8.0 * np.pi)
    want[np.diag_indices_from(want)] += 0.5 * st.Ca * np.tile(newton.EXTENSION,
                                                              prob.mesh.n_nodes)[fr]
    got = newton.elastic_jacobian(prob, st.x, A, extension=0.5)
    assert got.shape == want.shape
    assert np.abs(got - want).max() <= 1e-13 * np.abs(want).max()


def test_precond_extension_weighs_only_the_extension_diagonal(state_c1):
    """``precond_extension`` scales the Ca E diagonal of the preconditioner
    and nothing else; the solve reaches the same state with either weight
    (the preconditioner moves GMRES, not the fixed point); a weight outside
    [0, 1] is refused."""
    from capscale.solver import newton
    from capscale.solver.stokes import single_layer_matrix

    st = state_c1
    prob = Problem.make("skalak", 1.0, st.Ca, st.resolution)
    A = single_layer_matrix(prob.mesh, st.x, prob.plan(st.x))
    J1 = newton.elastic_jacobian(prob, st.x, A)
    J0 = newton.elastic_jacobian(prob, st.x, A, extension=0.0)
    D = J1 - J0
    fr = prob.mesh.free.ravel()
    expected = st.Ca * np.tile(newton.EXTENSION, prob.mesh.n_nodes)[fr]
    assert np.allclose(np.diag(D), expected, rtol=0.0, atol=1e-12 * np.abs(J0).max())
    assert np.count_nonzero(D - np.diag(np.diag(D))) == 0
    # and the Newton preconditioner takes its weight from the options
    nu = np.zeros_like(st.x)
    P = [newton.Newton(prob, st.x, newton.SolverOptions(precond_extension=w))
         .preconditioner_matrix(st.x, A, nu) for w in (1.0, 0.25)]
    dP = np.diag(P[0] - P[1])[:-1] * max(st.Ca, 1e-12)
    assert np.allclose(dP, 0.75 * expected, rtol=0.0, atol=1e-12 * np.abs(J0).max())

    a = capscale.solve("skalak", 1.0, 0.6, resolution=8, initial=st, tol=1e-8)
    b = capscale.solve("skalak", 1.0, 0.6, resolution=8, initial=st, tol=1e-8,
                       precond_extension=0.0)
    assert a.converged and b.converged
    assert np.abs(a.x - b.x).max() < 1e-6
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="precond_extension"):
            capscale.solve("skalak", 1.0, 0.6, resolution=8, initial=st, precond_extension=bad)


def test_a_leaking_discretisation_is_refused_with_a_bound_that_a_tight_tol_keeps(state_c1):
    """A state at rest but for a uniform normal velocity m n is converged only
    while |m|/(G a) <= 100 max(tol, 1e-7): a leak of 5e-7 passes at tol = 1e-9
    (a sound mesh leaks that much whatever tol asks), 2e-5 does not; at the
    default tol = 1e-6 the bound is 1e-4."""
    from capscale.solver import newton

    st = state_c1
    prob = Problem.make("skalak", 1.0, st.Ca, st.resolution)
    nu = np.ones_like(st.x)
    info = dict(u=np.zeros_like(st.x), nu=nu, vol=newton.V0)
    for tol, leak, ok in [(1e-9, 5e-7, True), (1e-9, 2e-5, False),
                          (1e-6, 2e-5, True), (1e-6, 2e-4, False)]:
        n = newton.Newton(prob, st.x, newton.SolverOptions(tol=tol))
        m = leak * n.scale
        # u + m n = 0: the velocity is exactly the leak's
        info["u"] = -m * nu
        verdict = n.convergence(n.pack(st.x, m), info)[2]
        assert (verdict == "converged") is ok, (tol, leak, verdict)
        if not ok:
            assert "too coarse" in verdict


def test_leak_tol_lets_a_converged_state_be_solved_far_below_its_tolerance():
    """On a coarse mesh (order 4, C = 1, Ca = 1) the volume multiplier, the
    mesh's volume leak, is 2e-5 G a: accepted at tol = 1e-6 (bound 1e-4),
    refused at tol = 1e-9 (bound 100 * 1e-7), accepted again there with the
    leak bound of the first solve (leak_tol = 1e-6)."""
    st = capscale.solve("skalak", 1.0, 1.0, resolution=4)
    assert st.converged and 1e-5 < abs(st.multiplier) < 1e-4
    tight = capscale.solve("skalak", 1.0, 1.0, resolution=4, initial=st, tol=1e-9)
    assert not tight.converged and "volume multiplier" in tight.reason
    again = capscale.solve("skalak", 1.0, 1.0, resolution=4, initial=st, tol=1e-9,
                           leak_tol=1e-6)
    assert again.converged and again.residual <= 1e-9


def test_fd_spacing_bounds_the_difference_step_of_jv(monkeypatch):
    """``fd_spacing``: no node of a J v difference quotient moves farther than
    fd_spacing times the smallest node spacing; where that bound is far below
    the default step the product is the same derivative (to the round-off of
    the smaller step), and where it is far above it changes nothing."""
    from capscale.solver.newton import Newton, SolverOptions, node_spacing

    st = capscale.solve("skalak", 1.0, 0.5, resolution=6)
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution)
    h = node_spacing(st.mesh, st.x)
    v = np.random.default_rng(3).standard_normal(3 * st.mesh.n_nodes)
    moves, products = [], {}
    real = prob.traction

    def traction(x):
        moves.append(np.abs(x - st.x).max())
        return real(x)

    for fs in (0.0, 1e-6, 1.0):
        nw = Newton(prob, st.x, SolverOptions(fd_spacing=fs))
        z = nw.pack(st.x, 0.0)
        R, info = nw.residual(z, prob.plan(st.x))
        jv = nw.jacobian_action(z, info, nw.shape_plan(st.x))
        monkeypatch.setattr(prob, "traction", traction)
        moves.clear()
        products[fs] = jv(v[:z.size])
        monkeypatch.setattr(prob, "traction", real)
        if fs == 1e-6:
            assert max(moves) <= 1e-6 * h + 1e-14   # (x + eps v) - x: round-off of x
    assert 0 < node_spacing(st.mesh, st.x) < 1.0
    scale = np.abs(products[0.0]).max()
    assert np.abs(products[1e-6] - products[0.0]).max() <= 1e-3 * scale
    assert np.array_equal(products[1.0], products[0.0])


def test_exact_stiffness_gives_the_same_product_without_difference_round_off():
    """``exact_stiffness``: J v with the exact membrane stiffness and volume
    gradient is the finite-difference product on a smooth coarse mesh (to the
    difference's own error), and unlike it does not change when the
    difference step shrinks to the round-off range."""
    from capscale.solver.newton import Newton, SolverOptions

    st = capscale.solve("skalak", 1.0, 0.5, resolution=6)
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution)
    products, v = {}, None
    for exact in (0, 1):
        for fs in (0.0, 1e-8):
            nw = Newton(prob, st.x, SolverOptions(fd_spacing=fs, exact_stiffness=exact))
            z = nw.pack(st.x, 0.0)
            if v is None:   # a stretch along x with some noise
                v = (nw.pack(st.x * np.array([1.0, -0.5, -0.5]), 0.0)
                     + 1e-3 * np.random.default_rng(5).standard_normal(z.size))
            R, info = nw.residual(z, prob.plan(st.x))
            jv = nw.jacobian_action(z, info, nw.shape_plan(st.x))
            products[exact, fs] = jv(v)
    scale = np.abs(products[1, 0.0]).max()
    assert np.abs(products[0, 0.0] - products[1, 0.0]).max() <= 1e-4 * scale
    # the tiny step: the difference of the traction is off, the exact product is not
    tiny_fd = np.abs(products[0, 1e-8] - products[1, 0.0]).max()
    tiny_exact = np.abs(products[1, 1e-8] - products[1, 0.0]).max()
    assert tiny_exact <= 1e-4 * scale
    print(f"tiny step: exact {tiny_exact:.2e}, difference {tiny_fd:.2e} (scale {scale:.2e})")
    assert tiny_exact < 0.25 * tiny_fd
