"""The time integrator (solver/dynamics.py) and the linear theory of the
relaxation of a spherical capsule (analysis/predictions.py)."""
import numpy as np
import pytest

import capscale
from capscale.analysis import predictions as P
from capscale.solver.dynamics import VOLUME_RELAXATION, Kinematics, evolve
from capscale.solver.geometry import build_mesh
from capscale.solver.problem import Problem
from capscale.solver.surface import area_volume, volume_gradient


@pytest.mark.parametrize("K", [0.5, 1.0, 3.0, 11.0, 201.0])
def test_relaxation_matrices_give_the_small_deformation_slope(K):
    """The l = 2 Stokes and membrane blocks, driven by the planar extension
    (1, 1/2), must reproduce the classical first-order slope (5/4)(3 + 1/K):
    an independent check of the Lamb-solution entries."""
    R = P.STOKES_L2 @ P.membrane_l2(K)
    a, b = -np.linalg.solve(R, [1.0, 0.5])
    assert a == pytest.approx(1.25 * (3.0 + 1.0 / K), rel=1e-13)
    assert b == pytest.approx(1.25, rel=1e-13)


def test_relaxation_rates_closed_form_and_reciprocity():
    """Rates [(11K + 10) +- sqrt(121K^2 - 4K + 100)]/35 (K = 1 + 2C for Skalak);
    the Stokes block is symmetric in the L2 product (|grad Y|^2 = 6 |Y|^2)."""
    for C in (0.0, 1.0, 5.0):
        K = 1.0 + 2.0 * C
        root = np.sqrt(121 * K * K - 4 * K + 100)
        fast, slow = P.relaxation_rates("skalak", C)
        assert fast == pytest.approx((11 * K + 10 + root) / 35, rel=1e-12)
        assert slow == pytest.approx((11 * K + 10 - root) / 35, rel=1e-12)
    assert P.STOKES_L2[0, 1] == pytest.approx(6 * P.STOKES_L2[1, 0])
    assert P.relaxation_rates("neo-hookean") == pytest.approx(P.relaxation_rates("skalak", 1.0))


def test_kinematics_hold_the_volume():
    """The volume multiplier sets dV/dt = dV/dx . dx/dt = -k (V - V0) exactly,
    on shapes that are no steady state, with the volume kept or not."""
    prob = Problem.make("skalak", 1.0, 0.7, 6)
    for stretch in ((1.3, 0.8, 1.0), (1.3, 0.8, 1.0 / 1.04)):
        x = prob.mesh.X * np.array(stretch)
        rate, m = Kinematics(prob).rate(x)
        g = volume_gradient(prob.mesh, x)
        _, vol = area_volume(prob.mesh, x)
        want = -VOLUME_RELAXATION * (vol - 4 * np.pi / 3)
        assert abs(np.sum(g * rate) - want) < 1e-12 * np.abs(g).sum() * np.abs(rate).max()
        assert m != 0.0


def test_evolve_rejects_bad_input():
    for kw, msg in ((dict(method="Euler"), "method must be one of"),
                    (dict(t_end=-1.0), "t_end must be"), (dict(t_end=float("nan")), "t_end"),
                    (dict(n_out=0), "n_out"), (dict(steady_tol=0.0), "steady_tol"),
                    (dict(rtol=0.0), "rtol")):
        with pytest.raises(ValueError, match=msg):
            evolve("skalak", 1.0, 0.5, **{"t_end": 1.0, "resolution": 4, **kw})


def test_start_up_from_the_sphere_moves_with_the_flow():
    """At t = 0 the sphere is unstressed, so it moves with u_inf: over a short
    time G dt the tip advances by G dt to first order; the volume is kept to
    the integrator's tolerance."""
    tr = evolve("skalak", 1.0, 0.5, t_end=0.02, resolution=6, n_out=2, rtol=1e-7)
    Lc = tr.table["Lc"].to_numpy()
    assert Lc[1] - 1.0 == pytest.approx(0.01, rel=0.05)
    assert np.all(np.abs(tr.table["volume_ratio"] - 1.0) < 1e-6)
    _, res, x = tr.frames[-1]
    _, vol = area_volume(build_mesh(res), x)
    assert vol == pytest.approx(4 * np.pi / 3, rel=1e-6)


def test_a_steady_stop_is_measured_on_a_plan_made_at_the_shape():
    """The plan is held while the shape moves by up to PLAN_RENEWAL_MOVE; a
    steady stop renews it at the stopping shape first (stats["replans"]), so
    the end is a steady state of the operator Newton uses there.  Measured
    (C = 1, Ca = 0.5, order 4, steady_tol 1e-7): Newton to 1e-10 from the end
    moves it by 9e-9 with the renewal, by 7e-8 without."""
    from capscale.solver import dynamics

    tr = evolve("skalak", 1.0, 0.5, t_end=60.0, resolution=4, n_out=120, steady_tol=1e-7,
                rtol=1e-6)
    assert tr.stats["status"].startswith("steady") and 1 <= tr.stats["replans"] \
        <= dynamics.STEADY_REPLANS, tr.stats
    end = tr.frame_state(-1)
    again = capscale.solve("skalak", 1.0, 0.5, resolution=4, initial=end, tol=1e-10)
    assert again.converged and np.abs(again.x - end.x).max() < 3e-8
