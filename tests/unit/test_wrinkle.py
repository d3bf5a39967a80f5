"""analysis/wrinkle.py: the mesh's mode told apart from the shape's modes."""
import numpy as np
import pandas as pd

from capscale.analysis.wrinkle import mesh_mode_rate, mesh_mode_rates, unshared


def test_the_mesh_mode_is_the_largest_eigenvalue_no_other_mesh_has():
    shape = [-0.0517, -0.0725]                      # the same on both meshes
    coarse = [shape[0], -0.0645, shape[1]]          # its own mode second
    fine = [-0.0368, shape[0] + 2e-6, shape[1]]     # its own mode rightmost
    assert mesh_mode_rate(coarse, [fine]) == -0.0645
    assert mesh_mode_rate(fine, [coarse]) == -0.0368
    assert np.isnan(mesh_mode_rate(shape, [shape]))


def test_an_eigenvalue_below_the_other_meshes_computed_range_is_not_the_meshs_own():
    """The rightmost few are computed on each mesh: one below all of another mesh's
    may be a mode that mesh did not reach."""
    other = [-0.05, -0.07]
    e = [-0.05 + 1e-6, -0.06, -0.07, -0.09]
    assert unshared(e, [other]).tolist() == [False, True, False, False]
    assert np.isnan(mesh_mode_rate([-0.05, -0.09], [other]))
    assert unshared(e, [other], shared=0.02).tolist() == [False] * 4


def test_rates_of_a_table_need_a_second_mesh():
    T = pd.DataFrame(dict(law="skalak", C=[0.1, 0.1, 0.1], Ca=[0.38, 0.38, 0.4],
                          order=[8, 10, 8],
                          eigenvalues_re=[[-0.036, -0.1], [0.0017, -0.1], [-0.14, -0.2]]))
    r = mesh_mode_rates(T)
    assert r.tolist()[:2] == [-0.036, 0.0017] and np.isnan(r.iloc[2])


def test_rates_follow_the_rows_not_the_index_labels():
    """Tables concatenated without a new index repeat labels; each row keeps its own rate."""
    a = pd.DataFrame(dict(law="skalak", C=[0.1, 0.1], Ca=[0.38, 0.38], order=[8, 10],
                          eigenvalues_re=[[-0.036, -0.1], [0.0017, -0.1]]))
    b = pd.DataFrame(dict(law="skalak", C=[0.1], Ca=[0.38], order=[12],
                          eigenvalues_re=[[0.047, -0.1]]))
    T = pd.concat([a, b])                                   # labels 0, 1, 0
    r = mesh_mode_rates(T)
    assert r.index.tolist() == [0, 1, 0] and r.tolist() == [-0.036, 0.0017, 0.047]
