"""studies/verdict_change.py: the meshes it builds from a dataset state (no solves)."""
import pytest

import capscale
from tests.helpers import import_study


def test_mesh_changes_replace_fields_other_than_the_order():
    study = import_study("verdict_change")
    changes = study.mesh_changes("nsub=2,tip=16,grade=2,layers=0,rim=0")
    assert changes == dict(nsub=2, tip=16.0, grade=2.0, layers=0, rim=0)
    _, start_file, res = study.study_mesh("skalak", 0.1, 0.38, 8, changes)
    assert start_file.startswith("skalak_C0.1/") and res == "8,2,16,2"
    # without changes, the dataset state's own elements at the order asked for
    _, _, own = study.study_mesh("skalak", 0.1, 0.38, 12)
    r = capscale.Resolution.parse(own)
    assert r.order == 12 and r.nsub == 1 and r.layers >= 1


@pytest.mark.parametrize("text", ["order=12", "nsub=two", "tips=4"])
def test_mesh_changes_refuse_what_is_no_field(text):
    with pytest.raises(ValueError, match="--mesh"):
        import_study("verdict_change").mesh_changes(text)
