"""The single-layer operator against exact Stokes results and the unfolded
(no-symmetry) surface."""
import numpy as np
import pytest

from capscale.solver.geometry import IMAGES, build_mesh, unfold
from capscale.solver.stokes import plan_single_layer, single_layer_matrix
from capscale.solver.surface import element_geometry, nodal_normals

from tests.helpers import assert_convergence, ellipsoid


def _normals(mesh, x):
    _, _, _, nrm, _ = element_geometry(mesh, x)
    return nodal_normals(mesh, nrm)


def test_octant_images_equal_full_surface_sum(mesh8):
    """The 8-fold image folding is exact: same numbers as integrating all
    eight octants explicitly, on a non-spherical shape, to round-off."""
    mesh = build_mesh((6, 1, 1.0))
    x = ellipsoid(mesh, 1.6, 0.7, 1 / (1.6 * 0.7))
    f = np.sin(3 * x) * np.cos(x[:, ::-1]) * (~mesh.fixed)   # a symmetric field
    f[:, 0] *= np.sign(x[:, 0] + 1e-300)
    A = single_layer_matrix(mesh, x)
    u_oct = (A @ f.ravel()).reshape(-1, 3)
    full, xf, index = unfold(mesh, x)
    ff = np.zeros_like(xf)
    for s, R in enumerate(IMAGES):
        ff[index[s]] = f * R
    Af = single_layer_matrix(full, xf, images=IMAGES[:1])
    u_full = (Af @ ff.ravel()).reshape(-1, 3)[index[0]]
    assert np.abs(u_oct - u_full).max() < 1e-11 * np.abs(u_full).max()


@pytest.mark.parametrize("order,tol", [(8, 1e-5), (12, 2e-6)])
def test_uniform_normal_traction_gives_no_flow(order, tol):
    """int_S S(x0 - x) . n dS = 0 for any closed surface (a uniform pressure)."""
    mesh = build_mesh((order, 1, 1.0))
    for x in (mesh.X, ellipsoid(mesh, 1.8, 0.6, 1 / 1.08)):
        n = _normals(mesh, x)
        u = (single_layer_matrix(mesh, x) @ n.ravel()).reshape(-1, 3)
        assert np.abs(u).max() < tol


def test_uniform_traction_translates_sphere():
    """A uniform traction f on the unit sphere: int_S S dS = (16 pi a / 3) I on
    the surface, so u = -(1/8 pi mu) (16 pi a/3) f = -(2a/3mu) f, i.e. the
    Stokes drag F = 6 pi mu a U with F = 4 pi a^2 f.  Not mirror-symmetric, so
    it is done on the unfolded surface."""
    mesh = build_mesh((6, 1, 1.0))
    full, xf, _ = unfold(mesh)
    f = np.tile([0.3, -0.5, 0.8], (full.n_nodes, 1))
    A = single_layer_matrix(full, xf, images=IMAGES[:1])
    u = -(A @ f.ravel()).reshape(-1, 3) / (8 * np.pi)
    assert np.abs(u - (-2.0 / 3.0) * f).max() < 1e-6


def test_rigid_sphere_in_planar_extension():
    """Held fixed in u_inf = E x, a sphere carries the traction 5 mu E.n; the
    single layer of it must cancel u_inf on the surface exactly."""
    mesh = build_mesh((10, 1, 1.0))
    x = mesh.X
    E = np.diag([1.0, -1.0, 0.0])
    f = 5.0 * (x @ E)
    u = (single_layer_matrix(mesh, x) @ f.ravel()).reshape(-1, 3) / (8 * np.pi)
    assert np.abs(u - x @ E).max() < 1e-6


def test_spectral_convergence_of_singular_quadrature():
    """Error of the pressure identity on an ellipsoid falls by orders of
    magnitude as the order grows (spectral, not algebraic)."""
    errs = []
    for order in (4, 6, 8, 10):
        mesh = build_mesh((order, 1, 1.0))
        x = ellipsoid(mesh, 1.5, 0.75, 1 / 1.125)
        n = _normals(mesh, x)
        u = (single_layer_matrix(mesh, x) @ n.ravel()).reshape(-1, 3)
        errs.append(np.abs(u).max())
    # at least a factor 5 per two orders: exponential convergence in the order
    assert_convergence([4, 6, 8, 10], errs, -0.8, name="pressure identity max|u|")


def test_plan_marks_own_elements_singular(mesh8):
    plan = plan_single_layer(mesh8, mesh8.X)
    sing = plan.rows[plan.rows[:, 5] == 0.0]
    # every node is singular on each (image, element) pair that contains it
    counts = np.bincount(sing[:, 0].astype(int), minlength=mesh8.n_nodes)
    tip = mesh8.node_of("tip")
    assert counts[tip] == 4          # four images of the +x quarter face
    assert counts.min() >= 1


@pytest.mark.parametrize("rule", [{}, dict(near=0.3, polar=0.05, q=8, q_up=10)])
def test_matrix_free_product_equals_matrix(rule):
    """single_layer_apply (no matrix) uses the same quadrature as the
    assembled matrix, all three tiers included: equal to round-off on a
    stretched shape whose near pairs cross the symmetry planes."""
    from capscale.solver.stokes import single_layer_apply

    mesh = build_mesh((8, 1, 4.0))
    x = ellipsoid(mesh, 2.2, 0.45, 1 / (2.2 * 0.45))
    f = np.cos(2 * x) * x[:, ::-1] * (~mesh.fixed)
    plan = plan_single_layer(mesh, x, **rule)
    assert set(np.unique(plan.rows[:, 6])) == {0.0, 1.0, 2.0}
    u_mat = (single_layer_matrix(mesh, x, plan) @ f.ravel()).reshape(-1, 3)
    u_free = single_layer_apply(mesh, x, f, plan)
    assert np.abs(u_free - u_mat).max() < 1e-12 * np.abs(u_mat).max()


def _flat_element_trace(aspect, q, aniso, order=8):
    """trace of the polar rule's integral of the Stokeslet over the flat
    element [0, aspect] x [0, 1] seen from its corner node: 4 int dA / r."""
    from capscale.solver.kernels import polar_element_integral
    from capscale.solver.spectral import barycentric_weights, gauss, gll

    xi = np.asarray(gll(order)[0])
    n = xi.size
    X, Y = np.meshgrid(xi, xi, indexing="ij")
    F = np.zeros((n, n, 9))
    F[..., 0], F[..., 1] = aspect * (X + 1) / 2, (Y + 1) / 2
    F[..., 3], F[..., 7] = aspect / 2, 0.5          # t_xi, t_eta
    gr, wr = (np.asarray(a) for a in gauss(q))
    M, MT = np.zeros((n, n, 9)), np.zeros((n, n, 9))
    polar_element_integral(F, np.ascontiguousarray(F.transpose(1, 0, 2)), xi,
                           barycentric_weights(xi), -1.0, -1.0, 0.0, np.zeros(3), gr, wr, gr,
                           wr, M, MT, aniso)
    tot = M.sum(axis=(0, 1)) + MT.sum(axis=(0, 1))
    return tot[0] + tot[4] + tot[8]


@pytest.mark.parametrize("aspect", [20.0, 50.0])
def test_metric_pieces_make_the_polar_rule_exact_on_stretched_elements(aspect):
    """int over [0, a] x [0, 1] of dA / r from a corner is
    a asinh(1/a) + asinh(a).  The parametric polar rule (q = 13) misses it by
    1.1e-5 (aspect 20) and 1.3e-4 (aspect 50); angular pieces that follow the
    apex metric (aniso = 2) give it to round-off; on a square element both are
    exact."""
    exact = 4 * (aspect * np.arcsinh(1 / aspect) + np.arcsinh(aspect))
    plain = abs(_flat_element_trace(aspect, 13, 0.0) / exact - 1)
    metric = abs(_flat_element_trace(aspect, 13, 2.0) / exact - 1)
    assert plain > 1e-6 and metric < 1e-12
    square = 4 * 2 * np.arcsinh(1.0)
    assert abs(_flat_element_trace(1.0, 13, 0.0) / square - 1) < 1e-12
