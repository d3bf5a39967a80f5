"""The quadrature study (``make quadrature``, studies/quadrature_study.py,
data/quadrature.json) bears out what README ("Known limits") and
book/validation.md ("Quadrature") say.

Per state, the nodal single-layer velocity error (over G a) of each rule
against the reference rule, the reference against a finer one, and for three
states what re-solving with the strongest rule changes in the measurements.
"""
import json

import pytest

from capscale.dataset import data_dir

LONG_ENDS = ["skalak_C1/Ca_6.00000.npz", "skalak_C5/Ca_6.00000.npz"]


@pytest.fixture(scope="module")
def study():
    return json.loads((data_dir() / "quadrature.json").read_text())


def test_the_reference_rule_is_converged(study):
    """Every state's reference agrees with a finer rule to 1e-5 G a, and at
    the long ends (where the rules are compared) far below the errors it
    measures.  (On the flat C = 0.1, Ca = 2.875 the two differ by a nearly
    uniform 8e-6: book/validation.md.)"""
    assert len(study) >= 7
    for name, r in study.items():
        assert r["errors"]["reference vs finer"]["max"] <= 1e-5, name
    for name in LONG_ENDS:
        e = study[name]["errors"]
        assert e["reference vs finer"]["max"] <= 0.01 * e["default"]["max"], name


def test_raising_the_polar_order_alone_plateaus_at_the_long_ends(study):
    """At the pointed ends q = 40 alone stays more than 10 times above the
    rule with anisotropic pieces and wider bands (polar 0.6, near 1.0) at the
    same q, which cuts the default's error by more than 10; at C = 1 q = 40
    barely improves on the default at all."""
    for name in LONG_ENDS:
        e = {k: v["max"] for k, v in study[name]["errors"].items()}
        assert e["q40"] >= 10 * e["q40-aniso-wide"], (name, e)
        assert e["q40-aniso-wide"] <= 0.1 * e["default"], (name, e)
        assert e["q40-aniso-wide"] < e["q25-aniso-wide"] < e["q25-aniso"], (name, e)
    e = study["skalak_C1/Ca_6.00000.npz"]["errors"]
    assert e["q40"]["max"] >= 0.5 * e["default"]["max"]


def test_the_long_ends_lengths_are_limited_by_the_quadrature(study):
    """Re-solving the pointed ends with the strong rule moves L_c by more than
    the issue's 1e-5, at C = 1 and 5 (Ca = 6) and at the end of the flat
    C = 0.1 (Ca = 2.875, whose tip is as sharp): the dataset's rule is what
    limits the lengths there."""
    for name in [*LONG_ENDS, "skalak_C0.1/Ca_2.87500.npz"]:
        r = study[name]["resolve"]
        assert r["converged"] and r["change"]["Lc"] > 1e-5, (name, r)
