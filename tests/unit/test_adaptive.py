"""The tip policy: rings chosen from the tip curvature (solver/adaptive.py)."""
import numpy as np
import pytest

from capscale.solver.adaptive import (TipPolicy, is_policy, predicted_curvature,
                                      solve_adaptive, tip_curvature)
from capscale.solver.geometry import Resolution, build_mesh
from capscale.solver.state import State

from .test_geometry import _rounded_cone


def test_layers_are_the_fewest_that_resolve_the_curvature():
    p = TipPolicy()
    for c in np.geomspace(0.5, 1e5, 40):
        L = p.layers_for(c)
        assert p.tip_size(L) * c <= p.resolve or L == p.max_layers
        assert L == 0 or p.tip_size(L - 1) * c > p.resolve
    assert [p.layers_for(c) for c in (1, 10, 100, 1e3, 1e4)] == sorted(
        p.layers_for(c) for c in (1, 10, 100, 1e3, 1e4))
    assert p.resolution(0) == Resolution(10, 1, 4.0)
    assert p.resolution(3) == Resolution(10, 1, 4.0, 1.0, 3, 0.2)
    assert p.admits(p.resolution(2)) and not p.admits(Resolution(14, 1, 8.0))
    assert p.quadrature(1) is None and p.quadrature(2) == {"q": 25}
    assert p.quadrature(3, {"q": 40, "near": 1.0}) == {"q": 40, "near": 1.0}


def test_policy_parsing_and_errors():
    assert TipPolicy.parse("auto") == TipPolicy()
    assert TipPolicy.parse("auto:12").order == 12
    assert TipPolicy.parse("auto:12,0.5,30") == TipPolicy(order=12, resolve=0.5, q_layered=30)
    assert TipPolicy.parse({"order": 8, "resolve": 0.5}) == TipPolicy(order=8, resolve=0.5)
    assert is_policy("auto") and is_policy(TipPolicy()) and not is_policy("14,1,8")
    for bad in ("auto:x", "auto:10,0.5,30,1", "auto:10,x", "manual", {"orders": 8},
                {"ratio": 2.0}, {"resolve": 0.0}):
        with pytest.raises(ValueError):
            TipPolicy.parse(bad)


def _cone_state(res, Ca, d):
    m = build_mesh(res)
    return State(law="skalak", C=1.0, Ca=Ca, resolution=Resolution.parse(res),
                 x=_rounded_cone(m.X, d), converged=True, reason="converged", residual=0.0,
                 volume_error=0.0, iterations=1, linear_iterations=2, wall_time=1.0,
                 version="test")


def test_predicted_curvature_extrapolates_exponential_growth():
    res = (10, 1, 4.0, 1.0, 4, 0.2)
    a, b = _cone_state(res, 1.0, 1e-2), _cone_state(res, 2.0, 2e-3)
    ca, cb = (tip_curvature(s.mesh, s.x) for s in (a, b))
    assert predicted_curvature(b, a, 3.0) == pytest.approx(cb * cb / ca, rel=1e-12)
    assert predicted_curvature(b, None, 3.0) == cb
    assert predicted_curvature(a, b, 0.0) == ca   # falling curvature: no extrapolation


def test_solve_adaptive_refines_until_the_tip_is_resolved():
    """With a stand-in for the solver whose tip sharpens with Ca (radius
    d = 0.1 exp(-2 Ca)), the state comes back on a mesh that resolves it, and
    carries the work of every solve."""
    calls = []

    def fake_solve(law, C, Ca, resolution, initial=None, previous=None, quadrature=None, **kw):
        calls.append(resolution)
        # two or more rings get the raised polar order, fewer the default rule
        assert quadrature == ({"q": 25} if resolution.layers >= 2 else None)
        return _cone_state(resolution, Ca, 0.1 * np.exp(-2.0 * Ca))

    p = TipPolicy(order=6)
    st = solve_adaptive(fake_solve, "skalak", 1.0, 2.5, p)
    c = tip_curvature(st.mesh, st.x)
    assert p.tip_size(st.resolution.layers) * c <= p.resolve
    assert calls[0].layers == 0 and len(calls) >= 2
    assert st.iterations == len(calls) and st.linear_iterations == 2 * len(calls)
    # from a resolved neighbour with a predictor, one solve suffices
    calls.clear()
    st2 = solve_adaptive(fake_solve, "skalak", 1.0, 2.6, p, initial=st,
                         previous=_cone_state(st.resolution, 2.4, 0.1 * np.exp(-4.8)))
    assert len(calls) == 1 and st2.resolution.layers >= st.resolution.layers

