"""Differential geometry of the spectral surface: tangents, metrics, normals,
area and volume by GLL quadrature, and the assembled membrane traction."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .geometry import OctantMesh
from .laws import get_law
from .membrane import all_element_loads, element_load_jacobian


def tangents(mesh: OctantMesh, xe: np.ndarray):
    """Spectral derivatives (d/dxi, d/deta) of an element field (E, n, n, k)."""
    D = mesh.D
    return np.einsum("ik,ekjc->eijc", D, xe), np.einsum("jk,eikc->eijc", D, xe)


def metric(t1, t2):
    """Covariant metric components g11, g12, g22 and sqrt(det g)."""
    g11 = np.einsum("...c,...c->...", t1, t1)
    g12 = np.einsum("...c,...c->...", t1, t2)
    g22 = np.einsum("...c,...c->...", t2, t2)
    return g11, g12, g22, np.sqrt(g11 * g22 - g12**2)


@dataclass
class Reference:
    """Reference-sphere metric on every element node (computed spectrally from
    the reference node positions, so the reference shape is stress-free to
    round-off)."""

    Ginv: np.ndarray   # (E, n, n, 3): G^11, G^12, G^22
    sqrtG: np.ndarray  # (E, n, n)
    G: np.ndarray      # (E, n, n, 3): G_11, G_12, G_22

    @classmethod
    def of(cls, mesh: OctantMesh, X: np.ndarray | None = None) -> "Reference":
        Xe = mesh.gather(mesh.X if X is None else X)
        T1, T2 = tangents(mesh, Xe)
        G11, G12, G22, sG = metric(T1, T2)
        det = sG**2
        Ginv = np.stack([G22 / det, -G12 / det, G11 / det], axis=-1)
        return cls(np.ascontiguousarray(Ginv), np.ascontiguousarray(sG),
                   np.stack([G11, G12, G22], axis=-1))


def element_geometry(mesh: OctantMesh, x: np.ndarray):
    """Per element node: tangents, unit normal, area element (E, n, n)."""
    xe = mesh.gather(x)
    t1, t2 = tangents(mesh, xe)
    nrm = np.cross(t1, t2)
    J = np.linalg.norm(nrm, axis=-1)
    return xe, t1, t2, nrm / J[..., None], J


def nodal_areas(mesh: OctantMesh, x: np.ndarray) -> np.ndarray:
    """The lumped (GLL) area of each octant node at the shape x, (nn,): the
    divisor that turns :func:`membrane_traction`'s nodal loads into loads per
    area, and the weight of the single layer's columns."""
    J = element_geometry(mesh, x)[4]
    a = np.zeros(mesh.n_nodes)
    np.add.at(a, mesh.conn.ravel(), (mesh.wq[:, None] * mesh.wq[None, :] * J).ravel())
    return a


def nodal_normals(mesh: OctantMesh, normals_e: np.ndarray) -> np.ndarray:
    """Average of the element normals at shared nodes, projected on symmetry
    planes and normalised."""
    acc = np.zeros((mesh.n_nodes, 3))
    np.add.at(acc, mesh.conn.ravel(), normals_e.reshape(-1, 3))
    acc = np.where(mesh.fixed, 0.0, acc)
    return acc / np.linalg.norm(acc, axis=1, keepdims=True)


def area_volume(mesh: OctantMesh, x: np.ndarray) -> tuple[float, float]:
    """Total surface area and enclosed volume (the mesh and its images: all
    eight octants)."""
    xe, _, _, nrm, J = element_geometry(mesh, x)
    w2 = np.outer(mesh.wq, mesh.wq)[None]
    copies = float(mesh.images.shape[0])
    area = copies * float(np.sum(J * w2))
    vol = copies / 3.0 * float(np.sum(J * w2 * np.einsum("eijc,eijc->eij", xe, nrm)))
    return area, vol


def volume_gradient(mesh: OctantMesh, x: np.ndarray) -> np.ndarray:
    """Exact gradient dV/dx of the discrete volume V = (s/3) sum w x.(t1 x t2)
    (s the number of images: 8 for the octant)
    with respect to the octant node positions, shape (nn, 3)."""
    xe = mesh.gather(x)
    t1, t2 = tangents(mesh, xe)
    w2 = np.outer(mesh.wq, mesh.wq)[None, :, :, None]
    D = mesh.D
    a = w2 * np.cross(t1, t2)              # d/dx_kl directly
    b = w2 * np.cross(t2, xe)              # multiplies dt1_kl = sum_m D_km x_ml
    c = w2 * np.cross(xe, t1)              # multiplies dt2_kl = sum_m D_lm x_km
    ge = a + np.einsum("km,eklc->emlc", D, b) + np.einsum("lm,eklc->ekmc", D, c)
    out = np.zeros((mesh.n_nodes, 3))
    np.add.at(out, mesh.conn.reshape(-1), ge.reshape(-1, 3))
    return mesh.images.shape[0] / 3.0 * out


def _assemble(mesh: OctantMesh, Fe: np.ndarray, ae: np.ndarray):
    F = np.zeros((mesh.n_nodes, 3))
    np.add.at(F, mesh.conn.ravel(), Fe.reshape(-1, 3))
    a = np.zeros(mesh.n_nodes)
    np.add.at(a, mesh.conn.ravel(), ae.ravel())
    return np.where(mesh.fixed, 0.0, F), a


def membrane_traction(mesh: OctantMesh, ref: Reference, x: np.ndarray, law: str, C: float):
    """Nodal membrane load Delta f = -div_s tau (eq. 2.3), shape (nn, 3): the
    virtual-work load dW/dx over the lumped nodal area.  On a symmetry plane
    the mirror element contributes the reflected load and the same area, so
    the components normal to the plane cancel."""
    xe = np.ascontiguousarray(mesh.gather(x))
    Fe, ae = all_element_loads(xe, ref.Ginv, ref.sqrtG, mesh.D, mesh.wq, get_law(law).kernel_id,
                               float(C))
    F, a = _assemble(mesh, Fe, ae)
    return F / a[:, None]


def stiffness_blocks(mesh: OctantMesh, ref: Reference, x: np.ndarray, law: str, C: float):
    """The element blocks of :func:`membrane_stiffness`: a list of (r, B),
    r the element's 3 n^2 coordinate indices and B the dense block, with
    K = sum over elements of B placed at rows and columns r."""
    n = mesh.n
    xe_all = np.ascontiguousarray(mesh.gather(x))
    Fe, ae = all_element_loads(xe_all, ref.Ginv, ref.sqrtG, mesh.D, mesh.wq,
                               get_law(law).kernel_id, float(C))
    F, a = _assemble(mesh, Fe, ae)
    f = F / a[:, None]
    keep = (~mesh.fixed).astype(float)
    blocks = []
    for e in range(mesh.n_elements):
        jF, ja = element_load_jacobian(xe_all[e], ref.Ginv[e], ref.sqrtG[e], mesh.D, mesh.wq,
                                       get_law(law).kernel_id, float(C))
        g = mesh.conn[e].ravel()
        jF = jF.reshape(n * n, 3, n * n * 3) * keep[g][:, :, None]
        ja = ja.reshape(n * n, 1, n * n * 3)
        # d(F_i / a_i) = dF_i / a_i - f_i da_i / a_i
        blk = (jF - f[g][:, :, None] * ja) / a[g][:, None, None]
        r = (3 * g[:, None] + np.arange(3)[None, :]).ravel()
        blocks.append((r, blk.reshape(r.size, r.size)))
    return blocks


def membrane_stiffness(mesh: OctantMesh, ref: Reference, x: np.ndarray, law: str, C: float):
    """Sparse exact Jacobian d(Delta f)/dx of :func:`membrane_traction` over all
    3*nn nodal coordinates (complex-step per element)."""
    return assemble_stiffness(mesh, stiffness_blocks(mesh, ref, x, law, C))


def assemble_stiffness(mesh: OctantMesh, blocks):
    """The sparse matrix (3 nn x 3 nn) of :func:`stiffness_blocks`' blocks."""
    rows = [np.repeat(r, r.size) for r, _ in blocks]
    cols = [np.tile(r, r.size) for r, _ in blocks]
    vals = [b.ravel() for _, b in blocks]
    N3 = 3 * mesh.n_nodes
    K = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(N3, N3)).tocsr()
    K.eliminate_zeros()
    return K


def gauss_surface(mesh: OctantMesh, xe: np.ndarray, q: int):
    """The element interpolants sampled on a q x q Gauss rule: Lagrange matrix
    L (q, n), points (E, q, q, 3) and weighted area vectors n dA (E, q, q, 3)
    (so |n dA| summed is the area)."""
    from .spectral import gauss, lagrange_matrix

    g, w = gauss(q)
    L = lagrange_matrix(mesh.xi, g)
    dL = L @ mesh.D
    X = np.einsum("pk,ql,eklc->epqc", L, L, xe)
    T1 = np.einsum("pk,ql,eklc->epqc", dL, L, xe)
    T2 = np.einsum("pk,ql,eklc->epqc", L, dL, xe)
    return L, X, np.cross(T1, T2) * np.outer(w, w)[None, :, :, None]


def _symmetrise_nodal_tensors(mesh: OctantMesh, T: np.ndarray) -> np.ndarray:
    """Average nodal 3x3 tensors with their mirror images on symmetry planes
    (R T R with R flipping a pinned axis kills the mixed components)."""
    T = T.copy()
    for c in range(3):
        on = mesh.fixed[:, c]
        for d in range(3):
            if d != c:
                T[on, c, d] = 0.0
                T[on, d, c] = 0.0
    return T


def membrane_state(mesh: OctantMesh, ref: Reference, x: np.ndarray, law: str, C: float):
    """Principal stretches, tensions (eq. 2.4 / neo-Hookean) and directions at
    every octant node.  Element values at shared nodes (one-sided spectral
    derivatives) are averaged as 3D tensors, then diagonalised in the tangent
    plane.  Returns a dict of arrays: l1 >= l2, tau1 >= tau2, e_tau1, e_tau2
    (unit tangents), normal."""
    xe = mesh.gather(x)
    t1, t2 = tangents(mesh, xe)
    g11, g12, g22, sg = metric(t1, t2)
    Gi = ref.Ginv
    # M = G^{-1} g (mixed components); eigenvalues lambda^2
    m11 = Gi[..., 0] * g11 + Gi[..., 1] * g12
    m12 = Gi[..., 0] * g12 + Gi[..., 1] * g22
    m21 = Gi[..., 1] * g11 + Gi[..., 2] * g12
    m22 = Gi[..., 1] * g12 + Gi[..., 2] * g22
    tr = m11 + m22
    det = m11 * m22 - m12 * m21
    disc = np.sqrt(np.maximum(0.25 * tr**2 - det, 0.0))
    L1 = 0.5 * tr + disc
    L2 = 0.5 * tr - disc
    # eigenvector of M for L1 in parametric components, mapped to 3D
    row1 = np.hypot(m12, L1 - m11) >= np.hypot(L1 - m22, m21)
    va = np.where(row1, m12, L1 - m22)
    vb = np.where(row1, L1 - m11, m21)
    deg = (np.abs(va) + np.abs(vb)) < 1e-14
    va = np.where(deg, 1.0, va)
    vb = np.where(deg, 0.0, vb)
    e1 = va[..., None] * t1 + vb[..., None] * t2
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    nrm = np.cross(t1, t2)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    e2 = np.cross(nrm, e1)
    l1 = np.sqrt(L1)
    l2 = np.sqrt(np.maximum(L2, 0.0))
    s1, s2 = get_law(law).tensions(l1, l2, C)
    outer = lambda a, b: a[..., :, None] * b[..., None, :]  # noqa: E731
    Tt = s1[..., None, None] * outer(e1, e1) + s2[..., None, None] * outer(e2, e2)
    Bt = L1[..., None, None] * outer(e1, e1) + L2[..., None, None] * outer(e2, e2)
    idx = mesh.conn.ravel()
    acc = np.zeros((mesh.n_nodes, 2, 3, 3))
    np.add.at(acc, idx, np.stack([Tt, Bt], axis=-3).reshape(-1, 2, 3, 3))
    acc /= mesh.multiplicity[:, None, None, None]
    T = _symmetrise_nodal_tensors(mesh, acc[:, 0])
    B = _symmetrise_nodal_tensors(mesh, acc[:, 1])
    _, _, _, nrm_e, _ = element_geometry(mesh, x)
    nn = nodal_normals(mesh, nrm_e)
    # tangent basis
    ref_axis = np.where(np.abs(nn[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    p = np.cross(nn, ref_axis)
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    q = np.cross(nn, p)
    basis = np.stack([p, q], axis=1)  # (nn, 2, 3)
    T2 = np.einsum("nai,nij,nbj->nab", basis, T, basis)
    B2 = np.einsum("nai,nij,nbj->nab", basis, B, basis)
    wt, vt = np.linalg.eigh(T2)
    wb, _ = np.linalg.eigh(B2)
    et1 = np.einsum("na,nai->ni", vt[:, :, 1], basis)
    et2 = np.einsum("na,nai->ni", vt[:, :, 0], basis)
    return {
        "l1": np.sqrt(np.maximum(wb[:, 1], 0.0)), "l2": np.sqrt(np.maximum(wb[:, 0], 0.0)),
        "tau1": wt[:, 1], "tau2": wt[:, 0], "e_tau1": et1, "e_tau2": et2, "normal": nn,
        "tension_tensor": T,
    }
