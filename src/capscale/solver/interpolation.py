"""The spectral surface interpolant: point evaluation and resampling.

On each element the surface is the tensor Lagrange interpolant of its GLL
nodes, x(xi, eta) = sum_kl l_k(xi) l_l(eta) x_kl.  Measurements evaluate it
between nodes, and continuation across resolutions evaluates one state's
interpolant at another resolution's material points.
"""
from __future__ import annotations

import numpy as np

from .geometry import OctantMesh, build_mesh
from .kernels import project_to_element
from .spectral import lagrange_matrix
from .surface import tangents


def element_point(mesh: OctantMesh, xe: np.ndarray, s: float, t: float) -> np.ndarray:
    """x(s, t) on one element, ``xe`` (n, n, 3) its node positions."""
    ls = lagrange_matrix(mesh.xi, [s])[0]
    lt = lagrange_matrix(mesh.xi, [t])[0]
    return np.einsum("k,l,klc->c", ls, lt, xe)


def packed_fields(mesh: OctantMesh, X: np.ndarray) -> np.ndarray:
    """(x, t_xi, t_eta) at every element node, (E, n, n, 9) contiguous."""
    Xe = np.ascontiguousarray(mesh.gather(X))
    T1, T2 = tangents(mesh, Xe)
    return np.ascontiguousarray(np.concatenate([Xe, T1, T2], axis=-1))


def locate(mesh: OctantMesh, F: np.ndarray, P: np.ndarray):
    """The element and parameters (e, s, t) of the surface point closest to
    P, ``F`` the surface's :func:`packed_fields`: projection on the candidate
    elements (those with a node within 0.5 of the best distance)."""
    Xe = F[..., :3]
    best = None
    for e in range(mesh.n_elements):
        d0 = np.linalg.norm(Xe[e] - P, axis=-1)
        k, l = np.unravel_index(np.argmin(d0), d0.shape)
        if best is not None and d0[k, l] > best[0] + 0.5:
            continue
        s, t, d = project_to_element(F[e], mesh.xi, mesh.bw, P, mesh.xi[k], mesh.xi[l])
        if best is None or d < best[0]:
            best = (d, e, s, t)
    return best[1], best[2], best[3]


def resample(state, resolution) -> np.ndarray:
    """Evaluate a state's surface interpolant at the material points (the
    reference nodes) of another resolution: continuation across resolutions,
    and resampling for measurement checks.  With the same elements (nsub and
    tip) the new nodes sit at known parameters and the same polynomial surface
    is reproduced exactly; otherwise each new node is located on the old
    reference interpolant by projection."""
    old = state.mesh
    new = build_mesh(resolution)
    if not old.resolution.same_elements(new.resolution):
        return project_onto(old, state.x, new)
    L = lagrange_matrix(old.xi, new.xi)
    xe = np.einsum("pk,ql,eklc->epqc", L, L, old.gather(state.x))
    out = np.empty_like(new.X)
    out[new.conn.ravel()] = xe.reshape(-1, 3)
    return np.where(new.fixed, 0.0, out)


def project_onto(old: OctantMesh, x: np.ndarray, new: OctantMesh) -> np.ndarray:
    """The surface interpolant of positions ``x`` on mesh ``old`` at the
    material points of mesh ``new``, each located on the old reference
    interpolant by projection (any two meshes of the sphere)."""
    xe, F = old.gather(x), packed_fields(old, old.X)
    out = np.empty_like(new.X)
    for i, P in enumerate(new.X):
        e, s, t = locate(old, F, P)
        out[i] = element_point(old, xe[e], s, t)
    return np.where(new.fixed, 0.0, out)
