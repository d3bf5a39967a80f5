"""The numerics sets: $CAPSCALE_NUMERICS picks the defaults of the tip policy
and the solver options, explicit settings win, an unknown name is an error."""
import json
import os
import subprocess
import sys

import pytest

from capscale.solver.adaptive import TipPolicy
from capscale.solver.newton import SolverOptions
from capscale.solver.numerics import DEFAULT_NUMERICS, PRESETS, NumericsError, selected

PROBE = """
import json
from capscale.solver.adaptive import TipPolicy
from capscale.solver.newton import SolverOptions
from capscale.sweep import read_spec
from capscale.dataset import data_dir
from capscale.solver.numerics import measure_default
b = {x.name: x for x in read_spec(data_dir() / "sweep.toml")}
print(json.dumps(dict(auto=TipPolicy.parse("auto").as_dict(),
                      fixed=TipPolicy.parse("auto:12,0.5,30,rim=0").as_dict(),
                      options=SolverOptions().__dict__,
                      c1=b["skalak_C1"].resolution.as_dict(), c1_options=b["skalak_C1"].options,
                      c1000=b["skalak_C1000"].resolution.as_dict(),
                      edge=measure_default("edge_curvature", "node"))))
"""


def probe(name):
    """The defaults seen by a fresh process with CAPSCALE_NUMERICS=name (None: unset)."""
    env = {k: v for k, v in os.environ.items() if k != "CAPSCALE_NUMERICS"}
    if name is not None:
        env["CAPSCALE_NUMERICS"] = name
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout)


def test_the_default_set_is_the_dataset_numerics():
    assert selected({}) == DEFAULT_NUMERICS == "0.3"
    assert PRESETS["0.2"] == dict(policy={}, options={}, measure={})
    assert probe(None) == probe("0.3")
    d = probe("0.2")
    p = d["auto"]
    assert (p["rim"], p["rim_resolve"], p["aniso_layered"], p["near_layered"],
            p["projection"]) == (0, 0.0, 0.0, 0.0, "gauss-newton")
    assert (d["options"]["slow_newton"], d["options"]["precond_extension"],
            d["options"]["mesh_secant"], d["options"]["switch_rule"]) == (0.0, 1.0, 0, 0)
    assert d["edge"] == "node"   # 0.2: the edge curvatures at the element corner
    # and this process sees the set it was started with
    assert TipPolicy().projection == PRESETS[selected()]["policy"].get("projection",
                                                                       "gauss-newton")
    assert SolverOptions().slow_newton == PRESETS[selected()]["options"].get("slow_newton", 0.0)


def test_the_candidate_set_changes_only_its_fields_and_explicit_settings_win():
    base, cand = probe("0.2"), probe("0.3")
    want = PRESETS["0.3"]
    changed = {k for k in base["auto"] if base["auto"][k] != cand["auto"][k]}
    assert changed == set(want["policy"])
    for k, v in want["policy"].items():
        assert cand["auto"][k] == v
    assert cand["options"] == {**base["options"], **want["options"]}
    assert cand["edge"] == want["measure"]["edge_curvature"] == "fit"
    from capscale.solver.newton import CUT_SWITCH
    assert want["options"]["cut_switch"] == CUT_SWITCH and base["options"]["cut_switch"] == 0.0
    # the order, tip and polar order given in the string stay; rim=0 given wins
    assert cand["fixed"]["order"] == 12 and cand["fixed"]["q_layered"] == 30
    assert cand["fixed"]["rim"] == 0 and cand["fixed"]["projection"] == "newton"
    # the committed sweep file on 0.3: its default branches take the candidate policy,
    # a branch's own resolution string keeps its fields (C = 1000 on order 14)
    assert cand["c1"] == cand["auto"] and base["c1"] == base["auto"]
    assert cand["c1_options"].get("slow_newton") is None   # the file sets none: the default
    assert cand["c1000"] == dict(cand["auto"], order=14)
    assert base["c1000"] == dict(base["auto"], order=14, projection="newton")


def test_an_unknown_set_is_refused_with_the_names():
    with pytest.raises(NumericsError, match="0.2, 0.3"):
        selected({"CAPSCALE_NUMERICS": "0.25"})
    env = dict(os.environ, CAPSCALE_NUMERICS="latest")
    out = subprocess.run([sys.executable, "-c", "import capscale"], env=env, capture_output=True,
                         text=True)
    assert out.returncode != 0 and "not a numerics set" in out.stderr
