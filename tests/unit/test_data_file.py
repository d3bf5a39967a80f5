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
