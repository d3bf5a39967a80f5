"""The steady-state problem: mesh, reference metric, law and flow strength,
and the membrane velocity u(x) whose zero is a steady shape.

With lambda = 1 the velocity of the membrane is (eq. 2.1, units a, Gs, mu)

    u(x) = Ca (x, -y, 0) - (1/8pi) A[x] Delta f[x],

A the single-layer operator (stokes.py) and Delta f the membrane load
(eq. 2.3, surface.py).  Steady states do not depend on the viscosity ratio
(no flow inside a steady capsule in this flow, section 2 of the paper), so
lambda = 1 loses nothing.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import OctantMesh, build_mesh
from .laws import check_law
from .quadrature import DEFAULT_RULE, QuadratureRule
from .stokes import plan_single_layer, single_layer_apply
from .surface import Reference, element_geometry, membrane_traction, nodal_normals

V0 = 4.0 * np.pi / 3.0          # volume of the rest sphere (units a^3)
EXTENSION = np.array([1.0, -1.0, 0.0])   # u_inf = G (x, -y, 0)
# smallest admissible ratio of current to reference area element: below it an
# element is taken as folded and the shape rejected
FOLD_AREA_RATIO = 1e-3


@dataclass
class Problem:
    """Everything fixed during a solve: mesh, reference metric, law, Ca and
    the single-layer quadrature rule."""

    mesh: OctantMesh
    ref: Reference
    law: str
    C: float
    Ca: float
    prestretch: float = 1.0
    rule: QuadratureRule = DEFAULT_RULE

    @classmethod
    def make(cls, law, C, Ca, resolution, quadrature=None) -> "Problem":
        """Validated problem; ``quadrature`` a QuadratureRule or its keywords."""
        law, C = check_law(law, C)
        Ca = float(Ca)
        if not np.isfinite(Ca) or Ca < 0:
            raise ValueError(f"capillary number Ca must be finite and >= 0, got {Ca}")
        rule = QuadratureRule.from_dict(quadrature)
        mesh = build_mesh(resolution)
        return cls(mesh, Reference.of(mesh), law, C, Ca, rule=rule)

    @property
    def quadrature(self) -> dict | None:
        """The rule's departures from the default (what a state file records)."""
        return self.rule.overrides()

    def with_(self, Ca=None, prestretch=None, C=None) -> "Problem":
        """The same problem at another Ca or hardness C, or with the membrane's
        reference sphere shrunk by 1/prestretch (an isotropic pre-tension, used
        only as a homotopy to reach tensed states without crossing compressed
        ones)."""
        ps = self.prestretch if prestretch is None else float(prestretch)
        ref = self.ref if ps == self.prestretch else Reference.of(self.mesh, self.mesh.X / ps)
        C = self.C if C is None else check_law(self.law, C)[1]
        return Problem(self.mesh, ref, self.law, C, self.Ca if Ca is None else float(Ca), ps,
                       self.rule)

    def plan(self, x):
        """Quadrature plan of the single layer at the shape x."""
        return plan_single_layer(self.mesh, x, self.rule)

    # -- evaluation -----------------------------------------------------
    def traction(self, x):
        return membrane_traction(self.mesh, self.ref, x, self.law, self.C)

    def velocity(self, x, plan=None, A=None, f=None):
        """Membrane velocity u(x) at every octant node (nn, 3), eq. 2.1
        with lambda = 1; A and f may be passed when already computed."""
        if f is None:
            f = self.traction(x)
        if A is None:
            Af = single_layer_apply(self.mesh, x, f, plan if plan is not None else self.plan(x))
        else:
            Af = (A @ f.ravel()).reshape(-1, 3)
        return self.Ca * x * EXTENSION - Af / (8.0 * np.pi)

    def inadmissible(self, x) -> str | None:
        """Why the shape x cannot be used (NaN, folded element), or None."""
        if not np.all(np.isfinite(x)):
            return "non-finite node positions"
        _, _, _, _, J = element_geometry(self.mesh, x)
        ratio = J / self.ref.sqrtG
        if ratio.min() <= FOLD_AREA_RATIO:
            return f"element folding (min area ratio {ratio.min():.2e})"
        return None


def velocity(law, C, Ca, x, resolution=None, quadrature=None):
    """Membrane velocity of the shape ``x`` (octant nodes) - for checks.

    ``quadrature``: the single-layer rule, as a state file records it
    (``state.quadrature``); the states of the tip policies are solved with
    their own rule, and their velocity is only small with it."""
    prob = Problem.make(law, C, Ca, resolution, quadrature=quadrature)
    return prob.velocity(np.asarray(x, dtype=float))


def steady_residual(state) -> float:
    """max|u/Ca + m n| of a saved state, recomputed from its shape on its own
    mesh and quadrature rule (m its volume multiplier per unit Ca, n the nodal
    normal), with a quadrature plan made at that shape: an independent check
    that a state file is at rest.  It differs from ``state.residual`` by the
    plan's quadrature error, since Newton freezes its plan near convergence
    (e.g. 1.6e-7 recorded, 8.5e-7 recomputed for C = 1, Ca = 0.5 at order 8)."""
    prob = Problem.make(state.law, state.C, state.Ca, state.resolution,
                        quadrature=state.quadrature)
    x = np.asarray(state.x, dtype=float)
    u = prob.velocity(x) / max(prob.Ca, 1e-12)
    nu = nodal_normals(prob.mesh, element_geometry(prob.mesh, x)[3])
    return float(np.abs(u + state.multiplier * nu).max())
