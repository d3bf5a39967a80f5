import numpy as np
import pytest

from capscale.solver.geometry import Resolution, build_mesh, unfold
from capscale.solver.surface import area_volume
from tests.helpers import assert_convergence


def test_mesh_on_unit_sphere_with_symmetry_planes(mesh8):
    assert np.allclose(np.linalg.norm(mesh8.X, axis=1), 1.0)
    assert np.all(mesh8.X >= 0)
    # pinned coordinates are exactly the symmetry-plane coordinates
    assert np.array_equal(mesh8.fixed, mesh8.X == 0.0)
    # tip, top and front points are element corners shared by several elements
    for which, axis in (("tip", 0), ("top", 1), ("front", 2)):
        i = mesh8.node_of(which)
        assert mesh8.X[i, axis] == 1.0


@pytest.mark.parametrize("res", [(6, 1, 1.0), (8, 2, 1.0), (8, 1, 2.0)])
def test_area_and_volume_converge_spectrally(res):
    m = build_mesh(res)
    area, vol = area_volume(m, m.X)
    assert abs(area - 4 * np.pi) < 1e-4 and abs(vol - 4 * np.pi / 3) < 1e-4


def test_area_error_decreases_exponentially():
    errs = []
    for order in (4, 6, 8, 10):
        m = build_mesh((order, 1, 1.0))
        errs.append(abs(area_volume(m, m.X)[0] - 4 * np.pi))
    # a factor 10 per two orders or better, until round-off (1e-13)
    assert_convergence([4, 6, 8, 10], errs, np.log(0.1) / 2, name="sphere area", floor=1e-13)


def test_unfold_closes_the_surface(mesh8):
    full, pts, index = unfold(mesh8)
    assert full.n_elements == 8 * mesh8.n_elements
    assert np.allclose(np.linalg.norm(pts, axis=1), 1.0)
    # every full-mesh node appears, nodes on the planes are shared by images
    assert len(np.unique(index)) == full.n_nodes < 8 * mesh8.n_nodes


def test_resolution_parsing_and_errors():
    assert Resolution.parse("10,2,1.5") == Resolution(10, 2, 1.5)
    assert Resolution.parse(12) == Resolution(12, 1, Resolution.tip)
    assert Resolution.parse("12,1,1") == Resolution(12, 1, 1.0)
    for bad in ("x", (3,), (8, 0), (8, 1, 0.5), "8,1.5"):
        with pytest.raises(ValueError):
            Resolution.parse(bad)


def test_graded_mesh_is_conforming_and_graded_towards_the_tip():
    from capscale.solver.geometry import breakpoints
    from capscale.solver.kernels import element_sizes

    uni, gr = build_mesh((8, 3, 1.0)), build_mesh((8, 3, 1.0, 3.0))
    # the same node pattern: element edges match across the cube edges
    assert gr.n_nodes == uni.n_nodes and np.array_equal(gr.multiplicity, uni.multiplicity)
    assert np.array_equal(gr.fixed.sum(axis=0), uni.fixed.sum(axis=0))
    area, vol = area_volume(gr, gr.X)
    assert abs(area - 4 * np.pi) < 1e-12 and abs(vol - 4 * np.pi / 3) < 1e-12
    h = element_sizes(np.ascontiguousarray(gr.gather(gr.X)))
    tip_elem = np.flatnonzero((gr.conn == gr.node_of("tip")).any(axis=(1, 2)))
    assert tip_elem.size == 1 and h[tip_elem[0]] == h.min()
    assert h.max() / h.min() > 5
    s = breakpoints(3, 3.0)
    assert np.allclose(np.diff(s)[1:] / np.diff(s)[:-1], 3.0) and s[0] == 0 and s[-1] == 1


def _assert_state_roundtrip(r, path):
    """A state on the reference mesh of ``r`` saved and loaded keeps its
    resolution and positions."""
    from capscale.solver.state import State

    m = build_mesh(r)
    st = State(law="skalak", C=1.0, Ca=0.0, resolution=r, x=m.X.copy(), converged=True,
               reason="converged", residual=0.0, volume_error=0.0, iterations=0,
               linear_iterations=0, wall_time=0.0, version="test")
    back = State.load(st.save(path))
    assert back.resolution == r and np.array_equal(back.x, st.x)


def test_graded_resolution_parsing_and_state_roundtrip(tmp_path):

    r = Resolution.parse("10,3,4,2.5")
    assert r.grade == 2.5 and r.as_tuple() == (10, 3, 4.0, 2.5)
    assert Resolution.parse("10,3,4").as_tuple() == (10, 3, 4.0)   # uniform: 3 entries
    assert not r.same_elements(Resolution(10, 3, 4.0)) and r.same_elements(Resolution.parse(
        (12, 3, 4.0, 2.5)))
    with pytest.raises(ValueError, match="nsub >= 2"):
        Resolution(10, 1, 8.0, 2.0)
    _assert_state_roundtrip(r, tmp_path / "g.npz")


def _assert_conforming(m):
    """Every element edge off the symmetry planes is shared by exactly two elements."""
    edges = {}
    for e in range(m.n_elements):
        c = m.conn[e]
        for ed in (c[:, 0], c[:, -1], c[0, :], c[-1, :]):
            edges.setdefault(tuple(sorted(ed)), []).append(e)
    for key, owners in edges.items():
        on_plane = np.any(np.all(m.fixed[list(key)], axis=0))
        assert len(owners) == (1 if on_plane else 2), (key, owners)


def test_tip_layers_are_conforming_and_nested_towards_the_tip():
    from capscale.solver.geometry import tip_layers
    from capscale.solver.kernels import element_sizes

    # the quadrilaterals tile the quarter face: shoelace areas sum to 1
    quads = tip_layers(3, 0.2)
    def shoelace(q):
        a, b = np.array(q).T
        return 0.5 * abs(a @ np.roll(b, -1) - b @ np.roll(a, -1))
    assert len(quads) == 7 and abs(sum(shoelace(q) for q in quads) - 1.0) < 1e-14
    m = build_mesh((8, 1, 4.0, 1.0, 3, 0.2))
    assert m.n_elements == 3 + 2 * 3
    area, vol = area_volume(m, m.X)   # order 8: the sphere to spectral accuracy
    assert abs(area - 4 * np.pi) < 1e-9 and abs(vol - 4 * np.pi / 3) < 1e-9
    _assert_conforming(m)
    # sizes shrink by the ratio towards the tip, whose element is the smallest
    h = element_sizes(np.ascontiguousarray(m.gather(m.X)))
    tip_elem = np.flatnonzero((m.conn == m.node_of("tip")).any(axis=(1, 2)))
    assert tip_elem.size == 1 and h[tip_elem[0]] == h.min()
    # (ring by ring: the pair of one ring, then the tip square; the polar
    # remap of tip = 4 shrinks them further towards the pole)
    ring = h[np.flatnonzero(m.face == 0)][::2]
    assert np.all(ring[1:] / ring[:-1] < 0.25)


def test_tip_layer_resolution_parsing_and_state_roundtrip(tmp_path):

    r = Resolution.parse("10,1,4,1,3,0.2")
    assert (r.layers, r.ratio) == (3, 0.2) and r.as_tuple() == (10, 1, 4.0, 1.0, 3, 0.2)
    assert r.same_elements(r.finer()) and r.finer().order == 14
    assert not r.same_elements(Resolution(10, 1, 4.0, 1.0, 3, 0.25))
    for bad in ((10, 2, 4, 1, 3, 0.2), (10, 1, 4, 1, 3, 1.5), (10, 1, 4, 1, 2.5, 0.2),
                (10, 1, 4, 1, 3)):
        with pytest.raises(ValueError):
            Resolution.parse(bad)
    _assert_state_roundtrip(r, tmp_path / "t.npz")


def _rounded_cone(X, d, L=4.0, squash=0.3):
    """A surface of revolution about x (squashed in y) whose tip is a cone
    rounded at radius ~d: x = L cos(th) - (sqrt(sin(th)^2 + d^2) - d); the
    tip curvatures are (L + 1/d)/squash^2 (z = 0 section) and L + 1/d (y = 0)."""
    r = np.hypot(X[:, 1], X[:, 2])
    th = np.arctan2(r, X[:, 0])
    s = np.sin(th)
    f = np.where(r > 0, s / np.where(r > 0, r, 1.0), 1.0)
    x = L * np.cos(th) - (np.sqrt(s ** 2 + d ** 2) - d)
    return np.stack([x, squash * X[:, 1] * f, X[:, 2] * f], axis=1)


@pytest.mark.parametrize("d", [1e-2, 1e-3, 3e-4])
def test_tip_layers_resolve_edge_curvatures_the_uniform_mesh_cannot(d):
    """The interpolation side of the pointed-edge problem: curvature 1/d at
    the tip.  Four rings of ratio 0.2 at order 10 give it to < 1e-4; the
    tip-clustered single-element octant misses it by > 1 % even at order 18."""
    from capscale.analysis.measure import section_curvature

    exact = {2: (4.0 + 1.0 / d) / 0.3 ** 2, 1: 4.0 + 1.0 / d}
    errors = {}
    for res in [(18, 1, 8.0), (10, 1, 4.0, 1.0, 4, 0.2)]:
        m = build_mesh(res)
        x = _rounded_cone(m.X, d)
        errors[res] = max(abs(section_curvature(m, x, m.node_of("tip"), p) / exact[p] - 1)
                          for p in (1, 2))
    assert errors[(10, 1, 4.0, 1.0, 4, 0.2)] < 1e-4
    assert errors[(18, 1, 8.0)] > 1e-2


def test_tip_layer_curvature_converges_with_order():
    """At a fixed layered mesh the tip curvature error falls with the order
    (spectral: measured 1.8e-3, 3.2e-5, 3.9e-7, 5.1e-9 at orders 4-10 for
    d = 1e-3 and four rings; asserted: each +2 in order gains > 10)."""
    from capscale.analysis.measure import section_curvature

    d = 1e-3
    errs = []
    for order in (4, 6, 8, 10):
        m = build_mesh((order, 1, 4.0, 1.0, 4, 0.2))
        x = _rounded_cone(m.X, d)
        errs.append(abs(section_curvature(m, x, m.node_of("tip"), 2) / ((4 + 1 / d) / 0.09) - 1))
    rates = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(rates > 10), errs


@pytest.mark.parametrize("layers", [0, 3])
def test_rim_strips_are_conforming_and_graded_towards_the_rim(layers):
    from capscale.solver.geometry import rim_breakpoints

    plain = build_mesh((8, 1, 4.0, 1.0, layers, 0.2))
    m = build_mesh((8, 1, 4.0, 1.0, layers, 0.2, 2, 0.25))
    # rim + 1 = 3 strips on the +z face and on every +x element touching y = 0
    assert m.n_elements == plain.n_elements + 2 * (1 + (layers + 1))
    area, vol = area_volume(m, m.X)
    assert abs(area - 4 * np.pi) < 1e-9 and abs(vol - 4 * np.pi / 3) < 1e-9
    _assert_conforming(m)
    # the elements along the rim (an edge in y = 0) are thinner in y than the plain mesh's
    def rim_width(mesh):
        w = []
        for e in range(mesh.n_elements):
            on_rim = mesh.fixed[mesh.conn[e], 1]
            if on_rim.any() and mesh.face[e] == 2:
                w.append(mesh.X[mesh.conn[e], 1].max())
        return max(w)
    s = rim_breakpoints(2, 0.25)
    assert np.allclose(s, [0, 0.0625, 0.25, 1])
    assert rim_width(m) < 0.1 * rim_width(plain)


def test_rim_resolution_parsing_policy_and_state_roundtrip(tmp_path):
    from capscale.solver.adaptive import TipPolicy

    r = Resolution.parse("10,1,4,1,2,0.2,2,0.3")
    assert (r.rim, r.rim_ratio) == (2, 0.3) and r.as_tuple() == (10, 1, 4.0, 1.0, 2, 0.2, 2, 0.3)
    assert r.same_elements(r.finer()) and not r.same_elements(Resolution.parse(
        "10,1,4,1,2,0.2,3,0.3"))
    for bad in ((10, 1, 4, 1, 2, 0.2, 2.5, 0.3), (10, 2, 4, 1, 0, 0.2, 2, 0.3),
                (10, 1, 4, 1, 2, 0.2, 2), (10, 1, 4, 1, 2, 0.2, 2, 1.5)):
        with pytest.raises(ValueError):
            Resolution.parse(bad)
    _assert_state_roundtrip(r, tmp_path / "r.npz")
    p = TipPolicy.parse("auto:12,0.5,rim=2,rim_ratio=0.3,rim_resolve=0")   # two strips always
    assert (p.order, p.resolve, p.rim, p.rim_ratio) == (12, 0.5, 2, 0.3)
    assert p.resolution(3).rim == 2 and p.admits(p.resolution(0))
    for bad in ("auto:10,rim=2.5", "auto:10,size=1", "auto:rim=1,10", "auto:10,order=12"):
        with pytest.raises(ValueError, match="tip policy"):
            TipPolicy.parse(bad)


def _rounded_lens(X, d, squash=0.3, k=0.5):
    """A flat capsule-like surface whose rim in the y = 0 plane is rounded at
    radius ~d (in the reference coordinate Y): the in-plane radius is scaled by
    1 - k (sqrt(Y^2 + d^2) - d), y by ``squash``; the x = 0 section has the
    curvature (1 + k/d)/squash^2 at the front point."""
    g = 1.0 - k * (np.sqrt(X[:, 1] ** 2 + d ** 2) - d)
    return np.stack([X[:, 0] * g, squash * X[:, 1], X[:, 2] * g], axis=1)


def test_rim_strips_resolve_the_rim_curvature_the_plain_mesh_cannot():
    """The lateral counterpart of the tip test: curvature ~1/d along the rim.
    Three strips of ratio 0.2 at order 10 give the front-point curvature to
    < 1e-5 (measured 4.2e-7) for d = 0.01; the single +z element misses it by
    > 0.5 % even at order 18 (measured 0.7 %), and by 88 % at order 10."""
    from capscale.analysis.measure import section_curvature

    d = 1e-2
    exact = (1.0 + 0.5 / d) / 0.3 ** 2
    err = {}
    for res in [(18, 1, 4.0), (10, 1, 4.0, 1.0, 2, 0.2, 3, 0.2)]:
        m = build_mesh(res)
        err[res] = abs(section_curvature(m, _rounded_lens(m.X, d), m.node_of("front"), 0)
                       / exact - 1)
    assert err[(10, 1, 4.0, 1.0, 2, 0.2, 3, 0.2)] < 1e-5
    assert err[(18, 1, 4.0)] > 5e-3


def test_rim_curvature_converges_with_order():
    """On a fixed rim-graded mesh the rim curvature error falls spectrally
    with the order (asserted: each +2 in order gains > 10)."""
    from capscale.analysis.measure import section_curvature

    d = 1e-2
    exact = (1.0 + 0.5 / d) / 0.3 ** 2
    errs = []
    for order in (4, 6, 8, 10):
        m = build_mesh((order, 1, 4.0, 1.0, 0, 0.25, 3, 0.2))
        errs.append(abs(section_curvature(m, _rounded_lens(m.X, d), m.node_of("front"), 0)
                        / exact - 1))
    rates = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(rates > 10), errs


def test_resolution_key_matches_the_same_mesh_however_it_is_written():
    """Resolution.key, the tables' resolution column: one mesh written as a string,
    a tuple or with a float order has one key, and meshes that differ in any
    entry (the ring's ratio, the rings, the rim) have different keys."""
    a = Resolution.parse("10,1,8,1,1,0.2")
    assert Resolution.parse((10, 1, 8.0, 1.0, 1, 0.2)).key == a.key
    assert Resolution.parse(",".join(f"{v:g}" for v in a.as_tuple())).key == a.key
    others = ["10,1,8,1,1,0.35", "10,1,8,1,2,0.2", "12,1,8,1,1,0.2", "10,1,8",
              "10,1,8,1,1,0.2,2,0.3"]
    keys = {Resolution.parse(o).key for o in others}
    assert len(keys) == len(others) and a.key not in keys


@pytest.mark.parametrize("res,rings", [("4,1,4", 0), ("4,1,4,1,1,0.2", 2), ("4,1,4,1,2,0.2", 4),
                                       ("4,1,4,1,2,0.2,1,0.25", 6), ("4,1,4,1,0,0.25,2,0.25", 0)])
def test_tip_ring_elements_are_the_rings_not_the_tip_square(res, rings):
    """Each ring is two elements, the one above the diagonal cut in rim + 1 strips;
    the tip square (and its strips) and the other faces are not rings."""
    from capscale.solver.geometry import build_mesh, tip_ring_elements, tip_ring_nodes

    mesh = build_mesh(res)
    ring = tip_ring_elements(mesh)
    assert ring.shape == (mesh.n_elements,) and ring.sum() == rings
    assert (mesh.face[ring] == 0).all()
    nodes = tip_ring_nodes(mesh)
    assert not nodes[mesh.node_of("tip")] and nodes.any() == bool(rings)
    # the ring elements' nodes reach the tip square's outer corner, not the tip
    if rings:
        r = np.linalg.norm(mesh.X[nodes] - mesh.X[mesh.node_of("tip")], axis=1)
        assert r.min() > 0
