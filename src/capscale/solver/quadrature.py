"""Quadrature rules of the single layer and the plan that applies them.

Every (target node, image octant, element) pair of the single-layer integral
(eq. 2.1) gets one of four rules, decided from the distance d between the
(imaged) target and the element, in units of the element diameter h:

* ``TIER_SINGULAR`` (0): the target is a node of the element: polar (Duffy)
  rule about the target;
* ``TIER_POLAR`` (1): d < ``polar`` h: polar rule about the closest point, with
  a sinh-graded radial variable;
* ``TIER_UPSAMPLED`` (2): d < ``near`` h: tensor Gauss rule of ``q_up`` points
  per direction;
* far (not listed in the plan): the element's own GLL rule.

The polar rule's angular pieces follow the parametric ray length; with
``aniso`` > 1 they also follow the apex metric, so that stretched elements get
angular nodes where the integrand peaks (off by default).  With ``subdivide``
= eta > 0 tier 1 takes instead a Gauss rule of ``q_sub`` points per direction
(default 8) on pieces of the element cut until each lies eta of its diameter
from the target (solver/subdivided.py; off by default).

The distance d, and the apex of the polar rule, come from a closest-point
projection onto the element (solver/projection.py): ``projection`` chooses
the routine ("gauss-newton", the default of numerics 0.2; "active-set",
which finds the true closest point where the former stalls on stretched
elements; or "newton", the active-set routine with exact-Hessian steps, which
finds the same points in a third of the time; one of the last two becomes the
default with the next regeneration of the data).

A ``QuadratureRule`` holds these numbers; a ``SingleLayerPlan`` the pairs
that need the first three tiers, as a float table whose columns are named by
the ``COL_*`` constants below (the numba kernels read it by these names).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

# columns of SingleLayerPlan.rows
COL_TARGET, COL_IMAGE, COL_ELEMENT, COL_XI, COL_ETA, COL_DIST, COL_TIER = range(7)
N_COLS = 7
# tiers (values of the COL_TIER column)
TIER_SINGULAR, TIER_POLAR, TIER_UPSAMPLED = 0, 1, 2
TIER_NAMES = {TIER_SINGULAR: "singular", TIER_POLAR: "near_polar",
              TIER_UPSAMPLED: "upsampled"}
# closest-point routines of the plan (solver/projection.py)
PROJECTIONS = ("gauss-newton", "active-set", "newton")


@dataclass(frozen=True)
class QuadratureRule:
    """Distances (element diameters) and orders of the single-layer rule.

    ``q`` (polar rule, points per direction) defaults to order + 5 of the
    mesh (``n + 4`` with n = order + 1 nodes), ``q_up`` (upsampled Gauss
    rule) to 2n.  ``projection``, ``subdivide`` and ``q_sub``: see the
    module docstring.
    """

    near: float = 0.6
    polar: float = 0.2
    q: int | None = None
    q_up: int | None = None
    aniso: float = 0.0
    projection: str = "gauss-newton"
    subdivide: float = 0.0
    q_sub: int | None = None

    def __post_init__(self):
        for k in ("near", "polar"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and 0.0 <= float(v) <= 2.0):
                raise ValueError(f"quadrature {k} must be in [0, 2] element diameters, got {v!r}")
        for k in ("q", "q_up"):
            v = getattr(self, k)
            if v is not None and not (isinstance(v, (int, np.integer)) and 2 <= int(v) <= 80):
                raise ValueError(f"quadrature {k} must be an integer in [2, 80], got {v!r}")
        if self.polar > self.near:
            raise ValueError("quadrature polar must not exceed near")
        a = self.aniso
        if not (isinstance(a, (int, float)) and (a == 0.0 or 1.0 < float(a) <= 10.0)):
            raise ValueError(f"quadrature aniso must be 0 (off) or in (1, 10], got {a!r}")
        e = self.subdivide
        if not (isinstance(e, (int, float)) and (e == 0.0 or 1.0 <= float(e) <= 4.0)):
            raise ValueError(f"quadrature subdivide must be 0 (the polar rule) or in [1, 4] "
                             f"piece diameters, got {e!r}")
        if self.q_sub is not None and not (isinstance(self.q_sub, (int, np.integer))
                                           and 2 <= int(self.q_sub) <= 30):
            raise ValueError(f"quadrature q_sub must be an integer in [2, 30], got "
                             f"{self.q_sub!r}")
        if self.projection not in PROJECTIONS:
            raise ValueError(f"quadrature projection must be one of {PROJECTIONS}, got "
                             f"{self.projection!r}")

    @classmethod
    def from_dict(cls, d: dict | None) -> "QuadratureRule":
        """A rule from keywords (unknown keys are an error); None: the default."""
        if d is None:
            return cls()
        if isinstance(d, QuadratureRule):
            return d
        bad = set(d) - set(cls.__dataclass_fields__)
        if bad:
            raise ValueError(f"unknown quadrature keys {sorted(bad)}; allowed: "
                             f"{tuple(cls.__dataclass_fields__)}")
        return cls(**d)

    def overrides(self) -> dict | None:
        """The fields that differ from the default rule (None when none do):
        what a state file records."""
        d = {k: v for k, v in asdict(self).items() if v != getattr(DEFAULT_RULE, k)}
        return d or None

    def polar_order(self, n: int) -> int:
        return int(self.q or n + 4)

    def upsampled_order(self, n: int) -> int:
        return int(self.q_up or 2 * n)

    def subdivided_order(self) -> int:
        return int(self.q_sub or 8)


DEFAULT_RULE = QuadratureRule()
# Quadrature of the shape-derivative term dA[v] f in Jacobian products: a
# cheaper version of the residual's rule (polar rule only very close to an
# element, low orders).  It sets only the Newton direction, not the fixed
# point; measured (C = 1, Ca 1 -> 1.25, secant start): GLL-only gives 4 Newton
# steps (linear convergence, factor ~10), this rule 3 at lower cost than both
# GLL-only and the full rule (benchmarks/bench_solver.py).
JACOBIAN_RULE = QuadratureRule(near=0.3, polar=0.05, q=8, q_up=10)


@dataclass
class SingleLayerPlan:
    """The (target, image, element) pairs that need special quadrature for one
    shape, sorted by target, and the rule they were classified with."""

    excl: np.ndarray     # (nt, 8, E) bool: the pair is not integrated by the GLL rule
    rows: np.ndarray     # (m, N_COLS) float table, columns COL_*
    offsets: np.ndarray  # (nt + 1,) CSR offsets of rows by target
    rule: QuadratureRule
    q: int               # polar rule order used
    q_up: int            # upsampled rule order used

    @property
    def n_special(self) -> int:
        return self.rows.shape[0]

    @property
    def tiers(self) -> np.ndarray:
        return self.rows[:, COL_TIER].astype(np.int64)

    def has_tier(self, tier: int) -> bool:
        return bool(np.any(self.rows[:, COL_TIER] == tier))

    def only_tiers(self, keep) -> "SingleLayerPlan":
        """The plan reduced to the pairs of the given tiers; the special pairs
        of the other tiers are then skipped altogether (not integrated): for
        timing the tiers apart, not for computing."""
        rows = np.ascontiguousarray(self.rows[np.isin(self.tiers, list(keep))])
        return SingleLayerPlan(self.excl, rows, target_offsets(rows, self.excl.shape[0]),
                               self.rule, self.q, self.q_up)


def target_offsets(rows: np.ndarray, n_targets: int) -> np.ndarray:
    """CSR offsets of a plan table sorted by target: the pairs of target t
    are rows[offsets[t]:offsets[t + 1]]."""
    counts = np.bincount(rows[:, COL_TARGET].astype(np.int64), minlength=n_targets)
    return np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
