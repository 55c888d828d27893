"""``kinmodels fk`` and ``export`` against hostile input, in process: joint readings that are
no numbers or too large, chain files beyond the coordinate bound, and ``-o`` onto a file."""

import json

import pytest
from click.testing import CliRunner

from kinmodels.cli.kinematics import MAX_JOINT_READING
from kinmodels.cli.main import main
from kinmodels.io.chain_io import load_chain


@pytest.fixture
def cli():
    runner = CliRunner()

    def invoke(*args):
        return runner.invoke(main, list(map(str, args)), catch_exceptions=False,
                             env={"COLUMNS": "200"})

    return invoke


@pytest.mark.parametrize("q,message", [
    ("1e400,0,0,0,0,0", "must be at most"),
    (f"{10 * MAX_JOINT_READING},0,0,0,0,0", "must be at most"),
    ("1_0,0,0,0,0,0", "got '1_0'"),
    ("\u0661,0,0,0,0,0", "expected 6 numbers"),  # an Arabic-Indic digit, which float() takes
    ("-Infinity,0,0,0,0,0", "must be finite"),
    ("x" * 10**5, "characters)"),
])
def test_joint_readings_that_are_not_usable_numbers_exit_2(cli, q, message):
    out = cli("fk", "dh", "--robot", "ur5", "--q", q)
    assert out.exit_code == 2, out.output
    assert message in out.stderr and len(out.stderr) < 400


def test_the_largest_joint_reading_is_within_tolerance(cli, tmp_path):
    path = tmp_path / "rpr.json"
    assert cli("export", "ur5", "-o", path).exit_code == 0
    doc = json.loads(path.read_text())
    doc["joints"][2] = {"name": "slide", "kind": "P", "axis": [0.0, 0.0, 1.0]}
    path.write_text(json.dumps(doc))
    for model in ("dh", "poe"):
        out = cli("fk", model, "--chain", path, "--q", f"0,0,{MAX_JOINT_READING},0,0,0", "--json")
        assert out.exit_code == 0, out.output
        assert json.loads(out.stdout)["within_tolerance"]


def test_a_chain_file_with_huge_coordinates_is_refused_without_a_traceback(cli, tmp_path):
    path = tmp_path / "huge.json"
    assert cli("export", "ur5", "-o", path).exit_code == 0
    doc = json.loads(path.read_text())
    doc["tool"][0][3] = 1e300
    path.write_text(json.dumps(doc))
    out = cli("fk", "dh", "--chain", path, "--json")
    assert out.exit_code == 2 and "tool[0][3]" in out.stderr and "largest coordinate" in out.stderr


def test_export_replaces_a_chain_file_even_the_one_read(cli, tmp_path):
    path = tmp_path / "robot.json"
    assert cli("export", "puma560", "-o", path).exit_code == 0
    assert cli("fk", "dh", "--chain", path).exit_code == 0
    out = cli("export", "ur5", "-o", path)
    assert out.exit_code == 0, out.output
    assert load_chain(path).names[0] == "shoulder_pan_joint"
    assert [p.name for p in tmp_path.iterdir()] == ["robot.json"]


@pytest.mark.parametrize("content", [
    b"import kinmodels\n", b"", b"\xff\xfe", b'{"a": 1}',
    # a conformance report: its counterexamples embed chains, its own schema is another
    b'{"schema": "kinmodels.conformance", "models": [{"chain": {"schema": "kinmodels.chain"}}]}'])
def test_export_leaves_any_other_existing_file_alone(cli, tmp_path, content):
    path = tmp_path / "my_model.py"
    path.write_bytes(content)
    out = cli("export", "ur5", "-o", path)
    assert out.exit_code == 2 and "not a kinmodels chain file" in out.stderr
    assert path.read_bytes() == content


HUGE_ROBOT = '''
import numpy as np
import kinmodels
from kinmodels.kinematics.chain import Chain
from kinmodels.robots import Robot

def _chain():
    tool = np.eye(4)
    tool[0, 3] = 1e300
    return Chain.from_arrays("RP", [[0, 0, 1], [1, 0, 0]], [[0, 0, 0], [0, 0, 0]], tool)

@kinmodels.hookimpl
def register_robots(register):
    register(Robot("huge", "a tool 1e300 m out", "test", _chain))
'''


def test_a_pose_too_large_to_compare_is_a_failed_check_not_a_traceback(cli, tmp_path):
    plugin = tmp_path / "huge_robot.py"
    plugin.write_text(HUGE_ROBOT)
    for extra in ((), ("--json",)):
        out = cli("--plugin", plugin, "fk", "poe", "--robot", "huge", "--q", "0.5,1", *extra)
        assert out.exit_code == 1, out.output
        assert "overflows" in out.stderr


@pytest.mark.parametrize("args,message", [
    (("fk", "x" * 10**6, "--robot", "ur5"), "unknown model 'xxx"),
    (("fk", "dh", "--robot", "y" * 10**6), "unknown robot 'yyy"),
])
def test_a_huge_unknown_name_gives_a_short_message(cli, args, message):
    out = cli(*args)
    assert out.exit_code == 2 and message in out.stderr
    assert "(1000000 characters)" in out.stderr and len(out.stderr) < 1000


def test_export_to_a_name_too_long_for_the_file_system_is_a_message(cli, tmp_path):
    out = cli("export", "ur5", "-o", tmp_path / ("w" * 300 + ".json"))
    assert out.exit_code == 2 and "cannot write" in out.stderr


def test_export_never_replaces_a_device(cli):
    out = cli("export", "ur5", "-o", "/dev/null")
    assert out.exit_code == 2 and "not a regular file" in out.stderr


def test_export_replaces_a_hand_written_chain_file_with_non_ascii_names(cli, tmp_path):
    path = tmp_path / "robot.json"
    assert cli("export", "ur5", "-o", path).exit_code == 0
    doc = json.loads(path.read_text())
    # names of 249 characters, under a chain file's limit on a name (256)
    doc = {"joints": [dict(j, name="Gelenk-ä" * 31 + str(i)) for i, j in
                      enumerate(doc["joints"])], **{k: v for k, v in doc.items() if k != "joints"}}
    path.write_text(json.dumps(doc, ensure_ascii=False))  # "schema" after 1.7 kB of names
    assert load_chain(path).n == 6
    out = cli("export", "puma560", "-o", path)
    assert out.exit_code == 0, out.output
