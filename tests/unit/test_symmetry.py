"""The closed (unfolded) surface and the symmetry classes of its fields
(solver/symmetry.py)."""
import itertools

import numpy as np
import pytest

from capscale.solver.geometry import build_mesh, unfold
from capscale.solver.surface import area_volume, volume_gradient
from capscale.solver.symmetry import (REFLECTIONS, parities, reflection_permutations,
                                      unfold_field)

CLASSES = list(itertools.product((1, -1), repeat=3))


@pytest.fixture(scope="module")
def meshes():
    octant = build_mesh((6, 1, 8.0))
    full, x, index = unfold(octant)
    return octant, full, x, index


def test_unfolded_mesh_has_no_images_and_the_same_area_volume_and_gradient(meshes):
    octant, full, x, index = meshes
    assert full.images.shape[0] == 1 and octant.images.shape[0] == 8
    # an ellipsoid: the area and volume of the closed mesh are the octant's eight copies
    y = octant.X * np.array([1.6, 0.7, 0.9])
    yf = unfold(octant, y)[1]
    assert np.allclose(area_volume(full, yf), area_volume(octant, y), rtol=1e-12)
    # moving an octant node off the planes moves its eight images: dV/dx there is
    # eight times dV/dx of the one full-mesh node
    g8, g1 = volume_gradient(octant, y), volume_gradient(full, yf)
    inside = ~octant.fixed.any(axis=1)
    assert np.allclose(g8[inside], 8 * g1[index[0][inside]], rtol=1e-10, atol=1e-14)


def test_reflection_permutations_are_involutions_onto_the_mirror_nodes(meshes):
    octant, full, _, _ = meshes
    perm = reflection_permutations(full)
    for c, R in enumerate(REFLECTIONS):
        assert np.array_equal(perm[c][perm[c]], np.arange(full.n_nodes))
        assert np.allclose(full.X[perm[c]], full.X * R, atol=1e-12)
    with pytest.raises(ValueError, match="closed"):
        reflection_permutations(octant)


@pytest.mark.parametrize("parity", CLASSES)
def test_a_field_continued_in_a_class_is_measured_in_that_class(meshes, parity):
    octant, full, _, index = meshes
    rng = np.random.default_rng(abs(hash(parity)) % 2**32)
    # a smooth field with no symmetry of its own; on the planes the class forces
    # some components to vanish (e.g. u_x = 0 on x = 0 for p_x = +1)
    X = octant.X
    v = np.column_stack([np.sin(2 * X[:, 0] + X[:, 1]) + X[:, 2], np.cos(X[:, 1] * 3) * X[:, 0],
                         rng.normal() + X[:, 0] * X[:, 2]])
    for c, p in enumerate(parity):
        on = X[:, c] == 0.0
        v[on, c] *= (1 - p) / 2      # kept for p = -1, zero for p = +1
        others = [d for d in range(3) if d != c]
        v[np.ix_(on, others)] *= (1 + p) / 2
    f = unfold_field(v, index, full.n_nodes, parity)
    cls, dep = parities(f, reflection_permutations(full))
    assert cls == parity and dep < 1e-12
    # a mixture of two classes lies in neither
    other = tuple(-p for p in parity)
    mix = f + unfold_field(np.ones_like(v), index, full.n_nodes, other)
    assert parities(mix, reflection_permutations(full))[1] > 0.1


def test_rigid_translations_are_in_their_classes(meshes):
    _, full, _, _ = meshes
    perm = reflection_permutations(full)
    for c, cls in enumerate([(-1, 1, 1), (1, -1, 1), (1, 1, -1)]):
        e = np.zeros((full.n_nodes, 3))
        e[:, c] = 1.0
        assert parities(e, perm) == (cls, 0.0)
    with pytest.raises(ValueError, match="zero"):
        parities(np.zeros((full.n_nodes, 3)), perm)
