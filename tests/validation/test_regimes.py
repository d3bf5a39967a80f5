"""Eq. 4.5's two terms from the committed dataset (analysis/regimes.py)."""
import numpy as np
import pytest

from capscale.analysis.regimes import collapse_fit, share_crossover, stress_terms
from capscale.dataset import load_table

# the spindle branches whose eq. 4.5/4.9 behaviour these tests assert (the hard
# branches, C > 10, are tested in tests/validation/test_hardness.py)
SPINDLE = (0.5, 10.0)


@pytest.fixture(scope="module")
def table():
    return load_table()


def test_the_lateral_share_grows_with_hardness_at_a_given_length(table):
    """At L_c = 2.5 (interpolated along each branch) the lateral term's share
    of eq. 4.5 rises with C over every spindle branch (0.5 <= C <= 10), as eq.
    4.9's C L_c^2 term says it should (the hard branches: tests/validation/
    test_hardness.py)."""
    t = stress_terms(table[(table.law == "skalak") & table.C.between(*SPINDLE)])
    shares = []
    for C, r in sorted(t.groupby("C")):
        r = r.sort_values("Lc")
        assert r.Lc.min() < 2.5 < r.Lc.max(), C
        shares.append(np.interp(2.5, r.Lc, r.lateral_share))
    assert len(shares) >= 5 and np.all(np.diff(shares) > 0), shares


def test_the_lateral_term_takes_over_at_moderate_hardness(table):
    """The share passes 1/2 on the harder branches, rising with L_c (eq. 4.9
    has it fall, as C/L_c^(1/2)), at C L_c^2 of order 20: far below both
    C = L_c^(1/2) (eq. 4.9 with unit prefactors) and the paper's C >> L_c
    (measured on 0.2.0: (C, L_c) = (2, 3.55), (3, 2.47), (5, 1.89), (10, 1.51))."""
    x = share_crossover(table)
    x = x[x.C >= 0.5]
    assert len(x) >= 3 and np.all(x.direction == 1)
    # the crossing moves to shorter capsules as C grows
    x = x.sort_values("C")
    assert np.all(np.diff(x.Lc) < 0)
    assert np.all(x.Lc < x.C ** 2)


# the longest state of the 0.2 dataset, where the spindle branches ended (C = 1, Ca = 6); on
# 0.3 C = 0.5, 1 and 5 go on to L_c = 6.6-7.1 (Ca = 8.5-10)
COLLAPSE_MAX_LC = 5.3


def test_one_formula_for_every_spindle_branch(table):
    """Eq. 4.9 with one prefactor per term, fitted over every spindle branch
    (0.5 <= C <= 10) at 1.5 <= L_c <= 5.3, describes each branch to about 10 %
    (rms relative misfit; measured on 0.3: 0.106, 0.088-0.114 per branch; on 0.2,
    whose branches ended at L_c = 5.3: 0.103)."""
    f = collapse_fit(table[table.Lc <= COLLAPSE_MAX_LC], min_Lc=1.5, min_C=SPINDLE[0],
                     max_C=SPINDLE[1])
    assert f.a > 0 and f.b > 0 and f.hardness[1] >= 10.0
    assert f.rms_relative < 0.15 and max(f.by_branch.values()) < 0.2


@pytest.mark.xfail(strict=True, reason="the longest capsules (L_c 5.3-7.1, Ca to 10) "
                   "leave the two-term formula: rms 0.154, C = 5 0.184 (measured on 0.3)")
def test_one_formula_for_every_spindle_branch_to_its_end(table):
    """The same fit over every state with L_c >= 1.5, to the ends of the branches. Its
    first prefactor falls from 0.102 to 0.093 and the misfit grows to 15 % rms: at
    L_c > 5 Ca grows more slowly than L_c^2.5 with a constant prefactor."""
    f = collapse_fit(table, min_Lc=1.5, min_C=SPINDLE[0], max_C=SPINDLE[1])
    assert f.rms_relative < 0.15 and max(f.by_branch.values()) < 0.2
