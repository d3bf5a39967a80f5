"""Which refinement removes the error of the flat capsules' widths: the
committed comparison (``make mesh-options``, studies/mesh_options.py,
data/mesh_options.parquet) bears out what README ("Known limits") and
book/validation.md ("Where the error of the flat capsules comes from") say.

Each row is a dataset state re-solved on one option from that state alone:
the dataset's policy ``auto`` (order 10, rings at the tip), ``auto:12`` (the
order raised), and order 10 with one or two strips graded towards the rim
(``auto:10,rim=1``, ``auto:10,rim=2,q_layered=40,aniso_rim=0``), against a reference refined
in order, tip, rim and polar order (``auto:12,0.5,40,rim=2,aniso_rim=0``).
"""
import numpy as np
import pandas as pd
import pytest

from capscale.analysis.convergence import resolution_changes
from capscale.dataset import data_dir, data_file
from tests.helpers import skip_unless_default_numerics

REFERENCE = "auto:12,0.5,40,rim=2,aniso_rim=0"
AUTO, ORDER12, RIM1 = "auto", "auto:12", "auto:10,rim=1"
RIM2 = "auto:10,rim=2,q_layered=40,aniso_rim=0"
WIDTHS = ("Lc", "Sc", "Wc", "area_ratio")
TENSIONS = ("tau_L_y", "tau_W_y", "tau_L_z", "tau_max")
FLAT = [("skalak", 0.1), ("skalak", 0.0), ("neo-hookean", 0.0)]   # rims with C_yz > 20


@pytest.fixture(scope="module")
def table():
    return pd.read_parquet(data_file("mesh_options.parquet"))


# the solves of the study that did not converge (book/validation.md), all "Newton
# stagnated" from the dataset's state on another mesh: one strip at the end of C = 0.1
# (two strips converge), order 12 and one strip at the pointed end of C = 1 (probably the
# cheap Newton Jacobian there, which SolverOptions.slow_newton addresses; not re-run with it)
KNOWN_FAILURES = {(RIM1, "skalak", 0.1, 2.875), (ORDER12, "skalak", 1.0, 6.0),
                  (RIM1, "skalak", 1.0, 6.0)}


def worst(table, option, quantities, flat_only=True):
    """Per state, the largest relative change of ``quantities`` against the
    reference (the known failures left out)."""
    ch = resolution_changes(table, quantities, coarse=option, fine=REFERENCE)
    if flat_only:
        keep = np.zeros(len(ch), dtype=bool)
        for law, C in FLAT:
            keep |= (ch.law == law).to_numpy() & np.isclose(ch.C, C)
        ch = ch[keep]
    # a failed option's row has no measurements (NaN): left out
    rel = ch.set_index(["law", "C", "Ca"])[[f"{q}_rel" for q in quantities]]
    return rel.dropna().max(axis=1)


def test_every_option_ran_on_every_state_and_the_reference_is_finest(table):
    failed = {(r.resolution, r.law, round(r.C, 10), round(r.Ca, 10))
              for r in table[~table.converged].itertuples()}
    assert failed <= KNOWN_FAILURES, failed
    for (_, _, _), g in table.groupby(["law", "C", "Ca"]):
        assert set(g.resolution) == {AUTO, ORDER12, RIM1, RIM2, REFERENCE}
        ref = g[g.resolution == REFERENCE]
        assert len(ref) == 1 and bool(ref.converged.iloc[0])
        assert (g.nodes.dropna() <= ref.nodes.iloc[0]).all()
    # the flat states of the study are the ones with a sharp rim
    flat = table[table.resolution == REFERENCE]
    assert len(worst(table, AUTO, WIDTHS)) >= 3 and (flat.C_yz.max() > 30)


def test_rim_strips_beat_the_order_on_the_flat_capsules(table):
    """Order 10 with one strip towards the rim is far closer to the reference
    than the dataset's policy and than order 12 without strips, on every flat
    state where it converged (measured: 88-374 and 9-68 times)."""
    auto, order12, rim1 = (worst(table, o, WIDTHS) for o in (AUTO, ORDER12, RIM1))
    auto, order12 = auto[rim1.index], order12[rim1.index]
    assert len(rim1) >= 3
    assert (auto / rim1 > 50).all(), pd.DataFrame(dict(auto=auto, rim1=rim1))
    assert (order12 / rim1 > 5).all(), pd.DataFrame(dict(order12=order12, rim1=rim1))


def test_two_rim_strips_meet_the_issue_targets_on_the_flat_capsules(table):
    """The targets of the tip-discretisation issue (1e-5 in the lengths and
    the area, 1 % in the curvatures and tensions) hold with two strips on
    every flat state, the rim curvature C_yz included (measured: 2.1e-6,
    0.8 %); on the dataset's policy they do not."""
    assert worst(table, RIM2, WIDTHS).max() <= 1e-5
    assert worst(table, RIM2, ("C_xy", "C_xz", "C_yz") + TENSIONS).max() <= 1e-2
    assert worst(table, AUTO, WIDTHS).max() > 1e-4


def test_recomputed_row_matches_the_table(table):
    """One row solved again (C = 0.1, Ca = 1.5, one rim strip, from the
    dataset's state): the table holds what the solver gives."""
    skip_unless_default_numerics(data_file("mesh_options.parquet"))
    import capscale
    from capscale.analysis.measure import measure

    st = capscale.load(data_dir() / "states" / "skalak_C0.1" / "Ca_1.50000.npz")
    f = capscale.solve("skalak", 0.1, 1.5, resolution=RIM1, initial=st)
    assert f.converged and f.resolution.rim == 1
    m = measure(f)
    row = table[(table.resolution == RIM1) & np.isclose(table.C, 0.1) & np.isclose(table.Ca, 1.5)]
    assert len(row) == 1
    for q in WIDTHS + ("C_yz", "tau_max"):
        assert getattr(m, q) == pytest.approx(float(row[q].iloc[0]), rel=1e-7), q
