"""The quadrature study (``make quadrature``, studies/quadrature_study.py,
data/quadrature.json) bears out what README ("Known limits") and
book/validation.md ("Quadrature") say about the default rule of numerics 0.3.

Per state, the nodal single-layer velocity error (over G a) of each rule
against the reference rule, the reference against a finer one, and for the
pointed end of C = 1 what re-solving with the strongest rule of the study
changes in the measurements.  On 0.2 (git history) the default rule was the
one that limited the lengths at the long ends; on 0.3 it is not.
"""
import json

import pytest

from capscale.dataset import data_dir

# the states of studies/quadrature_study.py (a copy of its ENDS: the tests do not import
# the study scripts), and the long pointed end
STATES = ["skalak_C1/Ca_3.00000.npz", "skalak_C1/Ca_6.00000.npz", "skalak_C0.5/Ca_5.00000.npz",
          "skalak_C0.1/Ca_2.87500.npz", "skalak_C5/Ca_6.00000.npz",
          "neo-hookean/Ca_0.40000.npz", "skalak_C1/Ca_1.00000.npz"]
LONG_END = "skalak_C1/Ca_6.00000.npz"
WITHOUT_LAYERED_RULE = ("q32", "q40", "q25-aniso")   # no anisotropic pieces, or default bands


@pytest.fixture(scope="module")
def study():
    return json.loads((data_dir() / "quadrature.json").read_text())


def errors(study, name):
    return {k: v["max"] for k, v in study[name]["errors"].items()}


def test_the_study_holds_its_states_and_its_reference_is_converged(study):
    """Every state studied is one of the study's, its reference agrees with a finer
    rule to 2e-6 G a, and the pointed end of C = 1 is among them."""
    assert set(study) <= set(STATES) and LONG_END in study and len(study) >= 3
    for name in study:
        assert errors(study, name)["reference vs finer"] <= 2e-6, name


@pytest.mark.xfail(strict=True, reason="the 0.3 study has 3 of its 7 states so far: "
                   "`make quadrature` resumes it")
def test_the_study_covers_all_seven_states(study):
    assert set(study) == set(STATES)


def test_the_default_rule_is_as_accurate_as_the_reference_can_tell(study):
    """The default rule's largest nodal error is at most twice the reference's own
    uncertainty (reference vs finer) or 2e-7 G a, whichever is larger: the study
    cannot resolve it further.  (Measured: 1.5e-7, 1.1e-6, 1.7e-7 against 3.9e-8,
    1.1e-6, 1.6e-7.)"""
    for name in study:
        e = errors(study, name)
        assert e["default"] <= max(2 * e["reference vs finer"], 2e-7), (name, e)


def test_the_rules_without_the_layered_pieces_are_far_worse(study):
    """Raising the polar order alone (q = 32, 40), or adding the anisotropic pieces
    without the wider bands, leaves errors at least 100 times the default's; the
    strongest rule of 0.2's study (q = 40 with both) is itself worse than the
    default at the long end."""
    for name in study:
        e = errors(study, name)
        for rule in WITHOUT_LAYERED_RULE:
            assert e[rule] >= 100 * e["default"], (name, rule, e)
    e = errors(study, LONG_END)
    assert e["q40-aniso-wide"] > e["default"]


def test_the_long_ends_lengths_are_not_limited_by_the_quadrature(study):
    """Re-solving the pointed end of C = 1 (Ca = 6) with another accurate rule moves
    the lengths and the area by less than 1e-6, a tenth of the issue's 1e-5 (on 0.2
    the same re-solve moved L_c by 7.8e-5), and the curvatures by less than 1e-4."""
    r = study[LONG_END]["resolve"]
    assert r["converged"], r
    ch = r["change"]
    assert max(ch[k] for k in ("Lc", "Sc", "Wc", "area_ratio")) < 1e-6, ch
    assert max(ch["C_xy"], ch["C_xz"]) < 1e-4, ch
