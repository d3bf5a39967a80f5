"""Linear stability of a steady state within the octant-symmetric subspace.

Near a steady state x*, a perturbation of the node positions evolves as
d(dx)/dt = J dx, J the Jacobian of the kinematic map dx/dt = u(x) + m n of
:mod:`~capscale.solver.dynamics` (eq. 2.2 at lambda = 1, volume held).  The
state is linearly stable when every eigenvalue of J has a negative real part;
the least stable mode is the eigenvector of the rightmost eigenvalue.

J is applied matrix-free by central differences of the full rate (the
residual's own quadrature, plan frozen at x*; not the cheap rule of the
Newton Jacobian).  Its rightmost eigenvalues (or those nearest a shift
sigma) are found by a Davidson iteration preconditioned with the dense
approximation P = P_n (Ca E - A K/8pi) - k n g^T/(g . n) (P_n the projection
of the volume multiplier, g = dV/dx; J without the shape derivative of the
Stokes operator), or by ARPACK (:func:`scipy.sparse.linalg.eigs`) with
shift-invert, each inverse applied by GMRES preconditioned with P - sigma I.
The volume mode is moved to -k with a large volume relaxation k
(STABILITY_VOLUME_RELAXATION), far left of the modes of interest.

Rates are in Gs/(mu a) (the elastic unit of dynamics.py); ``growth_rate_G`` is
the rightmost real part in units of G (= rate / Ca).  Modes that break the
octant symmetry (among them the drift of the centroid along x away from the
stagnation point, which grows like e^{G t} in a code without symmetry and is
no instability of the shape) are not represented by the octant;
:func:`whole_surface_modes` checks them at low order on the closed surface.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .dynamics import Kinematics
from .newton import capped_step, cheap_plan, elastic_jacobian, node_spacing
from .problem import Problem
from .stokes import single_layer_apply, single_layer_matrix
from .surface import element_geometry, nodal_normals, volume_gradient

STABILITY_VOLUME_RELAXATION = 1e2
# relative step of the central-difference Jacobian products (error ~ step^2)
CENTRAL_EPS = 1e-7
# ... capped so that no node moves by more than this fraction of the smallest
# node spacing.  On four tip rings the relative step alone moves the tip nodes
# by a sizeable part of their spacing: measured on C = 1, Ca = 8 (1171 nodes,
# spacing 6.4e-6 a), the product along a random direction at relative steps
# 1e-6 ... 1e-8 is off the one with the load differentiated exactly by 1.4 to
# 4.2 times its size; capped at 1e-2, 1e-3 or 1e-4 of the spacing the two agree
# to <= 6e-5.  Along a dilation (a smooth direction) the cap adds round-off,
# 2e-6 / cap: 1.9e-5 at 1e-2, 2e-4 at 1e-3.  Redone with the cap, the
# stability rows of C = 1 at Ca 0.25, 1.25 and 2.25 (one and two rings) are
# bit for bit the old ones, and at 3.25 (three rings) the eigenvalues moved by
# <= 3e-8.  The seed operator's products are capped the same way.
CENTRAL_SPACING = 1e-2
# the Davidson iteration stops at this relative residual |J u - theta u|/|theta u|
# (the central-difference products are linear only to ~1e-9 .. 1e-11)
DAVIDSON_TOL = 1e-7
# the seed stage of the Davidson iteration (leading_modes): Ritz pairs of the
# seed operator to this relative residual start the iteration on the exact
# products
SEED_TOL = 1e-4
# ARPACK's tolerance (on its Ritz estimates; the true residuals come out ~1e-6)
ARNOLDI_TOL = 1e-8
# the exact stage's corrections (leading_modes with a seed): the Jacobi-Davidson
# correction equation on the seed operator, solved by GMRES preconditioned with
# P - theta to this relative residual, in at most INNER_PRODUCTS seed products.
# The seed operator is within ~1e-3 of J in its eigenvalues (C = 1, Ca = 2.25:
# 6e-4 for the rightmost), so a correction close to (M - theta)^-1 on u's
# complement gains about what J - M leaves; a tighter inner solve buys nothing.
INNER_TOL = 1e-2
INNER_PRODUCTS = 20


@dataclass
class StabilityResult:
    """The eigenvalues of J nearest the shift (rightmost first, units
    Gs/(mu a)) and their modes (nodal displacement fields, complex)."""

    law: str
    C: float
    Ca: float
    eigenvalues: np.ndarray
    modes: np.ndarray            # (k, nodes, 3) complex, unit max-norm
    sigma: float
    matvecs: int                 # shift-invert solves (+ regular-mode products)
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))  # |J v - lam v| / |lam|
    seed_products: int = 0       # products of the seed operator (Davidson's first stage)

    @property
    def rightmost(self) -> complex:
        return complex(self.eigenvalues[0])

    @property
    def growth_rate_G(self) -> float:
        """Real part of the rightmost eigenvalue in units of G (NaN at Ca = 0)."""
        return float(self.rightmost.real / self.Ca) if self.Ca > 0 else float("nan")

    @property
    def stable(self) -> bool:
        return bool(self.rightmost.real < 0.0)


def _kinematics(prob: Problem, x: np.ndarray) -> Kinematics:
    kin = Kinematics(prob, volume_relaxation=STABILITY_VOLUME_RELAXATION)
    kin.plan, kin.plan_x = prob.plan(x), np.array(x, dtype=float)
    kin.freeze_plan = True
    return kin


def _central_operator(rate, x: np.ndarray, kin: Kinematics, move: float | None = None):
    """v -> d rate/dx . v on the free coordinates of ``kin``, by central
    differences of ``rate`` (positions -> nodal rates) about x, as a
    LinearOperator.  The step is CENTRAL_EPS relative to the positions, and
    with ``move`` at most the one that displaces no node by more than ``move``."""
    x = np.asarray(x, dtype=float)
    free = kin.free
    y0 = x.ravel()[free]
    scale = 1.0 + np.linalg.norm(y0)

    def jv(v):
        v = np.asarray(v)
        if np.iscomplexobj(v):
            return jv(v.real) + 1j * jv(v.imag)
        nv = np.linalg.norm(v)
        if nv == 0.0:
            return np.zeros_like(v)
        # central differences: second order, so that the products are linear
        # in v to ~1e-11 and the inner GMRES can reach its tolerance
        eps = capped_step(CENTRAL_EPS * scale / nv, v, move)
        up = rate(kin.positions(y0 + eps * v, x)).ravel()[free]
        down = rate(kin.positions(y0 - eps * v, x)).ravel()[free]
        return (up - down) / (2.0 * eps)

    n = y0.size
    return spla.LinearOperator((n, n), matvec=jv, dtype=float)


def _counted(op, tick):
    """The LinearOperator ``op`` calling ``tick()`` after each product."""
    def matvec(v):
        out = op.matvec(v)
        tick()
        return out

    return spla.LinearOperator(op.shape, matvec=matvec, dtype=op.dtype)


def jacobian_operator(prob: Problem, x: np.ndarray, spacing: float | None = CENTRAL_SPACING):
    """(J as a LinearOperator on the free coordinates, the Kinematics used).

    The difference step is CENTRAL_EPS relative to the positions, but never
    one that moves a node by more than ``spacing`` times the smallest node
    spacing (None: no such cap)."""
    kin = _kinematics(prob, x)
    move = None if spacing is None else spacing * node_spacing(prob.mesh, np.asarray(x, float))
    return _central_operator(lambda xp: kin.rate(xp)[0], x, kin, move), kin


def seed_operator(prob: Problem, x: np.ndarray, kin: Kinematics, A: np.ndarray,
                  spacing: float | None = CENTRAL_SPACING):
    """J with the shape derivative of the Stokes operator on the Newton
    Jacobian's cheap rule (JACOBIAN_RULE) and the exact matrix A at x for the
    rest: a close, cheap approximation of J whose Ritz vectors seed the
    iteration on the exact products (:func:`leading_modes`).  Its difference
    step is capped as J's (``spacing``; None: uncapped), for the same reason:
    on tip rings an uncapped step carries the truncation of the difference
    (CENTRAL_SPACING)."""
    mesh = prob.mesh
    cheap = cheap_plan(prob, x)
    f0 = prob.traction(x)
    Af0 = single_layer_apply(mesh, x, f0, cheap)

    def rate(xp):
        dAf = single_layer_apply(mesh, xp, f0, cheap) - Af0
        return kin.closed(xp, prob.velocity(xp, A=A) - dAf / (8.0 * np.pi))[0]

    move = None if spacing is None else spacing * node_spacing(mesh, np.asarray(x, float))
    return _central_operator(rate, x, kin, move)


def dense_jacobian(prob: Problem, x: np.ndarray) -> np.ndarray:
    """J column by column (one rate evaluation each): for checks at low order."""
    J, _ = jacobian_operator(prob, x)
    n = J.shape[0]
    return np.column_stack([J.matvec(e) for e in np.eye(n)])


def approximate_jacobian(prob: Problem, x: np.ndarray, kin: Kinematics,
                         A: np.ndarray | None = None) -> np.ndarray:
    """P_n (Ca E - A K/8pi) - k n g^T/(g.n) on the free coordinates: J without
    the shape derivative of the Stokes operator (the GMRES preconditioner);
    A the single-layer matrix at x (assembled when not given)."""
    if A is None:
        A = single_layer_matrix(prob.mesh, x, kin.plan)
    return volume_held(prob, x, kin, elastic_jacobian(prob, x, A))


def volume_held(prob: Problem, x: np.ndarray, kin: Kinematics, Ju: np.ndarray) -> np.ndarray:
    """A dense rate Jacobian Ju on the free coordinates with the volume held as
    the Kinematics holds it: P_n Ju - k n g^T/(g.n) (n the nodal normals, g =
    dV/dx, k the volume relaxation)."""
    free = prob.mesh.free.ravel()
    _, _, _, nrm, _ = element_geometry(prob.mesh, x)
    n = nodal_normals(prob.mesh, nrm).ravel()[free]
    g = volume_gradient(prob.mesh, x).ravel()[free]
    gn = float(g @ n)
    return Ju - np.outer(n, g @ Ju) / gn - kin.volume_relaxation * np.outer(n, g) / gn


def _orthonormal_columns(V: np.ndarray, basis: np.ndarray | None, drop: float = 1e-8):
    """The columns of V made orthonormal to ``basis`` and to each other (two
    passes of Gram-Schmidt, columns that fall below ``drop`` of their norm
    discarded: a conjugate pair gives its real span once)."""
    out = []
    for v in V.T:
        v = v.copy()
        n0 = np.linalg.norm(v)
        if n0 == 0.0:
            continue
        for _ in range(2):
            if basis is not None and basis.shape[1]:
                v -= basis @ (basis.T @ v)
            for q in out:
                v -= q * (q @ v)
        nv = np.linalg.norm(v)
        if nv > drop * n0:
            out.append(v / nv)
    return np.column_stack(out) if out else np.zeros((V.shape[0], 0))


def _real_span(Z: np.ndarray) -> np.ndarray:
    """Real and imaginary parts of complex columns, side by side."""
    return np.column_stack([Z.real, Z.imag]) if np.iscomplexobj(Z) else Z


@dataclass(frozen=True)
class DenseSpectrum:
    """The eigen-decomposition P = S diag(lam) S^-1 of a dense approximation
    of J, computed once and shared by Davidson runs on the same state."""

    lam: np.ndarray
    S: np.ndarray
    lu_S: tuple

    @classmethod
    def of(cls, P) -> "DenseSpectrum":
        if isinstance(P, DenseSpectrum):
            return P
        lam, S = sla.eig(P)
        return cls(lam, S, sla.lu_factor(S, check_finite=False))


def davidson_eigenpairs(matvec, P: np.ndarray | DenseSpectrum, k: int, sigma: float | None = None,
                        tol: float = 1e-6, start: int | None = None, max_basis: int = 80,
                        max_products: int = 2000, V0: np.ndarray | None = None, monitor=None,
                        inner=None, inner_tol: float = INNER_TOL,
                        inner_products: int = INNER_PRODUCTS):
    """The k rightmost eigenpairs of an operator J (``matvec``), or the k
    nearest ``sigma``, by a generalised Davidson iteration preconditioned with
    a dense approximation P of J.

    The search space starts from the ``start`` eigenvectors of P wanted in the
    same sense (default 2k + 8; P is diagonalised once, P = S L S^-1; pass a
    :class:`DenseSpectrum` to share it), or from the columns of ``V0`` filled
    up to ``start`` with those, and grows
    by the correction t = (P - theta)^-1 r of each unconverged Ritz pair
    (theta, u), r = J u - theta u.  The space is real (complex vectors enter by their real and
    imaginary parts), so conjugate pairs come together.  Converged when
    |r| <= tol max_j |theta_j| |u| for all k (the scale of the wanted
    spectrum, so that an eigenvalue at 0 converges too).  Returns (values,
    vectors, products, relative residuals |r|/(|theta| |u|)), rightmost (or
    nearest sigma) first.  ``monitor``, if given, is called after each
    Rayleigh-Ritz step with (products so far, Ritz values, relative residuals),
    to follow a long run.

    ``inner``, if given, is the matvec of a cheaper operator M close to J (the
    seed operator): each correction then solves the Jacobi-Davidson equation
    (I - u u*)(M - theta)(I - u u*) t = -r, t orthogonal to u, by GMRES
    preconditioned with P - theta (projected on u's complement), to
    ``inner_tol`` in at most ``inner_products`` products of M.  Each outer step
    then gains about the distance of M from J instead of that of P."""
    spec = DenseSpectrum.of(P)
    lam, S, lu_S = spec.lam, spec.S, spec.lu_S
    n = S.shape[0]

    def rank(values):
        return np.argsort(-values.real) if sigma is None else np.argsort(np.abs(values - sigma))

    def correction(r, theta):
        c = sla.lu_solve(lu_S, r.astype(complex), check_finite=False)
        d = lam - theta
        d[np.abs(d) < 1e-12 * (1.0 + abs(theta))] = 1e-12 * (1.0 + abs(theta))
        return S @ (c / d)

    def jd_correction(r, theta, u):
        cplx = bool(np.any(np.iscomplex(r)) or np.any(np.iscomplex(u)) or np.iscomplex(theta))
        dt = complex if cplx else float
        u = u / np.linalg.norm(u)
        Ku = correction(u, theta)
        uKu = np.vdot(u, Ku)
        if not cplx:
            u, Ku, uKu, theta = u.real, Ku.real, uKu.real, theta.real

        def project(y):
            return y - u * np.vdot(u, y)

        def precond(y):      # (P - theta)^-1 on u's complement
            Ky = correction(y, theta)
            Ky = Ky if cplx else Ky.real
            return Ky - Ku * (np.vdot(u, Ky) / uKu)

        def op(y):
            y = project(y)
            return project(inner(y) - theta * y)

        A_op = spla.LinearOperator((n, n), matvec=op, dtype=dt)
        M_op = spla.LinearOperator((n, n), matvec=precond, dtype=dt)
        rhs = -r.astype(dt) if cplx else -r.real
        t, _ = spla.gmres(A_op, rhs, M=M_op, rtol=inner_tol, atol=0.0,
                          restart=inner_products, maxiter=1)
        return project(t)

    m0 = min(n - 1, 2 * k + 8 if start is None else start)
    V = _real_span(S[:, rank(lam)[:m0]])
    if V0 is not None:      # a given start space first, filled up to m0 from P's
        V0 = _real_span(V0)
        V = np.column_stack([V0, V[:, :max(m0 - V0.shape[1], 0)]])
    V = _orthonormal_columns(V, None)
    W = np.column_stack([matvec(v) for v in V.T])
    products = V.shape[1]
    while True:
        if sigma is None:       # Ritz values: the rightmost are exterior
            theta, Y = sla.eig(V.T @ W)
            pick = rank(theta)[:k]
        else:                   # harmonic Ritz values: interior ones near sigma
            Ws = W - sigma * V
            mu, Y = sla.eig(Ws.T @ Ws, Ws.T @ V)
            ok = np.isfinite(mu)
            mu, Y = mu[ok], Y[:, ok]
            pick = np.argsort(np.abs(mu))[:k]
        Y = Y[:, pick]
        U, JU = V @ Y, W @ Y
        # Rayleigh quotients of the (harmonic) Ritz vectors
        theta = np.einsum("ij,ij->j", U.conj(), JU) / np.einsum("ij,ij->j", U.conj(), U)
        R = JU - U * theta
        rnorm = np.linalg.norm(R, axis=0) / np.linalg.norm(U, axis=0)
        rel = rnorm / np.maximum(np.abs(theta), 1e-300)
        # converged against the scale of the wanted spectrum: an eigenvalue at 0
        # (a neutral mode, such as the translation along z on the closed
        # surface, or a fold) can never meet a test relative to itself
        done = rnorm <= tol * np.abs(theta).max()
        if monitor is not None:
            monitor(products, theta, rel)
        if np.all(done) or products >= max_products:
            return theta, U, products, rel
        if V.shape[1] + 2 * k > max_basis:   # restart on the wanted Ritz vectors
            V = _orthonormal_columns(_real_span(U), None)
            W = np.column_stack([matvec(v) for v in V.T])
            products += V.shape[1]
        if inner is None:
            T = np.column_stack([correction(R[:, i], theta[i]) for i in range(k) if not done[i]])
        else:
            T = np.column_stack([jd_correction(R[:, i], theta[i], U[:, i])
                                 for i in range(k) if not done[i]])
        T = _orthonormal_columns(_real_span(T), V)
        if T.shape[1] == 0:
            return theta, U, products, rel
        V = np.column_stack([V, T])
        W = np.column_stack([W, np.column_stack([matvec(t) for t in T.T])])
        products += T.shape[1]


METHODS = ("davidson", "arnoldi")


def leading_modes(state, k: int = 6, sigma: float | None = None, tol: float | None = None,
                  inner_tol: float = 1e-7, prob: Problem | None = None,
                  method: str = "davidson", seed: bool = True, inner_solves: bool = True,
                  progress=None) -> StabilityResult:
    """The k rightmost eigenvalues of J (units Gs/(mu a)), or with ``sigma``
    the k nearest sigma, sorted by decreasing real part, with their modes, for
    a steady ``state`` (a State, or its node positions with ``prob``).

    ``method="davidson"`` (the default): :func:`davidson_eigenpairs`, preconditioned
    by the dense approximation of J (one product per new search direction, no inner
    solves), to the residual ``tol`` relative to the largest |eigenvalue| sought
    (default DAVIDSON_TOL; the result's ``residuals`` are relative to each
    eigenvalue, so larger for those near 0).  Measured at order 6, Skalak C = 1,
    Ca = 0.05, the four rightmost: 42 products against ARPACK's 593, 39 s against 439 s
    on a loaded machine, the same eigenvalues to 6 digits.  With ``sigma`` it uses
    harmonic Ritz values and returns converged eigenpairs *near* sigma, not always
    the nearest: it settles on those its start space (the approximation's
    eigenvectors nearest sigma) leads to (measured on the closed surface of C = 1,
    Ca = 0.3, order 4: sigma at the symmetric mode -1.463 G returned the translation
    at -1.0 G).  Where the nearest matters, use ``method="arnoldi"``, whose
    shift-invert targets the nearest. With ``seed`` (the default; rightmost
    eigenvalues only, not with ``sigma``) the iteration runs twice: first on the
    cheap products of :func:`seed_operator` to SEED_TOL, then on the exact products
    from the Ritz vectors found (the start space filled up to 2k with P's
    eigenvectors); the result's ``matvecs`` counts the exact products,
    ``seed_products`` the cheap ones.  Measured on numerics 0.3, Skalak C = 1,
    Ca = 2 (751 nodes, two tip rings), the four rightmost, one run each on a loaded
    machine: 98 exact products in 2057 s without the seed; 54 seed products (94 s)
    and 74 exact ones (1480 s) with it, the same eigenvalues to 2.3e-8.  With
    ``inner_solves`` (the default) the second stage takes each correction from the
    Jacobi-Davidson equation on the seed operator
    (``davidson_eigenpairs(inner=...)``); ``seed_products`` then counts those
    products too.  Measured at C = 1, Ca = 2.25 (two tip rings, 2150 unknowns), one
    run after the other beside two solves: 29 exact and 228 seed products, 342 s,
    against 74 and 56, 633 s, without them; the eigenvalues agree to 5e-8.

    ``progress``: called with no argument after every product of J (exact
    or seed), e.g. a tqdm bar's ``update``.

    ``method="arnoldi"``: ARPACK in regular mode (which='LR') on the products,
    then refined by shift-invert about the rightmost value found (ARPACK's
    ``tol``, default ARNOLDI_TOL).  Shift-invert
    alone about 0 is not enough: it returns the eigenvalues nearest 0, and a
    compressed membrane has growing modes far from it (measured: Skalak C = 1,
    Ca = 0.05, order 6: nearest 0 the largest is +0.054, the rightmost +0.79)."""
    from .state import State

    if isinstance(state, State):
        prob = Problem.make(state.law, state.C, state.Ca, state.resolution, state.quadrature)
        x = np.asarray(state.x, dtype=float)
    else:
        if prob is None:
            raise ValueError("leading_modes: give a State, or positions with prob")
        x = np.asarray(state, dtype=float)
    if not (isinstance(k, (int, np.integer)) and k >= 1):
        raise ValueError(f"k must be a positive integer, got {k!r}")
    J, kin = jacobian_operator(prob, x)
    if progress is not None:
        J = _counted(J, progress)
    n = J.shape[0]
    if k >= n - 1:
        raise ValueError(f"k = {k} eigenvalues need more than {n} free coordinates")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "davidson":
        A = single_layer_matrix(prob.mesh, x, kin.plan)
        P = DenseSpectrum.of(approximate_jacobian(prob, x, kin, A))
        V0, seed_products = None, 0
        seeded = seed and sigma is None
        if seeded:
            S = seed_operator(prob, x, kin, A)
            if progress is not None:
                S = _counted(S, progress)
            cheap = [0]
            S = _counted(S, lambda: cheap.__setitem__(0, cheap[0] + 1))
            _, V0, _, _ = davidson_eigenpairs(S.matvec, P, k, None, SEED_TOL)
        vals, vecs, products, res = davidson_eigenpairs(
            J.matvec, P, k, sigma, DAVIDSON_TOL if tol is None else tol,
            start=2 * k if seeded else None, V0=V0,
            inner=S.matvec if seeded and inner_solves else None)
        if seeded:
            seed_products = cheap[0]
        return _result(prob, kin, vals, vecs, np.nan if sigma is None else sigma, products, res,
                       seed_products)
    regular = 0
    if sigma is None:
        counted = [0]

        def jv(v):
            counted[0] += 1
            return J.matvec(v)

        lr = spla.eigs(spla.LinearOperator((n, n), matvec=jv), k=k, which="LR", tol=1e-6,
                       maxiter=100 * n, return_eigenvectors=False)
        regular = counted[0]
        # just right of the rightmost: shift-invert then returns the k rightmost
        sigma = float(lr.real.max()) + 1e-3 * (1.0 + abs(float(lr.real.max())))
    P = approximate_jacobian(prob, x, kin) - sigma * np.eye(n)
    lu = sla.lu_factor(P, check_finite=False)
    M = spla.LinearOperator((n, n), matvec=lambda r: sla.lu_solve(lu, r, check_finite=False))
    shifted = spla.LinearOperator((n, n), matvec=lambda v: J.matvec(v) - sigma * v)
    count = [0]

    def inverse(b):
        count[0] += 1
        # the products are linear in v only to ~1e-9 (finite differences), and
        # J - sigma is nearly singular when an eigenvalue lies near sigma, so the
        # true residual stalls near 1e-7: the inner solve stops there; the
        # accuracy of each eigenpair is measured afterwards (``residuals``)
        w, _ = spla.gmres(shifted, b, M=M, rtol=inner_tol, atol=0.0, restart=80, maxiter=2)
        return w

    OPinv = spla.LinearOperator((n, n), matvec=inverse, dtype=float)
    vals, vecs = spla.eigs(J, k=k, sigma=sigma, OPinv=OPinv,
                           tol=ARNOLDI_TOL if tol is None else tol, which="LM")
    order = np.argsort(-vals.real)
    vals, vecs = vals[order], vecs[:, order]
    res = np.array([np.linalg.norm(J.matvec(vecs[:, i]) - vals[i] * vecs[:, i])
                    / max(abs(vals[i]), 1e-300) / np.linalg.norm(vecs[:, i]) for i in range(k)])
    return _result(prob, kin, vals, vecs, sigma, regular + count[0], res)


def _result(prob, kin, vals, vecs, sigma, products, res, seed_products=0) -> StabilityResult:
    """Eigenpairs on the free coordinates as a StabilityResult (rightmost
    first, modes as nodal fields of unit max-norm)."""
    order = np.argsort(-vals.real, kind="stable")
    vals, vecs, res = vals[order], vecs[:, order], np.asarray(res)[order]
    k = vals.size
    modes = np.zeros((k, prob.mesh.n_nodes * 3), dtype=complex)
    modes[:, kin.free] = vecs.T
    modes /= np.abs(modes).max(axis=1, keepdims=True)
    return StabilityResult(prob.law, prob.C, prob.Ca, vals, modes.reshape(k, -1, 3), sigma,
                           products, res, seed_products)


def whole_surface_modes(state, k: int = 8, sigma: float | None = None,
                        tol: float | None = None, method: str = "davidson"):
    """The check without symmetry: the k rightmost eigenpairs of J on the
    closed (unfolded) surface of a steady ``state``, each with its symmetry
    class (solver/symmetry.py).  Returns (StabilityResult, classes, departures):
    ``classes[i]`` the parities (p_x, p_y, p_z) of mode i, ``departures[i]``
    how far the mode is from lying in one class.  Eight times the unknowns of
    the octant: meant for low orders.  The (+, +, +) modes are the octant's;
    the rigid translations appear at +Ca (along x, class (-, +, +)), -Ca and
    0 in units Gs/(mu a)."""
    from .symmetry import parities, reflection_permutations, whole_surface

    prob, x, _ = whole_surface(state)
    res = leading_modes(x, k=k, sigma=sigma, tol=tol, prob=prob, method=method)
    perm = reflection_permutations(prob.mesh)
    found = [parities(m, perm) for m in res.modes]
    return res, [c for c, _ in found], np.array([d for _, d in found])
