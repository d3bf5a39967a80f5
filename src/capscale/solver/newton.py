"""Newton-Krylov solution of R(x, m) = 0 at fixed (law, C, Ca).

A uniform pressure jump produces no flow, so the enclosed volume is not fixed
by u = 0: it is imposed explicitly, with a Lagrange multiplier m (a uniform
normal velocity) that closes the system

    R(x, m) = [u(x) + m n(x);  (V(x) - V0)/V0] = 0.

Newton steps are solved by right-preconditioned GMRES with Jacobian-vector
products by finite differences of R (one matrix-free single-layer product
each, with the cheaper ``JACOBIAN_RULE`` for the shape derivative, or the
residual's own rule once Newton slows down with ``slow_newton``) and a dense
preconditioner P = Ca E - A K / 8pi, K the exact (complex-step) membrane
stiffness.  P misses only the shape derivative of the Stokes operator, so
GMRES needs few iterations.  A backtracking line search on |R| globalises.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .._names import closest_name
from .numerics import option_default
from .problem import EXTENSION, V0, Problem
from .quadrature import JACOBIAN_RULE, QuadratureRule
from .stokes import plan_single_layer, single_layer_apply, single_layer_matrix
from .surface import (area_volume, assemble_stiffness, element_geometry, nodal_normals,
                      stiffness_blocks, volume_gradient)

# -- named thresholds of the iteration -----------------------------------
# give up when STAGNATION_STEPS Newton steps reduced max|u| by less than
# 1/STAGNATION_FACTOR (the continuation then halves its step instead of
# burning iterations); only once STAGNATION_MIN_STEPS residuals exist
STAGNATION_FACTOR = 0.3
STAGNATION_STEPS = 3
STAGNATION_MIN_STEPS = 5
# refactor the preconditioner when the last GMRES solve needed more iterations
PRECONDITIONER_REFRESH_GMRES = 10
GMRES_RESTART = 60              # Krylov space of the single GMRES cycle
LINE_SEARCH_HALVINGS = 8        # backtracking steps before the line search fails
ARMIJO = 1e-4                   # sufficient decrease |R(z + a dz)| < (1 - ARMIJO a)|R(z)|
# the quadrature plan is renewed at a trial point that moved more than this
# (units a) from where the plan was made, unless max|u| <= PLAN_FROZEN_RESIDUAL
# (near convergence the discrete operator stays fixed so that Newton converges
# to its exact zero)
PLAN_RENEWAL_MOVE = 2e-2
PLAN_FROZEN_RESIDUAL = 1e-4
# a converged state must have |m|/(G a) <= MULTIPLIER_FACTOR * max(tol,
# MULTIPLIER_FLOOR): a larger uniform normal velocity means the discretisation
# leaks volume.  The floor keeps tight tolerances from refusing sound meshes:
# the leak of a sound mesh is set by the quadrature, not by tol (measured:
# neo-Hookean, Ca = 0.2, orders 5-8: 7e-9 ... 1.9e-7, moving with round-off
# changes of the rule), so at tol = 1e-9 a bound of 100 tol = 1e-7 refused it.
MULTIPLIER_FACTOR = 100.0
MULTIPLIER_FLOOR = 1e-7
FD_EPS = 1e-7                   # relative finite-difference step of J v
# the shape derivative of the Jacobian products can switch from JACOBIAN_RULE
# to the residual's own rule once a full Newton step (no backtracking) reduced
# max|u| by less than the factor ``SolverOptions.slow_newton``: the cheap rule
# misses the shape derivative on the stretched elements of pointed tips, and
# Newton then converges linearly with a factor near 1 (measured: C = 1,
# Ca = 6, 4 tip rings, a residual rule with anisotropic pieces: 3.8e-5,
# 3.5e-5, 3.0e-5, 2.3e-5, ... until it counted as stagnated; with the switch
# 3.5e-5 -> 2.1e-8 in one step; C = 0.1, Ca 2.875 -> 3, where the dataset's
# branch stalled: converged in 6 steps, 186 s).  Off by default until the
# dataset is regenerated with it (it changes which solves fail, not the
# states); RESCUE_SLOW_NEWTON is the measured setting.
RESCUE_SLOW_NEWTON = 0.5
# with ``slow_newton`` on, a direction of the cheap shape derivative gets
# this many line-search trials; when none descends, the direction is
# recomputed with the residual's rule (the exact Jacobian) and gets the full
# LINE_SEARCH_HALVINGS.  Measured: C = 0.5, Ca 7 -> 7.25, 4 tip rings, 1781
# nodes: from max|u| = 9e-4 the cheap direction failed all 8 trials, 344 s
# of residuals (43 s each) before the step was given up.
RESCUE_HALVINGS = 3
# with ``switch_rule`` = 1 the switched shape derivative (above) takes this
# rule instead of the residual's own, with the residual's anisotropic pieces
# and closest point, and never finer than it: measured on C = 0.5, Ca = 7
# (4 tip rings, 1781 nodes, residual rule q 25, near 1, aniso 2), J v with
# it differs from the residual's rule by 1.2e-4 along the secant direction
# and costs 7.2 s against 27.7 s a product; the sweep's step Ca 6.5 -> 7
# (secant through 6.0), one thread beside two other solves: 993 s, 5 Newton,
# 65 GMRES, against 1546 s, 4, 54 with the residual's rule; both states
# equal the committed one to 1.4e-8 in max|x| (the rule moves the path, not
# the zero).
SWITCH_RULE = QuadratureRule(near=0.45, polar=0.1, q=12, q_up=14)
# ``cut_switch`` of numerics 0.3: the switch to the accurate shape derivative
# also once the line search had to cut a step at max|u| <= this.  Measured on
# the sweep's step C = 1, Ca 6.5 -> 7 (4 tip rings, 1171 nodes, secant through
# 6.0): every cheap direction from max|u| = 8.6e-4 on overshot (steps cut to
# 1/4 and 1/2, |dz| 4.8e-3 where the converged correction is 6.6e-4), the
# slow_newton rule never fired (it looks at full steps only), the solve
# stagnated at 2.9e-4 and the continuation took waypoints: 22 Newton, 284
# GMRES, 1342 s; with the switch 4 Newton, 42 GMRES, 708 s, the same state to
# 9.6e-9 (one thread, both beside two other solves)
CUT_SWITCH = 1e-3
# switch_below default: above any residual, so the slow-Newton switch may act anywhere
SWITCH_ALWAYS = 1e3

# residual to which intermediate continuation states (waypoints) are solved
WAYPOINT_TOL = 1e-4


@dataclass(frozen=True)
class SolverOptions:
    """Tolerances and step controls of a steady-state solve (validated).

    Converged when max|u| <= tol * G a and |V/V0 - 1| <= vol_tol.  The
    continuation in Ca takes steps of at most ``ca_step`` and gives up when
    its step falls below ``min_step_fraction`` of the first; from the sphere
    (above ``direct_ca``) it climbs on a membrane pre-stretched by
    ``prestretch`` and then releases it.  ``slow_newton`` > 0: once a full
    Newton step reduces max|u| by less than this factor, the Jacobian takes
    the shape derivative with the residual's rule instead of the cheap one,
    and so does a cheap direction that none of RESCUE_HALVINGS line-search
    trials accepts (0: never; RESCUE_SLOW_NEWTON = 0.5 rescues the pointed
    ends).
    ``precond_extension`` weighs the Ca E term of the preconditioner (1: the
    elastic Jacobian; 0: without it, which hard membranes need, see
    :func:`elastic_jacobian`).  A converged state's volume multiplier (the
    discretisation's volume leak) may be MULTIPLIER_FACTOR times
    max(tol, ``leak_tol``, MULTIPLIER_FLOOR) in units G a: ``leak_tol`` > tol
    lets a state be solved far below the tolerance its mesh's leak was
    accepted at (0: tol alone).  ``mesh_secant`` = 1: the secant predictor
    of a continuation from a neighbour also takes a ``previous`` state on
    another mesh, resampled onto the target one (0: only a state on the same
    mesh, the path of numerics 0.2).  ``switch_rule`` = 1: the switched shape
    derivative takes SWITCH_RULE (0: the residual's rule).  ``cut_switch``
    > 0: the shape derivative switches as well once a step had to be cut by
    the line search at max|u| <= cut_switch G a (a cheap direction that
    overshoots near convergence; 0: never).  ``fd_spacing`` > 0: the finite
    difference of J v moves no node farther than fd_spacing times the smallest
    node spacing (0: the step FD_EPS relative to the whole shape, which at a
    tip with nodes 1e-8 a apart moves them by hundreds of spacings; measured on
    the finer mesh of C = 5, Ca = 10: that J v differs from the bounded one by
    1e9 relative, the bounded ones among themselves by 2e-3 for fd_spacing
    1e-4 ... 1e-3).  ``switch_below``: the ``slow_newton`` switch and its
    rescue act only at max|u| <= switch_below G a (the default,
    SWITCH_ALWAYS, is above any residual).  Far from the solution a full
    step that gains little is the nonlinearity, not the cheap rule: measured
    from the sphere (C = 1, Ca = 1, numerics 0.3), the step Ca 0.5 -> 1 switches
    at max|u| = 0.74 G a and then pays about 5 s per Newton step for the exact
    shape derivative instead of about 1 s, and a failed release step of the
    pre-stretch spends 19 s in rescued directions that fail all the same.
    ``exact_stiffness`` = 1: the membrane part of J v is
    the exact (complex-step) stiffness product K v and the volume row the
    exact volume gradient, instead of finite differences of the traction and
    the volume (0).  On the finest tip elements a difference of the traction
    is round-off: second derivatives of node positions x ~ 7 a across
    elements 1e-5 a wide carry round-off of about 1e-16 * 7 / (1e-5)^2 ~ 1e-5,
    which the difference step divides.  Measured at C = 0.5, Ca = 9 on five tip rings
    and a rim strip (nodes 9e-7 a apart): the difference of the traction along
    a dilation is off K v by 4e2 (relative) with ``fd_spacing`` = 1e-3 and by
    0.7 with the default step, and only the random directions of
    ``fd_spacing`` are right (1e-3).  The defaults of
    ``slow_newton``, ``precond_extension``, ``mesh_secant``, ``switch_rule`` and
    ``cut_switch`` come from ``$CAPSCALE_NUMERICS`` (solver/numerics.py)."""

    tol: float = 1e-6
    vol_tol: float = 1e-6
    max_newton: int = 12
    gmres_tol: float = 1e-3
    ca_step: float = 0.5
    prestretch: float = 1.1
    direct_ca: float = 0.02
    min_step_fraction: float = 1.0 / 64.0
    slow_newton: float = option_default("slow_newton", 0.0)
    precond_extension: float = option_default("precond_extension", 1.0)
    leak_tol: float = 0.0
    mesh_secant: int = option_default("mesh_secant", 0)
    switch_rule: int = option_default("switch_rule", 0)
    cut_switch: float = option_default("cut_switch", 0.0)
    fd_spacing: float = option_default("fd_spacing", 0.0)
    exact_stiffness: int = option_default("exact_stiffness", 0)
    switch_below: float = option_default("switch_below", SWITCH_ALWAYS)

    # (low, high) of each field, both inclusive
    _BOUNDS = dict(tol=(1e-13, 1e-2), vol_tol=(1e-13, 1e-2), max_newton=(1, 200),
                   gmres_tol=(1e-10, 0.5), ca_step=(1e-6, 100.0), prestretch=(1.0, 2.0),
                   direct_ca=(0.0, 100.0), min_step_fraction=(1e-9, 1.0),
                   slow_newton=(0.0, 1.0), precond_extension=(0.0, 1.0),
                   leak_tol=(0.0, 1e-2), mesh_secant=(0, 1), switch_rule=(0, 1),
                   cut_switch=(0.0, 1.0), fd_spacing=(0.0, 1.0),
                   exact_stiffness=(0, 1), switch_below=(1e-13, SWITCH_ALWAYS))

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type == "int":
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                    raise ValueError(f"{f.name} must be an integer, got {v!r}")
            elif isinstance(v, bool) or not isinstance(v, (int, float, np.floating,
                                                              np.integer)):
                raise ValueError(f"{f.name} must be a number, got {v!r}")
            lo, hi = self._BOUNDS[f.name]
            if not (np.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{f.name} = {v!r} is outside [{lo:g}, {hi:g}]")

    @classmethod
    def names(cls) -> tuple:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, d: dict | None, base: "SolverOptions | None" = None,
                     where: str = "") -> "SolverOptions":
        """Options from keywords on top of ``base``; an unknown key is an error
        that names the closest valid one."""
        base = base or cls()
        d = dict(d or {})
        for k in d:
            cls._check_name(k, where)
        return replace(base, **d)

    @classmethod
    def _check_name(cls, k: str, where: str = ""):
        if k not in cls.names():
            close = closest_name(k, cls.names())
            hint = f" (did you mean {close!r}?)" if close else ""
            raise ValueError(f"{where}unknown solver option {k!r}{hint}; valid: "
                             f"{', '.join(cls.names())}")

    @classmethod
    def parse_item(cls, text: str) -> tuple[str, float | int]:
        """One ``key=value`` of a command line, the value of the field's own
        type (``exact_stiffness=1`` an integer, ``fd_spacing=1`` a float); an
        unknown key or a value that is no number of that type is a ValueError."""
        k, eq, v = (p.strip() for p in text.partition("="))
        if not eq or not k or not v:
            raise ValueError(f"a solver option is key=value, got {text!r}")
        cls._check_name(k)
        kind = {f.name: f.type for f in fields(cls)}[k]
        try:
            return k, (int(v) if kind == "int" else float(v))
        except ValueError:
            what = "an integer" if kind == "int" else "a number"
            raise ValueError(f"solver option {k} takes {what}, got {v!r}") from None

    def loosened(self) -> "SolverOptions":
        """The options of a waypoint: tolerances no tighter than WAYPOINT_TOL."""
        return replace(self, tol=max(self.tol, WAYPOINT_TOL),
                       vol_tol=max(self.vol_tol, WAYPOINT_TOL))


@dataclass
class SolveResult:
    """Outcome of a Newton solve or of a continuation (one or more solves)."""

    x: np.ndarray
    m: float
    converged: bool
    reason: str
    residual: float = np.nan        # max|u + m n| / (G a)
    volume_error: float = np.nan    # |V - V0| / V0
    iterations: int = 0             # Newton iterations, all stages
    linear_iterations: int = 0      # GMRES iterations, all stages
    history: list = field(default_factory=list)   # residual of every Newton step

    def after(self, earlier: "SolveResult") -> "SolveResult":
        """This result, with the work of an ``earlier`` stage added to it."""
        return replace(self, iterations=earlier.iterations + self.iterations,
                       linear_iterations=earlier.linear_iterations + self.linear_iterations,
                       history=list(earlier.history) + list(self.history))


def elastic_jacobian(prob: Problem, x: np.ndarray, A: np.ndarray,
                     extension: float = 1.0, blocks=None) -> np.ndarray:
    """du/dx without the shape derivative of the Stokes operator,
    extension * Ca E - A K / 8pi, on the free coordinates (K the exact
    membrane stiffness, from its element ``blocks`` at x when given; A the
    single-layer matrix at x).

    ``extension`` < 1 is for preconditioning only.  At a steady state the
    fluid inside the membrane is at rest, so the disturbance flow there is
    -Ca E x; moving a collocation point through it is part of the shape
    derivative left out here, and it cancels the imposed flow's Ca E in the
    full Jacobian (exactly for tangential motions).  For a hard membrane
    (Ca ~ C) that term dwarfs the shear stiffness, and keeping it spoils the
    preconditioner."""
    fr = np.flatnonzero(prob.mesh.free.ravel())
    col = np.full(3 * prob.mesh.n_nodes, -1)
    col[fr] = np.arange(fr.size)
    # A K on the free rows and columns, element block by element block: K
    # is a sum of dense element blocks, and one BLAS product per block does
    # a fraction of the work of A times the assembled K (measured: 1781
    # nodes, 17 elements, 6.9x faster than the dense product)
    J = np.zeros((fr.size, fr.size))
    if blocks is None:
        blocks = stiffness_blocks(prob.mesh, prob.ref, x, prob.law, prob.C)
    for r, B in blocks:
        c = col[r]
        free_cols = c >= 0
        J[:, c[free_cols]] -= A[np.ix_(fr, r)] @ B[:, free_cols]
    J /= 8.0 * np.pi
    J[np.diag_indices_from(J)] += extension * prob.Ca * np.tile(EXTENSION,
                                                                 prob.mesh.n_nodes)[fr]
    return J


def node_spacing(mesh, x: np.ndarray) -> float:
    """The smallest distance between neighbouring nodes of an element (along
    either parameter direction) at the shape x."""
    xe = mesh.gather(x)
    d1 = np.linalg.norm(np.diff(xe, axis=1), axis=-1).min()
    d2 = np.linalg.norm(np.diff(xe, axis=2), axis=-1).min()
    return float(min(d1, d2))


def capped_step(eps: float, displacement: np.ndarray, move: float | None) -> float:
    """The difference step eps, reduced (when ``move`` is set) so that no node
    moves farther than ``move`` along ``displacement``."""
    if not move:
        return eps
    return min(eps, move / max(np.abs(displacement).max(), 1e-300))


def cheap_plan(prob: Problem, x: np.ndarray):
    """The plan of JACOBIAN_RULE at x, with the closest-point routine of the
    problem's own rule: the cheap quadrature of shape derivatives."""
    return plan_single_layer(prob.mesh, x, replace(JACOBIAN_RULE,
                                                   projection=prob.rule.projection))


class Newton:
    """One Newton-GMRES solve of R(z) = 0, z = (free coordinates, m)."""

    def __init__(self, prob: Problem, x0, options: SolverOptions, verbose: bool = False):
        self.p = prob
        self.mesh = prob.mesh
        self.free = prob.mesh.free.ravel()
        self.nf = int(self.free.sum())
        self.x0 = np.array(x0, dtype=float)
        self.opt = options
        self.verbose = verbose
        self.n_gmres = 0
        self._last_gmres = 0
        self.history: list = []
        self.exact_shape_derivative = False
        self._last_alpha = 0.0
        # the leak |m|/(G a) a converged state may have: MULTIPLIER_FACTOR times this
        self.multiplier_tol = max(options.tol, options.leak_tol)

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

    # the pieces of one step ----------------------------------------------
    def residual(self, z, plan, matrix=True):
        """R(z) and what the next Newton step reuses; with ``matrix=False``
        the velocity is a matrix-free product and info["A"] is None (for a
        trial point that is expected to be the converged one)."""
        x, m = self.unpack(z)
        return self.residual_of(self.p, x, m, plan, matrix)

    def residual_of(self, prob: Problem, x, m, plan, matrix=True):
        """R at the shape x and multiplier m of the problem ``prob`` (the
        solve's own, or the same capsule at another Ca)."""
        A = single_layer_matrix(self.mesh, x, plan) if matrix else None
        f = prob.traction(x)
        u = prob.velocity(x, plan=plan, A=A, f=f)
        _, _, _, nrm, _ = element_geometry(self.mesh, x)
        nu = nodal_normals(self.mesh, nrm)
        _, vol = area_volume(self.mesh, x)
        scale = max(prob.Ca, 1e-12)
        R = np.concatenate([(u + m * nu).ravel()[self.free] / scale, [(vol - V0) / V0]])
        return R, dict(u=u, A=A, f=f, nu=nu, vol=vol)

    def jacobian_action(self, z, info, cheap):
        """v -> J v by finite differences: the exact (stored) operator A for
        the elastic part, the cheap plan only for the shape derivative dA[v] f;
        the Newton fixed point is set by the full-accuracy residual."""
        x, m = self.unpack(z)
        A, f, nu = info["A"], info["f"], info["nu"]
        Af0 = single_layer_apply(self.mesh, x, f, cheap)
        vol = info["vol"]
        scale = self.scale
        znorm = np.linalg.norm(z)
        # fd_spacing > 0: no node moves farther than fd_spacing times the smallest
        # node spacing in a difference quotient (the finest tip meshes' nodes are 1e-8 a apart)
        move = self.opt.fd_spacing * node_spacing(self.mesh, x) if self.opt.fd_spacing else 0.0
        K = (assemble_stiffness(self.mesh, self.stiffness_blocks(x, info))
             if self.opt.exact_stiffness else None)
        gV = volume_gradient(self.mesh, x) if self.opt.exact_stiffness else None

        def jv(v):
            nv = np.linalg.norm(v)
            if nv == 0:
                return np.zeros_like(v)
            eps = FD_EPS * (1.0 + znorm) / nv
            vx, vm = self.unpack(v)
            eps = capped_step(eps, vx, move)
            x1 = x + eps * vx
            df = ((K @ vx.ravel()).reshape(vx.shape) if K is not None
                  else (self.p.traction(x1) - f) / eps)
            dAf = (single_layer_apply(self.mesh, x1, f, cheap) - Af0) / eps
            du = self.p.Ca * vx * EXTENSION - ((A @ df.ravel()).reshape(-1, 3) + dAf) / (8 * np.pi)
            _, _, _, nrm1, _ = element_geometry(self.mesh, x1)
            dnu = (nodal_normals(self.mesh, nrm1) - nu) / eps
            dV = (np.vdot(gV, vx) if gV is not None
                  else (area_volume(self.mesh, x1)[1] - vol) / eps)
            return np.concatenate([(du + m * dnu + vm * nu).ravel()[self.free] / scale,
                                   [dV / V0]])
        return jv

    def shape_plan(self, x):
        """The cheap quadrature plan of the shape derivative in J v at x."""
        return cheap_plan(self.p, x)

    def cheap_rule_failing(self) -> bool:
        """Whether the last step shows the cheap shape derivative failing:
        a full step that reduced max|u| by less than ``slow_newton`` (at
        max|u| <= ``switch_below``), or a step the line search had to cut at
        max|u| <= ``cut_switch``."""
        h, alpha = self.history, self._last_alpha
        slow = self.slow_switch_armed() and alpha == 1.0 and h[-1] > self.opt.slow_newton * h[-2]
        cut = 0.0 < alpha < 1.0 and h[-1] <= self.opt.cut_switch
        return slow or cut

    def slow_switch_armed(self) -> bool:
        """Whether ``slow_newton`` may act at the current iterate: on, and the
        residual down to ``switch_below``."""
        return self.opt.slow_newton > 0.0 and self.history[-1] <= self.opt.switch_below

    def switched_plan(self, x, plan):
        """The plan of the switched (accurate) shape derivative at x: the
        residual's own ``plan``, or with ``switch_rule`` SWITCH_RULE capped
        by the residual's rule."""
        if not self.opt.switch_rule:
            return plan
        return plan_single_layer(self.mesh, x, self.capped_switch_rule)

    @property
    def capped_switch_rule(self) -> QuadratureRule:
        """SWITCH_RULE, no finer than the residual's rule in any field, with
        its anisotropic pieces and closest point."""
        r, n = self.p.rule, self.mesh.n
        return replace(r, near=min(SWITCH_RULE.near, r.near),
                       polar=min(SWITCH_RULE.polar, r.polar),
                       q=min(SWITCH_RULE.q, r.polar_order(n)),
                       q_up=min(SWITCH_RULE.q_up, r.upsampled_order(n)))

    def stiffness_blocks(self, x, info):
        """The membrane stiffness's element blocks at the iterate x, computed
        once per iterate (kept in its ``info``): with ``exact_stiffness`` both
        J v and the preconditioner take them."""
        if "blocks" not in info:
            info["blocks"] = stiffness_blocks(self.mesh, self.p.ref, x, self.p.law, self.p.C)
        return info["blocks"]

    def preconditioner_matrix(self, x, A, nu, blocks=None):
        """P = [w Ca E - A K/8pi, n; dV/dx, 0] (scaled) on the free coordinates,
        w = ``precond_extension`` (K from its element ``blocks`` when given)."""
        J = elastic_jacobian(self.p, x, A, self.opt.precond_extension, blocks)
        fr = self.free
        scale = self.scale
        P = np.zeros((self.nf + 1, self.nf + 1))
        P[:-1, :-1] = J / scale
        P[:-1, -1] = nu.ravel()[fr] / scale
        P[-1, :-1] = volume_gradient(self.mesh, x).ravel()[fr] / V0
        return P

    def preconditioner(self, z, info):
        """LU factors of the preconditioner at the iterate z."""
        x, _ = self.unpack(z)
        blocks = self.stiffness_blocks(x, info) if self.opt.exact_stiffness else None
        return sla.lu_factor(self.preconditioner_matrix(x, info["A"], info["nu"], blocks),
                             check_finite=False)

    def krylov_step(self, jv, lu, R):
        """Newton direction dz from J dz = -R by one right-preconditioned GMRES
        cycle: GMRES minimises the true residual of J P^-1 y = -R, so its own
        residual estimate is the Newton forcing term."""
        def precond(r):
            return sla.lu_solve(lu, r, check_finite=False)

        JP = spla.LinearOperator((R.size, R.size), matvec=lambda y: jv(precond(y)))
        count = [0]

        def cb(_):
            count[0] += 1

        y, _ = spla.gmres(JP, -R, rtol=self.opt.gmres_tol, atol=0.0, restart=GMRES_RESTART,
                          maxiter=1, callback=cb, callback_type="pr_norm")
        self.n_gmres += count[0]
        self._last_gmres = count[0]
        return precond(y)

    def line_search(self, z, dz, Rn, plan, plan_x, final, halvings=LINE_SEARCH_HALVINGS):
        """Backtracking on |R|.  The quadrature plan follows large moves only,
        renewed at the trial point itself; when the last two residuals
        extrapolate to convergence (``final``) the full step's residual is a
        matrix-free product: a converged point needs no operator matrix.
        Returns (z, R, info, plan, plan_x, alpha), or None on failure."""
        alpha = 1.0
        for _ in range(halvings):
            zt = z + alpha * dz
            xt, _ = self.unpack(zt)
            if self.p.inadmissible(xt) is None:
                plan_t, plan_xt = plan, plan_x
                if (np.abs(xt - plan_x).max() > PLAN_RENEWAL_MOVE
                        and self.history[-1] > PLAN_FROZEN_RESIDUAL):
                    plan_t, plan_xt = self.p.plan(xt), xt
                Rt, info_t = self.residual(zt, plan_t, matrix=not (final and alpha == 1.0))
                if np.all(np.isfinite(Rt)) and np.linalg.norm(Rt) < (1 - ARMIJO * alpha) * Rn:
                    return zt, Rt, info_t, plan_t, plan_xt, alpha
            alpha *= 0.5
        return None

    def convergence(self, z, info):
        """(max|u + m n|/(G a), |dV|/V0, verdict): verdict None while not done,
        else the reason string (``"converged"`` on success)."""
        m_now = self.unpack(z)[1]
        umax = float(np.abs(info["u"] + m_now * info["nu"]).max()) / self.scale
        verr = abs(info["vol"] - V0) / V0
        if umax <= self.opt.tol and verr <= self.opt.vol_tol:
            mult = abs(m_now) / self.scale
            bound = MULTIPLIER_FACTOR * max(self.multiplier_tol, MULTIPLIER_FLOOR)
            if mult <= bound:
                return umax, verr, "converged"
            return umax, verr, (f"volume multiplier |m|/Ga = {mult:.1e} > {bound:g}: the "
                                "discretisation is too coarse")
        return umax, verr, None

    def stagnated(self) -> bool:
        h = self.history
        return (len(h) >= STAGNATION_MIN_STEPS
                and h[-1] > STAGNATION_FACTOR * h[-1 - STAGNATION_STEPS])

    # the iteration ---------------------------------------------------------
    def run(self) -> SolveResult:
        z = self.pack(self.x0, 0.0)
        reason = "maximum Newton iterations reached"
        it, info, lu, R = 0, None, None, None
        plan = plan_x = None
        umax = verr = np.nan
        t0 = time.perf_counter()
        for it in range(self.opt.max_newton + 1):
            x, _ = self.unpack(z)
            bad = self.p.inadmissible(x)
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
            umax, verr, verdict = self.convergence(z, info)
            self.history.append(umax)
            if self.verbose:
                print(f"  newton {it}: max|u|/Ca={umax:.3e} dV/V={verr:.1e} m={z[-1]:.2e} "
                      f"gmres={self.n_gmres} ({time.perf_counter() - t0:.1f} s)", flush=True)
            if verdict is not None:
                reason = verdict
                break
            if it == self.opt.max_newton:
                break
            if self.stagnated():
                reason = "Newton stagnated"
                break
            if info["A"] is None:   # the trial point was expected to converge but did not
                info["A"] = single_layer_matrix(self.mesh, x, plan)
            if lu is None or self._last_gmres > PRECONDITIONER_REFRESH_GMRES:
                lu = self.preconditioner(z, info)
            h = self.history
            if self.cheap_rule_failing():
                self.exact_shape_derivative = True
            shape_plan = (self.switched_plan(x, plan) if self.exact_shape_derivative
                          else self.shape_plan(x))
            dz = self.krylov_step(self.jacobian_action(z, info, shape_plan), lu, R)
            final = len(h) >= 2 and h[-1] ** 2 / h[-2] < 0.5 * self.opt.tol
            Rn = np.linalg.norm(R)
            rescue = self.slow_switch_armed() and not self.exact_shape_derivative
            step = self.line_search(z, dz, Rn, plan, plan_x, final,
                                    RESCUE_HALVINGS if rescue else LINE_SEARCH_HALVINGS)
            if step is None and rescue:
                # the cheap shape derivative gave no descent: the direction
                # again with the residual's own rule, from the same point
                self.exact_shape_derivative = True
                if self.verbose:
                    print(f"    no descent in {RESCUE_HALVINGS} trials: the direction again "
                          "with the exact shape derivative")
                dz = self.krylov_step(self.jacobian_action(z, info, self.switched_plan(x, plan)),
                                      lu, R)
                step = self.line_search(z, dz, Rn, plan, plan_x, final)
            if step is None:
                reason = "line search failed (no descent: no steady state nearby?)"
                break
            z, R, info, plan, plan_x, alpha = step
            self._last_alpha = alpha
            if self.verbose:
                print(f"    gmres its={self._last_gmres} alpha={alpha:g} "
                      f"|dz|={np.abs(dz).max():.2e}"
                      + (" (exact shape derivative)" if self.exact_shape_derivative else ""))
        self.z = z
        x, m = self.unpack(z)
        if info is None:
            umax = verr = np.nan
        else:
            umax = self.history[-1] if self.history else np.nan
            verr = abs(info["vol"] - V0) / V0
        return SolveResult(x, m, reason == "converged", reason, umax, verr, it, self.n_gmres,
                           list(self.history))
