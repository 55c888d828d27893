"""Chain files: round trip, schema version, errors that name the file and the place."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinmodels import chain_from_json, chain_to_json, load_chain, save_chain
from kinmodels.errors import ChainFileError
from kinmodels.io.chain_io import chain_from_dict
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.sampling import random_chain


def test_round_trip_is_exact(tmp_path):
    chain = random_chain(np.random.default_rng(0), "RRPRRR")
    path = tmp_path / "c.json"
    save_chain(chain, path)
    assert load_chain(path) == chain
    assert json.loads(path.read_text())["schema_version"] == 1
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def _doc():
    return json.loads(chain_to_json(random_chain(np.random.default_rng(1), "RP")))


def test_syntax_error_names_line_and_column(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{\n  "schema": "kinmodels.chain",\n  "joints": [,]\n}')
    with pytest.raises(ChainFileError, match=r"bad\.json: line 3, column"):
        load_chain(path)


@pytest.mark.parametrize("edit,match", [
    (lambda d: d.update(schema_version=99), "schema_version"),
    (lambda d: d.update(schema="other"), "schema"),
    (lambda d: d["joints"][0].update(axis=[0, 0, 3]), r"joints\[0\].*length"),
    (lambda d: d["joints"][1].update(kind="X"), r"joints\[1\].*kind"),
    (lambda d: d["joints"][0].pop("point"), r"joints\[0\].*point"),
    (lambda d: d["joints"][0].update(colour="red"), r"joints\[0\].*unknown"),
    (lambda d: d.update(tool=[[1, 0], [0, 1]]), "tool"),
    (lambda d: d.update(joints=[]), "joints"),
    (lambda d: d.pop("tool"), "tool: missing"),
    (lambda d: d.update(tol=[]), r"document: unknown field\(s\) \['tol'\]"),
    (lambda d: d.update(length_unit="mm"), "length_unit"),
])
def test_content_errors_name_the_field(edit, match):
    doc = _doc()
    edit(doc)
    with pytest.raises(ChainFileError, match=match):
        chain_from_json(json.dumps(doc), "robot.json")


def test_missing_file_is_a_chain_file_error(tmp_path):
    with pytest.raises(ChainFileError, match="cannot read"):
        load_chain(tmp_path / "none.json")


#: Joints in the file that shows loading is linear (the duplicate-name check was quadratic:
#: 10^5 joints took 166 s); benchmarks/bench_chain_io.py prints the timings.
MANY_JOINTS = 10_000


def _write(tmp_path, doc, name="robot.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_non_utf8_bytes_name_file_line_column_and_byte(tmp_path):
    path = tmp_path / "latin1.json"
    path.write_bytes(b'{"schema": "kinmodels.chain",\n "joints": [{"name": "Gr\xfcn"}]}')
    with pytest.raises(ChainFileError, match=r"latin1\.json: line 2, column 25: .*byte 0xfc is not UTF-8"):
        load_chain(path)


def test_deep_nesting_names_the_line(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text('{"schema": "kinmodels.chain",\n "tool": ' + "[" * 100_000 + "]" * 100_000
                    + "}")
    with pytest.raises(ChainFileError, match=r"deep\.json: line 2, column \d+: nested more"):
        load_chain(path)


def test_a_5000_digit_integer_names_its_field():
    doc = _doc()
    doc["joints"][0]["point"] = "@"
    text = json.dumps(doc).replace('"@"', "[" + "9" * 5000 + ", 0, 0]")
    with pytest.raises(ChainFileError, match=r"joints\[0\]\.point\[0\]: .*5000 digits"):
        chain_from_json(text, "robot.json")


@pytest.mark.parametrize("edit,match", [
    (lambda d: d["joints"][0].update(axis=["0", "0", "1"]),
     r"joints\[0\]\.axis\[0\]: expected a number, got the string '0'"),
    (lambda d: d["joints"][0].update(point=[True, 0, 0]),
     r"joints\[0\]\.point\[0\]: expected a number, got the boolean true"),
    (lambda d: d["tool"][1].__setitem__(1, False), r"tool\[1\]\[1\]: .*boolean false"),
    (lambda d: d["tool"].__setitem__(3, "0 0 0 1"), r"tool\[3\]: .*the string"),
    (lambda d: d["joints"][0].update(axis=None), r"joints\[0\]\.axis: .*null"),
    (lambda d: d.update(schema_version=True), "schema_version"),
    (lambda d: d["joints"][0].update(name=7), r"joints\[0\]\.name: expected a string"),
    (lambda d: d["joints"][1].update(name=d["joints"][0]["name"]),
     r"joints\[1\]\.name: 'j1' is already the name of joints\[0\]"),
    (lambda d: d["joints"][0].update(kind=["R"]), r"joints\[0\]\.kind: expected 'R' or 'P'"),
])
def test_only_json_numbers_are_numbers(edit, match):
    doc = _doc()
    edit(doc)
    with pytest.raises(ChainFileError, match=match):
        chain_from_json(json.dumps(doc), "robot.json")


def test_nan_and_infinity_tokens_name_their_field():
    text = json.dumps(_doc()).replace('"axis": [', '"axis": [NaN, ', 1)
    with pytest.raises(ChainFileError, match=r"joints\[0\]\.axis: expected a 3 list"):
        chain_from_json(text, "robot.json")
    text = json.dumps(_doc()).replace('"tool": [[', '"tool": [[Infinity, ', 1)
    with pytest.raises(ChainFileError, match=r"tool\[0\]: expected a 4 list"):
        chain_from_json(text, "robot.json")


def test_many_joints_load(tmp_path):
    doc = _doc()
    joint = doc["joints"][0]
    doc["joints"] = [dict(joint, name=f"j{i}") for i in range(MANY_JOINTS)]
    chain = load_chain(_write(tmp_path, doc))
    assert chain.n == MANY_JOINTS and chain.names[-1] == f"j{MANY_JOINTS - 1}"


_json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner,
                                                                max_size=4),
    max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(field=st.sampled_from(["axis", "point", "kind", "name"]), value=_json_values,
       where=st.sampled_from(["joint", "tool", "document"]))
def test_any_json_value_anywhere_is_a_chain_or_a_chain_file_error(field, value, where):
    doc = _doc()
    if where == "joint":
        doc["joints"][0][field] = value
    elif where == "tool":
        doc["tool"] = value
    else:
        doc = value
    try:
        chain = chain_from_json(json.dumps(doc), "robot.json")
    except ChainFileError as exc:
        assert str(exc).startswith("robot.json: ")
    else:
        assert chain.n == 2


@settings(max_examples=150, deadline=None)
@given(data=st.binary(max_size=60))
def test_any_bytes_are_a_chain_or_a_chain_file_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("bytes") / "x.json"
    path.write_bytes(data)
    with pytest.raises(ChainFileError, match=r"x\.json: "):
        load_chain(path)


def test_a_byte_order_mark_is_skipped(tmp_path):
    path = tmp_path / "bom.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(_doc()).encode())
    assert load_chain(path) == chain_from_json(json.dumps(_doc()))


@pytest.mark.parametrize("text,key", [
    ('{"schema": "kinmodels.chain", "schema": "other"', "schema"),
    ('{"joints": [{"kind": "R", "kind": "P"}]', "kind"),
])
def test_a_key_given_twice_is_refused(text, key):
    with pytest.raises(ChainFileError, match=rf"robot.json: key '{key}' appears twice"):
        chain_from_json(text + "}", "robot.json")


@pytest.mark.parametrize("value", [1e300, -1e10, 1.7e308])
def test_a_coordinate_beyond_the_bound_names_its_field(value):
    doc = _doc()
    doc["joints"][0]["point"] = [0.0, value, 0.0]
    with pytest.raises(ChainFileError, match=r"joints\[0\]\.point\[1\]: .*largest coordinate"):
        chain_from_json(json.dumps(doc), "robot.json")


@pytest.mark.parametrize("value", [-0.0, 5e-324, 1e-310])
def test_negative_zero_and_denormals_are_numbers(value):
    doc = _doc()
    doc["joints"][0]["point"] = [value, 0.0, 0.0]
    doc["tool"][0][3] = value
    chain = chain_from_json(json.dumps(doc), "robot.json")
    assert chain.tool[0, 3] == value and np.isfinite(chain.characteristic_length())


def test_joint_names_and_limits_travel_through_a_chain_file(tmp_path):
    from kinmodels.io.joint_limits import LimitedJoint, with_names_and_limits
    from kinmodels.robots import BY_NAME

    robot = BY_NAME["ur5"]
    plain = Chain.from_arrays("RRRRRR", robot.chain().axes, robot.chain().points,
                              robot.chain().tool)
    named = with_names_and_limits(plain, robot.chain().names, robot.joint_limits())
    path = tmp_path / "c.json"
    save_chain(named, path)
    back = load_chain(path)
    assert back.names == robot.chain().names
    assert all(isinstance(j, LimitedJoint) for j in back.joints)
    np.testing.assert_array_equal([(j.lower, j.upper) for j in back.joints],
                                  robot.joint_limits())
    # a chain without limits is the version-1 file it always was
    save_chain(plain, path)
    assert json.loads(path.read_text())["schema_version"] == 1


def test_bad_limits_in_a_chain_file_are_named(tmp_path):
    data = {"schema": "kinmodels.chain", "schema_version": 2, "tool": np.eye(4).tolist(),
            "joints": [{"name": "a", "kind": "R", "axis": [0, 0, 1], "point": [0, 0, 0],
                        "lower": 1.0, "upper": -1.0}]}
    with pytest.raises(ChainFileError, match=r"joints\[0\].*lower limit"):
        chain_from_dict(data, "c.json")
    data["schema_version"] = 1  # version 1 knows no limits
    with pytest.raises(ChainFileError, match="unknown field"):
        chain_from_dict(data, "c.json")


def test_a_continuous_joint_travels_through_a_chain_file(tmp_path):
    """The Kinova's joints 1, 4 and 6 turn without end; a chain file said nothing of it, so a
    URDF made of it clamped them to [-pi, pi]."""
    from kinmodels.io.joint_limits import with_names_and_limits
    from kinmodels.robots import BY_NAME

    chain = BY_NAME["kinova"].chain()
    endless = [{"continuous": True} if i in (0, 3) else {} for i in range(chain.n)]
    limits = np.tile([-1.0, 1.0], (chain.n, 1))  # a continuous joint takes none of them
    path = tmp_path / "c.json"
    save_chain(with_names_and_limits(chain, None, limits, endless), path)
    back = load_chain(path)
    assert [getattr(j, "continuous", False) for j in back.joints] == [
        bool(e) for e in endless]
    assert [j.lower for j in back.joints] == [None if e else -1.0 for e in endless]


@pytest.mark.parametrize("fields, match", [
    ({"continuous": 1}, r"joints\[0\]\.continuous: expected true or false"),
    ({"continuous": True, "lower": -1.0, "upper": 1.0}, "no lower and upper limits"),
    ({"continuous": True, "kind": "P"}, "a continuous joint is revolute")])
def test_a_wrong_continuous_field_is_named(fields, match):
    joint = {"name": "a", "kind": "R", "axis": [0, 0, 1], "point": [0, 0, 0]} | fields
    data = {"schema": "kinmodels.chain", "schema_version": 2, "tool": np.eye(4).tolist(),
            "joints": [joint]}
    with pytest.raises(ChainFileError, match=match):
        chain_from_dict(data, "c.json")
