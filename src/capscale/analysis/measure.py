"""Measurements of a steady state on its spectral surface interpolant.

Lengths in units of a, tensions in units of Gs.

* Lc, Sc, Wc: half the maximum extent along x, y, z (fig. 1 caption): the
  coordinate is maximised over the high-order interpolant of every element
  (bounded quasi-Newton from the element's best node), not read off nodes.
* D = (Lc - Sc)/(Lc + Sc), area S_B/S_B0 and volume V/V0 by GLL quadrature.
* Edge curvatures at the tip (fig. 7): C_xy, the curvature of the z = 0 cross
  section, and C_xz, of the y = 0 section (C_yz: the x = 0 section at the
  front point).  Two estimators of the same curvature: ``"node"``, the
  spectral second derivative of the section's element edge at the point (an
  element corner), and ``"fit"``, an even least-squares fit of the section
  over a quarter radius of curvature (:func:`edge_curvature`).  The numerics
  set chooses (solver/numerics.py: "node" on 0.2, "fit" on 0.3).
* Principal tensions (eq. 2.4 / neo-Hookean): tau_L^y, tau_W^y at the top point
  (+y; L along x, W along z), tau_L^z at the front point (+z), and the maximum
  principal tension over the nodes, its location and direction (fig. 6).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize

from ..solver.geometry import OctantMesh, build_mesh
from ..solver.interpolation import element_point
from ..solver.numerics import measure_default
from ..solver.spectral import lagrange_matrix
from ..solver.state import State, StateFileError
from ..solver.surface import Reference, gauss_surface, membrane_state

AXES = "xyz"


class MeasurementError(ValueError):
    """The input cannot be measured (failed solve, NaNs, not a state)."""


def _element_max(mesh: OctantMesh, xe: np.ndarray, axis: int, s0: float, t0: float):
    """Maximise x_axis(xi, eta) on one element (Lagrange interpolant)."""
    D = mesh.D
    c = xe[..., axis]

    def f(p):
        ls = lagrange_matrix(mesh.xi, [p[0]])[0]
        lt = lagrange_matrix(mesh.xi, [p[1]])[0]
        val = ls @ c @ lt
        gs = ls @ (D @ c) @ lt
        gt = ls @ (c @ D.T) @ lt
        return -val, -np.array([gs, gt])

    r = minimize(f, [s0, t0], jac=True, method="L-BFGS-B", bounds=[(-1, 1), (-1, 1)],
                 options=dict(ftol=1e-16, gtol=1e-13, maxiter=200))
    return -r.fun, r.x


def extent(mesh: OctantMesh, x: np.ndarray, axis: int):
    """Maximum of coordinate ``axis`` over the surface interpolant; returns
    (value, point (3,), element, (xi, eta))."""
    xe = mesh.gather(x)
    best = None
    top = x[:, axis].max()
    for e in range(mesh.n_elements):
        c = xe[e, ..., axis]
        k, l = np.unravel_index(np.argmax(c), c.shape)
        if c[k, l] < top - 0.05 * max(abs(top), 1e-12) and best is not None:
            continue
        val, (s, t) = _element_max(mesh, xe[e], axis, mesh.xi[k], mesh.xi[l])
        if best is None or val > best[0]:
            best = (val, e, s, t)
    val, e, s, t = best
    point = element_point(mesh, xe[e], s, t)
    return float(val), point, int(e), (float(s), float(t))


def section_curvature(mesh: OctantMesh, x: np.ndarray, node: int, plane_axis: int) -> float:
    """Line curvature at ``node`` of the cross-section with the plane
    x_plane_axis = 0 (positive where the section is convex)."""
    ed = _section_chain(mesh, node, plane_axis, max_edges=1)[0]
    pts = x[ed]
    D = mesh.D
    d1 = D @ pts
    d2 = D @ d1
    # curvature of a space curve at the first point; sign from the outward side
    cr = np.cross(d1[0], d2[0])
    kappa = np.linalg.norm(cr) / np.linalg.norm(d1[0]) ** 3
    # convex if the curve bends towards the origin (the inside)
    normal_dir = d2[0] - d1[0] * (d1[0] @ d2[0]) / (d1[0] @ d1[0])
    sign = -np.sign(normal_dir @ pts[0]) if np.linalg.norm(normal_dir) > 0 else 1.0
    return float(sign * kappa)


# edge_curvature: half-width of the fitted part of the section, in radii of
# curvature, and the number of even powers fitted (u^0, u^2, ..., u^8).
# Measured on ellipsoids on the order-10 mesh: the truncation of the fit is
# <= 2e-6 with these (5e-5 with four powers on an oblate end, where the
# quarter radius is a third of the semi-axis across; 3e-4 with a half radius)
EDGE_WINDOW = 0.25
EDGE_TERMS = 5
EDGE_METHODS = ("node", "fit")


def _section_chain(mesh: OctantMesh, node: int, plane_axis: int, max_edges: int = 8):
    """The element edges lying in the plane x_plane_axis = 0 that follow one
    another from ``node``, each as node indices in the direction away from it."""
    edges = []
    for e in range(mesh.n_elements):
        c = mesh.conn[e]
        edges += [ed for ed in (c[:, 0], c[:, -1], c[0, :], c[-1, :])
                  if np.all(mesh.fixed[ed, plane_axis])]
    chain, cur, used = [], node, set()
    while len(chain) < max_edges:
        for i, ed in enumerate(edges):
            if i not in used and cur in (ed[0], ed[-1]):
                used.add(i)
                chain.append(ed if ed[0] == cur else ed[::-1])
                cur = chain[-1][-1]
                break
        else:
            break
    if not chain:
        raise MeasurementError(f"no element edge through node {node} in plane "
                               f"{AXES[plane_axis]}=0")
    return chain


def section_axes(x: np.ndarray, node: int, plane_axis: int) -> tuple[int, int]:
    """(the axis the symmetry point ``node`` lies on, the other in-plane axis
    of the section x_plane_axis = 0: the coordinate u across the point)."""
    axis = int(np.argmax(np.abs(x[node])))
    other = 3 - axis - plane_axis
    if other in (axis, plane_axis):
        raise MeasurementError(f"node {node} is not on an axis in plane {AXES[plane_axis]}=0")
    return axis, other


def section_profile(mesh: OctantMesh, x: np.ndarray, node: int, plane_axis: int,
                    samples: int = 60, max_edges: int = 6):
    """Line curvature along the section x_plane_axis = 0 from ``node``, element
    edge by element edge (the spectral derivatives of each edge's interpolant):
    arc length s, curvature, and the arc length at each edge's end."""
    t = np.linspace(-1.0, 1.0, samples)
    L = lagrange_matrix(mesh.xi, t)
    s0, ss, ks, ends = 0.0, [], [], []
    for ed in _section_chain(mesh, node, plane_axis, max_edges):
        d1 = mesh.D @ x[ed]
        d2 = mesh.D @ d1
        a, b = L @ d1, L @ d2
        speed = np.linalg.norm(a, axis=1)
        ks.append(np.linalg.norm(np.cross(a, b), axis=1) / speed**3)
        seg = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
        ss.append(s0 + seg)
        s0 += seg[-1]
        ends.append(s0)
    return np.concatenate(ss), np.concatenate(ks), np.array(ends)


def _section_samples(mesh: OctantMesh, x: np.ndarray, chain, axis: int, other: int,
                     h: float, samples: int):
    """(u, w) on the section chain from its first point out to u = h:
    ``samples`` points per edge, uniform in the edge parameter over the part
    of the edge that reaches h; u = |x_other - x_other(0)| and w the outward
    displacement along ``axis`` (<= 0 on a convex section)."""
    p0 = x[chain[0][0]]
    sign = np.sign(p0[axis])
    probe = np.linspace(-1.0, 1.0, 4 * samples)
    Lp = lagrange_matrix(mesh.xi, probe)
    us, ws = [], []
    for ed in chain:
        up = np.abs(Lp @ x[ed][:, other] - p0[other])
        if up[0] >= h:
            break
        beyond = np.nonzero(up > h)[0]
        t1 = probe[beyond[0]] if len(beyond) else 1.0
        P = lagrange_matrix(mesh.xi, np.linspace(-1.0, t1, samples)) @ x[ed]
        u = np.abs(P[:, other] - p0[other])
        keep = u <= h
        us.append(u[keep])
        ws.append((P[keep, axis] - p0[axis]) * sign)
        if len(beyond):
            break
    return np.concatenate(us), np.concatenate(ws)


def edge_curvature(mesh: OctantMesh, x: np.ndarray, node: int, plane_axis: int,
                   window: float = EDGE_WINDOW, samples: int = 400,
                   terms: int = EDGE_TERMS) -> float:
    """Line curvature at the symmetry point ``node`` (tip or front) of the
    cross-section x_plane_axis = 0, by an even fit (positive where convex).

    The section is symmetric about the point: along the point's own axis n,
    x_n(u) = x_n(0) - C u^2 / 2 + O(u^4), u the other in-plane coordinate.
    x_n(u) is fitted by least squares (weights du) with the even powers
    u^0 ... u^8 to the interpolant sampled along the element edges from the
    point, over 0 <= u <= h with h = ``window`` / |C| (iterated from the node
    value; at most the extent of the edges, up to where u stops growing); C is
    minus twice the u^2 coefficient.  NaN where the section has a corner at
    the point (the interpolant does not resolve the edge there: the fitted
    curvature grows without bound as the window shrinks).

    Why not the node value (:func:`section_curvature`): the second derivative
    at an element corner amplifies the grid-scale error of the node positions
    by about n^4 / h_e^2, and the tip elements are graded for the sharper of
    the two sections, so the other one sees elements far smaller than its
    radius (measured, numerics 0.3: C = 0.5, Ca = 8.5, C_xz 92.2 at the node
    where the curvature is 116.5 from 1/8 of the element on; re-solved finer,
    the node value moves by 3e-3 ... 8e-3 where the fit moves by <= 1.4e-4 on
    the branch states tried, studies/edge_curvature.py)."""
    p0 = x[node]
    axis, other = section_axes(x, node, plane_axis)
    chain = _section_chain(mesh, node, plane_axis)
    # how far u grows along the chain (the section turns back beyond its extremum)
    L = lagrange_matrix(mesh.xi, np.linspace(-1.0, 1.0, samples))
    u_all = np.concatenate([np.abs(L @ x[ed][:, other] - p0[other]) for ed in chain])
    turn = np.nonzero(np.diff(u_all) < -1e-12 * (1.0 + u_all.max()))[0]
    extent = u_all[: turn[0] + 1].max() if len(turn) else u_all.max()
    kappa = section_curvature(mesh, x, node, plane_axis)
    powers = 2 * np.arange(terms)
    jumps = 0
    for _ in range(8):
        h = min(extent, window / max(abs(kappa), 1e-12))
        u, w = _section_samples(mesh, x, chain, axis, other, h, samples)
        if u.size < 2 * terms:
            return float("nan")
        du = np.gradient(u)
        sw = np.sqrt(np.maximum(du, 0.0) + 1e-300)
        c = np.linalg.lstsq(((u / h)[:, None] ** powers) * sw[:, None], w * sw, rcond=None)[0]
        new = -2.0 * c[1] / h ** 2
        # a corner at the point (an unresolved edge): the fitted curvature
        # grows like 1/h as the window shrinks; twice more than 4x in a row
        # (a resolved section converges in two to four rounds, the first of
        # which may correct a node value by 5x)
        jumps = jumps + 1 if abs(new) > 4.0 * abs(kappa) else 0
        if jumps == 2:
            return float("nan")
        done = abs(new - kappa) <= 1e-10 * abs(new) or h == extent
        kappa = new
        if done:
            break
    return float(kappa)


def surface_integrals(mesh: OctantMesh, x: np.ndarray, q: int | None = None):
    """Area and volume of the whole closed surface, integrated over the
    interpolant with a q x q Gauss rule per element (q = 3 n by default), so
    the result does not depend on where the nodes sit."""
    _, X, dA = gauss_surface(mesh, mesh.gather(x), q or max(3 * mesh.n, 30))
    area = 8.0 * float(np.sum(np.linalg.norm(dA, axis=-1)))
    vol = 8.0 / 3.0 * float(np.sum(X * dA))
    return area, vol


@dataclass
class Measurements:
    """One steady state's measured quantities with its provenance."""

    law: str
    C: float
    Ca: float
    order: int
    nsub: int
    tip_factor: float
    layers: int
    ring_ratio: float
    rim: int
    rim_ratio: float
    converged: bool
    residual: float
    volume_error: float
    version: str
    numerics: str            # the numerics set the state was solved on ("": unrecorded)
    newton_iterations: int   # of the solve that made the state (its last continuation step)
    gmres_iterations: int
    wall_time: float         # seconds of that solve
    Lc: float
    Sc: float
    Wc: float
    D: float
    Lc_point: tuple
    Sc_point: tuple
    Wc_point: tuple
    area_ratio: float
    volume_ratio: float
    C_xy: float
    C_xz: float
    C_yz: float           # lateral edge: curvature of the x = 0 section at the front point
    tau_L_y: float
    tau_W_y: float
    tau_L_z: float
    tau_W_z: float
    tau_max: float
    tau_max_point: tuple
    tau_max_direction: tuple
    tau_S_x: float        # at the tip (+x): tension along y (the z = 0 section)
    tau_W_x: float        # at the tip: tension along z (the y = 0 section)
    tau_min: float        # the smallest principal tension on the membrane (< 0: compressed)
    tau_min_point: tuple
    lambda_L_y: float
    lambda_W_y: float

    def to_dict(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = [float(t) for t in v]
        return d

    def to_row(self) -> dict:
        """Flat dict (points and directions split into _x, _y, _z columns)."""
        d = {}
        for k, v in asdict(self).items():
            if isinstance(v, tuple):
                for a, t in zip(AXES, v, strict=True):
                    d[f"{k}_{a}"] = float(t)
            else:
                d[k] = v
        return d


def table(measurements) -> "pandas.DataFrame":  # noqa: F821
    """A tidy pandas table, one row per steady state."""
    import pandas as pd

    return pd.DataFrame([m.to_row() for m in measurements])


def _tension_along(ms: dict, i: int, direction: np.ndarray) -> float:
    """Normal tension t.tau.t at node i along a unit tangent direction."""
    T = ms["tension_tensor"][i]
    return float(direction @ T @ direction)


def measure_shape(mesh: OctantMesh, x: np.ndarray, law: str, C: float,
                  ref: Reference | None = None, edge: str | None = None):
    """Measure a shape given by octant node positions (no provenance).
    ``edge``: the estimator of the edge curvatures, "node" or "fit" (default:
    the numerics set's)."""
    if not np.all(np.isfinite(x)):
        raise MeasurementError("node positions contain NaN or infinity")
    edge = edge or measure_default("edge_curvature", "node")
    if edge not in EDGE_METHODS:
        raise ValueError(f"edge curvature estimator must be one of {EDGE_METHODS}, got {edge!r}")
    curvature = section_curvature if edge == "node" else edge_curvature
    ref = ref or Reference.of(mesh)
    ext = [extent(mesh, x, a) for a in range(3)]
    area, vol = surface_integrals(mesh, x)
    tip, top, front = mesh.node_of("tip"), mesh.node_of("top"), mesh.node_of("front")
    ms = membrane_state(mesh, ref, x, law, C)
    ex, ey, ez = np.eye(3)
    i_max = int(np.argmax(ms["tau1"]))
    i_min = int(np.argmin(ms["tau2"]))
    return dict(
        Lc=ext[0][0], Sc=ext[1][0], Wc=ext[2][0],
        D=(ext[0][0] - ext[1][0]) / (ext[0][0] + ext[1][0]),
        Lc_point=tuple(ext[0][1]), Sc_point=tuple(ext[1][1]), Wc_point=tuple(ext[2][1]),
        area_ratio=area / (4 * np.pi), volume_ratio=vol / (4 * np.pi / 3),
        C_xy=curvature(mesh, x, tip, 2), C_xz=curvature(mesh, x, tip, 1),
        C_yz=curvature(mesh, x, front, 0),
        tau_L_y=_tension_along(ms, top, ex), tau_W_y=_tension_along(ms, top, ez),
        tau_L_z=_tension_along(ms, front, ex),
        tau_W_z=_tension_along(ms, front, ey),
        tau_max=float(ms["tau1"][i_max]), tau_max_point=tuple(x[i_max]),
        tau_max_direction=tuple(ms["e_tau1"][i_max] * np.sign(ms["e_tau1"][i_max][0] or 1.0)),
        tau_S_x=_tension_along(ms, tip, ey), tau_W_x=_tension_along(ms, tip, ez),
        tau_min=float(ms["tau2"][i_min]), tau_min_point=tuple(x[i_min]),
        lambda_L_y=float(ms["l1"][top]), lambda_W_y=float(ms["l2"][top]),
    )


def measure(state) -> Measurements:
    """Measure a converged :class:`State` (or a path to a state file)."""
    if not isinstance(state, State):
        try:
            state = State.load(state)
        except StateFileError as exc:
            raise MeasurementError(str(exc)) from exc
    if not state.converged:
        raise MeasurementError(f"state did not converge ({state.reason}): nothing to measure")
    mesh = build_mesh(state.resolution)
    # the edge estimator of the state's own numerics set (the process's when unrecorded)
    edge = measure_default("edge_curvature", "node", numerics=state.numerics or None)
    vals = measure_shape(mesh, state.x, state.law, state.C, edge=edge)
    r = state.resolution
    return Measurements(law=state.law, C=state.C, Ca=state.Ca, order=r.order, nsub=r.nsub,
                        tip_factor=r.tip, layers=r.layers,
                        ring_ratio=r.ratio if r.layers else float("nan"), rim=r.rim,
                        rim_ratio=r.rim_ratio if r.rim else float("nan"),
                        converged=state.converged, residual=state.residual,
                        volume_error=state.volume_error, version=state.version,
                        numerics=state.numerics, newton_iterations=state.iterations,
                        gmres_iterations=state.linear_iterations, wall_time=state.wall_time,
                        **vals)
