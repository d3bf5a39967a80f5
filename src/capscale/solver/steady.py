"""Steady states: Newton-Krylov solution of u(x) = 0 with the volume fixed.

A steady shape is one at which every material point of the membrane is at
rest (eq. 2.2 with dx/dt = 0).  With lambda = 1 the velocity is

    u(x) = Ca (x, -y, 0) - (1/8pi) A[x] Delta f[x]        (eq. 2.1, units a, Gs, mu)

and because steady states do not depend on the viscosity ratio (no flow inside
a steady capsule in this flow, §2 of the paper), lambda = 1 loses nothing.  A
uniform pressure jump produces no flow, so the enclosed volume is not fixed by
u = 0: it is imposed explicitly, with a Lagrange multiplier m (a uniform normal
velocity) that closes the system

    R(x, m) = [u(x) + m n(x);  (V(x) - V0)/V0] = 0.

Newton steps are solved by GMRES with Jacobian-vector products by finite
differences of R (one matrix-free single-layer product each, with a cheaper
quadrature for the shape derivative) and a dense preconditioner
P = Ca E - A K / 8pi, K the exact (complex-step) membrane stiffness.  P misses
only the shape derivative of the Stokes operator, so GMRES needs few iterations.
"""
from __future__ import annotations

import inspect
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .. import __version__
from .geometry import OctantMesh, Resolution, build_mesh
from .kernels import project_to_element
from .membrane import check_law
from .state import State
from .stokes import plan_single_layer, single_layer_apply, single_layer_matrix
from .surface import (Reference, area_volume, element_geometry, membrane_stiffness,
                      membrane_traction, nodal_normals, volume_gradient, tangents)

V0 = 4.0 * np.pi / 3.0
# Quadrature of the shape-derivative term dA[v] f in Jacobian products: a
# cheaper version of the residual's rule (polar rule only very close to an
# element, low orders).  It sets only the Newton direction, not the fixed
# point; measured (C = 1, Ca 1 -> 1.25, secant start): GLL-only gives 4 Newton
# steps (linear convergence, factor ~10), this rule 3 at lower cost than both
# GLL-only and the full rule (benchmarks/bench_solver.py).
JACOBIAN_QUADRATURE = dict(near=0.3, polar=0.05, q=8, q_up=10)
EXTENSION = np.array([1.0, -1.0, 0.0])
# residual to which intermediate continuation states (waypoints) are solved
WAYPOINT_TOL = 1e-4
QUADRATURE_KEYS = ("near", "polar", "q", "q_up")


def check_quadrature(quadrature):
    """Validate a single-layer rule override (None: the default rule)."""
    if quadrature is None:
        return None
    bad = set(quadrature) - set(QUADRATURE_KEYS)
    if bad:
        raise ValueError(f"unknown quadrature keys {sorted(bad)}; allowed: {QUADRATURE_KEYS}")
    q = dict(quadrature)
    for k in ("near", "polar"):
        if k in q and not (0.0 <= float(q[k]) <= 2.0):
            raise ValueError(f"quadrature {k} must be in [0, 2] element diameters, got {q[k]}")
    for k in ("q", "q_up"):
        if k in q and not (2 <= int(q[k]) <= 80):
            raise ValueError(f"quadrature {k} must be an integer in [2, 80], got {q[k]}")
    default = {k: v.default for k, v in inspect.signature(plan_single_layer).parameters.items()}
    if q.get("polar", default["polar"]) > q.get("near", default["near"]):
        raise ValueError("quadrature polar must not exceed near")
    return q


class SolverError(RuntimeError):
    """Raised by the CLI when a solve fails."""


@dataclass
class Problem:
    """Everything fixed during a solve: mesh, reference metric, law."""

    mesh: OctantMesh
    ref: Reference
    law: str
    C: float
    Ca: float
    prestretch: float = 1.0
    quadrature: dict | None = None   # single-layer rule (plan_single_layer keywords)

    @classmethod
    def make(cls, law, C, Ca, resolution, quadrature=None) -> "Problem":
        law, C = check_law(law, C)
        Ca = float(Ca)
        if not np.isfinite(Ca) or Ca < 0:
            raise ValueError(f"capillary number Ca must be finite and >= 0, got {Ca}")
        mesh = build_mesh(resolution)
        return cls(mesh, Reference.of(mesh), law, C, Ca, quadrature=check_quadrature(quadrature))

    def with_(self, Ca=None, prestretch=None, C=None) -> "Problem":
        """The same problem at another Ca or hardness C, or with the membrane's
        reference sphere shrunk by 1/prestretch (an isotropic pre-tension, used
        only as a homotopy to reach tensed states without crossing compressed
        ones)."""
        ps = self.prestretch if prestretch is None else float(prestretch)
        ref = self.ref if ps == self.prestretch else Reference.of(self.mesh, self.mesh.X / ps)
        C = self.C if C is None else check_law(self.law, C)[1]
        return Problem(self.mesh, ref, self.law, C, self.Ca if Ca is None else float(Ca), ps,
                       self.quadrature)

    def plan(self, x):
        """Quadrature plan of the single layer at the shape x."""
        return plan_single_layer(self.mesh, x, **(self.quadrature or {}))

    # -- evaluation -----------------------------------------------------
    def traction(self, x):
        return membrane_traction(self.mesh, self.ref, x, self.law, self.C)

    def velocity(self, x, plan=None, A=None, f=None):
        """Membrane velocity u(x) at every octant node (nn, 3), eq. (2.1)
        with lambda = 1; A and f may be passed when already computed."""
        if f is None:
            f = self.traction(x)
        Af = (single_layer_apply(self.mesh, x, f, plan) if A is None
              else (A @ f.ravel()).reshape(-1, 3))
        return self.Ca * x * EXTENSION - Af / (8.0 * np.pi)


def velocity(law, C, Ca, x, resolution=None):
    """Membrane velocity of the shape ``x`` (octant nodes) - for checks."""
    prob = Problem.make(law, C, Ca, resolution)
    return prob.velocity(np.asarray(x, dtype=float))


def _fold_check(prob: Problem, x) -> str | None:
    """Reason string if the shape is not admissible (folded elements, NaN)."""
    if not np.all(np.isfinite(x)):
        return "non-finite node positions"
    _, _, _, _, J = element_geometry(prob.mesh, x)
    ratio = J / prob.ref.sqrtG
    if ratio.min() <= 1e-3:
        return f"element folding (min area ratio {ratio.min():.2e})"
    return None


class _Newton:
    def __init__(self, prob: Problem, x0, tol, vol_tol, max_newton, gmres_tol, verbose):
        self.p = prob
        self.mesh = prob.mesh
        self.free = prob.mesh.free.ravel()
        self.nf = int(self.free.sum())
        self.x = np.array(x0, dtype=float)
        self.m = 0.0
        self.tol = tol
        self.vol_tol = vol_tol
        self.max_newton = max_newton
        self.gmres_tol = gmres_tol
        self.verbose = verbose
        self.n_gmres = 0
        self._last_gmres = 0
        self.history = []

    # packing -------------------------------------------------------------
    def pack(self, x, m):
        return np.concatenate([x.ravel()[self.free], [m]])

    def unpack(self, z):
        x = np.zeros(self.mesh.n_nodes * 3)
        x[self.free] = z[:-1]
        return x.reshape(-1, 3), float(z[-1])

    @property
    def scale(self) -> float:
        """Velocity scale G a (= Ca in units Gs/mu)."""
        return max(self.p.Ca, 1e-12)

    def residual(self, z, plan, matrix=True):
        """R(z) and what the next Newton step reuses; with ``matrix=False``
        the velocity is a matrix-free product and info["A"] is None (for a
        trial point that is expected to be the converged one)."""
        x, m = self.unpack(z)
        A = single_layer_matrix(self.mesh, x, plan) if matrix else None
        f = self.p.traction(x)
        u = self.p.velocity(x, plan=plan, A=A, f=f)
        _, _, _, nrm, _ = element_geometry(self.mesh, x)
        nu = nodal_normals(self.mesh, nrm)
        _, vol = area_volume(self.mesh, x)
        R = np.concatenate([(u + m * nu).ravel()[self.free] / self.scale, [(vol - V0) / V0]])
        return R, dict(u=u, A=A, f=f, nu=nu, vol=vol)

    def _jacobian_action(self, z, info, cheap):
        x, m = self.unpack(z)
        A, f, nu = info["A"], info["f"], info["nu"]
        Af0 = single_layer_apply(self.mesh, x, f, cheap)
        vol = info["vol"]
        scale = self.scale
        znorm = np.linalg.norm(z)

        def jv(v):
            nv = np.linalg.norm(v)
            if nv == 0:
                return np.zeros_like(v)
            eps = 1e-7 * (1.0 + znorm) / nv
            vx, vm = self.unpack(v)
            x1 = x + eps * vx
            df = (self.p.traction(x1) - f) / eps
            dAf = (single_layer_apply(self.mesh, x1, f, cheap) - Af0) / eps
            du = self.p.Ca * vx * EXTENSION - ((A @ df.ravel()).reshape(-1, 3) + dAf) / (8 * np.pi)
            _, _, _, nrm1, _ = element_geometry(self.mesh, x1)
            dnu = (nodal_normals(self.mesh, nrm1) - nu) / eps
            dV = (area_volume(self.mesh, x1)[1] - vol) / eps
            return np.concatenate([(du + m * dnu + vm * nu).ravel()[self.free] / scale,
                                   [dV / V0]])
        return jv

    def preconditioner(self, x, A, nu):
        p = self.p
        K = membrane_stiffness(self.mesh, p.ref, x, p.law, p.C)
        fr = self.free
        # the free rows and columns of A K: one dense BLAS product (K is
        # element-block dense, ~40 % of 3nn columns per row, so a sparse
        # product is slower)
        J = -(A[fr] @ K[:, fr].toarray()) / (8.0 * np.pi)
        J[np.diag_indices_from(J)] += p.Ca * np.tile(EXTENSION, self.mesh.n_nodes)[fr]
        scale = self.scale
        P = np.zeros((self.nf + 1, self.nf + 1))
        P[:-1, :-1] = J / scale
        P[:-1, -1] = nu.ravel()[fr] / scale
        P[-1, :-1] = volume_gradient(self.mesh, x).ravel()[fr] / V0
        return sla.lu_factor(P, check_finite=False)

    def run(self):
        z = self.pack(self.x, self.m)
        reason = "maximum Newton iterations reached"
        converged = False
        it = 0
        info = None
        lu = None
        plan = plan_x = None
        R = None
        for it in range(self.max_newton + 1):
            x, _ = self.unpack(z)
            bad = _fold_check(self.p, x)
            if bad:
                reason = bad
                break
            if plan is None:
                plan, plan_x = self.p.plan(x), x
            if R is None:
                R, info = self.residual(z, plan)
            if not np.all(np.isfinite(R)):
                reason = "non-finite residual"
                break
            scale = self.scale
            m_now = float(z[-1])
            umax = float(np.abs(info["u"] + m_now * info["nu"]).max()) / scale
            verr = abs(info["vol"] - V0) / V0
            self.history.append(umax)
            if self.verbose:
                print(f"  newton {it}: max|u|/Ca={umax:.3e} dV/V={verr:.1e} m={z[-1]:.2e} "
                      f"gmres={self.n_gmres}")
            if umax <= self.tol and verr <= self.vol_tol:
                if abs(m_now) / scale <= 100 * self.tol:
                    converged = True
                    reason = "converged"
                else:
                    reason = (f"volume multiplier |m|/Ga = {abs(m_now) / scale:.1e} > "
                              f"{100 * self.tol:g}: the discretisation is too coarse")
                break
            if it == self.max_newton:
                break
            if len(self.history) >= 5 and self.history[-1] > 0.3 * self.history[-4]:
                # three Newton steps gained less than a factor 3: give up early
                # (the continuation then halves its step), do not burn iterations
                reason = "Newton stagnated"
                break
            if info["A"] is None:   # the trial point was expected to converge but did not
                info["A"] = single_layer_matrix(self.mesh, x, plan)
            if lu is None or self._last_gmres > 10:
                lu = self.preconditioner(x, info["A"], info["nu"])
            Rn = np.linalg.norm(R)
            # Jacobian-vector products: J v = Ca E v - (A K v + dA[v] f)/8pi + ...
            # with the exact (stored) operator A for the elastic part and a
            # cheaper quadrature only for the shape derivative dA[v] f; the
            # Newton fixed point is set by the full-accuracy residual.
            cheap = plan_single_layer(self.mesh, x, **JACOBIAN_QUADRATURE)
            jv = self._jacobian_action(z, info, cheap)

            def precond(r):
                return sla.lu_solve(lu, r, check_finite=False)

            # right preconditioning: GMRES minimises the true residual of
            # J P^-1 y = -R, so its own residual estimate is the Newton
            # forcing term and no restart cycle is spent on a left-preconditioned
            # residual that has converged while the true one has not
            JP = spla.LinearOperator((z.size, z.size), matvec=lambda y: jv(precond(y)))
            count = [0]

            def cb(_):
                count[0] += 1

            y, _ = spla.gmres(JP, -R, rtol=self.gmres_tol, atol=0.0, restart=60, maxiter=1,
                              callback=cb, callback_type="pr_norm")
            dz = precond(y)
            self.n_gmres += count[0]
            self._last_gmres = count[0]
            # Backtracking line search on ||R||.  The quadrature plan (tiers,
            # closest points) follows large moves only, renewed at the trial
            # point itself so that no residual is spent on it; near convergence
            # (max|u| <= 1e-4 Ga) the discrete operator stays fixed so that
            # Newton converges to its exact zero.  When the last two residuals
            # extrapolate (linearly) to convergence, the full step's residual is
            # a matrix-free product: a converged point needs no operator matrix.
            final = (len(self.history) >= 2 and self.history[-1] ** 2 / self.history[-2]
                     < 0.5 * self.tol)
            alpha = 1.0
            accepted = False
            for _ in range(8):
                zt = z + alpha * dz
                xt, _ = self.unpack(zt)
                if _fold_check(self.p, xt) is None:
                    plan_t, plan_xt = plan, plan_x
                    if np.abs(xt - plan_x).max() > 2e-2 and self.history[-1] > 1e-4:
                        plan_t, plan_xt = self.p.plan(xt), xt
                    Rt, info_t = self.residual(zt, plan_t, matrix=not (final and alpha == 1.0))
                    if np.all(np.isfinite(Rt)) and np.linalg.norm(Rt) < (1 - 1e-4 * alpha) * Rn:
                        accepted = True
                        break
                alpha *= 0.5
            if not accepted:
                reason = "line search failed (no descent: no steady state nearby?)"
                break
            if self.verbose:
                print(f"    gmres its={count[0]} alpha={alpha:g} |dz|={np.abs(dz).max():.2e}")
            z, R, info = zt, Rt, info_t
            plan, plan_x = plan_t, plan_xt
        x, m = self.unpack(z)
        self.x, self.m = x, m
        if info is None:
            return x, m, converged, reason, np.nan, np.nan, it
        umax = self.history[-1] if self.history else np.nan
        verr = abs(info["vol"] - V0) / V0
        return x, m, converged, reason, umax, verr, it


def resample(state: State, resolution) -> np.ndarray:
    """Evaluate a state's surface interpolant at the material points (the
    reference nodes) of another resolution: continuation across resolutions,
    and resampling for measurement checks.  With the same elements (nsub and
    tip) the new nodes sit at known parameters and the same polynomial surface
    is reproduced exactly; otherwise each new node is located on the old
    reference interpolant by projection."""
    from .spectral import lagrange_matrix

    old = state.mesh
    new = build_mesh(resolution)
    Xo = old.gather(state.x)
    out = np.empty_like(new.X)
    if (old.resolution.nsub, old.resolution.tip) == (new.resolution.nsub, new.resolution.tip):
        L = lagrange_matrix(old.xi, new.xi)
        xe = np.einsum("pk,ql,eklc->epqc", L, L, Xo)
        out[new.conn.ravel()] = xe.reshape(-1, 3)
        return np.where(new.fixed, 0.0, out)
    Xe = np.ascontiguousarray(old.gather(old.X))
    T1, T2 = tangents(old, Xe)
    T1 = np.ascontiguousarray(T1)
    T2 = np.ascontiguousarray(T2)
    for i, P in enumerate(new.X):
        best = None
        for e in range(old.n_elements):
            d0 = np.linalg.norm(Xe[e] - P, axis=-1)
            k, l = np.unravel_index(np.argmin(d0), d0.shape)
            if best is not None and d0[k, l] > best[0] + 0.5:
                continue
            s, t, d = project_to_element(Xe[e], T1[e], T2[e], old.xi, old.bw, P,
                                         old.xi[k], old.xi[l])
            if best is None or d < best[0]:
                best = (d, e, s, t)
        _, e, s, t = best
        Ls = lagrange_matrix(old.xi, [s])[0]
        Lt = lagrange_matrix(old.xi, [t])[0]
        out[i] = np.einsum("k,l,klc->c", Ls, Lt, Xo[e])
    return np.where(new.fixed, 0.0, out)


def _march(make, x_start, p_start, p_target, first_step, max_step, tol, vol_tol,
           max_newton, gmres_tol, verbose, label="Ca", progress=False, x_prev=None,
           p_prev=None, min_step_fraction=1.0 / 64.0, final=True):
    """Adaptive natural-parameter continuation of steady states in a scalar
    parameter p (Ca, or the homotopy pre-stretch) from p_start to p_target,
    ``make(p)`` giving the Problem.  Secant predictor (through ``x_prev`` at
    ``p_prev`` for the first step, if given); the step doubles after a
    success and is halved after a failure (down to ``min_step_fraction`` of
    the first).  Waypoints (every step short of p_target, and p_target itself
    when ``final`` is False) are converged only to WAYPOINT_TOL: they are
    starting points, not results.
    Returns (x, m, converged, reason, umax, verr, newton_its, gmres_its, history)."""
    x, par = x_start, p_start
    xp, parp = x_prev, p_prev
    step = min(first_step, abs(p_target - p_start)) or 1.0
    min_step = step * min_step_fraction
    tot_it = tot_gm = 0
    hist: list = []
    direction = np.sign(p_target - p_start) or 1.0
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=abs(p_target - p_start), desc=f"{label} -> {p_target:g}",
                   unit=label, leave=False, bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} "
                   "[{elapsed}<{remaining}]")
    try:
        while True:
            p_k = par + direction * step
            if direction * (p_k - p_target) > -1e-12 * max(1.0, abs(p_target)):
                p_k = p_target
            prob_k = make(p_k)
            guess = x
            if xp is not None and parp is not None and par != parp:
                guess = x + (x - xp) * (p_k - par) / (par - parp)
                # the secant does not conserve volume: rescale the guess to V0
                vol = area_volume(prob_k.mesh, guess)[1]
                if np.isfinite(vol) and vol > 0:
                    guess = guess * (V0 / vol) ** (1.0 / 3.0)
            if verbose:
                print(f" {label} = {p_k:.6g} (step {step:.3g})")
            loose = not (final and p_k == p_target)
            tol_k = max(tol, WAYPOINT_TOL) if loose else tol
            vtol_k = max(vol_tol, WAYPOINT_TOL) if loose else vol_tol
            nw = _Newton(prob_k, guess, tol_k, vtol_k, max_newton, gmres_tol, verbose)
            xn, m, conv, reason, umax, verr, it = nw.run()
            tot_it += it
            tot_gm += nw.n_gmres
            hist += nw.history
            last = (xn, m, conv, reason, umax, verr)
            if conv:
                if bar is not None:
                    bar.update(abs(p_k - par))
                xp, parp = x, par
                x, par = xn, p_k
                if p_k == p_target:
                    return (*last, tot_it, tot_gm, hist)
                step = min(2.0 * step, max_step)
            else:
                step *= 0.5
                if step < min_step:
                    reason = f"{reason} (continuation in {label} stalled at {par:.6g}; no " \
                             f"steady state found at {p_k:.6g})"
                    return (xn, m, False, reason, umax, verr, tot_it, tot_gm, hist)
    finally:
        if bar is not None:
            bar.close()


def solve(law: str = "skalak", C: float = 1.0, Ca: float = 1.0, resolution=None,
          initial: State | None = None, previous: State | None = None,
          tol: float = 1e-6, vol_tol: float = 1e-6,
          max_newton: int = 12, gmres_tol: float = 1e-3, ca_step: float = 0.5,
          prestretch: float = 1.1, direct_ca: float = 0.02, verbose: bool = False,
          progress: bool = False, min_step_fraction: float = 1.0 / 64.0,
          quadrature: dict | None = None) -> State:
    """Steady state of a capsule (law, C) in planar extension at capillary
    number Ca = mu G a / Gs.

    ``initial``: a neighbouring steady state (other Ca, any resolution; with
    another C of the same law the solve first continues in C at the initial
    Ca, then in Ca) to start from; ``previous``, a second state of the same
    branch (law, C, resolution), makes the first guess the secant extrapolation
    through the two (a sweep's predictor).  Without ``initial`` the solve
    starts from the sphere and climbs in Ca by adaptive continuation (first step 0.02, at most
    ``ca_step``): a Newton step taken directly from the unstressed sphere at
    moderate Ca is dominated by the nearly isometric (bending-free) normal
    modes, whereas every tensed steady state on the branch is well
    conditioned.  Converged when max|u| <= tol * G a and |V/V0 - 1| <= vol_tol.
    ``quadrature`` overrides the single-layer rule of the residual
    (keywords of :func:`~capscale.solver.stokes.plan_single_layer`: near,
    polar, q, q_up), for quadrature-convergence checks; it is stored with
    the state.
    A failed solve is returned with ``converged=False`` and a ``reason``;
    the continuation gives up when its step falls below ``min_step_fraction``
    of the first (each halving costs a Newton solve that did not converge).
    """
    t0 = time.perf_counter()
    res = Resolution.parse(resolution if resolution is not None else
                           (initial.resolution if initial is not None else None))
    prob = Problem.make(law, C, Ca, res, quadrature)
    if initial is not None:
        if not isinstance(initial, State):
            raise TypeError("initial must be a capscale State")
        if not initial.converged:
            raise ValueError("initial state did not converge: " + initial.reason)
        x0 = initial.x if initial.resolution == res else resample(initial, res)
        if initial.law != prob.law:
            # a neighbouring law: one Newton solve from that shape
            start, first = initial.Ca, abs(prob.Ca - initial.Ca) or 1.0
        else:
            start, first = initial.Ca, max(abs(prob.Ca - initial.Ca), 1e-12)
    else:
        x0 = prob.mesh.X.copy()
        start, first = 0.0, 0.02
    args = (tol, vol_tol, max_newton, gmres_tol, verbose)
    kw = dict(progress=progress, min_step_fraction=min_step_fraction)
    kw_h = dict(progress=progress)  # the homotopy from the sphere keeps the full halving
    n_it0 = n_gm0 = 0
    h_c: list = []
    out = None
    if initial is not None and initial.law == prob.law and initial.C != prob.C:
        # continuation in the hardness C at the initial state's Ca, then in Ca
        at = prob.with_(Ca=initial.Ca)
        outc = _march(lambda c: at.with_(C=c), x0, initial.C, prob.C,
                      abs(prob.C - initial.C), abs(prob.C - initial.C), *args, label="C",
                      final=False, **kw)
        if outc[2]:
            x0, n_it0, n_gm0, h_c = outc[0], outc[6], outc[7], outc[8]
        else:
            out = outc  # failed in C: report that failure
    if out is not None:
        pass  # the continuation in C failed: that is the answer
    elif prob.Ca == start and initial is None:
        out = (x0, 0.0, True, "converged", 0.0,
               abs(area_volume(prob.mesh, x0)[1] - V0) / V0, 0, 0, [])
    elif initial is None and prob.Ca > direct_ca and prestretch > 1.0:
        # homotopy: pre-tensed membrane from Ca = 0 to Ca, then release the
        # pre-stretch; avoids the compressed (wrinkling-prone) low-Ca states
        pre = prob.with_(prestretch=prestretch)
        out = _march(lambda c: pre.with_(Ca=c), x0, 0.0, prob.Ca, 0.1, ca_step, *args,
                     final=False, **kw_h)
        if out[2]:
            n_it, n_gm, h0 = out[6], out[7], out[8]
            out = _march(lambda a: prob.with_(prestretch=a), out[0], prestretch, 1.0,
                         prestretch - 1.0, prestretch - 1.0, *args, label="prestretch", **kw_h)
            out = (*out[:6], out[6] + n_it, out[7] + n_gm, h0 + out[8])
    else:
        if (previous is not None and initial is not None and previous.converged
                and previous.resolution == res and initial.resolution == res
                and (previous.law, previous.C) == (prob.law, prob.C)
                and (initial.law, initial.C) == (prob.law, prob.C)
                and previous.Ca != initial.Ca):
            kw.update(x_prev=previous.x, p_prev=previous.Ca)
        out = _march(lambda c: prob.with_(Ca=c), x0, start, prob.Ca, first, ca_step, *args,
                     **kw)
    xn, m, conv, reason, umax, verr, its, gm, hist = out
    its, gm, hist = its + n_it0, gm + n_gm0, h_c + hist
    return State(law=prob.law, C=prob.C, Ca=prob.Ca, resolution=res, x=xn, converged=conv,
                 reason=reason, residual=float(umax), volume_error=float(verr),
                 iterations=its, linear_iterations=gm,
                 wall_time=time.perf_counter() - t0, version=__version__,
                 multiplier=m / max(prob.Ca, 1e-12),
                 history=hist, quadrature=prob.quadrature)
