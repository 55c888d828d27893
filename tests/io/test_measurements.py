"""Measurement files: parsing, units, round trips, and a typed error naming file, line and
column for every kind of bad input."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from kinmodels.errors import MeasurementFileError
from kinmodels.io.measurements import (
    load_measurements,
    measurements_from_csv,
    measurements_from_json,
    measurements_text,
    quaternion_from_rotation,
    rotation_from_quaternion,
)
from kinmodels.kinematics.screw import rotation_from_vector

#: Values written with repr and read back are bit-identical; unit factors cost one rounding.
ROUNDTRIP_TOL = 1e-15
#: Quaternion -> rotation -> quaternion is exact to a few ulps.
QUATERNION_TOL = 1e-14

GOOD = ("# a comment line\n"
        "q1,q2[deg],x[mm],y[mm],z[mm],qw,qx,qy,qz,marker,weight,set\n"
        "0.1,90,1,2,3,1,0,0,0,a,1,train\n"
        "\n"
        "0.2,-45,4,5,6,0,1,0,0,b,2.5,test\n")


def test_csv_units_markers_weights_sets_and_lines():
    m = measurements_from_csv(GOOD, "good.csv")
    assert m.kind == "pose" and m.count == 2 and m.joint_count == 2
    np.testing.assert_allclose(m.q, [[0.1, np.pi / 2], [0.2, -np.pi / 4]], rtol=ROUNDTRIP_TOL)
    np.testing.assert_allclose(m.positions, [[1e-3, 2e-3, 3e-3], [4e-3, 5e-3, 6e-3]],
                               rtol=ROUNDTRIP_TOL)
    assert m.markers.tolist() == ["a", "b"] and m.marker_ids == ("a", "b")
    assert m.weights.tolist() == [1.0, 2.5] and m.sets.tolist() == ["train", "test"]
    assert m.lines.tolist() == [3, 5]  # the comment and the blank line are counted


def written_and_loaded(measurements, path):
    """``measurements`` written to ``path`` (format by its suffix) and loaded back."""
    path.write_text(measurements_text(measurements, path))
    return load_measurements(path)


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_file_round_trip_is_exact(tmp_path, suffix):
    m = measurements_from_csv(GOOD, "good.csv")
    back = written_and_loaded(m, tmp_path / f"m{suffix}")
    for field in ("q", "positions", "quaternions", "weights"):
        np.testing.assert_array_equal(getattr(back, field), getattr(m, field))
    assert back.markers.tolist() == m.markers.tolist() and back.sets.tolist() == m.sets.tolist()


def test_quaternions_round_trip_through_rotations():
    rng = np.random.default_rng(3)
    rot = rotation_from_vector(rng.normal(size=(50, 3)) * 2)
    quat = quaternion_from_rotation(rot)
    assert np.all(quat[:, 0] >= 0)
    np.testing.assert_allclose(rotation_from_quaternion(quat), rot, atol=QUATERNION_TOL)


BAD_CSV = [
    # (text, line, column, words in the message)
    # a missing column: the header line, no column (one past the end read as a column there)
    ("q1,x,y,qw,qx,qy\n0,1,2,1,0,0\n", 1, None, "missing column(s) ['qz']"),
    ("q1\n0\n", 1, None, "missing column(s) ['x', 'y', 'z']"),
    ("q1,x,y,z\n\u0663,1,2,3\n", 2, 1, "ASCII digits"),  # an Arabic-Indic three
    ("q1,x,y,z\n\uff11,1,2,3\n", 2, 1, "ASCII digits"),  # a full-width one
    ("q1,x,y,z\n1_0,1,2,3\n", 2, 1, "ASCII digits"),  # Python's float reads ten
    ("q1,x,y,z\n0,1e160,2,3\n", 2, 2, "beyond any physical size"),
    ("q1,x,y,z\n0,1.1e6,2,3\n", 2, 2, "millimetres? write x[mm]"),
    ("q1,x,y,z,weight\n0,1,2,3,1e30\n", 2, 5, "weight must be positive, between 1e-06"),
    ("q1,q3,x,y,z\n0,0,1,2,3\n", 1, None, "missing column(s) ['q2']"),
    ("q1,x,y,z\n0,1,nan,3\n", 2, 3, "not finite"),
    ("q1,x,y,z\n0,1,inf,3\n", 2, 3, "not finite"),
    ("q1,x,y,z\n0,1,abc,3\n", 2, 3, "expected a number"),
    ("q1,x[furlong],y,z\n0,1,2,3\n", 1, 2, "unknown unit 'furlong'"),
    ("q1,qw[deg],qx,qy,qz,x,y,z\n0,1,0,0,0,1,2,3\n", 1, 2, "unknown unit 'deg'"),
    ("q1,x,y,z\n0,1,2\n", 2, 4, "row has 3 values, the header 4"),
    ("q1,x,y,z\n0,1,2,3,4\n", 2, 5, "row has 5 values"),
    ("q1,x,y,x,z\n0,1,2,3,4\n", 1, 4, "duplicate column 'x'"),
    ("q1,x,y,z,colour\n0,1,2,3,4\n", 1, 5, "unknown column 'colour'"),
    ("q1,x,y,z,weight\n0,1,2,3,-1\n", 2, 5, "weight must be positive"),
    ("q1,x,y,z,set\n0,1,2,3,validate\n", 2, 5, "set must be 'train' or 'test'"),
    ("q1,x,y,z,qw,qx,qy,qz\n0,1,2,3,1,1,0,0\n", 2, 5, "norm 1.41"),
]


def test_bad_json_rows_name_their_line():
    text = ('{"schema": "kinmodels.measurements", "schema_version": 1,\n'
            ' "columns": ["q1", "x", "y", "z"],\n'
            ' "rows": [\n'
            '   [0, 1, 2, 3],\n'
            '   [0, 1, NaN, 3]\n'
            ' ]}\n')
    with pytest.raises(MeasurementFileError) as info:
        measurements_from_json(text, "bad.json")
    assert (info.value.line, info.value.column) == (5, 3)


@pytest.mark.parametrize("text,words", [
    ('{"schema": "kinmodels.measurements", "schema_version": 1, "columns": ["q1","x","y","z"],'
     ' "rows": [[0, 1, true, 3]]}', "expected a number"),
    ('{"schema": "other"}', "schema"),
    ('{"schema": "kinmodels.measurements", "schema_version": 1,\n "columns": [}', "invalid JSON"),
])
def test_bad_json_documents(text, words):
    with pytest.raises(MeasurementFileError, match=words):
        measurements_from_json(text, "bad.json")


def test_unreadable_and_empty_files(tmp_path):
    with pytest.raises(MeasurementFileError, match="cannot read"):
        load_measurements(tmp_path / "absent.csv")
    (tmp_path / "empty.csv").write_text("# nothing\n")
    with pytest.raises(MeasurementFileError, match="empty file"):
        load_measurements(tmp_path / "empty.csv")
    (tmp_path / "header.csv").write_text("q1,x,y,z\n")
    with pytest.raises(MeasurementFileError, match="no readings"):
        load_measurements(tmp_path / "header.csv")


# ------------------------------------------------------------------ per-reading inputs
INPUTS = ("# payload_mass[g]: 5000\n"
          "# payload_x[mm]: 50\n# payload_y: 0\n# payload_z[mm]: 100\n"
          "# sequence: true\n"
          "q1,q2,x,y,z,dir1,dir2,temperature[K],tau1[N*m],tau2\n"
          "0.1,0.2,1,2,3,1,-1,300,10,20\n"
          "0.3,0.2,1,2,3,0,1,293.15,11,21\n")


def test_input_columns_and_metadata_lines_in_si_units():
    m = measurements_from_csv(INPUTS, "in.csv")
    np.testing.assert_array_equal(m.inputs["direction"], [[1, -1], [0, 1]])
    np.testing.assert_allclose(m.inputs["payload_mass"], [5.0, 5.0], rtol=ROUNDTRIP_TOL)
    np.testing.assert_allclose(m.inputs["payload_com"][0], [0.05, 0.0, 0.1], rtol=ROUNDTRIP_TOL)
    np.testing.assert_allclose(m.inputs["temperature"], [26.85, 20.0], atol=1e-12)
    np.testing.assert_array_equal(m.inputs["torque"], [[10, 20], [11, 21]])
    np.testing.assert_array_equal(m.inputs["sequence"], [0, 1])
    assert m.subset([1]).inputs["direction"].tolist() == [[0, 1]]


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_inputs_round_trip_through_files(tmp_path, suffix):
    m = measurements_from_csv(INPUTS, "in.csv")
    back = written_and_loaded(m, tmp_path / f"out{suffix}")
    assert set(back.inputs) == {"direction", "payload_mass", "payload_com", "temperature",
                                "sequence"}  # torques of a payload: the payload is written
    for key in back.inputs:
        np.testing.assert_allclose(back.inputs[key], m.inputs[key], rtol=ROUNDTRIP_TOL)


def test_json_metadata_gives_a_column_for_every_row():
    text = ('{"schema": "kinmodels.measurements", "schema_version": 1, '
            '"metadata": {"temperature[degC]": 31.5, "sequence": true}, '
            '"columns": ["q1", "x", "y", "z"], "rows": [[0, 1, 2, 3], [1, 1, 2, 3]]}')
    m = measurements_from_json(text, "meta.json")
    assert m.inputs["temperature"].tolist() == [31.5, 31.5]
    assert m.inputs["sequence"].tolist() == [0, 1]


BAD_INPUTS = [
    ("q1,x,y,z,payload_x[mm],payload_y,payload_z\n0,1,2,3,4,5,6\n", 1, 5,
     "centre of mass without its mass"),
    ("q1,x,y,z,payload_mass\n0,1,2,3,4\n", 1, 6, "mass without its centre of mass"),
    ("q1,x,y,z,payload_mass,payload_x,payload_y,payload_z\n0,1,2,3,-4,0,0,0\n", 2, 5,
     "mass is >= 0"),
    ("q1,q2,x,y,z,dir1\n0,0,1,2,3,1\n", 1, 7, "missing column 'dir2'"),
    ("q1,x,y,z,dir1\n0,1,2,3,2\n", 2, 5, "-1, 0 or +1"),
    ("q1,x,y,z,dir2\n0,1,2,3,1\n", 1, 5, "readings have 1 joints"),
    ("q1,x,y,z,temperature[F]\n0,1,2,3,4\n", 1, 5, "unknown unit 'F'"),
    ("q1,x,y,z,tau1\n0,1,2,3,nan\n", 2, 5, "finite"),
    ("q1,x,y,z,sequence\n0,1,2,3,1\n0,1,2,3,1\n", 1, 5, "distinct integers"),
]


@pytest.mark.parametrize("text,line,column,words", BAD_CSV + BAD_INPUTS)
def test_bad_csv_names_file_line_and_column(text, line, column, words):
    """Bad readings, poses and per-reading inputs alike: the error names file, line, column."""
    with pytest.raises(MeasurementFileError) as info:
        measurements_from_csv(text, "bad.csv")
    err = info.value
    assert (err.file, err.line, err.column) == ("bad.csv", line, column)
    where = f"bad.csv, line {line}" + (f", column {column}" if column else ":")
    assert words in str(err) and where in str(err)


def test_an_input_both_as_column_and_metadata_is_refused():
    with pytest.raises(MeasurementFileError, match="both as a column"):
        measurements_from_csv("# temperature: 20\nq1,x,y,z,temperature\n0,1,2,3,4\n", "d.csv")


@pytest.mark.parametrize("encode", [
    lambda t: t.encode("utf-8-sig"),  # a spreadsheet's byte-order mark
    lambda t: t.replace("\n", "\r\n").encode(),  # Windows line ends
    lambda t: (t + "\n\n  \n").encode(),  # trailing empty lines
    lambda t: t.replace("\n", "\r\n").encode("utf-8-sig") + b"\r\n\r\n",
], ids=["bom", "crlf", "trailing", "all"])
def test_spreadsheet_files_read_as_the_plain_one(tmp_path, encode):
    plain = measurements_from_csv(GOOD, "good.csv")
    path = tmp_path / "m.csv"
    path.write_bytes(encode(GOOD))
    m = load_measurements(path)
    np.testing.assert_array_equal(m.q, plain.q)
    np.testing.assert_array_equal(m.positions, plain.positions)
    assert m.markers.tolist() == plain.markers.tolist() and m.lines.tolist() == [3, 5]


def test_a_header_only_file_with_a_bom_names_the_header_line(tmp_path):
    path = tmp_path / "m.csv"
    path.write_bytes("q1,x,y,z\r\n\r\n".encode("utf-8-sig"))
    with pytest.raises(MeasurementFileError, match=r"line 1: no readings after the header"):
        load_measurements(path)


@pytest.mark.parametrize("head, words", [
    ("# euler: ZZX\n", "no axis twice in a row"),
    ("# euler: abc\n", "got '# euler: abc'"),
    ("", "got no '# euler:' line"),
    ("# euler: ZYX\n# euler: xyz\n", "two '# euler:' lines (lines 1 and 2)"),
])
def test_euler_orders_that_are_no_order_are_refused_by_line(head, words):
    text = head + "q1,x,y,z,euler1,euler2,euler3\n0,1,0,0,0.1,0.2,0.3\n"
    with pytest.raises(MeasurementFileError, match=re.escape(words)):
        measurements_from_csv(text, "job.csv")


def test_readings_from_standard_input_csv_and_json(monkeypatch):
    import io as _io

    from kinmodels.io.measurements import load_measurements

    csv_text = "q1,q2,x[mm],y,z\n0,0,1000,0,0\n0.1,0.2,900,0.1,0\n"
    monkeypatch.setattr("sys.stdin", _io.StringIO("\ufeff" + csv_text))
    meas = load_measurements("-")
    assert meas.count == 2 and meas.source == "<stdin>"
    assert meas.positions[0].tolist() == [1.0, 0.0, 0.0]
    monkeypatch.setattr("sys.stdin", _io.StringIO(json.dumps(
        {"schema": "kinmodels.measurements", "schema_version": 1,
         "columns": ["q1", "q2", "x", "y", "z"], "rows": [[0, 0, 1, 0, 0]]})))
    assert load_measurements("-").count == 1
    monkeypatch.setattr("sys.stdin", _io.StringIO("q1,q2,x\n0,zero,1\n"))
    with pytest.raises(MeasurementFileError) as info:
        load_measurements("-")
    assert info.value.file == "<stdin>" and info.value.line == 2
