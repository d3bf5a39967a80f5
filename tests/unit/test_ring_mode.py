"""Telling the tip rings' own mode from the shape's modes."""
import numpy as np
import pandas as pd
import pytest

from capscale.analysis.ring_mode import has_rings, ring_mode_rows


def row(Ca, resolution, eigs, Lc=2.3, order=10):
    return dict(law="skalak", C=300.0, Ca=Ca, order=order, resolution=resolution,
                tau_min=60.0, Lc=Lc, eigenvalues_re=list(eigs))


def test_has_rings_reads_the_layers_field():
    assert has_rings("10,1,4,1,1,0.2") and not has_rings("10,1,4")
    assert not has_rings("10,1,4,1,0,0.25")


def test_the_ring_meshs_own_eigenvalue_is_the_one_the_plain_mesh_lacks():
    plain = [-3.659, -5.2149, -6.823, -7.3026]
    T = pd.DataFrame([
        row(19.5, "10,1,4", plain),
        row(19.5, "10,1,4,1,1,0.2", [2.438, -3.6589, -5.215, -6.8226]),     # grows
        row(19.5, "12,1,4,1,1,0.2", [-3.6590, -5.0, -5.2149, -6.823], order=12),  # inside
        row(15.0, "10,1,4", [-3.16, -4.59, -6.02, -6.08], Lc=2.06),
        row(15.0, "10,1,4,1,1,0.2", [-3.16, -4.59, -6.02, -6.08], Lc=2.06 * (1 + 1e-7)),
    ])
    T.index = [4, 4, 7, 7, 7]      # repeated labels, as after pd.concat
    R = ring_mode_rows(T).set_index(["Ca", "order"])
    assert R.loc[(19.5, 10), "ring_mode"] == 2.438 and R.loc[(19.5, 10), "rate"] == 2.438
    assert R.loc[(19.5, 10), "plain"] == -3.659 and R.loc[(19.5, 12), "plain_order"] == 10
    assert np.isclose(R.loc[(19.5, 10), "shape_gap"], 4e-4 / 7.3026)
    assert R.loc[(19.5, 12), "ring_mode"] == -5.0 and R.loc[(19.5, 12), "rate"] == -3.659
    assert np.isnan(R.loc[(15.0, 10), "ring_mode"]) and R.loc[(15.0, 10), "shape_gap"] == 0
    assert np.isclose(R.loc[(15.0, 10), "Lc_gap"], 1e-7)
    with pytest.raises(ValueError, match="without rings"):
        ring_mode_rows(T[T["Ca"] == 19.5].iloc[1:])


def test_a_ring_mesh_may_have_several_own_eigenvalues_and_they_are_counted():
    """Ratio 0.1 at C = 300, Ca 19.5 has three eigenvalues the plain mesh lacks; an
    unshared one below the plain mesh's computed range is not counted as the ring's
    (the plain mesh did not compute there) and shows in shape_gap instead."""
    plain = [-3.659, -5.2149, -6.823, -7.3026]
    T = pd.DataFrame([
        row(19.5, "10,1,4", plain),
        row(19.5, "10,1,4,1,1,0.1", [32.59, 13.72, 0.688, -3.6591]),
        row(19.5, "10,1,4,1,1,0.35", [-3.659, -5.2149, -6.823, -7.3026]),
        row(19.5, "10,1,4,1,1,0.3", [-3.659, -5.2149, -6.823, -9.0]),
    ])
    R = ring_mode_rows(T).set_index("resolution")
    assert R.loc["10,1,4,1,1,0.1", "ring_modes"] == 3
    assert R.loc["10,1,4,1,1,0.1", "ring_mode"] == 32.59
    assert np.isclose(R.loc["10,1,4,1,1,0.1", "shape_gap"], 1e-4 / 7.3026)
    assert R.loc["10,1,4,1,1,0.35", "ring_modes"] == 0
    low = R.loc["10,1,4,1,1,0.3"]
    assert low["ring_modes"] == 0 and np.isnan(low["ring_mode"])
    assert np.isclose(R.loc["10,1,4,1,1,0.3", "shape_gap"], (9.0 - 7.3026) / 7.3026)
