"""Long validation runs (minutes): `make test-slow` or `pytest -m slow`."""
import numpy as np
import pytest

import capscale

pytestmark = pytest.mark.slow


def test_resolution_convergence_c1_ca1():
    """Skalak C = 1, Ca = 1 from the sphere: Lc, Sc, Wc agree to < 1e-5
    (relative) between the default (the tip policy) and the finer policy of
    the convergence table, and the finer one has the higher order."""
    a = capscale.solve("skalak", 1.0, 1.0)
    b = capscale.solve("skalak", 1.0, 1.0, resolution="auto:12,0.5,30", initial=a)
    assert a.converged and b.converged and b.resolution.order > a.resolution.order
    ea, eb = np.array(a.extents()), np.array(b.extents())
    assert np.all(np.abs(ea / eb - 1) < 1e-5), (ea, eb)


@pytest.mark.parametrize("law,C,Ca_max", [("skalak", 1.0, 3.0), ("skalak", 5.0, 5.0),
                                          ("skalak", 0.5, 3.5), ("skalak", 0.1, 2.0)])
def test_reach_of_the_branches(law, C, Ca_max):
    st = capscale.solve(law, C, 0.5)
    Ca = 0.5
    while st.converged and Ca < Ca_max - 1e-9:
        Ca = min(Ca + 0.25, Ca_max)
        st = capscale.solve(law, C, Ca, initial=st)
    assert st.converged, f"stopped at Ca = {Ca}: {st.reason}"
