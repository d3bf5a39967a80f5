"""The closest point of a spectral element (solver/projection.py)."""
import numpy as np
import pytest
from scipy.optimize import minimize

import capscale
from capscale.dataset import data_dir
from capscale.solver.geometry import build_mesh
from capscale.solver.interpolation import packed_fields
from capscale.solver.kernels import element_sizes
from capscale.solver.projection import (_interp_fields, _newton_model, closest_point,
                                        project_to_element, second_derivative_fields)
from capscale.solver.quadrature import QuadratureRule
from capscale.solver.stokes import plan_single_layer


def _grid_and_polish(mesh, Fe, p, m=41):
    """The reference: an m x m grid search polished by L-BFGS-B."""
    lx, ly, v = np.empty(mesh.n), np.empty(mesh.n), np.empty(9)

    def dist2(z):
        s, t = np.clip(z, -1.0, 1.0)
        _interp_fields(Fe, mesh.xi, mesh.bw, s, t, lx, ly, v)
        return float(np.sum((v[:3] - p) ** 2))

    g = np.linspace(-1.0, 1.0, m)
    D = np.array([[dist2((a, b)) for b in g] for a in g])
    k, l = np.unravel_index(D.argmin(), D.shape)
    r = minimize(dist2, [g[k], g[l]], method="L-BFGS-B", bounds=[(-1, 1), (-1, 1)],
                 options=dict(ftol=1e-15, gtol=1e-12))
    return np.sqrt(min(r.fun, D.min()))


def test_closest_point_on_a_flat_element_is_the_orthogonal_projection_or_the_nearest_side():
    """On a plane element x(s, t) = (s, 2 t, 0): inside, the foot of the
    perpendicular; beyond a side or a corner, the nearest point of the boundary."""
    mesh = build_mesh(6)
    s, t = np.meshgrid(mesh.xi, mesh.xi, indexing="ij")
    X = np.stack([s, 2.0 * t, np.zeros_like(s)], axis=-1)
    T1 = np.broadcast_to([1.0, 0.0, 0.0], X.shape)
    T2 = np.broadcast_to([0.0, 2.0, 0.0], X.shape)
    Fe = np.ascontiguousarray(np.concatenate([X, T1, T2], axis=-1))
    for p, st, d in [((0.3, -0.5, 0.2), (0.3, -0.25), 0.2),
                     ((1.5, 0.4, -0.1), (1.0, 0.2), np.hypot(0.5, 0.1)),
                     ((-1.2, -2.6, 0.3), (-1.0, -1.0), np.sqrt(0.04 + 0.36 + 0.09))]:
        s1, t1, d1 = closest_point(Fe, mesh.xi, mesh.bw, np.array(p))
        assert (s1, t1) == pytest.approx(st, abs=1e-9) and d1 == pytest.approx(d, rel=1e-12)


def test_closest_point_on_a_skewed_element_where_the_newton_step_leaves_the_square():
    """A sheared, bent element x(s, t) = (s + 0.9 t, t, 0.3 s^2): the metric
    couples s and t, so from a side the full Gauss-Newton step can point out
    of the square although the gradient points in; every closest point of
    200 random targets around it is found (grid search and polish as reference)."""
    mesh = build_mesh(6)
    s, t = np.meshgrid(mesh.xi, mesh.xi, indexing="ij")
    X = np.stack([s + 0.9 * t, t, 0.3 * s ** 2], axis=-1)
    T1 = np.stack([np.ones_like(s), np.zeros_like(s), 0.6 * s], axis=-1)
    T2 = np.stack([0.9 * np.ones_like(s), np.ones_like(s), np.zeros_like(s)], axis=-1)
    Fe = np.ascontiguousarray(np.concatenate([X, T1, T2], axis=-1))
    F2 = second_derivative_fields(mesh.D, Fe[None])[0]
    rng = np.random.default_rng(3)
    for p in rng.uniform([-2.5, -1.6, -0.6], [2.5, 1.6, 0.9], size=(200, 3)):
        ref = _grid_and_polish(mesh, Fe, p) + 1e-9
        assert closest_point(Fe, mesh.xi, mesh.bw, p)[2] <= ref, p
        assert closest_point(F2, mesh.xi, mesh.bw, p, True)[2] <= ref, p


@pytest.fixture(scope="module")
def pointed_end():
    """The dataset's C = 5, Ca = 6 state: four tip rings of strongly curved,
    stretched elements."""
    return capscale.load(data_dir() / "states" / "skalak_C5" / "Ca_6.00000.npz")


@pytest.mark.parametrize("newton", [False, True], ids=["active-set", "newton"])
def test_closest_point_on_the_pointed_end_of_a_dataset_state(pointed_end, newton):
    """Pairs of the plan's near band at a pointed end, against a grid search
    polished by L-BFGS-B: the active-set projection, with Gauss-Newton or
    Newton steps, finds every closest point to 1e-6 element diameters.  (The
    0.2 clamped Gauss-Newton from the nearest node misses about a third of them
    by more than 1e-3 h there.)"""
    st = pointed_end
    mesh, x = st.mesh, st.x
    F = packed_fields(mesh, x)
    F2 = second_derivative_fields(mesh.D, F) if newton else F
    h = element_sizes(F)
    rng = np.random.default_rng(7)
    misses, n = [], 0
    while n < 150:
        tgt, img, e = rng.integers(x.shape[0]), rng.integers(8), rng.integers(mesh.n_elements)
        p = mesh.images[img] * x[tgt]
        dn = np.linalg.norm(F[e, :, :, :3] - p, axis=-1)
        if dn.min() >= 0.6 * h[e] or tgt in mesh.conn[e]:
            continue
        n += 1
        d = closest_point(F2[e], mesh.xi, mesh.bw, p, newton)[2]
        ref = _grid_and_polish(mesh, F[e], p)
        if d > ref + 1e-6 * h[e]:
            misses.append((tgt, img, e, (d - ref) / h[e]))
    assert not misses, misses


def test_the_rule_chooses_the_projection_and_records_it(pointed_end):
    """QuadratureRule.projection reaches the plan: the active-set plan's
    distances are the closest points (never farther than the other routine's),
    and a non-default choice is what a state file records."""
    st = pointed_end
    rules = {name: QuadratureRule.from_dict({**(st.quadrature or {}), "projection": name})
             for name in ("gauss-newton", "active-set")}
    plans = {name: plan_single_layer(st.mesh, st.x, rule) for name, rule in rules.items()}
    key = lambda r: (int(r[0]), int(r[1]), int(r[2]))  # noqa: E731
    gn = {key(r): r[5] for r in plans["gauss-newton"].rows}
    common = [(r[5], gn[key(r)]) for r in plans["active-set"].rows if key(r) in gn]
    d_as, d_gn = np.array(common).T
    assert np.all(d_as <= d_gn + 1e-12) and np.any(d_as < d_gn - 1e-6)
    assert rules["active-set"].overrides()["projection"] == "active-set"
    assert "projection" not in (QuadratureRule().overrides() or {})
    with pytest.raises(ValueError, match="projection"):
        QuadratureRule(projection="gauss")


def test_the_active_set_routine_is_never_farther_than_the_old_one():
    """On a mildly pointed state (C = 1, Ca = 1) the active-set routine ends
    no farther than the clamped Gauss-Newton on any (target, element) pair of
    a sample, whatever the distance."""
    st = capscale.load(data_dir() / "states" / "skalak_C1" / "Ca_1.00000.npz")
    F = packed_fields(st.mesh, st.x)
    mesh = st.mesh
    for tgt in range(0, st.x.shape[0], 13):
        p = st.x[tgt] * np.array([1.0, 1.0, -1.0])
        for e in range(mesh.n_elements):
            dn = np.linalg.norm(F[e, :, :, :3] - p, axis=-1)
            k, l = np.unravel_index(dn.argmin(), dn.shape)
            d0 = project_to_element(F[e], mesh.xi, mesh.bw, p, mesh.xi[k], mesh.xi[l])[2]
            d1 = closest_point(F[e], mesh.xi, mesh.bw, p)[2]
            assert d1 <= d0 + 1e-12, (tgt, e, d1, d0)


def test_the_newton_model_holds_the_exact_hessian(pointed_end):
    """The Hessian of f = |x(s, t) - p|^2 / 2 that the Newton steps use (the
    Gauss-Newton matrix plus d . x_ss, d . x_st, d . x_tt from
    second_derivative_fields) is the derivative of its gradient: central
    differences agree to 1e-5 (measured 3.6e-7), on a tip element of a pointed end where the
    curvature term is large."""
    st = pointed_end
    mesh = st.mesh
    F2 = second_derivative_fields(mesh.D, packed_fields(mesh, st.x))
    e = int(np.argmax(element_sizes(F2) ** -1))          # the smallest element: the tip's
    n = mesh.n
    lx, ly, v, m = np.empty(n), np.empty(n), np.empty(18), np.empty(9)
    p = F2[e, n // 2, n // 2, :3] + 0.3 * element_sizes(F2)[e] * np.array([1.0, 0.5, -0.4])

    def model(s, t):
        _newton_model(F2[e], mesh.xi, mesh.bw, p, s, t, lx, ly, v, m)
        return m.copy()

    s0, t0, eps = 0.137, -0.291, 1e-5
    H = model(s0, t0)
    gs = (model(s0 + eps, t0)[1:3] - model(s0 - eps, t0)[1:3]) / (2 * eps)
    gt = (model(s0, t0 + eps)[1:3] - model(s0, t0 - eps)[1:3]) / (2 * eps)
    scale = abs(H[6]) + abs(H[8])
    assert abs(gs[0] - H[6]) <= 1e-5 * scale and abs(gt[1] - H[8]) <= 1e-5 * scale
    assert abs(gs[1] - H[7]) <= 1e-5 * scale and abs(gt[0] - H[7]) <= 1e-5 * scale
    # and the curvature term matters there: the Gauss-Newton matrix differs
    assert abs(H[6] - H[3]) + abs(H[8] - H[5]) > 1e-3 * scale


def test_the_newton_plan_has_the_active_set_plans_pairs_and_distances(pointed_end):
    """projection="newton" classifies the same pairs into the same tiers as
    "active-set" and finds the same distances on a pointed end: never a
    larger one (it is the better minimiser), and smaller by at most 1e-8 h.
    (Measured on the 0.3 C = 5, Ca = 6 state: 11 of 46213 distances smaller,
    the largest by 1.4e-8 = 3.7e-9 h, a pair at distance 0.9 h whose
    distance is flat along the element edge: the Gauss-Newton stop leaves
    8e-3 in the parameter there, which costs only its square in distance.)"""
    st = pointed_end
    plans = {name: plan_single_layer(st.mesh, st.x, QuadratureRule.from_dict(
                 {**(st.quadrature or {}), "projection": name}))
             for name in ("active-set", "newton")}
    a, b = plans["active-set"].rows, plans["newton"].rows
    assert np.array_equal(a[:, [0, 1, 2, 6]], b[:, [0, 1, 2, 6]])
    h = element_sizes(packed_fields(st.mesh, st.x))[a[:, 2].astype(int)]
    gap = a[:, 5] - b[:, 5]
    assert gap.min() >= -1e-12 * h.max() and gap.max() <= 1e-8 * h.max()
