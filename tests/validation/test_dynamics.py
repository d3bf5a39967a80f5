"""Validation of `capscale evolve` (solver/dynamics.py): the time evolution
must end in the Newton steady state, and a slightly deformed capsule must
relax at the rates of the linear theory (analysis/predictions.py)."""
import numpy as np
import pytest

import capscale
from capscale.analysis import predictions as P
from capscale.analysis.measure import measure_shape
from capscale.solver.dynamics import evolve


def test_start_up_ends_in_the_newton_steady_state():
    """C = 1, Ca = 0.5 from the sphere, order 6: integrated until
    max|dx/dt| <= 1e-7 G a, the lengths agree with the Newton state (same mesh,
    tol 1e-10) to 1e-5 (measured: 8e-9, 2.7e-7, 5.3e-8 in Lc, Sc, Wc)."""
    tr = evolve("skalak", 1.0, 0.5, t_end=30.0, resolution=6, n_out=60, steady_tol=1e-7,
                rtol=1e-6)
    assert tr.stats["status"].startswith("steady"), tr.stats
    st = capscale.solve("skalak", 1.0, 0.5, resolution=6, tol=1e-10)
    want = measure_shape(st.mesh, st.x, "skalak", 1.0)
    got = tr.table.iloc[-1]
    for k in ("Lc", "Sc", "Wc"):
        assert abs(got[k] / want[k] - 1.0) <= 1e-5, (k, got[k], want[k])
    # on the way the capsule only elongates (no overshoot at this Ca)
    assert np.all(np.diff(tr.table["Lc"]) > -1e-9)
    # the end frame is a steady state for the solver: Newton from it stays put
    end = tr.frame_state(-1)
    assert end.converged
    again = capscale.solve("skalak", 1.0, 0.5, resolution=6, initial=end)
    assert again.converged and np.abs(again.x - end.x).max() < 1e-5


def _late_rate(C, Ca, order):
    st = capscale.solve("skalak", C, Ca, resolution=order, tol=1e-10)
    tr = evolve("skalak", C, 0.0, t_end=12.0, initial=st, n_out=24, rtol=1e-8, atol=1e-11)
    t = tr.table["t"].to_numpy()
    a = tr.table["Lc"].to_numpy() - 1.0
    late = t >= 6.0
    return -np.polyfit(t[late], np.log(a[late]), 1)[0], t, a


def test_relaxation_after_the_flow_stops_matches_linear_theory():
    """Skalak C = 1 (K = 3), order 8: the steady state at Ca relaxes with the
    flow off.  Late in the relaxation (t >= 6 mu a/Gs, the fast mode has
    decayed by e^-13) Lc - 1 decays at the slow l = 2 rate
    [(11K + 10) - sqrt(121K^2 - 4K + 100)]/35 = 0.248359 Gs/(mu a).  The
    measured rate carries an O(Ca) nonlinear part (measured 0.24873 at
    Ca = 0.0025, 0.24854 at 0.00125); extrapolated to Ca -> 0 it is the linear
    rate to 4e-5.  The whole curve (both modes, from the first-order steady
    shape) follows the linear prediction to 0.5 % at Ca = 0.00125."""
    _, slow = P.relaxation_rates("skalak", 1.0)
    r1, _, _ = _late_rate(1.0, 0.0025, 8)
    r2, t, a = _late_rate(1.0, 0.00125, 8)
    assert abs(r2 / slow - 1) < abs(r1 / slow - 1)       # the gap closes with Ca
    assert (2 * r2 - r1) == pytest.approx(slow, rel=5e-4)
    theory = P.small_deformation_relaxation("skalak", 1.0, 0.00125, t)
    assert np.abs(a / a[0] - theory / theory[0]).max() < 5e-3
