"""Pseudo-arclength continuation of steady states in (x, Ca), through folds.

Continuation in Ca alone (continuation.py) cannot pass a fold: there the
branch turns back in Ca, the Jacobian dR/dz at fixed Ca becomes singular and
Newton stalls.  Here the unknowns are Z = (x, m, Ca) and the extra equation

    <tau, Z - Z_hat>_W = 0

(Keller's pseudo-arclength condition) fixes the point on the branch: Z_hat =
Z_k + ds tau_k is the predictor along the unit tangent tau_k of the last point.
The bordered Jacobian [dR/dz, dR/dCa; tau^T W] stays regular at a simple fold.
The inner product W weights the shape by the root mean square over the free
coordinates (so that ds does not depend on the mesh), Ca by 1 and the volume
multiplier m by 0.

Two ways to get the direction tau of each step (``tangents``):

- ``"exact"``: the tangent solves [dR/dz, dR/dCa; tau_prev^T W] tau = e with
  the residual's own quadrature rule.  A fold lies between two points whose
  tangents have dCa/ds of opposite signs; it is located by regula falsi on
  dCa/ds (Illinois variant), the points being solved on hyperplanes across
  the bracket, and Ca* is read from the cubic Hermite interpolant of Ca
  through the bracket (values and slopes).
- ``"secant"``: tau is the unit chord from the previous point (the first
  step takes a tangent with the Newton's cheap rule, whose error matters
  only near a fold).  No linear solve per point.  A fold is a point whose
  Ca is extreme among its neighbours (the chords' Ca parts change sign); it
  is located by maximising (or minimising) Ca along the chord across the
  bracket, by successive parabolic interpolation of points solved on
  hyperplanes normal to that chord.  Ca is stationary at the fold, so an
  error d in the abscissa costs only O(d^2) in Ca*.

Either way Ca* is located to a relative change below ``fold_rtol``.

Units as in problem.py: lengths a, Ca = mu G a/Gs; dR/dCa is exact (u depends
on Ca only through the far field, u = Ca E x - A f/8pi).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .. import __version__
from .newton import LINE_SEARCH_HALVINGS, Newton, SolveResult, SolverOptions
from .numerics import NUMERICS
from .problem import EXTENSION, V0, Problem
from .state import State
from .surface import area_volume

# relative residual of the GMRES solve of a tangent, whose products take the
# shape derivative with the residual's own quadrature rule.  Not the Newton's
# cheap rule: near a fold the Jacobian is nearly singular (smallest singular
# value 1.9e-7 at order 6) and the cheap rule's error decides dCa/ds there
# (measured, neo-Hookean order 6: Ca fell past its maximum 0.41098 while the
# cheap-rule tangents kept dCa/ds = +0.07 ... +0.08, so no fold was found)
TANGENT_TOL = 1e-8
TANGENT_RESTART = 80
# a step is rejected (and halved) when the tangent turns by more than this
# (radians) between consecutive points: the corrector may have jumped branches
MAX_TURN = math.radians(30.0)
# regula falsi steps of a fold location before it reports what it has
FOLD_ITERATIONS = 12
# residual tolerance of the points solved to locate a fold: at the default
# 1e-6 the Ca of a point near the fold is uncertain by ~1e-5 relative
# (measured: neo-Hookean, order 6, two bracketings gave Ca* 0.410925 and 0.410912)
FOLD_TOL = 1e-8
# step control: grow after an easy corrector, shrink after a hard one
# (Newton iterations of both passes of a point, see _Tracer.correct)
EASY_NEWTON, HARD_NEWTON = 4, 8
GROW, SHRINK = 1.5, 0.7
# how step directions are found (module docstring)
TANGENTS = ("exact", "secant")
# relative GMRES residual of the cheap-rule tangent that starts a secant tracing
START_TANGENT_TOL = 1e-6
# a parabolic step of the secant fold location closer than this fraction of
# the bracket to a solved point is replaced by a golden-section step
MIN_PARABOLIC_GAP = 0.02
GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))


def arc_weights(n_free: int) -> np.ndarray:
    """Diagonal of W for Z = (free coordinates, m, Ca): 1/n_free on the
    shape (its rms), 0 on the multiplier, 1 on Ca."""
    return np.concatenate([np.full(n_free, 1.0 / n_free), [0.0, 1.0]])


class ArclengthCorrector(Newton):
    """Newton-GMRES solve of [R(x, m; Ca); <tangent, Z - anchor>_W] = 0 for
    Z = (free coordinates, m, Ca): the residual, line search, quadrature plan
    and preconditioner of :class:`~capscale.solver.newton.Newton`, with the
    Ca column dR/dCa and the arclength row bordering the Jacobian and its
    preconditioner."""

    def __init__(self, prob: Problem, x0, Ca0: float, tangent, anchor,
                 options: SolverOptions, verbose: bool = False, m0: float = 0.0):
        super().__init__(prob.with_(Ca=Ca0), x0, options, verbose)
        self.base = prob
        self.m0 = float(m0)
        self.W = arc_weights(self.nf)
        if tangent is None:         # the Ca direction
            tangent = np.zeros(self.nf + 2)
            tangent[-1] = 1.0
        self.tangent = np.asarray(tangent, dtype=float)
        self.anchor = np.zeros(self.nf + 2) if anchor is None else np.asarray(anchor, float)
        self._wt = self.W * self.tangent

    # Z = (free coordinates, m, Ca) ----------------------------------------
    def pack(self, x, m):
        return np.concatenate([np.asarray(x).ravel()[self.free],
                               [self.m0 if m == 0.0 else m, self.p.Ca]])

    def unpack(self, z):
        x = np.zeros(self.mesh.n_nodes * 3)
        x[self.free] = z[:self.nf]
        return x.reshape(-1, 3), float(z[self.nf])

    def at(self, Ca: float) -> Problem:
        return self.p if Ca == self.p.Ca else self.base.with_(Ca=Ca)

    @property
    def Ca(self) -> float:
        """Ca of the last accepted iterate."""
        return self.p.Ca

    # bordered residual, Jacobian and preconditioner --------------------------
    def residual(self, z, plan, matrix=True):
        x, m = self.unpack(z)
        Ca = float(z[-1])
        if not (np.isfinite(Ca) and Ca > 0.0):
            return np.full(z.size, np.nan), dict(Ca=Ca)
        R, info = self.residual_of(self.at(Ca), x, m, plan, matrix)
        info["Ca"] = Ca
        # R_u = E x - (A f/8pi - m n)/Ca, so dR_u/dCa = (E x - R_u)/Ca
        info["dR_dCa"] = np.append(((x * EXTENSION).ravel()[self.free] - R[:-1]) / Ca, 0.0)
        return np.append(R, self._wt @ (z - self.anchor)), info

    def line_search(self, z, dz, Rn, plan, plan_x, final, halvings=LINE_SEARCH_HALVINGS):
        step = super().line_search(z, dz, Rn, plan, plan_x, final, halvings)
        if step is not None:
            self.p = self.at(float(step[0][-1]))
        return step

    def jacobian_action(self, z, info, cheap):
        jz = super().jacobian_action(z, info, cheap)
        d, wt = info["dR_dCa"], self._wt

        def jv(v):
            if not np.any(v):
                return np.zeros_like(v)
            return np.append(jz(v) + d * v[-1], wt @ v)
        return jv

    def preconditioner_matrix(self, x, A, nu):
        return super().preconditioner_matrix(x, A, nu)

    def preconditioner(self, z, info):
        x, _ = self.unpack(z)
        n = self.nf + 1
        P = np.zeros((n + 1, n + 1))
        P[:n, :n] = self.preconditioner_matrix(x, info["A"], info["nu"])
        P[:n, n] = info["dR_dCa"]
        P[n, :] = self._wt
        return sla.lu_factor(P, check_finite=False)

    def tangent_at(self, z, previous, exact: bool = True) -> tuple[np.ndarray, int]:
        """Unit tangent of the branch at the steady point z (oriented along
        ``previous``): [dR/dz, dR/dCa; previous^T W] t = (0, ..., 0, 1), the
        shape derivative with the residual's own quadrature rule (``exact``)
        or with the Newton's cheap rule to START_TANGENT_TOL.  Returns
        (t, GMRES iterations)."""
        x, _ = self.unpack(z)
        self.p = self.at(float(z[-1]))
        self._wt = self.W * previous
        plan = self.p.plan(x)
        _, info = self.residual(z, plan)
        lu = self.preconditioner(z, info)
        jv = self.jacobian_action(z, info, plan if exact else self.shape_plan(x))
        rhs = np.zeros(z.size)
        rhs[-1] = 1.0

        def precond(r):
            return sla.lu_solve(lu, r, check_finite=False)

        op = spla.LinearOperator((z.size, z.size), matvec=lambda y: jv(precond(y)))
        count = [0]

        def cb(_):
            count[0] += 1

        y, _ = spla.gmres(op, rhs, rtol=TANGENT_TOL if exact else START_TANGENT_TOL, atol=0.0,
                          restart=TANGENT_RESTART,
                          maxiter=3, callback=cb, callback_type="pr_norm")
        t = precond(y)
        t /= math.sqrt(t @ (self.W * t))
        if t @ (self.W * previous) < 0.0:
            t = -t
        self._wt = self.W * self.tangent
        return t, count[0]


# ----------------------------------------------------------------------------
@dataclass
class BranchPoint:
    """A converged point of the branch: its Ca, arclength s (sum of the W-norm
    chords from the start), the Ca-component of its unit tangent (dCa/ds) and
    the solve's record."""

    Ca: float
    s: float
    dCa_ds: float
    x: np.ndarray
    m: float
    residual: float
    volume_error: float
    iterations: int
    linear_iterations: int
    wall_time: float
    z: np.ndarray = field(repr=False, default=None)
    tangent: np.ndarray = field(repr=False, default=None)


@dataclass
class Fold:
    """A fold of the branch: Ca* (the extremum of the Hermite interpolant of
    Ca(s) over the final bracket), its estimated error (the last change of the
    estimate), the point solved nearest it, and the work it took."""

    Ca: float
    Ca_error: float
    kind: str                    # "maximum" (the branch turns back to lower Ca) or "minimum"
    point: BranchPoint
    bracket: tuple               # (Ca, dCa/ds) at the two ends of the final bracket
    solves: int
    witness: dict = field(default_factory=dict)   # Ca -> fold_witness, see trace_branch

    def as_dict(self) -> dict:
        return dict(Ca=self.Ca, Ca_error=self.Ca_error, kind=self.kind,
                    Ca_point=self.point.Ca, dCa_ds_point=self.point.dCa_ds,
                    s_point=self.point.s, bracket=[list(e) for e in self.bracket],
                    solves=self.solves,
                    witness=[[float(k), float(v)] for k, v in sorted(self.witness.items())])


@dataclass
class Branch:
    """A branch traced by pseudo-arclength continuation, its folds, and why
    the tracing stopped."""

    law: str
    C: float
    resolution: object
    quadrature: dict | None
    points: list = field(default_factory=list)
    folds: list = field(default_factory=list)
    reason: str = ""
    version: str = __version__
    numerics: str = NUMERICS
    tangents: str = "exact"

    def state(self, point: BranchPoint) -> State:
        """The point as a State (converged, with the branch's provenance)."""
        return State(law=self.law, C=self.C, Ca=point.Ca, resolution=self.resolution,
                     x=point.x, converged=True, reason="converged (arclength continuation)",
                     residual=float(point.residual), volume_error=float(point.volume_error),
                     iterations=point.iterations, linear_iterations=point.linear_iterations,
                     wall_time=point.wall_time, version=self.version,
                     multiplier=point.m / max(point.Ca, 1e-12), quadrature=self.quadrature,
                     numerics=self.numerics)

    def table(self, measure: bool = True):
        """One row per point (s, Ca, dCa/ds, residual, work; with ``measure``
        Lc, Sc, Wc, area, C_xy, C_xz, tau_max), fold points flagged."""
        import pandas as pd

        fold_ids = {id(f.point) for f in self.folds}
        rows = []
        for p in self.points:
            row = dict(s=p.s, Ca=p.Ca, dCa_ds=p.dCa_ds, residual=p.residual,
                       volume_error=p.volume_error, iterations=p.iterations,
                       linear_iterations=p.linear_iterations, wall_time=p.wall_time,
                       fold=id(p) in fold_ids)
            if measure:
                from ..analysis.measure import measure as measure_state
                ms = measure_state(self.state(p))
                row.update(Lc=ms.Lc, Sc=ms.Sc, Wc=ms.Wc, area_ratio=ms.area_ratio, C_xy=ms.C_xy,
                           C_xz=ms.C_xz, tau_max=ms.tau_max)
            rows.append(row)
        df = pd.DataFrame(rows)
        df.insert(0, "point", np.arange(len(df)))     # the order the points were found
        df = df.sort_values("s", kind="stable").reset_index(drop=True)
        df.attrs.update(self.provenance())
        return df

    def provenance(self) -> dict:
        return dict(law=self.law, C=self.C, resolution=list(self.resolution.as_tuple()),
                    quadrature=self.quadrature, version=self.version, stopped=self.reason,
                    tangents=self.tangents,
                    folds=[f.as_dict() for f in self.folds])

    def save(self, folder, vtk: bool = False):
        """Write folder/branch.parquet (the measured table, provenance in its
        metadata), folder/folds.json and folder/points/point_NNN.npz (and
        .vtu with ``vtk``), NNN the order along the branch.  Returns the table."""
        import json
        from pathlib import Path

        import pyarrow as pa
        import pyarrow.parquet as pq

        folder = Path(folder)
        (folder / "points").mkdir(parents=True, exist_ok=True)
        df = self.table()
        order = list(df["point"])
        for rank, i in enumerate(order):
            st = self.state(self.points[i])
            st.save(folder / "points" / f"point_{rank:03d}.npz")
            if vtk:
                st.to_vtk(folder / "points" / f"point_{rank:03d}.vtu")
        df["point"] = np.arange(len(df))
        meta = self.provenance()
        by_id = {id(p): k for k, p in enumerate(self.points)}
        for f, d in zip(self.folds, meta["folds"], strict=True):
            row = df.iloc[order.index(by_id[id(f.point)])]
            d.update(point=int(row["point"]), Lc=float(row["Lc"]), Sc=float(row["Sc"]),
                     Wc=float(row["Wc"]), C_xy=float(row["C_xy"]), C_xz=float(row["C_xz"]))
        table = pa.Table.from_pandas(df, preserve_index=False)
        table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                               b"capscale": json.dumps(meta).encode()})
        pq.write_table(table, folder / "branch.parquet")
        (folder / "folds.json").write_text(json.dumps(meta["folds"], indent=1))
        df.attrs.update(meta)
        return df


# ----------------------------------------------------------------------------
WITNESSES = ("dense", "eigen")


def fold_witness(prob: Problem, x, Ca: float, how: str = "eigen") -> float:
    """How nearly singular the kinematic Jacobian J = d(u + m n)/dx (volume
    held, stability.py) is at the steady shape x: its smallest singular value
    (``"dense"``: from J column by column, for low orders) or the modulus of
    its eigenvalue nearest 0 (``"eigen"``: shift-invert Arnoldi, matrix-free;
    an upper bound of the smallest singular value).  Both vanish at a fold,
    where a real eigenvalue of J crosses 0.  Units Gs/(mu a)."""
    from .stability import dense_jacobian, leading_modes

    if how not in WITNESSES:
        raise ValueError(f"fold witness must be one of {', '.join(WITNESSES)}, got {how!r}")
    p = prob.with_(Ca=Ca)
    if how == "dense":
        return float(sla.svdvals(dense_jacobian(p, np.asarray(x, float))).min())
    r = leading_modes(np.asarray(x, float), k=1, sigma=0.0, prob=p)
    return float(abs(r.eigenvalues[0]))


def hermite_extremum(s0, f0, g0, s1, f1, g1) -> tuple[float, float]:
    """(s*, f*) of the extremum inside [s0, s1] of the cubic Hermite
    interpolant with values f and slopes g at the ends (g0, g1 of opposite
    signs, so that it exists)."""
    h = s1 - s0
    if h == 0.0:
        raise ValueError("hermite_extremum: empty interval")
    # p(t) = f0 + h (g0 t + b t^2 + c t^3), t in [0, 1]
    d = (f1 - f0) / h
    b = 3.0 * d - 2.0 * g0 - g1
    c = g0 + g1 - 2.0 * d
    # p'(t)/h = g0 + 2 b t + 3 c t^2
    if abs(c) < 1e-14 * (abs(b) + abs(g0) + 1e-300):
        roots = [-g0 / (2.0 * b)] if b != 0.0 else []
    else:
        disc = max(b * b - 3.0 * c * g0, 0.0)
        r = math.sqrt(disc)
        roots = [(-b + r) / (3.0 * c), (-b - r) / (3.0 * c)]
    inside = [t for t in roots if -1e-12 <= t <= 1.0 + 1e-12]
    if not inside:   # numerically on an end: take the end with the smaller |slope|
        t = 0.0 if abs(g0) <= abs(g1) else 1.0
    else:
        t = min(inside, key=lambda t: abs(t - g0 / (g0 - g1)))
    t = min(max(t, 0.0), 1.0)
    return s0 + h * t, f0 + h * (g0 * t + b * t * t + c * t ** 3)


def illinois_point(s0, g0, s1, g1, side_kept: int) -> float:
    """Next abscissa of regula falsi on g over [s0, s1] (g0 g1 < 0); the
    Illinois variant halves the weight of an end kept twice in a row
    (``side_kept``: -1 the left end was kept twice, +1 the right, 0 none).
    Clamped to the inner 80 % of the bracket."""
    if side_kept < 0:
        g0 = 0.5 * g0
    elif side_kept > 0:
        g1 = 0.5 * g1
    s = s0 - g0 * (s1 - s0) / (g1 - g0)
    lo, hi = s0 + 0.1 * (s1 - s0), s0 + 0.9 * (s1 - s0)
    return min(max(s, min(lo, hi)), max(lo, hi))


def parabola_extremum(s0, f0, s1, f1, s2, f2) -> tuple[float, float, float]:
    """(s*, f*, c) of the parabola f = f* + c (s - s*)^2 through three points
    of distinct abscissae (c = 0: collinear, no extremum; then s* = s1 and
    f* = f1)."""
    if len({s0, s1, s2}) < 3:
        raise ValueError("parabola_extremum: the abscissae must be distinct")
    d01 = (f1 - f0) / (s1 - s0)
    d12 = (f2 - f1) / (s2 - s1)
    c = (d12 - d01) / (s2 - s0)
    if c == 0.0:
        return s1, f1, 0.0
    # f' = d01 + c (2 s - s0 - s1) vanishes at s*
    s_star = 0.5 * (s0 + s1) - d01 / (2.0 * c)
    return s_star, f1 - c * (s1 - s_star) ** 2, c


def next_parabolic_abscissa(points, i) -> float:
    """Where successive parabolic interpolation evaluates next: ``points`` is
    the sorted list of (s, g) with g to be maximised, i the index of the
    largest g.  The vertex of the parabola through i and its neighbours, or
    a golden-section point of the wider neighbouring interval when the
    vertex falls outside the bracket or within MIN_PARABOLIC_GAP of a
    solved point; the midpoint of the interval next to an end that is best
    (the bracket is not closed yet)."""
    if i == 0:
        return 0.5 * (points[0][0] + points[1][0])
    if i == len(points) - 1:
        return 0.5 * (points[-2][0] + points[-1][0])
    (s0, g0), (s1, g1), (s2, g2) = points[i - 1:i + 2]
    v = parabola_extremum(s0, g0, s1, g1, s2, g2)[0]
    gap = MIN_PARABOLIC_GAP * (s2 - s0)
    if s0 + gap < v < s2 - gap and all(abs(v - s) > gap for s, _ in points):
        return v
    if s2 - s1 >= s1 - s0:
        return s1 + GOLDEN * (s2 - s1)
    return s1 - GOLDEN * (s1 - s0)


# ----------------------------------------------------------------------------
class _Tracer:
    """The state of one tracing: the problem, the corrector options and the
    work counters."""

    def __init__(self, prob: Problem, options: SolverOptions, verbose: bool, counts=None,
                 multiplier_tol: float | None = None, secant: bool = False):
        self.prob = prob
        self.secant = secant         # step directions are chords, no tangent solves
        # the leak bound of the points (a fold location tightens tol, not this)
        self.multiplier_tol = (max(options.tol, options.leak_tol) if multiplier_tol is None
                               else multiplier_tol)
        self.counts = counts         # another tracer that also counts this one's work
        self.opt = options
        self.verbose = verbose
        self.solves = 0
        self.iterations = 0          # Newton iterations of every corrector
        self.linear_iterations = 0   # GMRES iterations, tangents included

    def count(self, newton: int, gmres: int):
        self.iterations += newton
        self.linear_iterations += gmres
        if self.counts is not None:
            self.counts.count(newton, gmres)

    def corrector(self, x0, Ca0, tangent, anchor, m0=0.0) -> ArclengthCorrector:
        return ArclengthCorrector(self.prob, x0, Ca0, tangent, anchor, self.opt, self.verbose, m0)

    def correct(self, base: BranchPoint, sigma: float, tangent=None, guess=None):
        """Solve on the hyperplane <tau, Z - (Z_base + sigma tau)>_W = 0 (tau
        the base's tangent unless given), from the predictor ``guess`` (default
        Z_base + sigma tau), rescaled to the rest volume.  The point's tangent
        is solved for, or with ``secant`` it is the unit chord from the base
        (dCa/ds then the chord's slope).  Returns (point or None, reason)."""
        t0 = time.perf_counter()
        tau = base.tangent if tangent is None else tangent
        anchor = base.z + sigma * tau
        guess = anchor if guess is None else guess
        nf = anchor.size - 2
        x_hat = np.zeros(self.prob.mesh.n_nodes * 3)
        x_hat[self.prob.mesh.free.ravel()] = guess[:nf]
        x_hat = x_hat.reshape(-1, 3)
        vol = area_volume(self.prob.mesh, x_hat)[1]
        if np.isfinite(vol) and vol > 0:
            x_hat = x_hat * (V0 / vol) ** (1.0 / 3.0)
        Ca_hat = float(guess[-1])
        if not (np.isfinite(Ca_hat) and Ca_hat > 0):
            return None, f"predictor left Ca > 0 (Ca = {Ca_hat:.4g})"
        start = (x_hat, Ca_hat, base.m if guess is anchor else float(guess[nf]))
        newton = gmres = 0
        for _ in range(2):
            # the second pass starts from the first's solution with the quadrature
            # plan made there: a plan frozen at the predictor changes the discrete
            # operator by the quadrature error (measured at order 6, neo-Hookean
            # near its fold: max|R| 5e-4 with the solution's own plan, Ca off by 6e-5)
            c = self.corrector(*start[:2], tau, anchor, m0=start[2])
            c.multiplier_tol = self.multiplier_tol
            res = c.run()
            self.solves += 1
            self.count(res.iterations, res.linear_iterations)
            newton, gmres = newton + res.iterations, gmres + res.linear_iterations
            if not res.converged:
                return None, res.reason
            start = (c.unpack(c.z)[0], float(c.z[-1]), float(c.z[nf]))
        z = c.z
        W = c.W
        chord = math.sqrt((z - base.z) @ (W * (z - base.z)))
        if self.secant:
            n_lin = 0
            t = (z - base.z) * (math.copysign(1.0, sigma) / chord) if chord > 0 else tau
        else:
            t, n_lin = c.tangent_at(z, tau)
            self.count(0, n_lin)
        turn = math.acos(min(1.0, max(-1.0, float(t @ (W * tau)))))
        if turn > MAX_TURN:
            return None, f"the tangent turned by {math.degrees(turn):.0f} degrees"
        pt = BranchPoint(Ca=float(z[-1]), s=base.s + math.copysign(chord, sigma),
                         dCa_ds=float(t[-1]), x=c.unpack(z)[0], m=float(z[nf]),
                         residual=res.residual, volume_error=res.volume_error,
                         iterations=newton, linear_iterations=gmres + n_lin,
                         wall_time=time.perf_counter() - t0, z=z, tangent=t)
        return pt, "converged"


def start_point(prob: Problem, x, Ca: float, direction: float, options: SolverOptions,
                m: float = 0.0, verbose: bool = False, exact: bool = True) -> BranchPoint:
    """The branch point of a steady state (x at Ca): its tangent (``exact``:
    with the residual's rule; else the cheap rule) oriented towards
    increasing Ca (``direction`` > 0) or decreasing."""
    t0 = time.perf_counter()
    c = ArclengthCorrector(prob, x, Ca, None, None, options, verbose, m)
    z = c.pack(np.asarray(x, dtype=float), m)
    t, n_lin = c.tangent_at(z, math.copysign(1.0, direction) * c.tangent, exact=exact)
    R, info = c.residual(z, c.p.plan(c.unpack(z)[0]), matrix=False)
    umax = float(np.abs(info["u"] + m * info["nu"]).max()) / max(Ca, 1e-12)
    return BranchPoint(Ca=float(Ca), s=0.0, dCa_ds=float(t[-1]), x=np.asarray(x, dtype=float),
                       m=float(m), residual=umax, volume_error=abs(info["vol"] - V0) / V0,
                       iterations=0, linear_iterations=n_lin,
                       wall_time=time.perf_counter() - t0, z=z, tangent=t)


def locate_fold(tracer: _Tracer, a: BranchPoint, b: BranchPoint, rtol: float = 1e-5,
                max_iterations: int = FOLD_ITERATIONS) -> Fold:
    """The fold between the branch points a and b (dCa/ds of opposite signs):
    regula falsi (Illinois) on dCa/dsigma along sigma = <tau_a, Z - Z_a>_W,
    each new point solved on the hyperplane sigma = const; Ca* from the cubic
    Hermite interpolant over the bracket, until it changes by <= rtol Ca*."""
    kind = "maximum" if a.dCa_ds > 0 else "minimum"
    tracer = _Tracer(tracer.prob, replace(tracer.opt, tol=min(tracer.opt.tol, FOLD_TOL)),
                     tracer.verbose, counts=tracer, multiplier_tol=tracer.multiplier_tol)
    # the ends, solved again at the tight tolerance (in place on their own
    # hyperplanes, the quadrature plan made at their shapes: a plan frozen
    # elsewhere moves Ca by the quadrature error, ~1e-4 at order 6)
    ends = []
    for p in (a, b):
        q, why = tracer.correct(p, 0.0)
        ends.append(p if q is None else q)
    if ends[0].dCa_ds * ends[1].dCa_ds < 0:
        a, b = ends
    W = arc_weights(a.z.size - 2)
    tau = a.tangent

    def abscissa(p):
        return float((p.z - a.z) @ (W * tau))

    def slope(p):   # dCa/dsigma = (dCa/ds)/(dsigma/ds)
        return p.dCa_ds / float(p.tangent @ (W * tau))

    lo, hi = (0.0, a), (abscissa(b), b)
    g_lo, g_hi = slope(a), slope(b)
    est = hermite_extremum(lo[0], a.Ca, g_lo, hi[0], b.Ca, g_hi)[1]
    change, kept, last_side, solves = math.inf, 0, 0, 2
    best = a if abs(a.dCa_ds) < abs(b.dCa_ds) else b
    for _ in range(max_iterations):
        sigma = illinois_point(lo[0], g_lo, hi[0], g_hi, kept)
        pt, why = tracer.correct(a, sigma)
        solves += 1
        if pt is None:
            if tracer.verbose:
                print(f"  fold location: solve at sigma = {sigma:.4g} failed ({why})")
            break
        g = slope(pt)
        side = -1 if g * g_lo > 0 else 1       # which end the new point replaces
        if side < 0:
            lo, g_lo = (sigma, pt), g
        else:
            hi, g_hi = (sigma, pt), g
        kept = (-side if side == last_side else 0)   # the other end was kept twice
        last_side = side
        new = hermite_extremum(lo[0], lo[1].Ca, g_lo, hi[0], hi[1].Ca, g_hi)[1]
        change = abs(new - est)
        est = new
        if abs(pt.dCa_ds) < abs(best.dCa_ds):
            best = pt
        if tracer.verbose:
            print(f"  fold location: Ca = {pt.Ca:.8g}, dCa/ds = {pt.dCa_ds:.3e}, "
                  f"Ca* ~ {est:.8g} (change {change:.1e})")
        if change <= rtol * abs(est):
            break
    # the error: the last change of the estimate, or (when larger) how far the
    # point nearest the fold lies from it; a discrete branch is smooth only
    # between changes of the quadrature plan's tiers, which move Ca by the
    # quadrature error (measured at order 6: 1.3e-4)
    err = max(change, abs(est - best.Ca))
    return Fold(Ca=est, Ca_error=err, kind=kind, point=best,
                bracket=((lo[1].Ca, lo[1].dCa_ds), (hi[1].Ca, hi[1].dCa_ds)), solves=solves)


def locate_fold_secant(tracer: _Tracer, a: BranchPoint | None, b: BranchPoint,
                       c: BranchPoint, rtol: float = 1e-5,
                       max_iterations: int = FOLD_ITERATIONS) -> Fold:
    """The fold at or near b, whose Ca is extreme among its neighbours a and c
    on the branch (a None: b is the start, whose tangent points towards the
    extremum).  Along sigma = <d, Z - Z_a>_W, d the unit chord from a to c,
    Ca(sigma) is maximised (or minimised) by successive parabolic
    interpolation, each point solved on the hyperplane sigma = const from a
    quadratic predictor.  Ca* is the vertex of the parabola through the best
    point and its neighbours, found when it changes by <= rtol Ca* and lies
    within rtol Ca* of the best solved Ca."""
    first = b if a is None else a
    kind = "maximum" if b.dCa_ds > 0 else "minimum"
    sign = 1.0 if kind == "maximum" else -1.0
    tracer = _Tracer(tracer.prob, replace(tracer.opt, tol=min(tracer.opt.tol, FOLD_TOL)),
                     tracer.verbose, counts=tracer, multiplier_tol=tracer.multiplier_tol,
                     secant=True)
    W = arc_weights(c.z.size - 2)
    d = c.z - first.z
    length = math.sqrt(d @ (W * d))
    d = d / length
    base = replace(first, tangent=d)
    ends = [(0.0, first), (length, c)] if a is None else [
        (0.0, a), (float((b.z - a.z) @ (W * d)), b), (length, c)]

    def s_of(sigma):   # arclength of a new point: sigma mapped onto [s_first, s_c]
        return first.s + sigma / length * (c.s - first.s)

    def guess_at(sigma, pts):   # quadratic interpolation of Z in sigma, nearest points
        near = sorted(pts, key=lambda q: abs(q[0] - sigma))[:3]
        z = np.zeros_like(first.z)
        for j, (sj, pj) in enumerate(near):
            w = 1.0
            for k, (sk, _) in enumerate(near):
                if k != j:
                    w *= (sigma - sk) / (sj - sk)
            z += w * pj.z
        return z

    # the bracket, solved again at the tight tolerance on this family of hyperplanes
    pts, solves = [], 0
    for sigma, p in ends:
        q, _ = tracer.correct(base, sigma, guess=p.z)
        solves += 1
        pts.append((sigma, replace(q, s=s_of(sigma)) if q is not None else p))
    est, change = math.nan, math.inf
    for _ in range(max_iterations):
        pts.sort(key=lambda q: q[0])
        g = [(sigma, sign * p.Ca) for sigma, p in pts]
        i = max(range(len(g)), key=lambda k: g[k][1])
        if 0 < i < len(g) - 1:
            new = sign * parabola_extremum(*g[i - 1], *g[i], *g[i + 1])[1]
            change = abs(new - est) if np.isfinite(est) else math.inf
            est = new
            if max(change, abs(est - pts[i][1].Ca)) <= rtol * abs(est):
                break
        sigma = next_parabolic_abscissa(g, i)
        pt, why = tracer.correct(base, sigma, guess=guess_at(sigma, pts))
        solves += 1
        if pt is None:
            if tracer.verbose:
                print(f"  fold location: solve at sigma = {sigma:.4g} failed ({why})")
            break
        pts.append((sigma, replace(pt, s=s_of(sigma))))
        if tracer.verbose:
            print(f"  fold location: sigma = {sigma:.5g}, Ca = {pt.Ca:.8g}, Ca* ~ {est:.8g}")
    pts.sort(key=lambda q: q[0])
    g = [(sigma, sign * p.Ca) for sigma, p in pts]
    i = max(range(len(g)), key=lambda k: g[k][1])
    lo, hi = max(i - 1, 0), min(i + 1, len(g) - 1)
    if hi - lo == 2:
        s_star, f_star, curv = parabola_extremum(*g[lo], *g[lo + 1], *g[hi])
        est = sign * f_star

        def slope(sigma):   # dCa/dsigma of the parabola
            return sign * 2.0 * curv * (sigma - s_star)
    else:               # the extremum was never bracketed: an end is best
        est, change = pts[i][1].Ca, abs(pts[hi][1].Ca - pts[lo][1].Ca)

        def slope(sigma):
            return (pts[hi][1].Ca - pts[lo][1].Ca) / (pts[hi][0] - pts[lo][0])
    best = replace(pts[i][1], dCa_ds=slope(pts[i][0]))
    err = max(change, abs(est - best.Ca))
    return Fold(Ca=est, Ca_error=err, kind=kind, point=best,
                bracket=((pts[lo][1].Ca, slope(pts[lo][0])), (pts[hi][1].Ca, slope(pts[hi][0]))),
                solves=solves)


def trace_branch(start: State, Ca_min: float = 0.0, Ca_max: float = math.inf,
                 direction: float = 1.0, ds: float = 0.05, ds_min: float = 1e-4,
                 ds_max: float = 0.5, max_points: int = 40, max_folds: int = 1,
                 after_fold: int = 3, locate: bool = True, fold_rtol: float = 1e-5,
                 options: SolverOptions | None = None, verbose: bool = False,
                 progress: bool = False, stop_at_fold: bool = False,
                 witness: str | None = None, tangents: str = "secant") -> Branch:
    """Trace the branch through the converged ``start`` by pseudo-arclength
    continuation, first towards increasing Ca (``direction`` > 0) or
    decreasing, on the start's mesh and quadrature rule.

    Steps begin at ``ds`` (W-norm: rms shape change plus change of Ca), grow
    by GROW after an easy corrector and shrink after a hard one or a failure,
    within [ds_min, ds_max].  A fold (dCa/ds changes sign) is located to
    ``fold_rtol`` relative in Ca* (``locate``); tracing goes on round it and
    stops ``after_fold`` points after the ``max_folds``-th fold (at once with
    ``stop_at_fold``), when Ca leaves [Ca_min, Ca_max], after ``max_points``
    points, or when the step falls below ds_min.  With ``witness`` ("dense"
    or "eigen", see :func:`fold_witness`) each fold also records how nearly
    singular the Jacobian is at the start, at the two points that bracketed
    the fold and at the point nearest it.  ``tangents`` ("secant" or
    "exact", see the module docstring) decides the step directions and how
    folds are located.
    """
    _check_trace(start, Ca_min, Ca_max, ds, ds_min, ds_max, max_points, witness, tangents)
    opt = options or SolverOptions()
    prob = Problem.make(start.law, start.C, start.Ca, start.resolution, start.quadrature)
    secant = tangents == "secant"
    tracer = _Tracer(prob, opt, verbose, secant=secant)
    branch = Branch(start.law, start.C, start.resolution, start.quadrature, tangents=tangents)
    here = start_point(prob, start.x, start.Ca, direction, opt,
                       m=start.multiplier * max(start.Ca, 1e-12), verbose=verbose,
                       exact=not secant)
    previous = None  # the point before ``here`` (the secant fold location needs it)
    branch.points.append(here)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=max_points, desc="arclength", unit="point", leave=False)
        bar.update(1)
    left = None      # points still to take after the last fold allowed
    try:
        while True:
            if len(branch.points) >= max_points:
                branch.reason = f"{max_points} points"
                break
            if left is not None and left <= 0:
                branch.reason = f"{len(branch.folds)} fold(s) passed"
                break
            pt, why = tracer.correct(here, ds)
            if pt is None:
                ds *= 0.5
                if verbose:
                    print(f" arclength: step failed ({why}); ds -> {ds:.3g}")
                if ds < ds_min:
                    branch.reason = f"step below ds_min at Ca = {here.Ca:.6g} ({why})"
                    break
                continue
            if verbose:
                print(f" arclength: Ca = {pt.Ca:.6g} dCa/ds = {pt.dCa_ds:+.3e} ds = {ds:.3g} "
                      f"newton = {pt.iterations}")
            branch.points.append(pt)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(Ca=f"{pt.Ca:.5g}")
            if left is not None:
                left -= 1
            if np.sign(pt.dCa_ds) != np.sign(here.dCa_ds) and here.dCa_ds != 0.0:
                fold = _fold_at(tracer, previous, here, pt, locate, fold_rtol)
                if witness is not None:
                    for q in (branch.points[0], here, pt, fold.point):
                        fold.witness[q.Ca] = fold_witness(prob, q.x, q.Ca, witness)
                branch.folds.append(fold)
                if fold.point is not pt and fold.point is not here:
                    branch.points.append(fold.point)
                if stop_at_fold:
                    branch.reason = f"fold at Ca = {fold.Ca:.6g}"
                    break
                if len(branch.folds) >= max_folds:
                    left = after_fold
            previous, here = here, pt
            if not Ca_min <= pt.Ca <= Ca_max:
                branch.reason = f"Ca = {pt.Ca:.6g} outside [{Ca_min:g}, {Ca_max:g}]"
                break
            ds = max(_next_step(ds, pt, ds_max), ds_min)
    finally:
        if bar is not None:
            bar.close()
    return branch


def _check_tangents(tangents: str) -> None:
    if tangents not in TANGENTS:
        raise ValueError(f"tangents must be one of {', '.join(TANGENTS)}, got {tangents!r}")


def _check_trace(start, Ca_min, Ca_max, ds, ds_min, ds_max, max_points, witness, tangents):
    _check_tangents(tangents)
    if witness is not None and witness not in WITNESSES:
        raise ValueError(f"witness must be None or one of {', '.join(WITNESSES)}, got "
                         f"{witness!r}")
    if not start.converged:
        raise ValueError("trace_branch needs a converged start state: " + start.reason)
    for name, v in (("ds", ds), ("ds_min", ds_min), ("ds_max", ds_max)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number, got {v!r}")
    if not ds_min <= ds <= ds_max:
        raise ValueError(f"need ds_min <= ds <= ds_max, got {ds_min}, {ds}, {ds_max}")
    if not (isinstance(max_points, (int, np.integer)) and max_points >= 1):
        raise ValueError(f"max_points must be a positive integer, got {max_points!r}")
    if not (np.isfinite(Ca_min) and Ca_min >= 0 and Ca_max > Ca_min):
        raise ValueError(f"need 0 <= Ca_min < Ca_max, got {Ca_min}, {Ca_max}")


def _fold_at(tracer: _Tracer, previous, here: BranchPoint, pt: BranchPoint, locate: bool,
             rtol: float = 1e-5) -> Fold:
    """The fold detected between ``here`` and ``pt`` (``previous`` the point
    before ``here``): located as the tracer's directions allow, or only
    bracketed."""
    if not locate:
        return _bracketed_fold(here, pt)
    if tracer.secant:
        return locate_fold_secant(tracer, previous, here, pt, rtol)
    return locate_fold(tracer, here, pt, rtol)


def _bracketed_fold(a: BranchPoint, b: BranchPoint) -> Fold:
    """A fold known only by its bracketing points (not located)."""
    top = a.dCa_ds > 0
    nearer = a if (a.Ca >= b.Ca) == top else b
    return Fold(Ca=nearer.Ca, Ca_error=abs(b.Ca - a.Ca),
                kind="maximum" if top else "minimum", point=nearer,
                bracket=((a.Ca, a.dCa_ds), (b.Ca, b.dCa_ds)), solves=0)


def _next_step(ds: float, pt: BranchPoint, ds_max: float) -> float:
    """Grow the step after an easy corrector, shrink it after a hard one."""
    if pt.iterations <= EASY_NEWTON:
        return min(GROW * ds, ds_max)
    if pt.iterations >= HARD_NEWTON:
        return SHRINK * ds
    return ds


def continue_to(prob: Problem, x0, Ca0: float, target: float, options: SolverOptions,
                verbose: bool = False, m0: float = 0.0, ds_max: float = 0.5,
                ds_min: float = 1e-4, max_solves: int = 200,
                tangents: str = "secant") -> SolveResult:
    """From the steady x0 at Ca0 to the steady state at ``target`` along
    the branch, by pseudo-arclength steps (the last one a Newton solve at
    Ca = target from the tangent predictor).  When the branch turns back
    first, the fold is located and the result fails with its Ca* (the
    state returned is the one nearest the fold).  The result counts the
    work of every solve.  ``tangents`` as for :func:`trace_branch`."""
    _check_tangents(tangents)
    direction = math.copysign(1.0, target - Ca0)
    secant = tangents == "secant"
    tracer = _Tracer(prob, options, verbose, secant=secant)
    here = start_point(prob, x0, Ca0, direction, options, m=m0, verbose=verbose,
                       exact=not secant)
    previous = None
    tracer.linear_iterations += here.linear_iterations

    def result(pt, converged, reason):
        return SolveResult(pt.x, pt.m, converged, reason, pt.residual, pt.volume_error,
                           tracer.iterations, tracer.linear_iterations)

    def distance(pt):   # W-arclength predicted to the target
        return abs(target - pt.Ca) / max(abs(pt.dCa_ds), 1e-12)

    ds = min(distance(here), ds_max)
    why = ""
    for _ in range(max_solves):
        if direction * here.dCa_ds > 0 and distance(here) <= ds * (1 + 1e-9):
            # the target is within this step: a Newton solve at Ca = target
            t = here.tangent
            guess = here.x.copy()
            guess.ravel()[prob.mesh.free.ravel()] += (target - here.Ca) / t[-1] * t[:-2]
            vol = area_volume(prob.mesh, guess)[1]
            if np.isfinite(vol) and vol > 0:
                guess = guess * (V0 / vol) ** (1.0 / 3.0)
            res = Newton(prob.with_(Ca=target), guess, options, verbose).run()
            tracer.iterations += res.iterations
            tracer.linear_iterations += res.linear_iterations
            if res.converged:
                return replace(res, iterations=tracer.iterations,
                               linear_iterations=tracer.linear_iterations)
            ds, why = 0.5 * ds, res.reason
        else:
            pt, why = tracer.correct(here, ds)
            if pt is None:
                ds *= 0.5
            elif np.sign(pt.dCa_ds) != np.sign(here.dCa_ds):
                fold = _fold_at(tracer, previous, here, pt, True)
                return result(fold.point, False,
                              f"fold at Ca* = {fold.Ca:.6g} (+- {fold.Ca_error:.1e}): the "
                              f"branch turns back before Ca = {target:g}")
            else:
                previous, here = here, pt
                ds = _next_step(ds, pt, ds_max)
                continue
        if ds < ds_min:
            return result(here, False, f"{why} (arclength continuation stalled at Ca = "
                                       f"{here.Ca:.6g}; target {target:g})")
    return result(here, False, f"arclength continuation exceeded {max_solves} solves "
                               f"(at Ca = {here.Ca:.6g})")
