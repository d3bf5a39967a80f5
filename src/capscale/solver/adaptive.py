"""Tip layers chosen from the state: the discretisation follows the pointed edges.

The edge curvatures at the +-x tips grow from O(1) at small Ca to 10^3-10^4
(units 1/a) at the ends of the branches.  A fixed mesh fine enough for the
sharpest tip is wasteful at low Ca, and there its tiny tip elements make the
point curvature sensitive to the quadrature (measured: C = 1, Ca = 1, four
rings give C_xz 1 % low, one or two rings agree with the uniform meshes).  A
:class:`TipPolicy` therefore picks the number of rings of
:func:`~capscale.solver.geometry.tip_layers` from the tip curvature: the
fewest rings whose tip element, in reference arc length, is at most
``resolve`` / curvature.  :func:`solve_adaptive` applies it before a solve
(from the starting state, extrapolated to the target Ca) and after it (from
the converged state), re-solving on more rings when the tip outgrew its
mesh.

On two or more rings the polar quadrature needs more points than its default
(order + 5): measured on C = 5, Ca = 4.5 with four rings at order 10, the
single-layer velocity is off by up to 4.7e-3 (median 1.1e-4) of G a at the
default q = 15 and Lc by 5e-5 relative; the rules with q >= 25 give Lc within
1e-5 of each other and C_xy within 0.05 %.  The policy therefore raises q to ``q_layered`` there.

Flat (lamellar) capsules have a second sharp edge: the rim in the y = 0
plane, whose curvature C_yz (x = 0 section at the front point) reaches 22-53
for C <= 0.1.  The policy can grade strips towards it as well, a fixed number
or chosen from C_yz like the rings from the tip (``rim_resolve``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .geometry import OctantMesh, Resolution
from .numerics import policy_default
from .quadrature import PROJECTIONS

# the discretisation of solve(), the CLI and sweeps unless told otherwise (since 0.2.0)
DEFAULT_RESOLUTION = "auto"

@dataclass(frozen=True)
class TipPolicy:
    """Order, polar remap and ring ratio of the layered mesh, and the rule
    for its number of rings: tip element size (reference arc length, about
    (pi/4) ratio^layers / tip near the pole) <= resolve / curvature.

    ``rim`` strips graded towards the y = 0 rim of flat capsules
    (:func:`~capscale.solver.geometry.rim_strips`): a fixed number, or with
    ``rim_resolve`` > 0 the most that the rim rule may choose, the fewest r
    with rim_ratio^r |C_yz| <= rim_resolve.  Two or more strips get the polar
    order ``q_rim`` (their thin elements need it: measured in
    data/mesh_options.parquet).

    ``aniso_layered`` and ``near_layered`` (0: the rule's own) set the polar
    rule's anisotropic pieces and the near band on two or more rings,
    ``subdivide_layered`` (0: off) the subdivided Gauss rule of the near-polar
    pairs there (the rule's ``subdivide``, solver/subdivided.py), and
    ``projection`` the closest-point routine of every mesh's plan
    (solver/quadrature.py).  Measured (experiments/near_field_subdivided.py,
    README): with ``subdivide_layered=1.5`` the near-polar pairs of a
    four-ring mesh cost 0.4-0.6 of the polar rule's time at the same accuracy,
    whereas on a mesh without rings, where the polar order is the mesh's own,
    the subdivided rule costs twice the polar rule's.  Their defaults are the
    numerics of the dataset; measured on the long ends (studies/quadrature_study.py): with
    ``aniso_layered=2``, ``near_layered=1`` and the active-set projection the
    largest nodal single-layer error at C = 1, Ca = 6 falls from 6.5e-4 to
    about 1e-5 G a.  The defaults of the five fields that differ between
    numerics sets (rim, rim_resolve, aniso_layered, near_layered, projection)
    come from ``$CAPSCALE_NUMERICS`` (solver/numerics.py).

    ``refine_start`` = 1: a step up in Ca whose target needs more rings or
    strips than its start has first re-solves the start, at its own Ca, on
    the finer mesh, and then steps on that mesh (0, the default: it steps
    from the start resampled onto the finer mesh).  Measured on C = 0.5 at
    Ca = 9: the start refined to five rings and a strip converges in 5 Newton
    steps, whereas the step to 9.25 on the resampled start stagnates at
    2e-3 (its tip elements, 9e-7 a across, start far from equilibrium).  The
    five rings there were asked for by the node curvature's noise (below).

    ``curvature``: how the rule measures the tip curvature, "node" (the
    default: the second derivative at the tip node) or "fit" (the even fit of
    analysis.measure.edge_curvature, the dataset's C_xy and C_xz).  The node
    value of the blunter section is grid-scale noise when the rings are graded
    for the sharper one: measured on C = 0.5 (four rings), the node C_xz is
    92, -1508 and 6574 at Ca = 8.5, 8.75 and 9 where the fit gives 116.5,
    119.5 and 129.6 (C_xy 1087 ... 1164, node and fit alike), so "node" asks
    for a fifth ring at Ca = 9 and extrapolates six for 9.25, where the fit
    needs four."""

    order: int = 10
    tip: float = 4.0
    ratio: float = 0.2
    resolve: float = 1.0
    max_layers: int = 8
    q_layered: int = 25
    rim: int = policy_default("rim", 0)
    rim_ratio: float = 0.25
    rim_resolve: float = policy_default("rim_resolve", 0.0)
    q_rim: int = 25
    aniso_rim: float = 4.0
    aniso_layered: float = policy_default("aniso_layered", 0.0)
    near_layered: float = policy_default("near_layered", 0.0)
    projection: str = policy_default("projection", "gauss-newton")
    subdivide_layered: float = policy_default("subdivide_layered", 0.0)
    refine_start: int = 0
    curvature: str = "node"

    def __post_init__(self):
        # validates the fields
        Resolution(self.order, 1, self.tip, 1.0, 1, self.ratio, self.rim, self.rim_ratio)
        if not (np.isfinite(self.resolve) and 0.01 <= self.resolve <= 100.0):
            raise ValueError(f"tip policy resolve must be in [0.01, 100], got {self.resolve!r}")
        if not (isinstance(self.max_layers, (int, np.integer)) and 0 <= self.max_layers <= 8):
            raise ValueError(f"tip policy max_layers must be in [0, 8], got {self.max_layers!r}")
        if not (isinstance(self.q_layered, (int, np.integer)) and 2 <= self.q_layered <= 80):
            raise ValueError(f"tip policy q_layered must be in [2, 80], got {self.q_layered!r}")
        if not (isinstance(self.q_rim, (int, np.integer)) and 2 <= self.q_rim <= 80):
            raise ValueError(f"tip policy q_rim must be in [2, 80], got {self.q_rim!r}")
        for name in ("aniso_rim", "aniso_layered"):
            a = getattr(self, name)
            if not (np.isfinite(a) and (a == 0.0 or 1.0 < a <= 10.0)):
                raise ValueError(f"tip policy {name} must be 0 (off) or in (1, 10], got {a!r}")
        if not (np.isfinite(self.near_layered) and (self.near_layered == 0.0
                                                    or 0.2 <= self.near_layered <= 2.0)):
            raise ValueError(f"tip policy near_layered must be 0 (the rule's own) or in "
                             f"[0.2, 2] element diameters, got {self.near_layered!r}")
        e = self.subdivide_layered
        if not (np.isfinite(e) and (e == 0.0 or 1.0 <= e <= 4.0)):
            raise ValueError(f"tip policy subdivide_layered must be 0 (off) or in [1, 4], "
                             f"got {e!r}")
        if self.projection not in PROJECTIONS:
            raise ValueError(f"tip policy projection must be one of {PROJECTIONS}, got "
                             f"{self.projection!r}")
        if self.curvature not in CURVATURE_MEASURES:
            raise ValueError(f"tip policy curvature must be one of {CURVATURE_MEASURES}, got "
                             f"{self.curvature!r}")
        if self.refine_start not in (0, 1):
            raise ValueError(f"tip policy refine_start must be 0 or 1, got {self.refine_start!r}")
        if not (np.isfinite(self.rim_resolve) and 0.0 <= self.rim_resolve <= 1e3):
            raise ValueError(f"tip policy rim_resolve must be in [0, 1000], got "
                             f"{self.rim_resolve!r}")

    def tip_size(self, layers: int) -> float:
        """Reference arc length of the tip element with ``layers`` rings."""
        return 0.25 * math.pi * self.ratio ** layers / self.tip

    def layers_for(self, curvature: float) -> int:
        """The fewest rings that resolve a tip of this curvature."""
        c = max(float(curvature), 1e-300)
        for layers in range(self.max_layers + 1):
            if self.tip_size(layers) * c <= self.resolve:
                return layers
        return self.max_layers

    @property
    def adaptive_rim(self) -> bool:
        """Are the rim strips chosen from the rim curvature (else fixed at ``rim``)?"""
        return self.rim_resolve > 0.0

    def strips_for(self, rim_curvature: float) -> int:
        """The rim strips for a rim of this curvature: ``rim`` when fixed; when
        adaptive the fewest r <= rim with rim_ratio^r * curvature <= rim_resolve."""
        if not self.adaptive_rim:
            return self.rim
        for r in range(self.rim + 1):
            if self.rim_ratio ** r * abs(float(rim_curvature)) <= self.rim_resolve:
                return r
        return self.rim

    def resolution(self, layers: int, strips: int | None = None) -> Resolution:
        """The mesh of ``layers`` rings and ``strips`` rim strips (default:
        the fixed ``rim``, or none when the strips are adaptive)."""
        if strips is None:
            strips = 0 if self.adaptive_rim else self.rim
        if layers == 0 and not strips:
            return Resolution(self.order, 1, self.tip)
        return Resolution(self.order, 1, self.tip, 1.0, int(layers), self.ratio, int(strips),
                          self.rim_ratio)

    def quadrature(self, layers: int, user: dict | None = None, strips: int = 0) -> dict | None:
        """The single-layer rule overrides for a mesh of ``layers`` rings and
        ``strips`` rim strips (the caller's own overrides win)."""
        rule = {}
        if strips >= 2:
            rule = dict(q=max(self.q_rim, self.q_layered))
            if self.aniso_rim:
                rule["aniso"] = float(self.aniso_rim)
        elif layers >= 2:
            rule = dict(q=self.q_layered)
            if self.aniso_layered:
                rule["aniso"] = float(self.aniso_layered)
        if (layers >= 2 or strips >= 2) and self.near_layered:
            rule["near"] = float(self.near_layered)
        if (layers >= 2 or strips >= 2) and self.subdivide_layered:
            rule["subdivide"] = float(self.subdivide_layered)
        if self.projection != PROJECTIONS[0]:
            rule["projection"] = self.projection
        rule.update(user or {})
        return rule or None

    def resolution_for(self, curvature: float) -> Resolution:
        return self.resolution(self.layers_for(curvature))

    def admits(self, res: Resolution) -> bool:
        """Is ``res`` one of this policy's meshes?"""
        strips = range(self.rim + 1) if self.adaptive_rim else (self.rim,)
        return res.rim in strips and res == self.resolution(res.layers, res.rim)

    def as_dict(self) -> dict:
        return dict(order=self.order, tip=self.tip, ratio=self.ratio, resolve=self.resolve,
                    max_layers=self.max_layers, q_layered=self.q_layered, rim=self.rim,
                    rim_ratio=self.rim_ratio, rim_resolve=self.rim_resolve, q_rim=self.q_rim,
                    aniso_rim=self.aniso_rim, aniso_layered=self.aniso_layered,
                    near_layered=self.near_layered, projection=self.projection,
                    subdivide_layered=self.subdivide_layered,
                    refine_start=self.refine_start, curvature=self.curvature)

    def tip_curvature(self, mesh: OctantMesh, x: np.ndarray) -> float:
        """The tip curvature the ring rule reads, measured as ``curvature`` says."""
        return tip_curvature(mesh, x, self.curvature)

    @classmethod
    def parse(cls, value) -> "TipPolicy":
        """A policy from itself, ``"auto"`` (the defaults),
        ``"auto:order[,resolve[,q_layered]]"``, the same with ``field=value``
        entries for any field after the positional ones (``"auto:10,rim=2"``),
        or a dict of its fields."""
        if isinstance(value, TipPolicy):
            return value
        if isinstance(value, dict):
            bad = set(value) - set(cls.__dataclass_fields__)
            if bad:
                raise ValueError(f"unknown tip policy keys {sorted(bad)}; allowed: "
                                 f"{tuple(cls.__dataclass_fields__)}")
            return cls(**value)
        if isinstance(value, str) and value.startswith("auto"):
            rest = value[4:].lstrip(":")
            if not rest:
                return cls()
            try:
                parts = [p.strip() for p in rest.split(",")]
                pos = [p for p in parts if "=" not in p]
                named = [p.split("=", 1) for p in parts if "=" in p]
                if len(pos) > 3 or parts[:len(pos)] != pos:
                    raise ValueError
                kw = dict(zip(("order", "resolve", "q_layered")[:len(pos)], pos, strict=True))
                for name, text in named:
                    if name not in cls.__dataclass_fields__ or name in kw:
                        raise ValueError
                    kw[name] = text
                types = {f: type(getattr(cls, f)) for f in cls.__dataclass_fields__}
                kw = {k: _parse_field(types[k], v) for k, v in kw.items()}
                return cls(**kw)
            except ValueError as exc:
                raise ValueError(f"cannot parse tip policy {value!r} ('auto', "
                                 "'auto:order[,resolve[,q_layered]]' or with field=value "
                                 f"entries, fields {tuple(cls.__dataclass_fields__)})") from exc
        raise ValueError(f"cannot interpret tip policy {value!r}")


def _parse_field(kind, text: str):
    """An int field from an integer literal only, a float field from any
    number, a str field from its text."""
    if kind is str:
        return text
    if kind is int:
        v = float(text)
        if v != int(v):
            raise ValueError(text)
        return int(v)
    return float(text)


def is_policy(value) -> bool:
    return isinstance(value, TipPolicy) or (isinstance(value, str) and value.startswith("auto"))


CURVATURE_MEASURES = ("node", "fit")


def tip_curvature(mesh: OctantMesh, x: np.ndarray, measure: str = "node") -> float:
    """The larger edge curvature at the +x tip, max(|C_xy|, |C_xz|): the node
    values (``measure="node"``) or the even fits of edge_curvature ("fit"; a
    section the fit finds unresolved, NaN, counts with its node value)."""
    from ..analysis.measure import edge_curvature, section_curvature

    tip = mesh.node_of("tip")
    out = 0.0
    for plane in (2, 1):
        c = edge_curvature(mesh, x, tip, plane) if measure == "fit" else np.nan
        out = max(out, abs(c if np.isfinite(c) else section_curvature(mesh, x, tip, plane)))
    return out


def rim_curvature(mesh: OctantMesh, x: np.ndarray) -> float:
    """|C_yz|: the curvature of the x = 0 section at the front point, the
    sharpness of a flat capsule's rim."""
    from ..analysis.measure import section_curvature

    return abs(section_curvature(mesh, x, mesh.node_of("front"), 0))


def predicted_curvature(state, previous, Ca: float, measure: str = "node") -> float:
    """Tip curvature expected at Ca: the state's, extrapolated exponentially
    in Ca through ``previous`` when it is given and the curvature grows (never
    less than the state's own); ``measure`` as for :func:`tip_curvature`."""
    c1 = tip_curvature(state.mesh, state.x, measure)
    if previous is None or previous.Ca == state.Ca:
        return c1
    c0 = tip_curvature(previous.mesh, previous.x, measure)
    if c0 <= 0 or c1 <= c0:
        return c1
    rate = math.log(c1 / c0) / (state.Ca - previous.Ca)
    return c1 * math.exp(max(rate * (Ca - state.Ca), 0.0))


# re-solves on more rings after a solve whose tip outgrew its mesh
MAX_REFINEMENTS = 3
# from the sphere: the first state (at most this Ca) has no rings, the rest of
# the way is walked in Ca steps of at most SPHERE_STEP, each step adapting the
# rings.  An unresolved tip measures too small a curvature (the interpolant
# rounds it off), so the rings must be chosen before the tip sharpens, from a
# resolved neighbour, never from the shape they are meant to resolve.
SPHERE_FIRST_CA = 0.5
SPHERE_STEP = 0.5


def _with_work_of(earlier, st, history: bool = True):
    """The state ``st`` carrying the work (Newton and GMRES iterations, wall
    time and, with ``history``, the residual history) of ``earlier`` too."""
    more = dict(history=list(earlier.history) + list(st.history)) if history else {}
    return replace(st, iterations=earlier.iterations + st.iterations,
                   linear_iterations=earlier.linear_iterations + st.linear_iterations,
                   wall_time=earlier.wall_time + st.wall_time, **more)


def solve_adaptive(solve, law, C, Ca, policy: TipPolicy, initial=None, previous=None,
                   quadrature=None, **kw):
    """``solve`` (steady.solve) on the policy's mesh for this state: rings
    from the starting state's curvature (extrapolated to Ca through
    ``previous``); from the sphere, none up to SPHERE_FIRST_CA and from there
    steps of SPHERE_STEP in Ca; then, while the converged tip needs more
    rings, re-solved from itself on them.  The state records the
    concrete resolution it was solved at, and the work of all its solves."""
    if initial is None and Ca > SPHERE_FIRST_CA:
        st = solve_adaptive(solve, law, C, SPHERE_FIRST_CA, policy, quadrature=quadrature, **kw)
        prev = None
        while st.converged and st.Ca < Ca:
            nxt = min(Ca, st.Ca + SPHERE_STEP)
            step = solve_adaptive(solve, law, C, nxt, policy, initial=st, previous=prev,
                                  quadrature=quadrature, **kw)
            prev, st = st, _with_work_of(st, step, history=False)
        return st
    if initial is not None:
        layers = policy.layers_for(predicted_curvature(initial, previous, Ca, policy.curvature))
        strips = policy.strips_for(rim_curvature(initial.mesh, initial.x))
        if Ca >= initial.Ca and policy.admits(initial.resolution):
            # going up, the tip only sharpens: never fewer rings (nor strips) than the start had
            layers = max(layers, initial.resolution.layers)
            strips = max(strips, initial.resolution.rim)
    else:
        layers, strips = 0, policy.strips_for(0.0)
    res = policy.resolution(layers, strips)
    start = None
    if (policy.refine_start and initial is not None and Ca > initial.Ca
            and policy.admits(initial.resolution) and res != initial.resolution):
        start = solve(law, C, initial.Ca, resolution=res, initial=initial,
                      quadrature=policy.quadrature(layers, quadrature, strips), **kw)
        if start.converged:
            initial = start
        # else: step from the start resampled, as without the option
    st = solve(law, C, Ca, resolution=res, initial=initial, previous=previous,
               quadrature=policy.quadrature(layers, quadrature, strips), **kw)
    if start is not None:   # its work counts, converged or not (a failed one's history does not)
        st = _with_work_of(start, st, history=start.converged)
    for _ in range(MAX_REFINEMENTS):
        if not st.converged:
            break
        need = max(policy.layers_for(policy.tip_curvature(st.mesh, st.x)), st.resolution.layers)
        need_strips = max(policy.strips_for(rim_curvature(st.mesh, st.x)), st.resolution.rim)
        if need == st.resolution.layers and need_strips == st.resolution.rim:
            break
        finer = solve(law, C, Ca, resolution=policy.resolution(need, need_strips), initial=st,
                      quadrature=policy.quadrature(need, quadrature, need_strips), **kw)
        if not finer.converged:
            # keep the coarser converged state (with the failed solve's work), and say
            # why it was not refined
            st = replace(_with_work_of(finer, st, history=False),
                         reason=f"converged; refinement to {need} tip layers and "
                                f"{need_strips} rim strips failed ({finer.reason})")
            break
        st = _with_work_of(st, finer)
    return st
