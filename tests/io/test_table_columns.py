"""The column-at-a-time path of measurement tables (kinmodels/io/table_columns.py) gives the
readings the cell-by-cell rules give, and hands every cell those rules would refuse back to
them, so that the error names its line and column as before."""

import numpy as np
import pytest

import kinmodels.io.measurement_table as table_module
from kinmodels.errors import MeasurementFileError
from kinmodels.io.measurements import measurements_from_csv, measurements_from_json

CLEAN = ("q1,q2[deg],x,y,z[mm],marker,weight,set\n"
         "0.1,10,0.5,0.25,100,a,1,train\n"
         "-0.2,-20.5,0.4,,200,b,2.5,TEST\n"
         "0.3, 30 ,1e-1,0.3,3e2,a,1,train\n")
JSON = ('{"schema": "kinmodels.measurements", "schema_version": 1,\n'
        ' "columns": ["q1", "q2", "x", "y", "z", "marker"],\n'
        ' "rows": [[0.1, 2, 0.5, 0.25, null, "a"],\n [0.2, -1, 0.4, 0.1, 0.3, 7]]}')


def both(parse, text, monkeypatch):
    fast = parse(text, "t")
    with monkeypatch.context() as m:
        m.setattr(table_module, "fast_cells", lambda *a, **k: None)
        slow = parse(text, "t")
    return fast, slow


@pytest.mark.parametrize("parse,text", [(measurements_from_csv, CLEAN),
                                        (measurements_from_json, JSON)])
def test_the_fast_path_reads_what_the_rules_read(parse, text, monkeypatch):
    fast, slow = both(parse, text, monkeypatch)
    for field in ("q", "positions", "weights", "lines", "markers", "sets"):
        np.testing.assert_array_equal(getattr(fast, field), getattr(slow, field), field)
    assert (fast.position_mask is None) == (slow.position_mask is None)
    if fast.position_mask is not None:
        np.testing.assert_array_equal(fast.position_mask, slow.position_mask)


def test_the_fast_path_is_taken_for_a_clean_file(monkeypatch):
    calls = []
    real = table_module.fast_cells
    monkeypatch.setattr(table_module, "fast_cells",
                        lambda *a, **k: calls.append(out := real(*a, **k)) or out)
    measurements_from_csv(CLEAN, "t")
    assert calls and calls[0] is not None


@pytest.mark.parametrize("cell,words", [
    ("1_000", "expected a number"), ("\u0661", "expected a number"),
    ("1" * 150, "expected a number"), ("nan", "not finite"), ("1e400", "not finite"),
    ("20000", "beyond any physical size"),
])
def test_a_cell_the_rules_refuse_is_named_by_line_and_column(cell, words):
    text = CLEAN.replace("0.4,,200", f"{cell},,200")
    with pytest.raises(MeasurementFileError, match=words) as err:
        measurements_from_csv(text, "t")
    assert err.value.line == 3 and err.value.column == 3


def test_a_json_boolean_is_no_number_and_a_bad_set_is_named():
    with pytest.raises(MeasurementFileError, match="line 4"):
        measurements_from_json(JSON.replace("[0.2, -1,", "[0.2, true,"), "t")
    with pytest.raises(MeasurementFileError, match="set must be 'train' or 'test'"):
        measurements_from_csv(CLEAN.replace("TEST", "held"), "t")
