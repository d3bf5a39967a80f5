"""Small-deformation theory for a spherical capsule in planar extension.

Derivation (lambda = 1, first order in Ca, units a, Gs, mu G): at steady state
the membrane is at rest, so to first order it carries the traction of a rigid
sphere in the strain E = diag(1, -1, 0), Delta f = 5 E.n = 5 [Y n + grad_s Y / 2]
with Y = n.E.n (an l = 2 harmonic).  A linear membrane (area modulus K = Ga/Gs,
shear modulus 1) displaced by w = A Y n + B grad_s Y has tension
tau = K (2A - 6B) Y P + 2B (grad grad Y + 3 Y P); with div(grad grad Y) = -5 grad Y
on the unit sphere, equilibrium div_s tau = -Delta f gives
    normal:      2 K (2A - 6B) = 5,      tangential:  K (2A - 6B) - 4B = -5/2,
so B = 5/4 and A = 15/4 + 5/(4K).  The tip and top move by +A Ca and -A Ca:
    D = (L - S)/(L + S) = (5/4) (3 + 1/K) Ca,   K = 1 + 2C (Skalak), 3 (neo-Hookean).
(Simple shear of rate G has half this strain rate: D = (5/4)(2 + nu)/(1 + nu) Ca with
nu = (K - 1)/(K + 1), the classical Barthes-Biesel result.)  The slope is extracted
from Ca and 2 Ca by Richardson extrapolation of D/Ca.
"""
import pytest

import capscale
from capscale.analysis.predictions import small_deformation_slope


# C = -0.25 (area modulus K = 1/2) is probed at smaller Ca: from the sphere its
# continuation stalls at Ca ~ 0.008 (the compressed top point; see book/softer)
@pytest.mark.parametrize("law,C,ca", [("skalak", 1.0, 0.005), ("neo-hookean", 0.0, 0.005),
                                      ("skalak", 0.1, 0.005), ("skalak", -0.25, 0.002)])
def test_deformation_slope_matches_first_order_theory(law, C, ca):
    ratios = []
    for Ca in (ca, 2 * ca):
        st = capscale.solve(law, C, Ca, resolution=8)
        assert st.converged, st.reason
        Lc, Sc, _ = st.extents()
        ratios.append((Lc - Sc) / (Lc + Sc) / Ca)
    slope = 2 * ratios[0] - ratios[1]
    assert slope == pytest.approx(small_deformation_slope(law, C), rel=0.01)
