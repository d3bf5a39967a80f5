"""Measurements on analytic shapes represented on the solver's discretisation."""
import numpy as np
import pytest
from scipy.special import ellipeinc, ellipkinc

from capscale.analysis.measure import MeasurementError, measure, measure_shape
from capscale.solver.geometry import build_mesh
from capscale.solver.membrane import neo_hookean_tensions, skalak_tensions


def ellipsoid_area(a, b, c):
    """Exact area of an ellipsoid (Legendre's form with incomplete elliptic
    integrals of the first and second kind)."""
    a, b, c = sorted([a, b, c], reverse=True)
    phi = np.arccos(c / a)
    k2 = a * a * (b * b - c * c) / (b * b * (a * a - c * c))
    s = np.sin(phi)
    return 2 * np.pi * c * c + 2 * np.pi * a * b / s * (ellipeinc(phi, k2) * s * s
                                                         + ellipkinc(phi, k2) * np.cos(phi) ** 2)


@pytest.mark.parametrize("abc", [(1.8, 0.6, 1 / 1.08), (1.3, 0.9, 0.7), (2.5, 0.5, 0.8)])
def test_ellipsoid_extents_area_curvatures(mesh_default, abc):
    A, B, Cz = abc
    x = mesh_default.X * np.array(abc)
    r = measure_shape(mesh_default, x, "skalak", 1.0)
    assert abs(r["Lc"] - A) < 1e-10 and abs(r["Sc"] - B) < 1e-10 and abs(r["Wc"] - Cz) < 1e-10
    assert abs(r["area_ratio"] * 4 * np.pi / ellipsoid_area(A, B, Cz) - 1) < 1e-8
    assert abs(r["volume_ratio"] - A * B * Cz) < 1e-10
    assert r["C_xy"] == pytest.approx(A / B**2, rel=1e-6)
    assert r["C_xz"] == pytest.approx(A / Cz**2, rel=1e-6)
    assert r["C_yz"] == pytest.approx(Cz / B**2, rel=1e-6)   # x = 0 section at the front
    assert r["D"] == pytest.approx((A - B) / (A + B), abs=1e-10)


@pytest.mark.parametrize("abc", [(1.8, 0.6, 1 / 1.08), (1.0, 1.0, 1.0), (0.8, 1.2, 1.05),
                                 (3.0, 0.3, 1.0)])
def test_edge_curvature_fit_on_ellipsoids(abc):
    """The even fit of the section (the 0.3 estimator) recovers the analytic
    curvatures of ellipsoids, prolate to oblate, on the order-10 mesh (to
    3e-5: on the pointed (3, 0.3, 1) the interpolant itself is off by 4e-4 at
    the tip node, the fit by 1.4e-5)."""
    from capscale.analysis.measure import edge_curvature

    m = build_mesh(10)
    A, B, Cz = abc
    x = m.X * np.array(abc)
    tip, front = m.node_of("tip"), m.node_of("front")
    assert edge_curvature(m, x, tip, 2) == pytest.approx(A / B**2, rel=3e-5)
    assert edge_curvature(m, x, tip, 1) == pytest.approx(A / Cz**2, rel=3e-5)
    assert edge_curvature(m, x, front, 0) == pytest.approx(Cz / B**2, rel=3e-5)
    r = measure_shape(m, x, "skalak", 1.0, edge="fit")
    assert r["C_xy"] == edge_curvature(m, x, tip, 2)


def test_edge_curvature_fit_is_robust_to_a_corner_error():
    """A grid-scale error at the tip (the node next to the tip on the z = 0
    section moved by 1e-7 of the length, the size of a solve's discretisation
    error): the node value of C_xy moves by far more than the even fit, which
    averages the interpolant over a quarter radius."""
    from capscale.analysis.measure import _section_chain, edge_curvature, section_curvature

    m = build_mesh(10)
    x = m.X * np.array([2.5, 0.5, 0.8])
    tip = m.node_of("tip")
    exact = 2.5 / 0.5**2
    y = x.copy()
    nb = _section_chain(m, tip, 2, max_edges=1)[0][1]
    y[nb, 0] += 1e-7 * 2.5
    node = abs(section_curvature(m, y, tip, 2) / exact - 1)
    fit = abs(edge_curvature(m, y, tip, 2) / exact - 1)
    assert node > 1e-4 and fit < node / 10, (node, fit)


def test_section_profile_of_an_ellipse():
    """The curvature along the y = 0 section of a prolate ellipsoid, from the
    tip: the analytic A / C^2 at the tip, falling monotonically to the
    front's C / A^2 a quarter perimeter away."""
    from capscale.analysis.measure import section_profile

    m = build_mesh(10)
    A, Cz = 2.5, 0.8
    s, k, ends = section_profile(m, m.X * np.array([A, 0.5, Cz]), m.node_of("tip"), 1)
    assert k[0] == pytest.approx(A / Cz**2, rel=1e-3)
    assert k[-1] == pytest.approx(Cz / A**2, rel=1e-3)
    assert np.all(np.diff(s) >= 0) and s[-1] == pytest.approx(ends[-1])
    assert np.all(np.diff(k) < 1e-4 * k[0])   # (the element junction: +1.3e-4 absolute)


def test_edge_curvature_of_a_corner_is_nan():
    """A section with a corner at the point (a crease along y = 0, as an
    unresolved rim looks on the mesh): the fit has no curvature to converge
    to, and says so with NaN instead of failing."""
    from capscale.analysis.measure import edge_curvature

    m = build_mesh(10)
    x = m.X * np.array([1.5, 0.4, 1.0])
    x[:, 2] -= 0.3 * np.abs(x[:, 1])
    assert np.isnan(edge_curvature(m, x, m.node_of("front"), 0))
    assert np.isfinite(edge_curvature(m, x, m.node_of("tip"), 2))


def test_edge_estimator_is_checked(mesh_default):
    with pytest.raises(ValueError, match="node.*fit"):
        measure_shape(mesh_default, mesh_default.X, "skalak", 1.0, edge="spline")


def test_extent_found_off_the_nodes():
    """A shape whose maximum x lies between nodes: the optimiser must beat the
    best node and land on the analytic maximum."""
    m = build_mesh(8)
    X = m.X
    # bulge the surface at polar angle 30 deg from the x axis in the xz plane
    bump = np.exp(-8 * ((X[:, 0] - np.cos(0.5)) ** 2 + (X[:, 2] - np.sin(0.5)) ** 2))
    x = X * (1 + 0.3 * bump)[:, None]
    r = measure_shape(m, x, "skalak", 1.0)
    assert r["Lc"] > x[:, 0].max() + 1e-6


@pytest.mark.parametrize("law,C", [("skalak", 1.0), ("skalak", 0.1), ("neo-hookean", 0.0)])
def test_homogeneous_stretch_tensions(mesh_default, law, C):
    l1, l2, l3 = 1.6, 0.7, 1 / (1.6 * 0.7)
    r = measure_shape(mesh_default, mesh_default.X * np.array([l1, l2, l3]), law, C)
    tens = (lambda a, b: skalak_tensions(a, b, C)) if law == "skalak" else neo_hookean_tensions
    tLy, tWy = tens(l1, l3)
    tLz, tWz = tens(l1, l2)
    assert r["tau_L_y"] == pytest.approx(tLy, abs=1e-9)
    assert r["tau_W_y"] == pytest.approx(tWy, abs=1e-9)
    assert r["tau_L_z"] == pytest.approx(tLz, abs=1e-9)
    assert r["lambda_L_y"] == pytest.approx(max(l1, l3), abs=1e-10)
    # at the tip the tangent plane is yz: stretches l2 along y, l3 along z
    assert r["tau_S_x"] == pytest.approx(tens(l2, l3)[0], abs=1e-9)
    assert r["tau_W_x"] == pytest.approx(tens(l3, l2)[0], abs=1e-9)
    assert r["tau_min"] <= min(r["tau_S_x"], r["tau_W_x"], r["tau_W_y"], r["tau_W_z"]) + 1e-12


def test_bad_input(tmp_path):
    with pytest.raises(MeasurementError):
        measure(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(MeasurementError):
        measure(bad)
    m = build_mesh(6)
    x = m.X.copy()
    x[3, 0] = np.nan
    with pytest.raises(MeasurementError):
        measure_shape(m, x, "skalak", 1.0)


def test_real_state_invariant_under_resampling_and_cli(tmp_path):
    import json
    import subprocess
    import sys

    import capscale
    from capscale.solver.state import State
    from capscale.solver.interpolation import resample

    st = capscale.solve("skalak", 1.0, 0.5, resolution=8)
    a = measure(st)
    fine = State(**{**st.__dict__, "resolution": capscale.Resolution(12),
                    "x": resample(st, 12)})
    b = measure(fine)
    from capscale.analysis.measure import table
    df = table([a, b])
    assert list(df["order"]) == [8, 12] and "tau_max_point_z" in df and df["Lc"].notna().all()
    for key in ("Lc", "Sc", "Wc", "area_ratio", "volume_ratio", "C_xy", "C_xz"):
        assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-8, abs=1e-10), key
    # command line: a record with provenance; a failed state is refused
    path = st.save(tmp_path / "st.npz")
    p = subprocess.run([sys.executable, "-m", "capscale.cli", "measure", str(path), "--json"],
                       capture_output=True, text=True)
    rec = json.loads(p.stdout)
    assert p.returncode == 0 and rec["Lc"] == pytest.approx(a.Lc) and rec["order"] == 8
    failed = State(**{**st.__dict__, "converged": False, "reason": "test"})
    fpath = failed.save(tmp_path / "failed.npz")
    p = subprocess.run([sys.executable, "-m", "capscale.cli", "measure", str(fpath)],
                       capture_output=True, text=True)
    assert p.returncode != 0 and "did not converge" in p.stderr and not p.stdout
    # the edge estimator is the one of the state's recorded numerics set, whatever the
    # process's (0.2: the node value at the element corner, 0.3: the even fit)
    mesh = build_mesh(st.resolution)
    for numerics, edge in (("0.2", "node"), ("0.3", "fit")):
        m = measure(State(**{**st.__dict__, "numerics": numerics}))
        assert m.numerics == numerics
        assert m.C_xy == measure_shape(mesh, st.x, "skalak", 1.0, edge=edge)["C_xy"], numerics
    assert (measure(State(**{**st.__dict__, "numerics": "0.2"})).C_xy
            != measure(State(**{**st.__dict__, "numerics": "0.3"})).C_xy)
