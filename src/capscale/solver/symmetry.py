"""The whole surface without symmetry, and the symmetry classes of its fields.

The flow and every steady shape are symmetric under the three reflections
x -> -x, y -> -y, z -> -z (the group (Z_2)^3 of eight elements), which is why
the solver discretises one octant.  A perturbation need not be symmetric.
Because the kinematic map commutes with the reflections, its Jacobian at a
steady state splits into eight classes, labelled by the parities
(p_x, p_y, p_z) = (+-1, +-1, +-1): a field v is in a class when, for each
reflection R_c (c = x, y, z), v(R_c X) = p_c R_c v(X) at every material point
X.  The octant solver sees only (+, +, +).  Rigid translations lie in other
classes: along x in (-, +, +) (rate +G: the centroid drifts away from the
stagnation point), along y in (+, -, +) (rate -G) and along z in (+, +, -)
(rate 0).  So do the three rotations of the reference sphere about x, y and z,
in (+, -, -), (-, +, -) and (-, -, +): the material turned on the fixed shape,
with the same shape and tensions in space, is steady too, so they are neutral
(rate 0 up to the discretisation).  A rigid rotation of the shape is not
neutral: the flow does not turn with it.

:func:`whole_surface` unfolds a state onto the closed mesh
(:func:`~capscale.solver.geometry.unfold`, identity images only) and
:func:`parities` measures the class of a nodal field on it.
"""
from __future__ import annotations

import numpy as np

from .geometry import IMAGES, OctantMesh, node_keys, unfold
from .problem import Problem
from .surface import Reference

# the three generating reflections, as diagonals of R_c
REFLECTIONS = np.array([[-1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, -1.0]])
# rigid motions: the class of each translation with its exact rate (units G),
# and the classes of the rotations of the reference sphere about x, y and z (neutral)
TRANSLATIONS = {(-1, 1, 1): 1.0, (1, -1, 1): -1.0, (1, 1, -1): 0.0}
ROTATIONS = ((1, -1, -1), (-1, 1, -1), (-1, -1, 1))
RIGID_TOL = 1e-3


def rigid_kind(parity, rate_G: float, tol: float = RIGID_TOL) -> str:
    """"translation" or "rotation" when a mode of class ``parity`` and growth
    rate ``rate_G`` (units G) is a rigid motion (a translation within ``tol``
    of its exact rate, a rotation within 10 tol of 0), else ""."""
    parity = tuple(int(p) for p in parity)
    if parity in TRANSLATIONS and abs(rate_G - TRANSLATIONS[parity]) < tol:
        return "translation"
    if parity in ROTATIONS and abs(rate_G) < 10 * tol:
        return "rotation"
    return ""


def class_label(parity) -> str:
    """The class (p_x, p_y, p_z) as a string of signs, e.g. "-++"."""
    return "".join("+" if p > 0 else "-" for p in parity)


def whole_surface(state) -> tuple[Problem, np.ndarray, np.ndarray]:
    """(Problem on the closed, unfolded mesh, node positions there, index)
    for a steady ``state``: the same law, C, Ca and quadrature rule, no
    symmetry; ``index[s, i]`` is the node of octant node i in image s."""
    octant = Problem.make(state.law, state.C, state.Ca, state.resolution, state.quadrature)
    full, x, index = unfold(octant.mesh, np.asarray(state.x, dtype=float))
    return Problem(full, Reference.of(full), octant.law, octant.C, octant.Ca,
                   rule=octant.rule), x, index


def unfold_field(v: np.ndarray, index: np.ndarray, n_nodes: int,
                 parity=(1, 1, 1)) -> np.ndarray:
    """An octant nodal field (nn, 3) continued to the closed mesh of
    ``n_nodes`` nodes in the class ``parity``: in image s (reflection R_s) it
    is chi(s) R_s v, chi(s) the product of the parities of the reflected axes."""
    v = np.asarray(v)
    out = np.zeros((n_nodes, 3), dtype=v.dtype)
    p = np.asarray(parity, dtype=float)
    for s, R in enumerate(IMAGES):
        chi = float(np.prod(np.where(R < 0, p, 1.0)))
        out[index[s]] = chi * v * R
    return out


def reflection_permutations(mesh: OctantMesh) -> np.ndarray:
    """(3, nn) int: node ``perm[c, i]`` sits at R_c X_i (reference positions)
    for the reflection R_c of :data:`REFLECTIONS`; the mesh must be closed
    under them (an unfolded mesh)."""
    keys = {tuple(k): i for i, k in enumerate(node_keys(mesh.X))}
    perm = np.empty((3, mesh.n_nodes), dtype=np.int64)
    for c, R in enumerate(REFLECTIONS):
        for i, k in enumerate(node_keys(mesh.X * R)):
            j = keys.get(tuple(k))
            if j is None:
                raise ValueError("the mesh is not closed under the reflections (not unfolded?)")
            perm[c, i] = j
    return perm


def parities(mode: np.ndarray, perm: np.ndarray) -> tuple[tuple[int, int, int], float]:
    """The symmetry class (p_x, p_y, p_z) of a nodal field ``mode`` (nn, 3),
    real or complex, and the largest relative departure from it: 0 for a
    field that lies in one class, up to 1 for a mixture."""
    v = np.asarray(mode)
    nv = np.linalg.norm(v)
    if nv == 0.0:
        raise ValueError("the zero field has no symmetry class")
    signs, worst = [], 0.0
    for c, R in enumerate(REFLECTIONS):
        image = v[perm[c]] * R          # (R_c v)(R_c X): the reflected field
        s = 1 if np.vdot(v, image).real >= 0.0 else -1
        signs.append(s)
        worst = max(worst, float(np.linalg.norm(image - s * v)) / (2.0 * nv))
    return (signs[0], signs[1], signs[2]), worst
