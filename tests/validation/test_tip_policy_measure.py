"""Which tip curvature the ring rule reads (solver/adaptive.py, the policy's
``curvature`` field), on the dataset's C = 0.5 long end: the node value of the
blunter section is grid-scale noise there, the fit is not."""
import numpy as np
import pytest

from capscale.analysis.measure import edge_curvature, section_curvature
from capscale.dataset import data_dir
from capscale.solver.adaptive import TipPolicy, predicted_curvature, tip_curvature
from capscale.solver.state import State

CAS = (8.5, 8.75, 9.0)


def _states():
    folder = data_dir() / "states" / "skalak_C0.5"
    paths = [folder / f"Ca_{ca:.5f}.npz" for ca in CAS]
    if not all(p.is_file() for p in paths):
        pytest.skip("the C = 0.5 long end is not in this dataset")
    return [State.load(p) for p in paths]


def test_fitted_tip_curvature_is_smooth_along_the_branch_where_the_node_value_is_not():
    states = _states()
    fit = np.array([tip_curvature(s.mesh, s.x, "fit") for s in states])
    node = np.array([tip_curvature(s.mesh, s.x, "node") for s in states])
    for s, c in zip(states, fit, strict=True):
        tip = s.mesh.node_of("tip")
        both = [abs(edge_curvature(s.mesh, s.x, tip, p)) for p in (2, 1)]
        assert c == pytest.approx(max(both), rel=1e-12)
    # the fit grows by a few per cent per step in Ca (C_xy ~ 1100-1200) ...
    assert np.all(np.abs(np.diff(np.log(fit))) < 0.1)
    # ... the node value jumps: the xz section's second derivative at the tip
    # node is noise on rings graded for the xy section
    assert node.max() > 3.0 * fit.max()
    tip = states[-1].mesh.node_of("tip")
    xz_node = section_curvature(states[-1].mesh, states[-1].x, tip, 1)
    xz_fit = edge_curvature(states[-1].mesh, states[-1].x, tip, 1)
    assert abs(xz_node) > 10.0 * abs(xz_fit)
    # so the rule asks for more rings on the node value than the fit needs
    node_rule, fit_rule = TipPolicy(), TipPolicy(curvature="fit")
    a, b = states[1], states[2]
    assert fit_rule.layers_for(predicted_curvature(b, a, 9.25, "fit")) == b.resolution.layers
    assert node_rule.layers_for(predicted_curvature(b, a, 9.25, "node")) > b.resolution.layers


def test_policy_curvature_field_is_validated():
    assert TipPolicy.parse("auto:curvature=fit").curvature == "fit"
    assert TipPolicy().curvature == "node"
    with pytest.raises(ValueError, match="curvature"):
        TipPolicy(curvature="mean")
