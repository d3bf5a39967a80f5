"""Membrane laws and the elastic load on analytic shapes."""
import numpy as np
import pytest

from capscale.solver.membrane import check_law, neo_hookean_tensions, skalak_tensions
from capscale.solver.surface import membrane_state, membrane_traction

from tests.helpers import assert_convergence, ellipsoid


def test_skalak_closed_form_and_small_strain_moduli():
    # equibiaxial stretch l: tau = l^2 - 1 + C l^2 (l^4 - 1)
    l, C = 1.3, 0.7
    t1, t2 = skalak_tensions(l, l, C)
    assert np.isclose(t1, l**2 - 1 + C * l**2 * (l**4 - 1)) and np.isclose(t1, t2)
    # small strain: area modulus K = 1 + 2C (Ga = Gs(1 + 2C)), shear modulus 1
    e = 1e-6
    ta, _ = skalak_tensions(1 + e, 1 + e, C)
    assert np.isclose(ta / (2 * e), 1 + 2 * C, rtol=1e-5)
    tb, tc = skalak_tensions(1 + e, 1 - e, C)
    assert np.isclose((tb - tc) / (2 * e), 2.0, rtol=1e-5)
    n1, _ = neo_hookean_tensions(1 + e, 1 + e)
    assert np.isclose(n1 / (2 * e), 3.0, rtol=1e-5)


def test_law_validation():
    assert check_law("NH", 5.0) == ("neo-hookean", 0.0)
    with pytest.raises(ValueError, match="-0.5"):
        check_law("skalak", -0.6)
    with pytest.raises(ValueError):
        check_law("mooney", 1.0)


@pytest.mark.parametrize("law,C", [("skalak", 1.0), ("skalak", 0.1), ("neo-hookean", 0.0)])
def test_reference_sphere_is_load_free(mesh8, ref8, law, C):
    f = membrane_traction(mesh8, ref8, mesh8.X, law, C)
    assert np.abs(f).max() < 1e-12


@pytest.mark.parametrize("law,C", [("skalak", 1.0), ("skalak", 5.0), ("neo-hookean", 0.0)])
def test_homogeneous_stretch_axis_points(mesh8, ref8, law, C):
    """x -> (l1 x, l2 y, l3 z): at the tip (+x) the stretches are (l2, l3), at
    the top (+y) (l1, l3), at the front (+z) (l1, l2), directions along the
    axes; tensions from the closed-form law."""
    l = np.array([1.7, 0.65, 1.1])
    x = ellipsoid(mesh8, *l)
    st = membrane_state(mesh8, ref8, x, law, C)
    tens = skalak_tensions if law == "skalak" else neo_hookean_tensions
    args = (C,) if law == "skalak" else ()
    for which, (a, b) in (("tip", (1, 2)), ("top", (0, 2)), ("front", (0, 1))):
        i = mesh8.node_of(which)
        hi, lo = max(l[a], l[b]), min(l[a], l[b])
        assert np.isclose(st["l1"][i], hi, atol=1e-10)
        assert np.isclose(st["l2"][i], lo, atol=1e-10)
        t_hi, t_lo = tens(hi, lo, *args)
        assert np.isclose(st["tau1"][i], max(t_hi, t_lo), atol=1e-9)
        assert np.isclose(st["tau2"][i], min(t_hi, t_lo), atol=1e-9)
        axis_hi = a if l[a] >= l[b] else b
        e = st["e_tau1"][i] if t_hi >= t_lo else st["e_tau2"][i]
        assert abs(abs(e[axis_hi]) - 1.0) < 1e-9


def test_isotropic_inflation_load_is_laplace_spectrally():
    """Sphere inflated to radius R: tension T uniform, load 2T/R outward; the
    weak-form load converges exponentially with the order."""
    from capscale.solver.geometry import build_mesh
    from capscale.solver.surface import Reference

    R, C = 1.2, 0.5
    T, _ = skalak_tensions(R, R, C)
    errs = []
    for order in (6, 8, 10, 12):
        m = build_mesh((order, 1, 1.0))
        f = membrane_traction(m, Reference.of(m), R * m.X, "skalak", C)
        errs.append(np.abs(f - 2 * T / R * m.X).max() / (2 * T / R))
    assert errs[-1] < 1e-7
    # > 20x per two orders: exponential convergence in the order
    assert_convergence([6, 8, 10, 12], errs, -1.5, name="Laplace load, relative")


def test_nodal_areas_are_the_loads_divisor_and_add_up_to_the_octant(mesh8, ref8):
    """surface.nodal_areas: the lumped areas that membrane_traction divides the
    virtual-work loads by, whose sum is an eighth of the surface."""
    from capscale.solver.membrane import get_law
    from capscale.solver.surface import _assemble, all_element_loads, area_volume, nodal_areas

    x = ellipsoid(mesh8, 1.4, 0.9, 0.8)
    a = nodal_areas(mesh8, x)
    xe = np.ascontiguousarray(mesh8.gather(x))
    _, ae = all_element_loads(xe, ref8.Ginv, ref8.sqrtG, mesh8.D, mesh8.wq,
                              get_law("skalak").kernel_id, 1.0)
    assert np.allclose(a, _assemble(mesh8, np.zeros(ae.shape + (3,)), ae)[1], rtol=1e-13)
    assert np.isclose(a.sum(), area_volume(mesh8, x)[0] / 8, rtol=1e-10)
