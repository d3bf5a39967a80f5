"""The tip policy: rings chosen from the tip curvature (solver/adaptive.py)."""
import numpy as np
import pytest

from capscale.solver.adaptive import (TipPolicy, is_policy, predicted_curvature,
                                      solve_adaptive, tip_curvature)
from capscale.solver.geometry import Resolution, build_mesh
from capscale.solver.state import State

from .test_geometry import _rounded_cone

# the policy without the options a numerics set may switch on (rim strips, the
# layered rule's pieces and near band, the Newton closest point): the tests of
# the ring rule state them, so that they hold under every set
PLAIN = dict(rim=0, rim_resolve=0.0, aniso_layered=0.0, near_layered=0.0,
             projection="gauss-newton")


def test_layers_are_the_fewest_that_resolve_the_curvature():
    p = TipPolicy(**PLAIN)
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

    p = TipPolicy(order=6, **PLAIN)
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



def test_refine_start_resolves_the_start_on_the_finer_mesh_before_stepping():
    """With ``refine_start``, a step whose target needs more rings is taken
    from the start re-solved at its own Ca on the finer mesh; without it (the
    default), from the start itself.  A failed refinement falls back."""
    calls = []
    fail_at = []

    def fake_solve(law, C, Ca, resolution, initial=None, previous=None, quadrature=None, **kw):
        calls.append((Ca, resolution.layers, initial.Ca, initial.resolution.layers))
        st = _cone_state(resolution, Ca, 0.1 * np.exp(-2.0 * Ca))
        if Ca in fail_at:
            from dataclasses import replace
            st = replace(st, converged=False, reason="stand-in failure")
        return st

    p = TipPolicy(order=6, **PLAIN)
    prev = _cone_state(p.resolution(1), 1.0, 0.1 * np.exp(-2.0))
    start = _cone_state(p.resolution(1), 2.0, 0.1 * np.exp(-4.0))
    plain = solve_adaptive(fake_solve, "skalak", 1.0, 2.5, p, initial=start, previous=prev)
    finer = calls[0][1]
    assert finer > 1 and plain.resolution.layers >= finer
    assert calls[0] == (2.5, finer, 2.0, 1)
    calls.clear()
    q = TipPolicy(order=6, refine_start=1, **PLAIN)
    st = solve_adaptive(fake_solve, "skalak", 1.0, 2.5, q, initial=start, previous=prev)
    assert calls[:2] == [(2.0, finer, 2.0, 1), (2.5, finer, 2.0, finer)]
    assert st.resolution.layers >= finer and st.iterations == len(calls)
    # a start already on the target's mesh, or a step down, is not re-solved
    calls.clear()
    solve_adaptive(fake_solve, "skalak", 1.0, 2.6, q, initial=st, previous=start)
    assert [c[0] for c in calls][:1] == [2.6]
    calls.clear()
    solve_adaptive(fake_solve, "skalak", 1.0, 1.5, q, initial=start)
    assert calls[0][0] == 1.5
    # the refinement fails: the step is taken from the start as without the option,
    # and the failed re-solve's work is counted in the state
    calls.clear()
    fail_at.append(2.0)
    st = solve_adaptive(fake_solve, "skalak", 1.0, 2.5, q, initial=start, previous=prev)
    assert calls[:2] == [(2.0, finer, 2.0, 1), (2.5, finer, 2.0, 1)]
    # bookkeeping, not timing: each stand-in solve reports wall_time = 1.0
    assert st.converged and st.iterations == len(calls)
    assert st.wall_time == pytest.approx(float(len(calls)))
    assert TipPolicy.parse("auto:refine_start=1").refine_start == 1
    with pytest.raises(ValueError):
        TipPolicy(refine_start=2)


def test_a_failed_refinement_keeps_the_coarser_state_with_the_work_of_both():
    """Without a predictor the step's rings are the start's; the tip then
    needs more, and when that re-solve fails the state is the coarser one,
    says why, and counts the failed solve's iterations and time."""
    from dataclasses import replace
    calls = []

    def fake_solve(law, C, Ca, resolution, initial=None, previous=None, quadrature=None, **kw):
        calls.append(resolution.layers)
        st = _cone_state(resolution, Ca, 0.1 * np.exp(-2.0 * Ca))
        if len(calls) > 1:   # every re-solve on more rings fails
            st = replace(st, converged=False, reason="stand-in failure")
        return st

    p = TipPolicy(order=6, **PLAIN)
    start = _cone_state(p.resolution(1), 1.0, 0.1 * np.exp(-2.0))
    st = solve_adaptive(fake_solve, "skalak", 1.0, 2.5, p, initial=start)
    assert len(calls) == 2 and calls[1] > calls[0]
    assert st.converged and st.resolution.layers == calls[0]
    assert "refinement" in st.reason and "stand-in failure" in st.reason
    # bookkeeping, not timing: each stand-in solve reports wall_time = 1.0
    assert st.iterations == 2 and st.linear_iterations == 4 and st.wall_time == 2.0


def test_rim_strips_are_the_fewest_that_resolve_the_rim_curvature():
    from capscale.solver.adaptive import rim_curvature

    fixed = TipPolicy(rim=2, rim_resolve=0.0)
    assert fixed.strips_for(1e4) == 2 and fixed.resolution(0).rim == 2
    p = TipPolicy(**dict(PLAIN, rim=3, rim_resolve=10.0))
    assert p.adaptive_rim and p.resolution(2).rim == 0
    for c in np.geomspace(1.0, 1e4, 30):
        r = p.strips_for(c)
        assert p.rim_ratio ** r * c <= p.rim_resolve or r == p.rim
        assert r == 0 or p.rim_ratio ** (r - 1) * c > p.rim_resolve
    # two or more strips get the rim's rule (anisotropic angular pieces), rings
    # alone the layered order; the caller's overrides win
    assert p.quadrature(2, None, 2) == {"q": 25, "aniso": 4.0}
    assert p.quadrature(2, None, 1) == {"q": 25}
    assert p.quadrature(0, {"q": 30}, 3) == {"q": 30, "aniso": 4.0}
    assert TipPolicy(**dict(PLAIN, q_rim=40, aniso_rim=0.0)).quadrature(0, None, 2) == {"q": 40}
    with pytest.raises(ValueError, match="aniso_rim"):
        TipPolicy(aniso_rim=0.5)
    # the layered rule and the projection: off in the plain policy, the
    # numerics set decides the default (test_numerics)
    nxt = TipPolicy.parse("auto:10,aniso_layered=2,near_layered=1,projection=active-set")
    assert nxt.quadrature(1) == {"projection": "active-set"}
    assert nxt.quadrature(2) == {"q": 25, "aniso": 2.0, "near": 1.0, "projection": "active-set"}
    assert nxt.quadrature(0, None, 2) == {"q": 25, "aniso": 4.0, "near": 1.0,
                                           "projection": "active-set"}
    plain = TipPolicy(**PLAIN)
    assert plain.quadrature(2) == {"q": 25} and plain.quadrature(1) is None
    # the subdivided near rule: only where the polar order is raised (two or more rings)
    sub = TipPolicy.parse("auto:10,subdivide_layered=1.5")
    assert sub.quadrature(2)["subdivide"] == 1.5 and "subdivide" not in (sub.quadrature(1) or {})
    for bad in ("aniso_layered=0.5", "near_layered=3", "projection=gauss",
                "subdivide_layered=0.5"):
        with pytest.raises(ValueError, match="tip policy"):
            TipPolicy.parse("auto:10," + bad)
    assert p.admits(p.resolution(1, 2)) and not p.admits(Resolution.parse(
        "10,1,4,1,1,0.2,4,0.25")) and not fixed.admits(p.resolution(1, 1))
    # the measured rim curvature is the x = 0 section's at the front point
    m = build_mesh((10, 1, 4.0, 1.0, 0, 0.25, 3, 0.2))
    from .test_geometry import _rounded_lens
    assert rim_curvature(m, _rounded_lens(m.X, 1e-2)) == pytest.approx(
        (1 + 0.5 / 1e-2) / 0.09, rel=1e-5)


def test_solve_adaptive_adds_rim_strips_when_the_rim_sharpens():
    """A stand-in solver whose rim sharpens with Ca: the converged state comes
    back with the strips its rim curvature needs, and never fewer than its start."""
    from capscale.solver.adaptive import rim_curvature

    from .test_geometry import _rounded_lens

    calls = []

    def fake_solve(law, C, Ca, resolution, initial=None, previous=None, quadrature=None, **kw):
        calls.append(resolution)
        m = build_mesh(resolution)
        return State(law="skalak", C=0.1, Ca=Ca, resolution=resolution,
                     x=_rounded_lens(m.X, 1.0 / (1 + 10 * Ca), squash=0.5), converged=True,
                     reason="converged", residual=0.0, volume_error=0.0, iterations=1,
                     linear_iterations=1, wall_time=1.0, version="test")

    p = TipPolicy(order=6, rim=3, rim_resolve=10.0)
    st = fake_solve("skalak", 0.1, 0.1, p.resolution(0))
    calls.clear()
    out = solve_adaptive(fake_solve, "skalak", 0.1, 2.0, p, initial=st)
    need = p.strips_for(rim_curvature(out.mesh, out.x))
    assert out.resolution.rim == need > 0 and calls[-1].rim == need
    # chosen from the start, then refined (an unresolved rim measures too blunt: maybe twice)
    strips = [c.rim for c in calls]
    assert len(calls) >= 2 and strips[0] == 0 and strips == sorted(strips)
    back = solve_adaptive(fake_solve, "skalak", 0.1, 2.1, p, initial=out)
    assert back.resolution.rim >= out.resolution.rim
