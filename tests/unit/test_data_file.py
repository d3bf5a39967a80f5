"""dataset.data_file / file_numerics: a table not yet regenerated on the default numerics is
read from the folder of the older set that made it, and says so."""
from capscale.dataset import data_file, file_numerics
from capscale.solver.numerics import DEFAULT_NUMERICS


def test_an_older_sets_table_is_found_and_labelled(tmp_path):
    old = tmp_path / "numerics-0.2"
    old.mkdir()
    (old / "study.parquet").write_bytes(b"x")
    f = data_file("study.parquet", tmp_path)
    assert f == old / "study.parquet" and file_numerics(f) == "0.2"
    # once the default set's own table exists, it wins
    (tmp_path / "study.parquet").write_bytes(b"y")
    f = data_file("study.parquet", tmp_path)
    assert f == tmp_path / "study.parquet" and file_numerics(f) == DEFAULT_NUMERICS
    # a table nobody made: the default set's path (its reader raises FileNotFoundError)
    assert data_file("missing.parquet", tmp_path) == tmp_path / "missing.parquet"


def test_stability_rows_of_an_older_set_fill_in_only_the_states_not_redone(tmp_path):
    import numpy as np
    import pandas as pd

    from capscale.dataset import load_stability

    assert load_stability(tmp_path).empty

    def rows(Cas, rate):
        return pd.DataFrame(dict(branch="skalak_C1", law="skalak", C=1.0, Ca=Cas,
                                 growth_rate_G=rate))

    (tmp_path / "numerics-0.2").mkdir()
    rows([0.25, 1.25, 4.25], -2.0).to_parquet(tmp_path / "numerics-0.2" / "stability.parquet")
    rows([1.25, 0.25], -1.0).to_parquet(tmp_path / "stability.parquet")
    S = load_stability(tmp_path)
    assert list(S["Ca"]) == [0.25, 1.25, 4.25]
    assert list(S["numerics"]) == [DEFAULT_NUMERICS, DEFAULT_NUMERICS, "0.2"]
    assert np.array_equal(S["growth_rate_G"], [-1.0, -1.0, -2.0])
