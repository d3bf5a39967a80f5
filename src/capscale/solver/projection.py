"""Closest point of a spectral element to a point (numba kernels).

The near-singular quadrature centres its polar rule at the point of an element
closest to the target, and its tier is decided by that distance; resampling
between meshes locates material points the same way.  On the element the
surface is the tensor Lagrange interpolant x(s, t), (s, t) in [-1, 1]^2, and
the closest point minimises f(s, t) = |x(s, t) - p|^2 / 2 there.

Two routines:

* :func:`project_to_element` (numerics 0.2): Gauss-Newton clamped to the
  square, from one start and without a line search.  On strongly curved,
  stretched elements (the rings at a pointed tip) it overshoots and stalls on
  the boundary away from the minimum: on the dataset's pointed ends (C = 1 and
  5 at Ca = 6) it leaves 33-39 % of sampled near pairs farther than the
  closest point by more than 1e-3 of the element size, by up to 0.89 of it
  (``experiments/closest_point.py``).
* :func:`closest_point`: a projected Gauss-Newton with an active set and a
  sufficient-decrease line search, started from the nearest node and from the
  next best nodal local minimum (a wrapped tip element can have two basins).
  Chosen by ``QuadratureRule(projection="active-set")``.
* the same with ``newton=True`` (``projection="newton"``): the exact Hessian of f
  (the Gauss-Newton matrix plus d . x_ss, d . x_st, d . x_tt, from the element's
  second-derivative fields, :func:`second_derivative_fields`) wherever it is
  positive definite on the free coordinates, Gauss-Newton elsewhere; a side
  whose coordinate the step would leave the square through is held at once;
  and a step whose predicted decrease is below round-off (1e-13 f) ends the
  descent.  Gauss-Newton ignores the curvature term, which is large next to
  |x_s|^2 where the target is far from a strongly curved element compared with
  the element's radius of curvature: along the edges of the stretched ring
  elements at a pointed tip its steps overshoot by up to ten times and
  zig-zag, 10-20 halvings per pair.  Measured on the plans of C = 1 and 5 at
  Ca = 6 (30741 and 41920 near pairs): 3.1 model evaluations per pair against
  20-28, and no distance longer than the active-set routine's by more than
  1.3e-11 h; plans 1.9-2.9 times faster (with C = 0.1 at Ca = 2.875;
  ``experiments/closest_point.py``).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .spectral import lagrange_weights

# a line-search step is taken when it gains at least this share of the decrease
# the Gauss-Newton model predicts for it
PROJECTION_SUFFICIENT_DECREASE = 0.1
# Gauss-Newton steps of one descent, and halvings of one step
PROJECTION_MAX_STEPS = 60
PROJECTION_MAX_HALVINGS = 40
# a descent stops once its parameter step is below this (the distance is
# stationary there: its error is of the order of the step squared)
PROJECTION_STEP_TOL = 1e-9
# (Newton) a step whose predicted decrease is below this share of f is taken and
# ends the descent: f cannot resolve a smaller decrease
PROJECTION_ROUNDOFF = 1e-13
# fields of an element's packed array: x, x_s, x_t (9); with the second
# derivatives x_ss, x_st, x_tt (18)
FIELDS = 9
FIELDS_SECOND = 18


def second_derivative_fields(D, F):
    """The packed element fields (E, n, n, 9) of x, x_s, x_t extended by
    x_ss, x_st, x_tt (E, n, n, 18), D the spectral differentiation matrix of
    the element's nodes (exact for the interpolant)."""
    xs, xt = F[..., 3:6], F[..., 6:9]
    xss = np.einsum("ik,ekjc->eijc", D, xs)
    xst = np.einsum("jk,eikc->eijc", D, xs)
    xtt = np.einsum("jk,eikc->eijc", D, xt)
    return np.ascontiguousarray(np.concatenate([F[..., :FIELDS], xss, xst, xtt], axis=-1))


@njit(cache=True)
def _interp_fields(F, xn, bw, s, t, lx, ly, out):
    """x, t_xi, t_eta at parametric (s, t) of one element (F: n, n, 9) -> out[9]."""
    n = xn.shape[0]
    lagrange_weights(xn, bw, s, lx)
    lagrange_weights(xn, bw, t, ly)
    for f in range(9):
        out[f] = 0.0
    for k in range(n):
        for l in range(n):
            w = lx[k] * ly[l]
            for f in range(9):
                out[f] += w * F[k, l, f]


@njit(cache=True)
def _distance_model(Fe, xn, bw, p, s, t, lx, ly, v, out):
    """f = |x(s, t) - p|^2 / 2, its gradient (g1, g2) and the Gauss-Newton
    Hessian (a11, a12, a22) at (s, t) -> out[6]."""
    _interp_fields(Fe, xn, bw, s, t, lx, ly, v)
    d0 = v[0] - p[0]
    d1 = v[1] - p[1]
    d2 = v[2] - p[2]
    out[0] = 0.5 * (d0 * d0 + d1 * d1 + d2 * d2)
    out[1] = v[3] * d0 + v[4] * d1 + v[5] * d2
    out[2] = v[6] * d0 + v[7] * d1 + v[8] * d2
    out[3] = v[3] * v[3] + v[4] * v[4] + v[5] * v[5]
    out[4] = v[3] * v[6] + v[4] * v[7] + v[5] * v[8]
    out[5] = v[6] * v[6] + v[7] * v[7] + v[8] * v[8]


@njit(cache=True)
def _newton_model(Fe, xn, bw, p, s, t, lx, ly, v, out):
    """:func:`_distance_model` (out[:6]; v has 18 entries, Fe 18 fields) and
    the exact Hessian h11, h12, h22 of f (out[6:9]): the Gauss-Newton matrix
    plus d . x_ss, d . x_st, d . x_tt, d = x - p."""
    _distance_model(Fe, xn, bw, p, s, t, lx, ly, v, out)
    n = xn.shape[0]
    for f in range(FIELDS, FIELDS_SECOND):      # x_ss, x_st, x_tt on the same weights
        v[f] = 0.0
    for k in range(n):
        for l in range(n):
            w = lx[k] * ly[l]
            for f in range(FIELDS, FIELDS_SECOND):
                v[f] += w * Fe[k, l, f]
    d0 = v[0] - p[0]
    d1 = v[1] - p[1]
    d2 = v[2] - p[2]
    out[6] = out[3] + d0 * v[9] + d1 * v[10] + d2 * v[11]
    out[7] = out[4] + d0 * v[12] + d1 * v[13] + d2 * v[14]
    out[8] = out[5] + d0 * v[15] + d1 * v[16] + d2 * v[17]


@njit(cache=True)
def project_to_element(Fe, xn, bw, p, s0, t0):
    """Closest point of an element to p: Gauss-Newton on the interpolant,
    clamped to [-1, 1]^2, from the parameters (s0, t0).  ``Fe`` (n, n, 9)
    holds (x, t_xi, t_eta) at the element's nodes.  Returns (s, t, distance).
    The numerics-0.2 routine (see the module docstring)."""
    n = xn.shape[0]
    lx = np.empty(n)
    ly = np.empty(n)
    v = np.empty(9)
    m = np.empty(6)
    s = s0
    t = t0
    for _ in range(12):
        _distance_model(Fe, xn, bw, p, s, t, lx, ly, v, m)
        g1, g2, a11, a12, a22 = m[1], m[2], m[3], m[4], m[5]
        det = a11 * a22 - a12 * a12
        ds = -(a22 * g1 - a12 * g2) / det
        dt = -(-a12 * g1 + a11 * g2) / det
        sn = min(1.0, max(-1.0, s + ds))
        tn = min(1.0, max(-1.0, t + dt))
        step = abs(sn - s) + abs(tn - t)
        s = sn
        t = tn
        if step < 1e-13:
            break
    _distance_model(Fe, xn, bw, p, s, t, lx, ly, v, m)
    return s, t, np.sqrt(2.0 * m[0])


@njit(cache=True, inline="always")
def _onto_square(u):
    """u clamped to [-1, 1], snapped onto a side within round-off of it (so
    that the active set sees the side)."""
    if u >= 1.0 - 1e-14:
        return 1.0
    if u <= -1.0 + 1e-14:
        return -1.0
    return u


@njit(cache=True, inline="always")
def _is_free(u, g):
    """Is a coordinate at u with gradient g free to move (not held by a side
    the descent direction -g points out of)?"""
    return not ((u == 1.0 and g < 0.0) or (u == -1.0 and g > 0.0))


@njit(cache=True, inline="always")
def _model_step(g1, g2, a11, a12, a22, free1, free2):
    """The minimiser of the quadratic model with gradient (g1, g2) and matrix
    (a11, a12, a22) -- Gauss-Newton's or the exact Hessian -- on the free
    coordinates (0 on the held ones)."""
    ds = 0.0
    dt = 0.0
    if free1 and free2:
        det = a11 * a22 - a12 * a12
        if det > 1e-12 * a11 * a22:
            ds = -(a22 * g1 - a12 * g2) / det
            dt = -(-a12 * g1 + a11 * g2) / det
        elif a11 + a22 > 0.0:   # a degenerate metric (collapsed edge): steepest descent
            ds = -g1 / (a11 + a22)
            dt = -g2 / (a11 + a22)
    elif free1 and a11 > 0.0:
        ds = -g1 / a11
    elif free2 and a22 > 0.0:
        dt = -g2 / a22
    return ds, dt


@njit(cache=True, inline="always")
def _newton_step(m, free1, free2):
    """The Newton step on the free coordinates with the exact Hessian
    (m[6:9]) where it is positive definite there, else the Gauss-Newton step
    (m[3:6]).  Returns ds, dt and the matrix used (h11, h12, h22)."""
    h11, h12, h22 = m[6], m[7], m[8]
    if free1 and free2:
        pd = h11 > 0.0 and h22 > 0.0 and h11 * h22 - h12 * h12 > 1e-12 * h11 * h22
    elif free1:
        pd = h11 > 0.0
    else:
        pd = h22 > 0.0
    if not pd:
        h11, h12, h22 = m[3], m[4], m[5]
    ds, dt = _model_step(m[1], m[2], h11, h12, h22, free1, free2)
    return ds, dt, h11, h12, h22


@njit(cache=True, inline="always")
def _leaves(u, du):
    """Does the step du take a coordinate on a side out of the square?"""
    return (u == 1.0 and du > 0.0) or (u == -1.0 and du < 0.0)


@njit(cache=True)
def _line_search(Fe, xn, bw, p, s, t, ds, dt, m, h11, h12, h22, mn, lx, ly, v, newton):
    """Backtracking along the projected step: the first (s, t) increment that
    gains PROJECTION_SUFFICIENT_DECREASE of the decrease the quadratic model
    (gradient m[1:3], matrix h) predicts, its model in mn; or (0, 0) when none
    does above PROJECTION_STEP_TOL.  With ``newton`` the model holds the exact
    Hessian too, and a step whose predicted decrease is below round-off
    (PROJECTION_ROUNDOFF f) is taken: returns (es, et, done)."""
    f, g1, g2 = m[0], m[1], m[2]
    lam = 1.0
    for _h in range(PROJECTION_MAX_HALVINGS):
        es = _onto_square(s + lam * ds) - s
        et = _onto_square(t + lam * dt) - t
        if abs(es) + abs(et) < PROJECTION_STEP_TOL:
            break   # converged (or no descent left)
        pred = -(g1 * es + g2 * et + 0.5 * (h11 * es * es + 2.0 * h12 * es * et + h22 * et * et))
        if newton:
            _newton_model(Fe, xn, bw, p, s + es, t + et, lx, ly, v, mn)
            if pred > 0.0 and pred <= PROJECTION_ROUNDOFF * f:
                return es, et, True
        else:
            _distance_model(Fe, xn, bw, p, s + es, t + et, lx, ly, v, mn)
        if pred > 0.0 and f - mn[0] >= PROJECTION_SUFFICIENT_DECREASE * pred:
            return es, et, False
        lam *= 0.5
    return 0.0, 0.0, False


@njit(cache=True)
def _descend(Fe, xn, bw, p, s, t, newton):
    """Projected Gauss-Newton (``newton``: Newton, module docstring) from
    (s, t) to a local minimum of f on the square.  A coordinate on a side is
    held while the gradient pushes out of it; when the full step's projection
    gains nothing although both are free (the coupled step leaves the square),
    the side's coordinate is held for that step (with ``newton`` at once).
    Returns (s, t, f)."""
    n = xn.shape[0]
    lx = np.empty(n)
    ly = np.empty(n)
    v = np.empty(FIELDS_SECOND)
    m = np.empty(9)
    mn = np.empty(9)
    s = _onto_square(s)
    t = _onto_square(t)
    if newton:
        _newton_model(Fe, xn, bw, p, s, t, lx, ly, v, m)
    else:
        _distance_model(Fe, xn, bw, p, s, t, lx, ly, v, m)
    for _ in range(PROJECTION_MAX_STEPS):
        if m[0] == 0.0:
            break
        free1 = _is_free(s, m[1])
        free2 = _is_free(t, m[2])
        if newton:
            ds, dt, h11, h12, h22 = _newton_step(m, free1, free2)
            out1 = _leaves(s, ds)
            out2 = _leaves(t, dt)
            if free1 and free2 and (out1 or out2):
                ds, dt, h11, h12, h22 = _newton_step(m, not out1, not out2)
        else:
            h11, h12, h22 = m[3], m[4], m[5]
            ds, dt = _model_step(m[1], m[2], h11, h12, h22, free1, free2)
        es, et, done = _line_search(Fe, xn, bw, p, s, t, ds, dt, m, h11, h12, h22, mn, lx,
                                    ly, v, newton)
        if es == 0.0 and et == 0.0 and free1 and free2 and (abs(s) == 1.0 or abs(t) == 1.0):
            ds, dt = _model_step(m[1], m[2], m[3], m[4], m[5], abs(s) != 1.0,
                                        abs(t) != 1.0)
            es, et, done = _line_search(Fe, xn, bw, p, s, t, ds, dt, m, m[3], m[4], m[5], mn,
                                        lx, ly, v, newton)
        if es == 0.0 and et == 0.0:
            break   # a local minimum on the square (or no metric to step with)
        s = s + es
        t = t + et
        for i in range(9):
            m[i] = mn[i]
        if done:
            break
    return s, t, m[0]


@njit(cache=True)
def _nodal_distances(Fe, p):
    """Squared distance of every node of the element to p (n, n)."""
    n = Fe.shape[0]
    d = np.empty((n, n))
    for k in range(n):
        for l in range(n):
            q = 0.0
            for c in range(3):
                r = Fe[k, l, c] - p[c]
                q += r * r
            d[k, l] = q
    return d


@njit(cache=True)
def _second_start(d, k0, l0):
    """The nodal local minimum (over the 8 neighbours) of least d other than
    (k0, l0), or (-1, -1)."""
    n = d.shape[0]
    k1 = -1
    l1 = -1
    for k in range(n):
        for l in range(n):
            if (k == k0 and l == l0) or (k1 >= 0 and d[k, l] >= d[k1, l1]):
                continue
            low = True
            for kk in range(max(k - 1, 0), min(k + 2, n)):
                for ll in range(max(l - 1, 0), min(l + 2, n)):
                    if d[kk, ll] < d[k, l]:
                        low = False
            if low:
                k1 = k
                l1 = l
    return k1, l1


@njit(cache=True)
def _reach(Fe, k, l):
    """Largest distance from node (k, l) to its 8 neighbours."""
    n = Fe.shape[0]
    reach = 0.0
    for kk in range(max(k - 1, 0), min(k + 2, n)):
        for ll in range(max(l - 1, 0), min(l + 2, n)):
            q = 0.0
            for c in range(3):
                r = Fe[kk, ll, c] - Fe[k, l, c]
                q += r * r
            reach = max(reach, np.sqrt(q))
    return reach


@njit(cache=True)
def closest_point(Fe, xn, bw, p, newton=False):
    """Closest point of an element to p: :func:`_descend` from the nearest
    node and from the best other nodal local minimum of the distance (unless
    that node, less its reach to its neighbours, is already farther than the
    first minimum); the better end wins.  ``Fe`` (n, n, 9) holds (x, t_xi,
    t_eta) at the element's nodes, with ``newton`` (n, n, 18) also x_ss, x_st,
    x_tt (:func:`second_derivative_fields`).  Returns (s, t, distance)."""
    d = _nodal_distances(Fe, p)
    i = np.argmin(d)
    k0 = i // d.shape[1]
    l0 = i % d.shape[1]
    s, t, f = _descend(Fe, xn, bw, p, xn[k0], xn[l0], newton)
    k1, l1 = _second_start(d, k0, l0)
    if k1 >= 0 and np.sqrt(d[k1, l1]) - _reach(Fe, k1, l1) < np.sqrt(2.0 * f):
        s1, t1, f1 = _descend(Fe, xn, bw, p, xn[k1], xn[l1], newton)
        if f1 < f:
            s, t, f = s1, t1, f1
    return s, t, np.sqrt(2.0 * f)
