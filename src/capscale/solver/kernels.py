"""numba kernels of the single-layer Stokes operator (arrays in, arrays out).

All integrals are over the octant's elements; the seven other octants enter by
reflecting the *target*: for a diagonal reflection R, S(x0 - R x) R = R S(R x0 - x),
so the image of element e seen from x0 is element e seen from R x0, with the
rows of the 3x3 result multiplied by the diagonal of R.

S_ij(r) = delta_ij / |r| + r_i r_j / |r|^3 is the Stokeslet (free-space Green's
function without the 1/(8 pi mu) factor): ``_stokeslet_add`` adds it to a 3x3
block, ``_stokeslet_dot`` applies it to a traction.  The pair table of a
quadrature plan is read through the column and tier names of quadrature.py.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .quadrature import (COL_DIST, COL_ELEMENT, COL_ETA, COL_IMAGE, COL_TARGET, COL_TIER,
                         COL_XI, N_COLS, TIER_POLAR, TIER_SINGULAR, TIER_UPSAMPLED)
from .projection import _interp_fields, closest_point, project_to_element
from .spectral import lagrange_weights
from .stokeslet import _stokeslet_add, _stokeslet_dot
from .subdivided import MAX_PIECES, subdivided_element_apply, subdivided_element_integral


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
def classify_pairs(x, F, conn, fixed, images, xn, bw, near, polar, projection):
    """For every (target node, image, element) decide the quadrature tier
    (quadrature.py): far (GLL, not listed), singular (the target is a node of
    the image element), near polar (closest point closer than ``polar`` * h_e)
    or upsampled (closer than ``near`` * h_e), h_e the element diameter.
    ``F`` (E, n, n, 9): element fields (x, t_xi, t_eta; 18 with x_ss, x_st,
    x_tt for the Newton projection).  The closest point is found by the
    routine of index ``projection`` in quadrature.PROJECTIONS: 0 the 0.2
    clamped Gauss-Newton from the nearest node, 1 the active-set
    :func:`~capscale.solver.projection.closest_point`, 2 the same with Newton
    steps.

    Returns excl (nt, 8, E) bool and the plan table of the listed pairs
    (columns COL_TARGET ... COL_TIER).
    """
    n_tgt = x.shape[0]
    E = F.shape[0]
    n = F.shape[1]
    h = element_sizes(F)
    n_img = images.shape[0]
    excl = np.zeros((n_tgt, n_img, E), dtype=np.bool_)
    cap = n_tgt * 8
    rows = np.empty((cap, N_COLS))
    m = 0
    p = np.empty(3)
    for tgt in range(n_tgt):
        for img in range(n_img):
            # is x_tgt fixed by this reflection?
            on = True
            for c in range(3):
                if images[img, c] < 0 and not fixed[tgt, c]:
                    on = False
                p[c] = images[img, c] * x[tgt, c]
            for e in range(E):
                kk = -1
                ll = -1
                if on:
                    for k in range(n):
                        for l in range(n):
                            if conn[e, k, l] == tgt:
                                kk = k
                                ll = l
                tier = TIER_SINGULAR
                if kk >= 0:
                    xi0 = xn[kk]
                    eta0 = xn[ll]
                    dist = 0.0
                else:
                    best = 1e300
                    for k in range(n):
                        for l in range(n):
                            d = 0.0
                            for c in range(3):
                                q = p[c] - F[e, k, l, c]
                                d += q * q
                            if d < best:
                                best = d
                                kk = k
                                ll = l
                    if np.sqrt(best) > near * h[e]:
                        continue
                    if projection > 0:
                        xi0, eta0, dist = closest_point(F[e], xn, bw, p, projection == 2)
                    else:
                        xi0, eta0, dist = project_to_element(F[e], xn, bw, p, xn[kk], xn[ll])
                    if dist > near * h[e]:
                        continue
                    tier = TIER_POLAR if dist < polar * h[e] else TIER_UPSAMPLED
                excl[tgt, img, e] = True
                if m == cap:
                    cap *= 2
                    nr = np.empty((cap, N_COLS))
                    nr[:m] = rows[:m]
                    rows = nr
                rows[m, COL_TARGET] = tgt
                rows[m, COL_IMAGE] = img
                rows[m, COL_ELEMENT] = e
                rows[m, COL_XI] = xi0
                rows[m, COL_ETA] = eta0
                rows[m, COL_DIST] = dist
                rows[m, COL_TIER] = tier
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
        for img in range(ns):
            p0 = images[img, 0] * x[t, 0]
            p1 = images[img, 1] * x[t, 1]
            p2 = images[img, 2] * x[t, 2]
            for e in range(E):
                if excl[t, img, e]:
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
                            ra = images[img, a]
                            for b in range(3):
                                A[t, a, j, b] += ra * blk[a, b]


@njit(cache=True, inline="always")
def _metric_factor(th, aff, afo, aoo):
    """|d x/d r| along the parametric ray at angle th from the side's normal
    (the apex metric a_ff, a_fo, a_oo; afo carries the ray's orientation)."""
    c = np.cos(th)
    sn = np.sin(th)
    return np.sqrt(max(aff * c * c + 2.0 * afo * sn * c + aoo * sn * sn, 1e-300))


# sub-angles scanned per piece for the metric criterion of _side_angles
METRIC_SCAN = 32


@njit(cache=True)
def _side_angles(h, other0, ga, wa, vs, vw, pb, aff, afo, aoo, aniso):
    """Angular nodes of one side's two right triangles in polar form: the
    far-edge coordinate vs, weights vw (dv = h / cos^2 theta dtheta) and the
    piece boundaries pb (ray length changes by at most 2x within a piece).
    With ``aniso`` > 1 a piece also ends where the metric factor |dx/dr| of
    the ray (apex metric aff, afo, aoo) has changed by that factor: on
    stretched elements the angular integrand peaks at the short direction,
    with a width of the inverse aspect ratio (0: the parametric rule only).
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
            if aniso > 1.0 and npc < pb.shape[0] - 4:
                ga0 = _metric_factor(tha, aff, direc * afo, aoo)
                for k in range(1, METRIC_SCAN + 1):
                    th = tha + (thb - tha) * k / METRIC_SCAN
                    r = _metric_factor(th, aff, direc * afo, aoo) / ga0
                    if r > aniso or r * aniso < 1.0:
                        thb = tha + (thb - tha) * max(k - 1, 1) / METRIC_SCAN
                        break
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


@njit(cache=True, inline="always")
def _stage1(Fs, lfix, G):
    """G = sum_k lfix[k] Fs[k, :]: contract the fixed direction (contiguous rows)."""
    for i in range(G.shape[0]):
        G[i] = 0.0
    for k in range(lfix.shape[0]):
        wk = lfix[k]
        for i in range(G.shape[0]):
            G[i] += wk * Fs[k, i]


# angular nodes handled together by the ray blocks (work arrays are sized by it)
RAY_CHUNK = 32


@njit(cache=True, inline="always")
def ray_work(n):
    """Work array of the ray blocks for n nodes per direction."""
    return np.empty(RAY_CHUNK * (2 * n + 12 + 6 + 1))


@njit(cache=True, inline="always")
def _work_views(W, n):
    """(LT, L2, VT, ST, s) views of the work array of :func:`ray_work`."""
    a = RAY_CHUNK * n
    LT = W[:a]
    L2 = W[a:2 * a]
    VT = W[2 * a:2 * a + 12 * RAY_CHUNK]
    ST = W[2 * a + 12 * RAY_CHUNK:2 * a + 18 * RAY_CHUNK]
    sb = W[2 * a + 18 * RAY_CHUNK:2 * a + 19 * RAY_CHUNK]
    return LT, L2, VT, ST, sb


@njit(cache=True, inline="always", error_model="numpy")
def _angular_lagrange(xn, bw, other0, u, vs, i0, k, LT, L2, s):
    """Lagrange weights of the varying direction at the k angular nodes
    i0:i0+k of one ray coordinate u, node-major (LT[m k + j]) and angle-major
    (L2[j n + m]): the barycentric formula of ``spectral.lagrange_weights``
    with the angles in the inner loop (SIMD), the same operations per node."""
    n = xn.shape[0]
    for j in range(k):
        s[j] = 0.0
    for m in range(n):
        bm = bw[m]
        xm = xn[m]
        for j in range(k):
            q = bm / ((other0 + u * (vs[i0 + j] - other0)) - xm)
            LT[m * k + j] = q
            s[j] += q
    for j in range(k):
        s[j] = 1.0 / s[j]
    for m in range(n):
        for j in range(k):
            LT[m * k + j] *= s[j]
    for j in range(k):   # an angle that falls on an interpolation node
        t = other0 + u * (vs[i0 + j] - other0)
        for m in range(n):
            if t == xn[m]:
                for mm in range(n):
                    LT[mm * k + j] = 0.0
                LT[m * k + j] = 1.0
                break
    for j in range(k):
        for m in range(n):
            L2[j * n + m] = LT[m * k + j]


@njit(cache=True, inline="always", error_model="numpy")
def _angular_fields(G, LT, n, nf, k, VT):
    """VT[f k + j] = field f at angular node j: G (stage 1) interpolated with
    the node-major weights LT, angles innermost."""
    for i in range(nf * k):
        VT[i] = 0.0
    for m in range(n):
        for f in range(nf):
            g = G[nf * m + f]
            for j in range(k):
                VT[f * k + j] += LT[m * k + j] * g


@njit(cache=True, inline="always", error_model="numpy")
def _area_element(VT, k, j):
    """|t_xi x t_eta| at angular node j (fields 3:9 of VT)."""
    v3 = VT[3 * k + j]
    v4 = VT[4 * k + j]
    v5 = VT[5 * k + j]
    v6 = VT[6 * k + j]
    v7 = VT[7 * k + j]
    v8 = VT[8 * k + j]
    c0 = v4 * v8 - v5 * v7
    c1 = v5 * v6 - v3 * v8
    c2 = v3 * v7 - v4 * v6
    return np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)


@njit(cache=True, inline="always", error_model="numpy")
def _chunk_fields(G, xn, bw, other0, u, vs, c0, k, nf, LT, L2, VT, sb):
    """Lagrange weights (LT, L2) and fields (VT) at the k angular nodes
    c0:c0+k of one ray coordinate u."""
    _angular_lagrange(xn, bw, other0, u, vs, c0, k, LT, L2, sb)
    _angular_fields(G, LT, xn.shape[0], nf, k, VT)


@njit(cache=True, error_model="numpy")
def _ray_block(Fs, xn, bw, p, fixed_coord, other0, u, wu, h, vs, vw, i0, i1,
               lfix, G, W, H6, H, Ms):
    """All angular nodes i0:i1 at one ray coordinate u of one side.

    ``Fs[k, m, :]`` are the element fields (x, t_xi, t_eta) with k along the
    coordinate that is fixed on this side (the element's own array, or its
    transpose), and ``Ms[k, m, 3a+b]`` accumulates the integral in the same
    order.  Stage 1 contracts the fixed direction once for all angles
    (G = l(fixed) . Fs); the angular nodes, RAY_CHUNK at a time, then
    interpolate G, evaluate the six Stokeslet components and spread them over
    the n basis functions of the varying direction (H6); the final outer
    product l(fixed) x H goes into Ms.  The loops run over contiguous arrays
    (SIMD); ``W`` is the work array of :func:`ray_work`."""
    n = xn.shape[0]
    n9 = n * 9
    LT, L2, VT, ST, sb = _work_views(W, n)
    lagrange_weights(xn, bw, fixed_coord, lfix)
    _stage1(Fs, lfix, G)
    for i in range(6 * n):
        H6[i] = 0.0
    for c0 in range(i0, i1, RAY_CHUNK):
        k = min(RAY_CHUNK, i1 - c0)
        _chunk_fields(G, xn, bw, other0, u, vs, c0, k, 9, LT, L2, VT, sb)
        for j in range(k):
            w = wu * vw[c0 + j] * u * h * _area_element(VT, k, j)
            r0 = p[0] - VT[j]
            r1 = p[1] - VT[k + j]
            r2 = p[2] - VT[2 * k + j]
            ir = 1.0 / np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
            wi = w * ir
            ir3 = wi * ir * ir
            ST[j] = wi + r0 * r0 * ir3               # S_00
            ST[k + j] = r0 * r1 * ir3                # S_01
            ST[2 * k + j] = r0 * r2 * ir3            # S_02
            ST[3 * k + j] = wi + r1 * r1 * ir3       # S_11
            ST[4 * k + j] = r1 * r2 * ir3            # S_12
            ST[5 * k + j] = wi + r2 * r2 * ir3       # S_22
        for j in range(k):
            for c in range(6):
                s = ST[c * k + j]
                for m in range(n):
                    H6[c * n + m] += L2[j * n + m] * s
    for m in range(n):
        b = 9 * m
        H[b] = H6[m]
        H[b + 1] = H6[n + m]
        H[b + 2] = H6[2 * n + m]
        H[b + 3] = H6[n + m]
        H[b + 4] = H6[3 * n + m]
        H[b + 5] = H6[4 * n + m]
        H[b + 6] = H6[2 * n + m]
        H[b + 7] = H6[4 * n + m]
        H[b + 8] = H6[5 * n + m]
    for kk in range(n):
        wk = lfix[kk]
        for i in range(n9):
            Ms[kk, i] += wk * H[i]


@njit(cache=True, error_model="numpy")
def _ray_block_apply(Fs, xn, bw, p, fixed_coord, other0, u, wu, h, vs, vw, i0, i1,
                     lfix, G, W, acc):
    """As :func:`_ray_block`, but Fs carries the traction as fields 9:12 and
    the Stokeslet is applied to it: acc[3] += integral of S(p - x) f(x) dA."""
    n = xn.shape[0]
    LT, L2, VT, ST, sb = _work_views(W, n)
    lagrange_weights(xn, bw, fixed_coord, lfix)
    _stage1(Fs, lfix, G)
    for c0 in range(i0, i1, RAY_CHUNK):
        k = min(RAY_CHUNK, i1 - c0)
        _chunk_fields(G, xn, bw, other0, u, vs, c0, k, 12, LT, L2, VT, sb)
        for j in range(k):
            w = wu * vw[c0 + j] * u * h * _area_element(VT, k, j)
            d0, d1, d2 = _stokeslet_dot(p[0] - VT[j], p[1] - VT[k + j], p[2] - VT[2 * k + j],
                                        w, VT[9 * k + j], VT[10 * k + j], VT[11 * k + j])
            acc[0] += d0
            acc[1] += d1
            acc[2] += d2


@njit(cache=True)
def polar_element_integral(F, FT, xn, bw, s0, t0, dist, p, gr, wr, ga, wa, M, MT,
                           aniso=0.0):
    """M[k, l, 3a+b] (+ MT[l, k, 3a+b]) += integral over one element of
    S_ab(p - x) l_k(xi) l_l(eta) dA; the caller adds MT transposed to M.
    ``F`` holds (x, t_xi, t_eta) at the nodes, (n, n, 9); ``FT`` its
    transpose in the two node indices.  The rule is :func:`_polar_rule`."""
    _polar_rule(F, FT, xn, bw, s0, t0, dist, p, gr, wr, ga, wa, M, MT, np.empty(3), False,
                aniso)


@njit(cache=True)
def polar_element_apply(F, FT, xn, bw, s0, t0, dist, p, gr, wr, ga, wa, acc, aniso=0.0):
    """acc[3] += integral over one element of S(p - x) f(x) dA, with F
    (n, n, 12) holding (x, t_xi, t_eta, f) at the nodes, FT its transpose."""
    e = np.empty((1, 1, 1))
    _polar_rule(F, FT, xn, bw, s0, t0, dist, p, gr, wr, ga, wa, e, e, acc, True, aniso)


@njit(cache=True)
def _polar_rule(F, FT, xn, bw, s0, t0, dist, p, gr, wr, ga, wa, M, MT, acc, apply, aniso):
    """Polar quadrature of one element about (s0, t0), as a matrix (M, MT)
    or applied to the traction (acc), see ``apply``.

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
    ``aniso`` > 1 adds angular pieces on stretched elements (:func:`_side_angles`).
    """
    n = xn.shape[0]
    qr = gr.shape[0]
    qa = ga.shape[0]
    lfix = np.empty(n)
    nf = F.shape[2]
    G = np.empty(n * nf)
    H = np.empty(n * 9)
    H6 = np.empty(n * 6)
    W = ray_work(n)
    lx = np.empty(n)
    ly = np.empty(n)
    v = np.empty(nf)
    va = np.empty(9)
    cap = 64 * qa
    vs = np.empty(cap)
    vw = np.empty(cap)
    pb = np.empty(66, dtype=np.int64)
    Fr = F.reshape(n, n * nf)
    FTr = FT.reshape(n, n * nf)
    Mr = M.reshape(M.shape[0], M.shape[1] * M.shape[2])
    MTr = MT.reshape(MT.shape[0], MT.shape[1] * MT.shape[2])
    if dist > 0.0 or aniso > 1.0:
        _interp_fields(F, xn, bw, s0, t0, lx, ly, va)
    a11 = va[3] * va[3] + va[4] * va[4] + va[5] * va[5] if aniso > 1.0 else 0.0
    a12 = va[3] * va[6] + va[4] * va[7] + va[5] * va[8] if aniso > 1.0 else 0.0
    a22 = va[6] * va[6] + va[7] * va[7] + va[8] * va[8] if aniso > 1.0 else 0.0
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
        Fs = Fr if fix_xi else FTr
        Ms = Mr if fix_xi else MTr
        # the ray runs along sgn * (fixed direction), turning towards the other
        aff = a11 if fix_xi else a22
        aoo = a22 if fix_xi else a11
        m, npc = _side_angles(h, other0, ga, wa, vs, vw, pb, aff, sgn * a12, aoo, aniso)
        if dist == 0.0:
            for iu in range(qr):
                u = 0.5 * (gr[iu] + 1.0)
                if apply:
                    _ray_block_apply(Fs, xn, bw, p, fixed0 + sgn * u * h, other0, u,
                                     0.5 * wr[iu], h, vs, vw, 0, m, lfix, G, W, acc)
                else:
                    _ray_block(Fs, xn, bw, p, fixed0 + sgn * u * h, other0, u, 0.5 * wr[iu],
                               h, vs, vw, 0, m, lfix, G, W, H6, H, Ms)
            continue
        if fix_xi:
            _interp_fields(F, xn, bw, s0 + sgn * h, t0, lx, ly, v)
        else:
            _interp_fields(F, xn, bw, s0, t0 + sgn * h, lx, ly, v)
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
                if apply:
                    _ray_block_apply(Fs, xn, bw, p, fixed0 + sgn * u * h, other0, u, du, h,
                                     vs, vw, i0, i1, lfix, G, W, acc)
                else:
                    _ray_block(Fs, xn, bw, p, fixed0 + sgn * u * h, other0, u, du, h,
                               vs, vw, i0, i1, lfix, G, W, H6, H, Ms)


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
def near_field_matrix(x, F, FT, conn, xn, bw, rows, offsets, images,
                      gr, wr, ga, wa, Xq, Wq, Lq, A, aniso, sub, gs, ws):
    """A[t, a, j, b] += special quadrature of the listed pairs: polar rule for
    tiers 0 and 1, pre-interpolated upsampled Gauss rule for tier 2; with
    ``sub`` > 0 tier 1 takes the subdivided rule of subdivided.py instead
    (eta = sub, Gauss nodes gs, weights ws).
    F (E, n, n, 9): element fields (x, t_xi, t_eta); FT the same with the two
    node indices swapped."""
    nt = x.shape[0]
    n = F.shape[1]
    for t in prange(nt):
        M = np.empty((n, n, 9))
        MT = np.empty((n, n, 9))
        M4 = np.empty((n, n, 3, 3))
        p = np.empty(3)
        pieces = np.empty((MAX_PIECES if sub > 0.0 else 1, 4))   # the subdivided rule's work
        for r in range(offsets[t], offsets[t + 1]):
            img = int(rows[r, COL_IMAGE])
            e = int(rows[r, COL_ELEMENT])
            for c in range(3):
                p[c] = images[img, c] * x[t, c]
            if rows[r, COL_TIER] == TIER_UPSAMPLED:
                M4[:] = 0.0
                upsampled_element_integral(Xq[e], Wq[e], Lq, p, M4)
                for k in range(n):
                    for l in range(n):
                        j = conn[e, k, l]
                        for a in range(3):
                            ra = images[img, a]
                            for b in range(3):
                                A[t, a, j, b] += ra * M4[k, l, a, b]
            else:
                M[:] = 0.0
                MT[:] = 0.0
                if sub > 0.0 and rows[r, COL_TIER] == TIER_POLAR:
                    subdivided_element_integral(F[e], xn, bw, p, sub, gs, ws, M, pieces)
                else:
                    polar_element_integral(F[e], FT[e], xn, bw, rows[r, COL_XI],
                                           rows[r, COL_ETA], rows[r, COL_DIST], p, gr, wr,
                                           ga, wa, M, MT, aniso)
                for k in range(n):
                    for l in range(n):
                        j = conn[e, k, l]
                        for a in range(3):
                            ra = images[img, a]
                            for b in range(3):
                                A[t, a, j, b] += ra * (M[k, l, 3 * a + b] + MT[l, k, 3 * a + b])


@njit(cache=True, parallel=True)
def far_field_apply(x, xe, Je, fe, wq, excl, images, u):
    """u[t, a] += GLL-quadrature single layer of the traction fe (E, n, n, 3)
    over every non-excluded (image, element) pair: the far part of
    ``A f`` without forming A."""
    nt = x.shape[0]
    E = xe.shape[0]
    n = xe.shape[1]
    ns = images.shape[0]
    for t in prange(nt):
        for img in range(ns):
            p0 = images[img, 0] * x[t, 0]
            p1 = images[img, 1] * x[t, 1]
            p2 = images[img, 2] * x[t, 2]
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            for e in range(E):
                if excl[t, img, e]:
                    continue
                for k in range(n):
                    for l in range(n):
                        d0, d1, d2 = _stokeslet_dot(
                            p0 - xe[e, k, l, 0], p1 - xe[e, k, l, 1], p2 - xe[e, k, l, 2],
                            wq[k] * wq[l] * Je[e, k, l],
                            fe[e, k, l, 0], fe[e, k, l, 1], fe[e, k, l, 2])
                        a0 += d0
                        a1 += d1
                        a2 += d2
            u[t, 0] += images[img, 0] * a0
            u[t, 1] += images[img, 1] * a1
            u[t, 2] += images[img, 2] * a2


@njit(cache=True, parallel=True)
def near_field_apply(x, F, FT, xn, bw, rows, offsets, images, gr, wr, ga, wa, Xq, Wq, fq, u,
                     aniso, sub, gs, ws):
    """u[t] += special quadrature of the listed pairs applied to the traction:
    polar rule (tiers 0, 1) with F (E, n, n, 12) = (x, t_xi, t_eta, f), or
    the upsampled Gauss rule (tier 2) with the traction fq sampled on it;
    ``sub``, ``gs``, ``ws`` as in :func:`near_field_matrix`."""
    nt = x.shape[0]
    q = Xq.shape[1]
    for t in prange(nt):
        p = np.empty(3)
        acc = np.empty(3)
        pieces = np.empty((MAX_PIECES if sub > 0.0 else 1, 4))   # the subdivided rule's work
        for r in range(offsets[t], offsets[t + 1]):
            img = int(rows[r, COL_IMAGE])
            e = int(rows[r, COL_ELEMENT])
            for c in range(3):
                p[c] = images[img, c] * x[t, c]
                acc[c] = 0.0
            if rows[r, COL_TIER] == TIER_UPSAMPLED:
                for a_ in range(q):
                    for b_ in range(q):
                        d0, d1, d2 = _stokeslet_dot(
                            p[0] - Xq[e, a_, b_, 0], p[1] - Xq[e, a_, b_, 1],
                            p[2] - Xq[e, a_, b_, 2], Wq[e, a_, b_],
                            fq[e, a_, b_, 0], fq[e, a_, b_, 1], fq[e, a_, b_, 2])
                        acc[0] += d0
                        acc[1] += d1
                        acc[2] += d2
            elif sub > 0.0 and rows[r, COL_TIER] == TIER_POLAR:
                subdivided_element_apply(F[e], xn, bw, p, sub, gs, ws, acc, pieces)
            else:
                polar_element_apply(F[e], FT[e], xn, bw, rows[r, COL_XI], rows[r, COL_ETA],
                                    rows[r, COL_DIST], p, gr, wr, ga, wa, acc, aniso)
            for c in range(3):
                u[t, c] += images[img, c] * acc[c]
