"""The octant mesh: spectral elements on a cubed sphere.

The flow u = G(x, -y, 0) and the reference sphere share the three mirror
symmetries x -> -x, y -> -y, z -> -z, and so does every steady shape.  Only the
octant x, y, z >= 0 is discretised; the other seven are images (see
``stokes.py``).  The octant is covered by the quarter-faces of the +x, +y and +z
faces of a cube projected onto the sphere (equiangular map), each split into
``nsub x nsub`` quadrilateral elements carrying ``(order+1)^2`` GLL nodes.  The
tip (+x), top (+y) and front (+z) points are element corners, where GLL nodes
cluster.

``tip`` >= 1 optionally moves nodes towards the +-x poles by a smooth
symmetric remapping of the polar angle about the x axis (``_to_sphere``),
which refines the pointed edges that develop at high Ca.  ``layers`` >= 1
refines them with elements instead: the +x quarter face is cut into a small
square at the tip and ``layers`` rings around it, each ``ratio`` times the
size of the next, every ring two quadrilaterals split along the diagonal
(:func:`tip_layers`).  The mesh stays conforming and the +y and +z faces keep
one element each.  ``rim`` >= 1 adds strips graded geometrically towards the
y = 0 plane, where a flat (lamellar) capsule has its sharp rim: the +z face is
cut into strips along x, the +x face (its rings and tip square) along rays from
the tip (:func:`rim_strips`).  Nodes are material
points: these are their positions on the reference (undeformed) sphere of
radius 1.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .spectral import barycentric_weights, differentiation_matrix, gll

# reflections of the eight octants: diagonal entries of R_sigma
IMAGES = np.array(
    [[sx, sy, sz] for sx in (1.0, -1.0) for sy in (1.0, -1.0) for sz in (1.0, -1.0)]
)


@dataclass(frozen=True)
class Resolution:
    """Discretisation of one octant: polynomial ``order``, ``nsub`` x ``nsub``
    elements per quarter cube face, the tip-clustering factor ``tip``
    (default 8: the pointed edges at +-x need it, see the convergence notes),
    and ``grade`` >= 1: with nsub >= 2, consecutive elements grow by this
    factor away from the y = 0 and z = 0 planes, so the elements at the tip
    (the corner of the +x face) are the smallest (default 1: uniform;
    experimental, not used by the dataset); ``layers`` >= 1 geometric rings
    of elements round the tip, each ``ratio`` (in (0, 1)) times the size of
    the next outer one (nsub = 1, grade = 1 only; 0: none); ``rim`` >= 1
    strips graded towards the rim in the y = 0 plane, widths ``rim_ratio``
    times the next (rim + 1 strips; nsub = 1, grade = 1 only; 0: none)."""

    order: int = 14
    nsub: int = 1
    tip: float = 8.0
    grade: float = 1.0
    layers: int = 0
    ratio: float = 0.25
    rim: int = 0
    rim_ratio: float = 0.25

    def __post_init__(self):
        for label, v, lo, hi, integer in (
                ("order", self.order, 4, 40, True), ("nsub", self.nsub, 1, 6, True),
                ("tip factor", self.tip, 1, 20, False), ("grade", self.grade, 1, 50, False),
                ("layers", self.layers, 0, 8, True), ("ratio", self.ratio, 0.01, 0.9, False),
                ("rim", self.rim, 0, 6, True), ("rim_ratio", self.rim_ratio, 0.01, 0.9, False)):
            ok = isinstance(v, (int, np.integer)) if integer else np.isfinite(v)
            if not (ok and lo <= v <= hi):
                kind = "an integer in" if integer else "in"
                raise ValueError(f"resolution {label} must be {kind} [{lo:g}, {hi:g}], got {v!r}")
        if self.grade != 1.0 and self.nsub < 2:
            raise ValueError("a graded resolution needs nsub >= 2")
        if self.layers and (self.nsub != 1 or self.grade != 1.0):
            raise ValueError("tip layers need nsub = 1 and grade = 1")
        if self.rim and (self.nsub != 1 or self.grade != 1.0):
            raise ValueError("rim strips need nsub = 1 and grade = 1")

    @classmethod
    def parse(cls, value) -> "Resolution":
        """Accept a Resolution, an int order, a tuple (order, nsub[, tip[,
        grade[, layers, ratio[, rim, rim_ratio]]]]) or the same as a
        comma-separated string."""
        if isinstance(value, Resolution):
            return value
        if value is None:
            return cls()
        if isinstance(value, (int, np.integer)):
            return cls(order=int(value))
        if isinstance(value, str):
            parts = [p for p in value.replace("x", ",").split(",") if p.strip()]
            try:
                nums = [float(p) for p in parts]
            except ValueError as exc:
                raise ValueError(f"cannot parse resolution {value!r}") from exc
            value = tuple(nums)
        if isinstance(value, (tuple, list)) and len(value) in (1, 2, 3, 4, 6, 8):
            if not all(isinstance(v, (int, float, np.integer, np.floating))
                       and not isinstance(v, bool) and np.isfinite(v) for v in value):
                raise ValueError(f"resolution entries must be finite numbers: {value!r}")
            order = int(value[0])
            nsub = int(value[1]) if len(value) > 1 else 1
            tip = float(value[2]) if len(value) > 2 else cls.tip
            grade = float(value[3]) if len(value) > 3 else cls.grade
            layers = int(value[4]) if len(value) > 4 else cls.layers
            ratio = float(value[5]) if len(value) > 5 else cls.ratio
            rim = int(value[6]) if len(value) > 6 else cls.rim
            rim_ratio = float(value[7]) if len(value) > 7 else cls.rim_ratio
            if (order != value[0] or nsub != (value[1] if len(value) > 1 else 1)
                    or (len(value) > 4 and layers != value[4])
                    or (len(value) > 6 and rim != value[6])):
                raise ValueError(f"order, nsub, layers and rim must be integers: {value!r}")
            return cls(order, nsub, tip, grade, layers, ratio, rim, rim_ratio)
        raise ValueError(f"cannot interpret resolution {value!r}")

    def finer(self) -> "Resolution":
        """The next finer resolution of the convergence study (order + 4)."""
        return replace(self, order=self.order + 4)

    def as_tuple(self):
        """(order, nsub, tip), with grade appended when the mesh is graded,
        grade, layers, ratio when it has tip layers, and all eight entries
        when it has rim strips (state files of the older meshes keep their
        three, four or six entries)."""
        base = (self.order, self.nsub, self.tip)
        if self.rim:
            return (*base, self.grade, self.layers, self.ratio, self.rim, self.rim_ratio)
        if self.layers:
            return (*base, self.grade, self.layers, self.ratio)
        return base if self.grade == 1.0 else (*base, self.grade)

    @property
    def key(self) -> str:
        """The resolution column of the project's tables: ``str(as_tuple())``,
        so that rows of two tables, or a row and a state file, match by it."""
        return str(self.as_tuple())

    def admits(self, res: "Resolution") -> bool:
        """Is ``res`` this resolution (the interface a tip policy shares)?"""
        return res == self

    def same_elements(self, other: "Resolution") -> bool:
        """Do the two resolutions have the same elements (so that resampling
        between them is exact)?"""
        return self.elements() == other.elements()

    def elements(self) -> tuple:
        """What fixes the elements (everything but the order)."""
        return (self.nsub, self.tip, self.grade, self.layers,
                self.ratio if self.layers else None, self.rim,
                self.rim_ratio if self.rim else None)


@dataclass(frozen=True)
class OctantMesh:
    """Connectivity and reference positions of the octant's spectral elements."""

    resolution: Resolution
    xi: np.ndarray          # GLL nodes, (n,)
    wq: np.ndarray          # GLL weights, (n,)
    bw: np.ndarray          # barycentric weights of the GLL nodes
    D: np.ndarray           # differentiation matrix (n, n)
    conn: np.ndarray        # (E, n, n) global node index of element node (k, l)
    X: np.ndarray           # (nn, 3) reference positions on the unit sphere
    fixed: np.ndarray       # (nn, 3) bool: coordinate pinned to a symmetry plane
    multiplicity: np.ndarray  # (nn,) number of octant elements sharing a node
    face: np.ndarray        # (E,) which cube face (0: +x, 1: +y, 2: +z)
    extra: dict = field(default_factory=dict, compare=False)
    # the reflections that complete the surface (diagonals of R_sigma): the
    # eight octants, or the identity alone for an unfolded (whole) surface
    images: np.ndarray = field(default_factory=lambda: IMAGES.copy(), compare=False)

    @property
    def n(self) -> int:
        return self.xi.shape[0]

    @property
    def n_elements(self) -> int:
        return self.conn.shape[0]

    @property
    def n_nodes(self) -> int:
        return self.X.shape[0]

    @property
    def free(self) -> np.ndarray:
        """(nn, 3) bool mask of the unknown coordinates."""
        return ~self.fixed

    def gather(self, x: np.ndarray) -> np.ndarray:
        """Nodal array (nn, k) -> element array (E, n, n, k)."""
        return x[self.conn]

    def node_of(self, which: str) -> int:
        """Index of the node at the tip (+x), top (+y) or front (+z) point."""
        axis = {"tip": 0, "x": 0, "top": 1, "y": 1, "front": 2, "z": 2}[which]
        return int(np.argmax(self.X[:, axis]))


def _face_point(face: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Equiangular cube-face point for quarter-face coordinates a, b in [0, 1]."""
    ta = np.tan(0.25 * np.pi * a)
    tb = np.tan(0.25 * np.pi * b)
    one = np.ones_like(ta)
    if face == 0:    # +x face: a along y, b along z
        p = np.stack([one, ta, tb], axis=-1)
    elif face == 1:  # +y face: a along x, b along z
        p = np.stack([ta, one, tb], axis=-1)
    else:            # +z face: a along x, b along y
        p = np.stack([ta, tb, one], axis=-1)
    return p


def _to_sphere(p: np.ndarray, tip: float) -> np.ndarray:
    """Project cube points to the unit sphere; for tip > 1 remap the polar
    angle theta from the x axis by g(theta) = theta - c sin(2 theta)/2 with
    c = 1 - 1/tip: nodes near the +-x poles move closer by the factor tip
    (g'(0) = 1/tip), the equator is at most 2x coarser (g'(pi/2) = 1 + c), and
    the map is smooth and keeps all three mirror symmetries."""
    p = p / np.linalg.norm(p, axis=-1, keepdims=True)
    if tip != 1.0:
        c = 1.0 - 1.0 / tip
        r = np.hypot(p[..., 1], p[..., 2])
        th = np.arctan2(r, p[..., 0])
        g = th - 0.5 * c * np.sin(2.0 * th)
        scale = np.where(r > 0, np.sin(g) / np.where(r > 0, r, 1.0), 0.0)
        p = np.stack([np.cos(g), p[..., 1] * scale, p[..., 2] * scale], axis=-1)
        p[..., 0] = np.where(r == 0, np.sign(p[..., 0]) * 1.0, p[..., 0])
    return p


def breakpoints(m: int, grade: float) -> np.ndarray:
    """Element boundaries in [0, 1] of m elements whose widths grow
    geometrically by ``grade`` from 0 (uniform for grade = 1)."""
    w = grade ** np.arange(m, dtype=float)
    return np.concatenate([[0.0], np.cumsum(w) / w.sum()])


# which axis each quarter-face parameter (a, b) runs along, see _face_point
_FACE_AXES = {0: (1, 2), 1: (0, 2), 2: (0, 1)}


def _face_parameters(face, i, j, t, m, grade):
    """Quarter-face coordinates (a, b) of the nodes of element (i, j).  With
    grading, the y and z directions are graded towards 0 (the tip corner of
    the +x face and the symmetry planes through it), the x direction stays
    uniform, so that elements match across the shared cube edges."""
    n = t.size
    if grade == 1.0:   # the uniform mesh, to the bit as it always was
        return (i + t)[:, None] / m * np.ones((1, n)), (j + t)[None, :] / m * np.ones((n, 1))
    s_of = {0: breakpoints(m, 1.0), 1: breakpoints(m, grade), 2: breakpoints(m, grade)}
    sa, sb = (s_of[ax] for ax in _FACE_AXES[face])
    a = sa[i] + t * (sa[i + 1] - sa[i])
    b = sb[j] + t * (sb[j + 1] - sb[j])
    return a[:, None] * np.ones((1, n)), b[None, :] * np.ones((n, 1))


def tip_layers(layers: int, ratio: float) -> list:
    """Corners (p00, p10, p11, p01) in quarter-face coordinates (a, b) of the
    +x quarter face cut round its tip corner (0, 0): ring k (k = 0 outermost)
    is the L-shaped region between the squares of sides ratio^k and
    ratio^(k+1), cut along the diagonal into two quadrilaterals; the last
    element is the square of side ratio^layers at the tip.  Every edge is
    shared whole by two elements (conforming), and the outer edges a = 1,
    b = 1 stay whole, so the +y and +z faces need no change."""
    quads = []
    for k in range(layers):
        o, i = ratio ** k, ratio ** (k + 1)
        quads.append(((i, 0.0), (o, 0.0), (o, o), (i, i)))
        quads.append(((0.0, i), (i, i), (o, o), (0.0, o)))
    t = ratio ** layers
    quads.append(((0.0, 0.0), (t, 0.0), (t, t), (0.0, t)))
    return quads


def rim_strips(quads: list, rim: int, rim_ratio: float) -> list:
    """Cut the +x quarter-face quadrilaterals of :func:`tip_layers` (corners
    (p00, p10, p11, p01), a along y, b along z) into ``rim + 1`` strips
    graded towards the edge a = 0, the y = 0 plane: the elements above the
    diagonal along the rays a = s b from the tip, the tip square along the
    lines a = s t, with s the breakpoints 0, rim_ratio^rim, ..., rim_ratio, 1.
    The cuts meet the outer edge b = 1 at a = s, where the strips of the +z
    face (:func:`_rim_face_strips`) meet it: the mesh stays conforming."""
    s = rim_breakpoints(rim, rim_ratio)
    out = []
    for p00, p10, p11, p01 in quads:
        if p00[0] == 0.0 and p01[0] == 0.0:   # touches a = 0: cut along a from that edge
            if p00 == (0.0, 0.0):             # the tip square: vertical lines
                t = p10[0]
                cuts = [((s[j] * t, 0.0), (s[j + 1] * t, 0.0), (s[j + 1] * t, t), (s[j] * t, t))
                        for j in range(s.size - 1)]
            else:                              # above the diagonal: rays a = s b
                i, o = p00[1], p01[1]
                cuts = [((s[j] * i, i), (s[j + 1] * i, i), (s[j + 1] * o, o), (s[j] * o, o))
                        for j in range(s.size - 1)]
            out.extend(cuts)
        else:
            out.append((p00, p10, p11, p01))
    return out


def rim_breakpoints(rim: int, rim_ratio: float) -> np.ndarray:
    """0, rim_ratio^rim, ..., rim_ratio, 1: strip boundaries graded towards 0."""
    return np.concatenate([[0.0], rim_ratio ** np.arange(rim, -1, -1, dtype=float)])


def _rim_face_strips(rim: int, rim_ratio: float) -> list:
    """Corners (a, b) of the +z quarter face (a along x, b along y) cut into
    strips b in [s_j, s_j+1], graded towards the rim b = 0 (y = 0)."""
    s = rim_breakpoints(rim, rim_ratio)
    return [((0.0, s[j]), (1.0, s[j]), (1.0, s[j + 1]), (0.0, s[j + 1]))
            for j in range(s.size - 1)]


def tip_ring_elements(mesh: OctantMesh) -> np.ndarray:
    """Bool per element of ``mesh``: the elements of the tip rings
    (:func:`tip_layers`, cut by :func:`rim_strips` if any), not the tip square
    (nor its rim strips) and not the other faces' elements (the +x face's come
    first, in the order of :func:`_element_parameters`)."""
    res = mesh.resolution
    flags = []
    if res.layers or res.rim:
        quads = tip_layers(res.layers, res.ratio)
        ring = [True] * (len(quads) - 1) + [False]          # the tip square is last
        pieces = [1] * len(quads)
        if res.rim:
            s = rim_breakpoints(res.rim, res.rim_ratio)
            pieces = [s.size - 1 if q[0][0] == 0.0 and q[3][0] == 0.0 else 1 for q in quads]
        for r, k in zip(ring, pieces, strict=True):
            flags += [r] * k
    return np.array(flags + [False] * (mesh.n_elements - len(flags)), dtype=bool)


def tip_ring_nodes(mesh: OctantMesh) -> np.ndarray:
    """Bool (nn,): the nodes of the tip rings' elements (all False without
    rings); the tip node itself is not one."""
    on = np.zeros(mesh.n_nodes, dtype=bool)
    on[mesh.conn[tip_ring_elements(mesh)].ravel()] = True
    return on


def _bilinear(corners, t):
    """(a, b) on the GLL grid of the quadrilateral with these corners."""
    p00, p10, p11, p01 = (np.array(c, dtype=float) for c in corners)
    u = t[:, None, None]
    v = t[None, :, None]
    ab = (1 - u) * (1 - v) * p00 + u * (1 - v) * p10 + u * v * p11 + (1 - u) * v * p01
    return ab[..., 0], ab[..., 1]


def _element_parameters(res: Resolution, t: np.ndarray):
    """(face, a, b) of every element of the octant, in mesh order."""
    m = res.nsub
    for face in range(3):
        if face == 0 and (res.layers or res.rim):
            quads = tip_layers(res.layers, res.ratio)
            if res.rim:
                quads = rim_strips(quads, res.rim, res.rim_ratio)
            for corners in quads:
                yield (face, *_bilinear(corners, t))
            continue
        if face == 2 and res.rim:
            for corners in _rim_face_strips(res.rim, res.rim_ratio):
                yield (face, *_bilinear(corners, t))
            continue
        for i in range(m):
            for j in range(m):
                yield (face, *_face_parameters(face, i, j, t, m, res.grade))


def build_mesh(resolution=None) -> OctantMesh:
    """Build the octant mesh for a :class:`Resolution` (or anything it parses)."""
    res = Resolution.parse(resolution)
    xi, wq = gll(res.order)
    n = xi.size
    D = differentiation_matrix(res.order)
    t = 0.5 * (xi + 1.0)
    elems = []
    faces = []
    for face, a, b in _element_parameters(res, t):
        P = _to_sphere(_face_point(face, a, b), res.tip)
        # orient so that t_xi x t_eta points outwards
        txi = np.einsum("ik,kjc->ijc", D, P)
        teta = np.einsum("jk,ikc->ijc", D, P)
        c = n // 2
        if np.dot(np.cross(txi[c, c], teta[c, c]), P[c, c]) < 0:
            P = P.transpose(1, 0, 2).copy()
        elems.append(P)
        faces.append(face)
    E = len(elems)
    pts = np.concatenate([e.reshape(-1, 3) for e in elems])
    # snap exact zeros on symmetry planes (tan(0) = 0 exactly, so they are exact)
    first, inverse = _merge_coincident(pts)
    # renumber in order of first appearance for locality
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    gid = rank[inverse]
    X = pts[first[order]]
    conn = gid.reshape(E, n, n)
    fixed = np.abs(X) < 1e-12
    X = np.where(fixed, 0.0, X)
    return OctantMesh(
        resolution=res,
        xi=np.asarray(xi),
        wq=np.asarray(wq),
        bw=barycentric_weights(np.asarray(xi)),
        D=np.asarray(D),
        conn=conn,
        X=X,
        fixed=fixed,
        multiplicity=_multiplicity(conn, X.shape[0]),
        face=np.array(faces),
    )


def node_keys(X: np.ndarray) -> np.ndarray:
    """Integer keys of reference positions (nn, 3), equal for nodes that
    coincide (to 1e-9): how shared and mirrored nodes are matched."""
    return np.round(np.asarray(X) * 1e9).astype(np.int64)


def _merge_coincident(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first, inverse): the first of each group of coincident points, and the
    group of every point (np.unique on :func:`node_keys`)."""
    _, first, inverse = np.unique(node_keys(pts), axis=0, return_index=True,
                                  return_inverse=True)
    return first, inverse.reshape(-1)


def _multiplicity(conn: np.ndarray, n_nodes: int) -> np.ndarray:
    """How many elements each node belongs to."""
    mult = np.zeros(n_nodes, dtype=np.int64)
    for e in range(conn.shape[0]):
        np.add.at(mult, np.unique(conn[e]), 1)
    return mult


def unfold(mesh: OctantMesh, x: np.ndarray | None = None):
    """The whole closed surface as one mesh without symmetry: the octant's
    elements and their seven mirror images (axes swapped where a reflection
    reverses orientation), shared nodes merged.  Returns (mesh, positions,
    index) with ``index[s, i]`` the full-mesh node of octant node i in image s.
    Used to check the symmetry folding and to export shapes."""
    x = mesh.X if x is None else x
    pts, ref, conns, faces = [], [], [], []
    for s, R in enumerate(IMAGES):
        c = mesh.conn + s * mesh.n_nodes
        if np.prod(R) < 0:
            c = c.transpose(0, 2, 1)
        conns.append(c)
        pts.append(x * R)
        ref.append(mesh.X * R)
        faces.append(mesh.face)
    pts = np.concatenate(pts)
    ref = np.concatenate(ref)
    first, inverse = _merge_coincident(ref)
    conn = inverse[np.concatenate(conns)]
    full = OctantMesh(
        resolution=mesh.resolution, xi=mesh.xi, wq=mesh.wq, bw=mesh.bw, D=mesh.D,
        conn=conn, X=ref[first], fixed=np.zeros((first.size, 3), dtype=bool),
        multiplicity=_multiplicity(conn, first.size), face=np.concatenate(faces),
        images=IMAGES[:1].copy(),
    )
    return full, pts[first], inverse.reshape(8, mesh.n_nodes)
