"""A subdivided Gauss rule for targets near, but not on, an element.

The element's parameter square is cut in two, always across the side that is
longer *physically* (so a stretched tip element is cut along its length
only), until every piece lies at least ``eta`` of its own physical diameter
from the target, measured from the piece's centre.  Each piece then gets a
g x g tensor Gauss rule whose geometry (and density) are interpolated from the
element's nodes in two tensor stages.  Where a piece is accepted the
integrand is smooth on it, so the rule converges like a Gauss rule on an
analytic function, at a rate set by eta (measured on the tip rings of
C = 5, Ca = 4.75, C = 1, Ca = 8 and C = 0.5, Ca = 8.5: eta = 1.5, g = 8
matches the polar rule to 6e-8 of the largest pair velocity at 0.3 of its time;
experiments/near_field_subdivided.py).

It is the option ``subdivide`` = eta of the quadrature rule
(solver/quadrature.py): the near-polar pairs (tier 1) then use it instead of
the polar rule; a target on the element itself (tier 0) keeps the polar rule.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .projection import _interp_fields
from .spectral import lagrange_weights
from .stokeslet import _stokeslet_add, _stokeslet_dot

# pieces of one element at most (a target 1e-6 of an element size away needs ~100)
MAX_PIECES = 2048


@njit(cache=True)
def subdivide(F, xn, bw, p, eta, pieces):
    """Accepted pieces [s0, s1, t0, t1] of the parameter square for the
    target p, written to ``pieces`` (MAX_PIECES, 4); returns their number.
    F (n, n, >= 9) holds (x, t_xi, t_eta, ...) at the nodes."""
    n = xn.shape[0]
    cap = pieces.shape[0]
    stack = np.empty((cap, 4))
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3] = -1.0, 1.0, -1.0, 1.0
    top = 1
    m = 0
    lx = np.empty(n)
    ly = np.empty(n)
    c = np.empty(9)
    while top > 0:
        top -= 1
        a, b, lo, hi = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3]
        sm = 0.5 * (a + b)
        tm = 0.5 * (lo + hi)
        _interp_fields(F, xn, bw, sm, tm, lx, ly, c)
        hs = 0.5 * (b - a) * np.sqrt(c[3] * c[3] + c[4] * c[4] + c[5] * c[5])
        ht = 0.5 * (hi - lo) * np.sqrt(c[6] * c[6] + c[7] * c[7] + c[8] * c[8])
        diam = 2.0 * np.sqrt(hs * hs + ht * ht)
        dist = np.sqrt((p[0] - c[0]) ** 2 + (p[1] - c[1]) ** 2 + (p[2] - c[2]) ** 2)
        # split while too close, as long as the stack and the output have room
        if dist < eta * diam and top + 2 <= cap and m + top + 2 <= cap:
            if hs >= ht:
                stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3] = a, sm, lo, hi
                stack[top + 1, 0], stack[top + 1, 1] = sm, b
                stack[top + 1, 2], stack[top + 1, 3] = lo, hi
            else:
                stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3] = a, b, lo, tm
                stack[top + 1, 0], stack[top + 1, 1] = a, b
                stack[top + 1, 2], stack[top + 1, 3] = tm, hi
            top += 2
            continue
        pieces[m, 0], pieces[m, 1], pieces[m, 2], pieces[m, 3] = a, b, lo, hi
        m += 1
    return m


@njit(cache=True, inline="always")
def _piece_work(g, n, nf):
    """Work arrays of one element's pieces: Lx, Ly (g, n), stage 1 G (g, n, nf)
    and the fields at a point v (nf)."""
    return np.empty((g, n)), np.empty((g, n)), np.empty((g, n, nf)), np.empty(nf)


@njit(cache=True, inline="always")
def _piece(F, xn, bw, gx, pieces, r, Lx, Ly, G):
    """Set up accepted piece r: the Lagrange weights at its Gauss abscissae in
    xi (Lx) and eta (Ly), the first interpolation stage G; returns the
    parametric Jacobian of its Gauss rule."""
    a, b, lo, hi = pieces[r, 0], pieces[r, 1], pieces[r, 2], pieces[r, 3]
    for i in range(gx.shape[0]):
        lagrange_weights(xn, bw, 0.5 * (a + b) + 0.5 * (b - a) * gx[i], Lx[i])
        lagrange_weights(xn, bw, 0.5 * (lo + hi) + 0.5 * (hi - lo) * gx[i], Ly[i])
    _stage_xi(F, Lx, G)
    return 0.25 * (b - a) * (hi - lo)


@njit(cache=True, inline="always")
def _stage_xi(F, Lx, G):
    """G[i, l, f] = sum_k Lx[i, k] F[k, l, f]: the first interpolation stage."""
    g = Lx.shape[0]
    n = F.shape[0]
    nf = F.shape[2]
    for i in range(g):
        for l in range(n):
            for f in range(nf):
                G[i, l, f] = 0.0
            for k in range(n):
                w = Lx[i, k]
                for f in range(nf):
                    G[i, l, f] += w * F[k, l, f]


@njit(cache=True, inline="always")
def _point(G, Ly, i, j, v):
    """Fields at Gauss point (i, j) from stage 1; returns |t_xi x t_eta|."""
    n = G.shape[1]
    nf = G.shape[2]
    for f in range(nf):
        v[f] = 0.0
    for l in range(n):
        w = Ly[j, l]
        for f in range(nf):
            v[f] += w * G[i, l, f]
    n0 = v[4] * v[8] - v[5] * v[7]
    n1 = v[5] * v[6] - v[3] * v[8]
    n2 = v[3] * v[7] - v[4] * v[6]
    return np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)


@njit(cache=True)
def subdivided_element_apply(F, xn, bw, p, eta, gx, gw, acc, pieces):
    """acc[3] += integral over one element of S(p - x) f dA by the subdivided
    rule; F (n, n, 12) = (x, t_xi, t_eta, f) at the nodes, ``pieces`` a work
    array (MAX_PIECES, 4).  Returns the number of quadrature points."""
    g = gx.shape[0]
    m = subdivide(F, xn, bw, p, eta, pieces)
    Lx, Ly, G, v = _piece_work(g, xn.shape[0], F.shape[2])
    for r in range(m):
        jac = _piece(F, xn, bw, gx, pieces, r, Lx, Ly, G)
        for i in range(g):
            for j in range(g):
                dA = _point(G, Ly, i, j, v) * gw[i] * gw[j] * jac
                d0, d1, d2 = _stokeslet_dot(p[0] - v[0], p[1] - v[1], p[2] - v[2], dA,
                                            v[9], v[10], v[11])
                acc[0] += d0
                acc[1] += d1
                acc[2] += d2
    return m * g * g


@njit(cache=True)
def subdivided_element_integral(F, xn, bw, p, eta, gx, gw, M, pieces):
    """M[k, l, 3a+b] += integral over one element of S_ab(p - x) l_k(xi)
    l_l(eta) dA by the subdivided rule; F (n, n, 9) = (x, t_xi, t_eta).  The
    basis is spread in two stages, as the geometry is interpolated.  Returns
    the number of quadrature points."""
    g = gx.shape[0]
    m = subdivide(F, xn, bw, p, eta, pieces)
    Lx, Ly, G, v = _piece_work(g, xn.shape[0], F.shape[2])
    blk = np.empty((3, 3))
    n = xn.shape[0]
    H = np.empty((n, 9))
    for r in range(m):
        jac = _piece(F, xn, bw, gx, pieces, r, Lx, Ly, G)
        for i in range(g):
            H[:] = 0.0
            for j in range(g):
                dA = _point(G, Ly, i, j, v) * gw[i] * gw[j] * jac
                blk[:] = 0.0
                _stokeslet_add(p[0] - v[0], p[1] - v[1], p[2] - v[2], dA, blk)
                for l in range(n):
                    w = Ly[j, l]
                    for a_ in range(3):
                        for b_ in range(3):
                            H[l, 3 * a_ + b_] += w * blk[a_, b_]
            for k in range(n):
                w = Lx[i, k]
                for l in range(n):
                    for c in range(9):
                        M[k, l, c] += w * H[l, c]
    return m * g * g
