"""Tests of kinmodels/io/param_tables.py: parameter tables as JSON and CSV files."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinmodels.errors import KinmodelsError, ParameterError
from kinmodels.io.param_tables import (
    TABLE_LIMIT,
    ParameterTableError,
    parse_parameter_table,
    read_parameter_table,
    table_format,
    table_structure,
    table_text,
    write_parameter_table,
)

NAMES = ("theta1", "d1", "a1", "alpha1")


def test_json_and_csv_read_in_the_models_order(tmp_path):
    (tmp_path / "t.json").write_text('{"a1": 3, "alpha1": 4.5, "theta1": 1, "d1": -2e-3}')
    (tmp_path / "t.csv").write_text("# a comment\nname,value\n\nd1, -2e-3\ntheta1,1\n"
                                    "alpha1,4.5\na1,3\n")
    for f in ("t.json", "t.csv"):
        assert read_parameter_table(tmp_path / f, NAMES).tolist() == [1.0, -2e-3, 3.0, 4.5]


def test_wrapped_json_and_its_structure(tmp_path):
    path = tmp_path / "truth.json"
    path.write_text(json.dumps({"model": "hayati", "structure": "RR:1=beta",
                                "parameters": dict(zip(NAMES, [1, 2, 3, 4]))}))
    assert read_parameter_table(path, NAMES).tolist() == [1, 2, 3, 4]
    assert table_structure(path) == "RR:1=beta"
    (tmp_path / "flat.json").write_text(json.dumps(dict(zip(NAMES, [1, 2, 3, 4]))))
    assert table_structure(tmp_path / "flat.json") is None


def test_format_by_suffix_then_content():
    assert table_format("x.CSV") == "csv" and table_format("x.json") == "json"
    assert table_format("x.txt", ' {"a": 1}') == "json"
    assert table_format("x.txt", "a,1") == "csv"


def assert_table_error(text, fmt, line, column, parameter, message):
    """Parsing ``text`` raises a ParameterTableError (a KinmodelsError) matching ``message``
    that names the source, line, column and parameter, and starts with where it is."""
    with pytest.raises(ParameterTableError, match=message) as info:
        parse_parameter_table(text, NAMES, source="tab", fmt=fmt)
    err = info.value
    assert isinstance(err, KinmodelsError)
    assert (err.file, err.line, err.column, err.parameter) == ("tab", line, column, parameter)
    assert str(err).startswith(f"tab, line {line}, column {column}: ")


@pytest.mark.parametrize("text, fmt, line, column, parameter, message", [
    ('{\n  "theta1": 1,\n  "dd1": 2\n}', "json", 3, 3, "dd1", "did you mean 'd1'"),
    ("theta1,1\nd1,2\nbogus,3\n", "csv", 3, 1, "bogus", "unknown parameter name"),
    ('{"theta1": 1,\n "theta1": 2}', "json", 2, 2, "theta1", "given twice"),
    ("theta1,1\ntheta1,2\n", "csv", 2, 1, "theta1", "first on line 1"),
    ("theta1,1,2\n", "csv", 1, 3, None, "expected 2 cells"),
    (",1\n", "csv", 1, 1, None, "empty parameter name"),
    ('{"theta1": 1,', "json", 1, 14, None, "not valid JSON"),
    ("[1, 2]", "json", 1, 1, None, "expected a JSON object"),
])
def test_bad_tables_name_file_line_column_and_parameter(text, fmt, line, column, parameter,
                                                        message):
    assert_table_error(text, fmt, line, column, parameter, message)


#: (format, value of theta1, words of the error): values that are no finite number.
BAD_VALUES = [
    ("json", "NaN", "finite"), ("json", "1e999", "finite"), ("csv", "inf", "finite"),
    ("csv", "nan", "finite"), ("csv", "abc", "expected a number, got 'abc'"),
    ("json", "true", "expected a number, got True"), ("json", '"1.0"', "expected a number"),
    ("json", "null", "expected a number, got None"), ("json", '{"x": 1}', "a JSON object"),
    # finite, but past where its own round-off passes 0.2 mm (FK once overflowed to inf and
    # convert reported an infinite deviation instead)
    ("csv", "1e308", "theta1 = 1e\\+308 is beyond 1e\\+12"), ("json", "-2e12", "beyond 1e\\+12"),
]


@pytest.mark.parametrize("fmt, value, message", BAD_VALUES)
def test_a_bad_value_names_its_cell(fmt, value, message):
    """The value of theta1 is the second cell of line 1 in either format."""
    text = f'{{"theta1": {value}}}' if fmt == "json" else f"theta1,{value}\n"
    assert_table_error(text, fmt, 1, 2, "theta1", message)


@pytest.mark.parametrize("fmt, text", [("json", '{"theta1": 1, "a1": 2}'),
                                       ("csv", "theta1,1\na1,2\n")])
def test_missing_names_are_listed(fmt, text):
    with pytest.raises(ParameterTableError, match=r"missing 2 parameter\(s\): d1, alpha1"):
        parse_parameter_table(text, NAMES, source="tab", fmt=fmt)


def test_empty_csv_and_unreadable_file(tmp_path):
    with pytest.raises(ParameterTableError, match="no 'name,value' rows"):
        parse_parameter_table("# nothing\nname,value\n", NAMES, fmt="csv")
    with pytest.raises(ParameterTableError, match="cannot read"):
        read_parameter_table(tmp_path / "absent.json", NAMES)
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ParameterTableError, match="cannot read"):
        read_parameter_table(tmp_path / "bin.csv", NAMES)


finite = st.floats(-TABLE_LIMIT, TABLE_LIMIT)


@settings(max_examples=50, deadline=None)
@given(st.lists(finite, min_size=4, max_size=4), st.sampled_from(["json", "csv"]))
def test_written_tables_read_back_exactly(values, fmt):
    text = table_text(NAMES, values, fmt)
    back = parse_parameter_table(text, NAMES, fmt=fmt)
    assert back.tolist() == [float(v) for v in values]  # exact: repr round-trips doubles


def test_a_value_beyond_the_limit_is_neither_written_nor_read():
    with pytest.raises(ParameterError, match="within 1e\\+12 only: a1 is 2e\\+12"):
        table_text(NAMES, [0.0, 0.0, 2e12, 0.0], "csv")
    assert parse_parameter_table(table_text(NAMES, [0, 0, TABLE_LIMIT, 0], "csv"), NAMES,
                                 fmt="csv")[2] == TABLE_LIMIT


def test_write_is_atomic_and_by_suffix(tmp_path):
    write_parameter_table(tmp_path / "t.csv", NAMES, [1, 2, 3, math.pi])
    assert (tmp_path / "t.csv").read_text().splitlines()[0] == "name,value"
    write_parameter_table(tmp_path / "t.json", NAMES, [1, 2, 3, math.pi])
    assert json.loads((tmp_path / "t.json").read_text())["alpha1"] == math.pi
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.json"]  # no temp left
    with pytest.raises(ValueError, match="finite"):
        table_text(NAMES, [1, 2, 3, np.nan])
    with pytest.raises(ValueError, match="4 names"):
        table_text(NAMES, [1, 2, 3])


# ------------------------------------------------------------------ units, frames, stdin
DH_NAMES = ("base_x", "base_rz", "theta1", "d1", "a1", "alpha1", "tool_x", "tool_rz")
DH_UNITS = ("m", "rad", "rad", "m", "m", "rad", "m", "rad")
#: A unit conversion is one multiplication: a few ulps.
UNIT_RTOL = 1e-15


def test_units_in_names_convert_to_si(tmp_path):
    (tmp_path / "t.csv").write_text("name,value\nd1[mm],400\nalpha1[deg],90\ntheta1,0.5\n"
                                    "a1[um],20\nbase_x,0\nbase_rz[mrad],2\ntool_x[cm],3\n"
                                    "tool_rz,0\n")
    values = read_parameter_table(tmp_path / "t.csv", DH_NAMES, units=DH_UNITS)
    np.testing.assert_allclose(values, [0, 2e-3, 0.5, 0.4, 2e-5, math.pi / 2, 0.03, 0],
                               rtol=UNIT_RTOL)
    (tmp_path / "t.json").write_text(json.dumps({"d1[mm]": 400, "alpha1 [deg]": 90,
                                                 "theta1": 0.5, "a1": 2e-5}))
    values = read_parameter_table(tmp_path / "t.json", DH_NAMES)
    np.testing.assert_allclose(values[2:6], [0.5, 0.4, 2e-5, math.pi / 2], rtol=UNIT_RTOL)


def test_a_unit_of_the_wrong_kind_or_unknown_is_named(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("theta1,0\nd1[deg],1\na1,0\nalpha1,0\n")
    with pytest.raises(ParameterTableError, match=r"unknown unit \[deg\]: d1 is a length") \
            as info:
        read_parameter_table(path, DH_NAMES, units=DH_UNITS)
    assert (info.value.line, info.value.parameter) == (2, "d1")
    path.write_text("theta1,0\nd1[nm],1\na1,0\nalpha1,0\n")
    with pytest.raises(ParameterTableError, match=r"unknown unit \[nm\]"):
        read_parameter_table(path, DH_NAMES)


def test_omitted_base_and_tool_are_zero_with_a_note(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("theta1,1\nd1,2\na1,3\nalpha1,4\n")
    notes = []
    values = read_parameter_table(path, DH_NAMES, notes=notes)
    assert values.tolist() == [0, 0, 1, 2, 3, 4, 0, 0]
    assert len(notes) == 1 and "base_x, base_rz, tool_x, tool_rz not given: zero" in notes[0]
    path.write_text("theta1,1\nd1,2\nalpha1,4\n")
    with pytest.raises(ParameterTableError, match="missing 1 parameter.*: a1"):
        read_parameter_table(path, DH_NAMES)


def test_names_fit_and_mismatch_name_what_is_wrong():
    from kinmodels.io.param_tables import mismatch, names_fit

    assert names_fit({"theta1", "d1", "a1", "alpha1"}, DH_NAMES)
    assert not names_fit({"theta1", "d1", "a1"}, DH_NAMES)
    assert mismatch({"theta1", "d1", "a1", "alpha1"}, DH_NAMES) is None
    words = mismatch(["theta1", "d1", "a_1", "alpha1"], DH_NAMES)
    assert words == "unknown a_1 (did you mean 'a1'?); missing a1"


def test_a_table_on_standard_input_is_read_once(monkeypatch):
    import io

    from kinmodels.io.param_tables import table_names

    monkeypatch.setattr("sys.stdin", io.StringIO('{"theta1": 1, "d1[mm]": 2, "a1": 3, '
                                                 '"alpha1": 4}'))
    assert table_names("-") == ("theta1", "d1", "a1", "alpha1")
    assert read_parameter_table("-", DH_NAMES).tolist() == [0, 0, 1, 0.002, 3, 4, 0, 0]
