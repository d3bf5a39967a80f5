"""numba kernels of the single-layer Stokes operator (arrays in, arrays out).

All integrals are over the octant's elements; the seven other octants enter by
reflecting the *target*: for a diagonal reflection R, S(x0 - R x) R = R S(R x0 - x),
so the image of element e seen from x0 is element e seen from R x0, with the
rows of the 3x3 result multiplied by the diagonal of R.

S_ij(r) = delta_ij / |r| + r_i r_j / |r|^3 is the Stokeslet (free-space Green's
function without the 1/(8 pi mu) factor).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .spectral import lagrange_weights


@njit(cache=True, inline="always")
def _stokeslet_add(r0, r1, r2, w, out):
    """out[3x3] += w * S(r)."""
    r2s = r0 * r0 + r1 * r1 + r2 * r2
    ir = 1.0 / np.sqrt(r2s)
    ir3 = ir * ir * ir * w
    wi = w * ir
    out[0, 0] += wi + r0 * r0 * ir3
    out[1, 1] += wi + r1 * r1 * ir3
    out[2, 2] += wi + r2 * r2 * ir3
    a = r0 * r1 * ir3
    b = r0 * r2 * ir3
    c = r1 * r2 * ir3
    out[0, 1] += a
    out[1, 0] += a
    out[0, 2] += b
    out[2, 0] += b
    out[1, 2] += c
    out[2, 1] += c


@njit(cache=True)
def element_sizes(xe):
    """Diameter estimate of each element: the longer corner diagonal, and the
    longest edge chord (E,)."""
    E = xe.shape[0]
    n = xe.shape[1]
    h = np.empty(E)
    for e in range(E):
        best = 0.0
        corners = ((0, 0), (n - 1, n - 1), (0, n - 1), (n - 1, 0))
        for p in range(4):
            for q in range(p + 1, 4):
                a = corners[p]
                b = corners[q]
                d = 0.0
                for c in range(3):
                    t = xe[e, a[0], a[1], c] - xe[e, b[0], b[1], c]
                    d += t * t
                best = max(best, np.sqrt(d))
        h[e] = best
    return h


@njit(cache=True)
def _interp_point(xe, t1e, t2e, xn, bw, s, t, lx, ly, out):
    """x, t_xi, t_eta at parametric (s, t) of one element -> out[9]."""
    n = xn.shape[0]
    lagrange_weights(xn, bw, s, lx)
    lagrange_weights(xn, bw, t, ly)
    for f in range(9):
        out[f] = 0.0
    for k in range(n):
        for l in range(n):
            w = lx[k] * ly[l]
            if w == 0.0:
                continue
            for c in range(3):
                out[c] += w * xe[k, l, c]
                out[3 + c] += w * t1e[k, l, c]
                out[6 + c] += w * t2e[k, l, c]


@njit(cache=True)
def project_to_element(xe, t1e, t2e, xn, bw, p, s0, t0):
    """Closest point of an element to p: Gauss-Newton on the interpolant,
    clamped to [-1, 1]^2.  Returns (s, t, distance)."""
    n = xn.shape[0]
    lx = np.empty(n)
    ly = np.empty(n)
    v = np.empty(9)
    s = s0
    t = t0
    for it in range(12):
        _interp_point(xe, t1e, t2e, xn, bw, s, t, lx, ly, v)
        d0 = v[0] - p[0]
        d1 = v[1] - p[1]
        d2 = v[2] - p[2]
        g1 = v[3] * d0 + v[4] * d1 + v[5] * d2
        g2 = v[6] * d0 + v[7] * d1 + v[8] * d2
        a11 = v[3] * v[3] + v[4] * v[4] + v[5] * v[5]
        a12 = v[3] * v[6] + v[4] * v[7] + v[5] * v[8]
        a22 = v[6] * v[6] + v[7] * v[7] + v[8] * v[8]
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
    _interp_point(xe, t1e, t2e, xn, bw, s, t, lx, ly, v)
    d = np.sqrt((v[0] - p[0]) ** 2 + (v[1] - p[1]) ** 2 + (v[2] - p[2]) ** 2)
    return s, t, d


@njit(cache=True)
def classify_pairs(x, xe, t1e, t2e, conn, fixed, images, xn, bw, near, polar):
    """For every (target node, image, element) decide the quadrature tier:
    far (GLL, not listed), singular (target is a node of the image element:
    tier 0), near (closest point closer than ``polar`` * h_e: polar rule,
    tier 1) or intermediate (closer than ``near`` * h_e: upsampled Gauss rule,
    tier 2), h_e the element diameter.

    Returns excl (nt, 8, E) bool and a pair table rows
    (t, s, e, xi0, eta0, d, tier) for the listed pairs.
    """
    nt = x.shape[0]
    E = xe.shape[0]
    n = xe.shape[1]
    h = element_sizes(xe)
    ns = images.shape[0]
    excl = np.zeros((nt, ns, E), dtype=np.bool_)
    cap = nt * 8
    rows = np.empty((cap, 7))
    m = 0
    p = np.empty(3)
    for t in range(nt):
        for s in range(ns):
            # is x_t fixed by this reflection?
            on = True
            for c in range(3):
                if images[s, c] < 0 and not fixed[t, c]:
                    on = False
                p[c] = images[s, c] * x[t, c]
            for e in range(E):
                kk = -1
                ll = -1
                if on:
                    for k in range(n):
                        for l in range(n):
                            if conn[e, k, l] == t:
                                kk = k
                                ll = l
                tier = 0
                if kk >= 0:
                    s0 = xn[kk]
                    t0 = xn[ll]
                    dist = 0.0
                else:
                    best = 1e300
                    for k in range(n):
                        for l in range(n):
                            d = 0.0
                            for c in range(3):
                                q = p[c] - xe[e, k, l, c]
                                d += q * q
                            if d < best:
                                best = d
                                kk = k
                                ll = l
                    if np.sqrt(best) > near * h[e]:
                        continue
                    s0, t0, dist = project_to_element(xe[e], t1e[e], t2e[e], xn, bw, p,
                                                      xn[kk], xn[ll])
                    if dist > near * h[e]:
                        continue
                    tier = 1 if dist < polar * h[e] else 2
                excl[t, s, e] = True
                if m == cap:
                    cap *= 2
                    nr = np.empty((cap, 7))
                    nr[:m] = rows[:m]
                    rows = nr
                rows[m, 0] = t
                rows[m, 1] = s
                rows[m, 2] = e
                rows[m, 3] = s0
                rows[m, 4] = t0
                rows[m, 5] = dist
                rows[m, 6] = tier
                m += 1
    return excl, rows[:m].copy()


@njit(cache=True, parallel=True)
def far_field_matrix(x, xe, Je, conn, wq, excl, images, A):
    """A[t, a, j, b] += GLL-quadrature Stokeslet of every non-excluded
    (image, element) pair, for all octant targets t."""
    nt = x.shape[0]
    E = xe.shape[0]
    n = xe.shape[1]
    ns = images.shape[0]
    for t in prange(nt):
        blk = np.zeros((3, 3))
        for s in range(ns):
            p0 = images[s, 0] * x[t, 0]
            p1 = images[s, 1] * x[t, 1]
            p2 = images[s, 2] * x[t, 2]
            for e in range(E):
                if excl[t, s, e]:
                    continue
                for k in range(n):
                    for l in range(n):
                        j = conn[e, k, l]
                        w = wq[k] * wq[l] * Je[e, k, l]
                        for a in range(3):
                            for b in range(3):
                                blk[a, b] = 0.0
                        _stokeslet_add(p0 - xe[e, k, l, 0], p1 - xe[e, k, l, 1],
                                       p2 - xe[e, k, l, 2], w, blk)
                        for a in range(3):
                            ra = images[s, a]
                            for b in range(3):
                                A[t, a, j, b] += ra * blk[a, b]


@njit(cache=True)
def _contract_fixed(xe, t1e, t2e, lfix, fix_xi, G):
    """Stage 1 of tensor interpolation: G[m, :] = sum_k l_k(fixed) F[k, m, :]
    (fixed xi) or F[m, k, :] (fixed eta), F = (x, t_xi, t_eta)."""
    n = xe.shape[0]
    for m in range(n):
        for f in range(9):
            G[m, f] = 0.0
    for k in range(n):
        wk = lfix[k]
        if wk == 0.0:
            continue
        for m in range(n):
            if fix_xi:
                for c in range(3):
                    G[m, c] += wk * xe[k, m, c]
                    G[m, 3 + c] += wk * t1e[k, m, c]
                    G[m, 6 + c] += wk * t2e[k, m, c]
            else:
                for c in range(3):
                    G[m, c] += wk * xe[m, k, c]
                    G[m, 3 + c] += wk * t1e[m, k, c]
                    G[m, 6 + c] += wk * t2e[m, k, c]


@njit(cache=True)
def _side_angles(h, other0, ga, wa, vs, vw, pb):
    """Angular nodes of one side's two right triangles in polar form: the
    far-edge coordinate vs, weights vw (dv = h / cos^2 theta dtheta) and the
    piece boundaries pb (ray length changes by at most 2x within a piece).
    Returns (number of nodes, number of pieces)."""
    qa = ga.shape[0]
    m = 0
    npc = 0
    pb[0] = 0
    for half in range(2):
        direc = -1.0 if half == 0 else 1.0
        length = (other0 + 1.0) if half == 0 else (1.0 - other0)
        if length < 1e-13:
            continue
        thmax = np.arctan(length / h)
        tha = 0.0
        while tha < thmax:
            thb = min(thmax, np.arccos(0.5 * np.cos(tha)))
            if thmax - thb < 1e-3 * thmax:
                thb = thmax
            for iv in range(qa):
                th = tha + 0.5 * (ga[iv] + 1.0) * (thb - tha)
                ct = np.cos(th)
                vs[m] = other0 + direc * h * np.tan(th)
                vw[m] = 0.5 * (thb - tha) * wa[iv] * h / (ct * ct)
                m += 1
            npc += 1
            pb[npc] = m
            tha = thb
    return m, npc


@njit(cache=True)
def _ray_block(xe, t1e, t2e, xn, bw, p, fix_xi, fixed_coord, other0, u, wu, h,
               vs, vw, i0, i1, lfix, lvar, G, H, v, blk, M):
    """All angular nodes i0:i1 at one ray coordinate u: stage-1 contraction
    at the fixed coordinate, kernel at each node, accumulation into M."""
    n = xn.shape[0]
    lagrange_weights(xn, bw, fixed_coord, lfix)
    _contract_fixed(xe, t1e, t2e, lfix, fix_xi, G)
    for m in range(n):
        for a in range(3):
            for b in range(3):
                H[m, a, b] = 0.0
    for iv in range(i0, i1):
        var = other0 + u * (vs[iv] - other0)
        lagrange_weights(xn, bw, var, lvar)
        for f in range(9):
            v[f] = 0.0
        for m in range(n):
            wm = lvar[m]
            if wm == 0.0:
                continue
            for f in range(9):
                v[f] += wm * G[m, f]
        c0 = v[4] * v[8] - v[5] * v[7]
        c1 = v[5] * v[6] - v[3] * v[8]
        c2 = v[3] * v[7] - v[4] * v[6]
        Jq = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        w = wu * vw[iv] * u * h * Jq
        for a in range(3):
            for b in range(3):
                blk[a, b] = 0.0
        _stokeslet_add(p[0] - v[0], p[1] - v[1], p[2] - v[2], w, blk)
        for m in range(n):
            wm = lvar[m]
            if wm == 0.0:
                continue
            for a in range(3):
                for b in range(3):
                    H[m, a, b] += wm * blk[a, b]
    for k in range(n):
        wk = lfix[k]
        if wk == 0.0:
            continue
        for m in range(n):
            for a in range(3):
                for b in range(3):
                    if fix_xi:
                        M[k, m, a, b] += wk * H[m, a, b]
                    else:
                        M[m, k, a, b] += wk * H[m, a, b]


@njit(cache=True)
def polar_element_integral(xe, t1e, t2e, xn, bw, s0, t0, dist, p, gr, wr, ga, wa, M):
    """M[k, l, :, :] += integral over one element of S(p - x) l_k(xi) l_l(eta) dA.

    The parameter square is split into triangles with apex at (s0, t0): the
    target itself (dist = 0) or its closest point on the element (dist > 0).
    Each triangle (apex, one side of the square) is cut at the foot of the
    perpendicular from the apex into two right triangles, integrated in polar
    form: the polar angle theta (Gauss, in pieces over which the ray length
    changes by at most a factor 2) and the ray coordinate u in [0, 1].  The
    polar Jacobian cancels the 1/r singularity; for dist > 0 the radial
    variable is further mapped, piece by piece, by the sinh transform of
    Johnston & Elliott (2005) that clusters nodes on the scale dist.  Along
    each u one parametric coordinate is constant on a whole side, so
    interpolation is done in two tensor stages shared by all its angles.
    """
    n = xn.shape[0]
    qr = gr.shape[0]
    qa = ga.shape[0]
    lfix = np.empty(n)
    lvar = np.empty(n)
    G = np.empty((n, 9))
    H = np.empty((n, 3, 3))
    blk = np.empty((3, 3))
    lx = np.empty(n)
    ly = np.empty(n)
    v = np.empty(9)
    va = np.empty(9)
    cap = 64 * qa
    vs = np.empty(cap)
    vw = np.empty(cap)
    pb = np.empty(66, dtype=np.int64)
    if dist > 0.0:
        _interp_point(xe, t1e, t2e, xn, bw, s0, t0, lx, ly, va)
    for side in range(4):
        if side == 0:
            h = 1.0 - s0
            sgn = 1.0
            fix_xi = True
        elif side == 1:
            h = 1.0 - t0
            sgn = 1.0
            fix_xi = False
        elif side == 2:
            h = 1.0 + s0
            sgn = -1.0
            fix_xi = True
        else:
            h = 1.0 + t0
            sgn = -1.0
            fix_xi = False
        if h < 1e-13:
            continue
        fixed0 = s0 if fix_xi else t0
        other0 = t0 if fix_xi else s0
        m, npc = _side_angles(h, other0, ga, wa, vs, vw, pb)
        if dist == 0.0:
            for iu in range(qr):
                u = 0.5 * (gr[iu] + 1.0)
                _ray_block(xe, t1e, t2e, xn, bw, p, fix_xi, fixed0 + sgn * u * h, other0,
                           u, 0.5 * wr[iu], h, vs, vw, 0, m, lfix, lvar, G, H, v, blk, M)
            continue
        if fix_xi:
            _interp_point(xe, t1e, t2e, xn, bw, s0 + sgn * h, t0, lx, ly, v)
        else:
            _interp_point(xe, t1e, t2e, xn, bw, s0, t0 + sgn * h, lx, ly, v)
        Lperp = np.sqrt((v[0] - va[0]) ** 2 + (v[1] - va[1]) ** 2 + (v[2] - va[2]) ** 2)
        for pc in range(npc):
            i0 = pb[pc]
            i1 = pb[pc + 1]
            # ray length of the piece's middle angle
            vm = vs[(i0 + i1) // 2]
            L = Lperp * np.sqrt(1.0 + ((vm - other0) / h) ** 2)
            bpar = dist / max(L, 1e-300)
            use_sinh = bpar < 0.5
            beta = np.arcsinh(1.0 / bpar) if use_sinh else 0.0
            for iu in range(qr):
                tau = gr[iu]
                if use_sinh:
                    arg = 0.5 * beta * (tau + 1.0)
                    u = bpar * np.sinh(arg)
                    du = 0.5 * bpar * beta * np.cosh(arg) * wr[iu]
                else:
                    u = 0.5 * (tau + 1.0)
                    du = 0.5 * wr[iu]
                _ray_block(xe, t1e, t2e, xn, bw, p, fix_xi, fixed0 + sgn * u * h, other0,
                           u, du, h, vs, vw, i0, i1, lfix, lvar, G, H, v, blk, M)


@njit(cache=True)
def upsampled_element_integral(Xq, Wq, Lq, p, M):
    """M[k, l, :, :] += sum_pq S(p - X_pq) W_pq L[p, k] L[q, l]: a tensor Gauss
    rule on the element, with geometry and weights pre-interpolated.  The two
    contractions with L are matrix products (BLAS)."""
    q = Xq.shape[0]
    n = Lq.shape[1]
    K = np.empty((q, 9, q))  # K[p, 3a+b, q] = S_ab(p - X_pq) W_pq
    blk = np.empty((3, 3))
    for a_ in range(q):
        for b_ in range(q):
            for a in range(3):
                for b in range(3):
                    blk[a, b] = 0.0
            _stokeslet_add(p[0] - Xq[a_, b_, 0], p[1] - Xq[a_, b_, 1], p[2] - Xq[a_, b_, 2],
                           Wq[a_, b_], blk)
            for a in range(3):
                for b in range(3):
                    K[a_, 3 * a + b, b_] = blk[a, b]
    H = np.dot(K.reshape(q * 9, q), Lq)                                   # [p, c, l]
    G = np.dot(np.ascontiguousarray(Lq.T), H.reshape(q, 9 * n)).reshape(n, 9, n)  # [k, c, l]
    for k in range(n):
        for l in range(n):
            for a in range(3):
                for b in range(3):
                    M[k, l, a, b] += G[k, 3 * a + b, l]


@njit(cache=True, parallel=True)
def near_field_matrix(x, xe, t1e, t2e, conn, xn, bw, rows, offsets, images,
                      gr, wr, ga, wa, Xq, Wq, Lq, A):
    """A[t, a, j, b] += special quadrature of the listed pairs: polar rule for
    tiers 0 and 1, pre-interpolated upsampled Gauss rule for tier 2."""
    nt = x.shape[0]
    n = xe.shape[1]
    for t in prange(nt):
        M = np.empty((n, n, 3, 3))
        p = np.empty(3)
        for r in range(offsets[t], offsets[t + 1]):
            s = int(rows[r, 1])
            e = int(rows[r, 2])
            for c in range(3):
                p[c] = images[s, c] * x[t, c]
            M[:] = 0.0
            if rows[r, 6] == 2:
                upsampled_element_integral(Xq[e], Wq[e], Lq, p, M)
            else:
                polar_element_integral(xe[e], t1e[e], t2e[e], xn, bw, rows[r, 3], rows[r, 4],
                                       rows[r, 5], p, gr, wr, ga, wa, M)
            for k in range(n):
                for l in range(n):
                    j = conn[e, k, l]
                    for a in range(3):
                        ra = images[s, a]
                        for b in range(3):
                            A[t, a, j, b] += ra * M[k, l, a, b]
