"""The subdivided Gauss rule of the near-polar pairs (solver/subdivided.py):
against adaptive quadrature on flat elements, its convergence in the points per
piece, matrix against applied form, and against the polar rule on a mesh."""
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import dblquad

from capscale.solver.geometry import build_mesh
from capscale.solver.quadrature import TIER_POLAR, QuadratureRule
from capscale.solver.spectral import barycentric_weights, gauss, gll
from capscale.solver.stokes import plan_single_layer, single_layer_apply, single_layer_matrix
from capscale.solver.subdivided import (MAX_PIECES, subdivided_element_apply,
                                        subdivided_element_integral)

from tests.helpers import ellipsoid

ORDER = 10


def density(s, t):
    """A traction field that the order-10 interpolant holds exactly."""
    return np.array([1.0 + s * s, s * t - 0.5, 0.3 + t ** 3])


def flat_element(L1, L2):
    """F (n, n, 12) = (x, t_xi, t_eta, f) of the rectangle x = (L1 s, L2 t, 0)."""
    xn, _ = gll(ORDER)
    n = xn.size
    F = np.zeros((n, n, 12))
    for k, s in enumerate(xn):
        for l, t in enumerate(xn):
            F[k, l, 0:3] = (L1 * s, L2 * t, 0.0)
            F[k, l, 3:6] = (L1, 0.0, 0.0)
            F[k, l, 6:9] = (0.0, L2, 0.0)
            F[k, l, 9:12] = density(s, t)
    return np.asarray(xn), barycentric_weights(np.asarray(xn)), F


def reference(L1, L2, p):
    """int S(p - x) f dA over the rectangle by scipy's adaptive quadrature."""
    def comp(c):
        def g(t, s):
            r = p - np.array([L1 * s, L2 * t, 0.0])
            d = np.linalg.norm(r)
            f = density(s, t)
            return (f[c] / d + r[c] * (r @ f) / d ** 3) * L1 * L2
        return dblquad(g, -1, 1, -1, 1, epsabs=1e-13, epsrel=1e-12)[0]
    return np.array([comp(c) for c in range(3)])


def subdivided(xn, bw, F, p, eta=1.5, g=8):
    gx, gw = (np.asarray(a) for a in gauss(g))
    acc = np.zeros(3)
    pts = subdivided_element_apply(F, xn, bw, p, eta, gx, gw, acc, np.empty((MAX_PIECES, 4)))
    return acc, pts


CASES = [   # (L1, L2, target): above the middle, near a side, a stretched tip element
    (1.0, 1.0, np.array([0.1, -0.2, 0.02])),
    (1.0, 1.0, np.array([0.95, 0.3, 0.005])),
    (1.0, 0.02, np.array([0.4, 0.0, 0.001])),
]


@pytest.mark.parametrize("L1,L2,p", CASES, ids=["middle", "side", "stretched"])
def test_subdivided_rule_converges_to_the_integral(L1, L2, p):
    """Against scipy: to 1e-9 relative at the default (eta 1.5, 8 points), and
    spectrally in the points per piece: each two more points gain at least a
    factor 5 until the 1e-11 floor of the reference."""
    xn, bw, F = flat_element(L1, L2)
    ref = reference(L1, L2, p)
    scale = np.abs(ref).max()
    errs = [np.abs(subdivided(xn, bw, F, p, g=g)[0] - ref).max() / scale for g in (4, 6, 8)]
    print(L1, L2, errs)
    assert errs[-1] <= 1e-9
    for a, b in zip(errs[:-1], errs[1:], strict=True):
        assert b <= max(a / 5, 1e-11)


def test_a_stretched_element_is_cut_along_its_length():
    """A 50:1 element with the target at 5 % of its width costs about what a
    square of that width costs (measured 10944 against 8960 points): the pieces
    are cut across the long side until they are square, then both ways (cut
    both ways from the start, they would keep the 50:1 shape and need far
    more)."""
    xn, bw, F = flat_element(1.0, 0.02)
    _, long = subdivided(xn, bw, F, np.array([0.4, 0.0, 0.001]))
    xn, bw, F = flat_element(0.02, 0.02)
    _, square = subdivided(xn, bw, F, np.array([0.008, 0.0, 0.001]))
    assert square < long <= 1.5 * square


def test_matrix_form_is_the_applied_form():
    """M[k, l, 3a + b] contracted with the nodal traction is the applied rule."""
    xn, bw, F = flat_element(1.0, 0.3)
    p = np.array([0.2, 0.1, 0.01])
    u, _ = subdivided(xn, bw, F, p)
    gx, gw = (np.asarray(a) for a in gauss(8))
    n = xn.size
    M = np.zeros((n, n, 9))
    subdivided_element_integral(np.ascontiguousarray(F[:, :, :9]), xn, bw, p, 1.5, gx, gw, M,
                                np.empty((MAX_PIECES, 4)))
    v = np.einsum("klab,klb->a", M.reshape(n, n, 3, 3), F[:, :, 9:12])
    assert np.abs(v - u).max() <= 1e-13 * np.abs(u).max()


def test_the_single_layer_with_the_subdivided_rule_is_at_least_as_accurate():
    """On a stretched shape with two tip rings (order 8), against a polar rule of
    order 45 with anisotropic pieces: the near-polar pairs by the subdivided rule
    leave a smaller error than by the polar rule of the default order (measured
    1.1e-5 against 3.0e-4 of max|u|; the rest is the other tiers'), and the
    matrix is the product's."""
    mesh = build_mesh((8, 1, 4.0, 1.0, 2, 0.2))
    x = ellipsoid(mesh, 2.2, 0.6, 1 / (2.2 * 0.6))
    f = np.cos(x) * (~mesh.fixed)
    polar = QuadratureRule()
    sub = replace(polar, subdivide=1.5)
    plan = plan_single_layer(mesh, x, sub)
    assert plan.has_tier(TIER_POLAR)
    ref = single_layer_apply(mesh, x, f, plan_single_layer(mesh, x, replace(polar, q=45,
                                                                            q_up=40, aniso=4.0)))
    u0 = single_layer_apply(mesh, x, f, plan_single_layer(mesh, x, polar))
    u1 = single_layer_apply(mesh, x, f, plan)
    A1 = single_layer_matrix(mesh, x, plan)
    scale = np.abs(ref).max()
    assert np.abs(u1 - ref).max() <= 0.2 * np.abs(u0 - ref).max()
    assert np.abs((A1 @ f.ravel()).reshape(-1, 3) - u1).max() <= 1e-12 * scale


@pytest.mark.parametrize("kw", [dict(subdivide=0.5), dict(subdivide=5.0), dict(q_sub=1),
                                dict(subdivide="1.5")])
def test_bad_subdivided_rule_is_refused(kw):
    with pytest.raises(ValueError, match="subdivide|q_sub"):
        QuadratureRule(**kw)
