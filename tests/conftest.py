import numpy as np
import pytest

from capscale.solver.geometry import build_mesh
from capscale.solver.surface import Reference


@pytest.fixture(scope="session")
def mesh8():
    return build_mesh((8, 1, 1.0))


@pytest.fixture(scope="session")
def ref8(mesh8):
    return Reference.of(mesh8)


def ellipsoid(mesh, a, b, c):
    """Homogeneous stretch of the reference sphere: x -> (a x, b y, c z)."""
    return mesh.X * np.array([a, b, c])
