"""Hostile input files through the command, in process: a FIFO (which blocked ``open``
forever) or /dev/zero (which filled the memory) as any input file; numbers too long, too deep
or too large for the parsers (tracebacks before); measurement JSON as strict as chain files."""

from __future__ import annotations

import json
import os
import threading

import pytest

#: Seconds a refused input may take: the reader checks the opened descriptor at once; a
#: reader that waits for a FIFO's writer waits forever, so a few seconds tell them apart.
FIFO_TIMEOUT_S = 20.0


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    """A chain file, a parameter table and point readings of puma560 (CSV and JSON)."""
    from click.testing import CliRunner

    from kinmodels.cli.main import main

    folder = tmp_path_factory.mktemp("hostile_inputs")
    for args in (["export", "puma560", "-o", folder / "chain.json"],
                 ["convert", "--robot", "puma560", "--to", "dh", "-o", folder / "dh.json"],
                 ["simulate", "--robot", "puma560", "--kind", "point", "--count", "12",
                  "-o", folder / "m.csv"],
                 ["simulate", "--robot", "puma560", "--kind", "point", "--count", "12",
                  "-o", folder / "m.json"]):
        res = CliRunner().invoke(main, [str(a) for a in args])
        assert res.exit_code == 0, res.output
    return folder


def _in_thread(cli, args, fifo=None):
    """``cli(*args)`` in a thread, joined within :data:`FIFO_TIMEOUT_S`; a reader still blocked
    on ``fifo`` then is released (a writer opens and closes it) and the test fails."""
    out = {}

    def run():
        try:
            out["result"] = cli(*args)
        except BaseException as exc:  # noqa: BLE001 - reported by the assertion below
            out["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(FIFO_TIMEOUT_S)
    if thread.is_alive():
        if fifo is not None:
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass
        thread.join(FIFO_TIMEOUT_S)
        pytest.fail(f"kinmodels {' '.join(map(str, args))} blocked on its input")
    if "error" in out:
        raise out["error"]
    return out["result"]


#: (the command's arguments, with ``{bad}`` for the hostile path, and the input's words)
COMMANDS = [
    (["calibrate", "dh", "--robot", "puma560", "--measurements", "{bad}"], "measurement file"),
    (["calibrate", "dh", "--chain", "{bad}", "--measurements", "{job}/m.csv"], "chain file"),
    (["calibrate", "dh", "--params", "{bad}", "--measurements", "{job}/m.csv"],
     "parameter table"),
    (["simulate", "--robot", "puma560", "--configurations", "{bad}", "-o", "{out}/s.csv"],
     "configuration file"),
    (["conform", "dh", "--chain", "{bad}"], "chain file"),
]


@pytest.mark.parametrize("special", ["fifo", "/dev/zero"])
@pytest.mark.parametrize("args,what", COMMANDS, ids=lambda v: v[0] if isinstance(v, list)
                         else v.replace(" ", "-"))
def test_a_fifo_or_a_device_as_an_input_exits_2_at_once(cli, job, tmp_path, special, args,
                                                        what):
    bad = str(tmp_path / "pipe") if special == "fifo" else special
    if special == "fifo":
        os.mkfifo(bad)  # nothing writes to it
    filled = [a.format(bad=bad, job=job, out=tmp_path) for a in args]
    res = _in_thread(cli, filled, fifo=bad if special == "fifo" else None)
    kind = "a FIFO (named pipe)" if special == "fifo" else "a character device"
    assert res.exit_code == 2, res.output
    assert f"{bad}: cannot read: the {what} is {kind}, not a regular file" in res.output
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "huge"])
@pytest.mark.parametrize("option", ["--plugin", "--urdf"])
def test_a_plugin_file_or_urdf_that_is_no_regular_file_or_too_large_exits_2(
        cli, job, tmp_path, special, option):
    """Python's import blocked on a FIFO as a plugin file ("no such plugin file" before), and
    neither a plugin file nor a URDF had a size limit."""
    from kinmodels.io.input_files import SMALL_INPUT_BYTES

    bad = str(tmp_path / ("pipe.py" if option == "--plugin" else "pipe.urdf"))
    if special == "fifo":
        os.mkfifo(bad)
    elif special == "huge":  # sparse: its size without its bytes
        with open(bad, "wb") as f:
            f.truncate(SMALL_INPUT_BYTES + 1)
    else:
        bad = special
    args = (["--plugin", bad, "models"] if option == "--plugin" else
            ["convert", "--urdf", bad, "--tip", "tool0", "--to", "dh"])
    res = _in_thread(cli, args, fifo=bad if special == "fifo" else None)
    assert res.exit_code == 2, res.output
    words = {"fifo": "is a FIFO (named pipe), not a regular file",
             "/dev/zero": "is a character device, not a regular file",
             "huge": "more than the 64 MiB"}[special]
    assert bad in res.output and words in res.output, res.output


def _edited_chain(job, tmp_path, text_of):
    doc = json.loads((job / "chain.json").read_text())
    doc["joints"][1]["point"][0] = "NUMBER"
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(doc, indent=1).replace('"NUMBER"', text_of))
    return path


@pytest.mark.parametrize("digits", [310, 350, 400])
def test_a_chain_integer_too_large_for_a_float_names_its_field(cli, job, tmp_path, digits):
    path = _edited_chain(job, tmp_path, "9" * digits)  # an OverflowError traceback before
    res = cli("calibrate", "dh", "--chain", path, "--measurements", job / "m.csv")
    assert res.exit_code == 2, res.output
    assert f"{path}: joints[1].point[0]:" in res.output
    assert "beyond the largest coordinate a chain file takes" in res.output


def _params_with(job, tmp_path, value_text):
    pairs = list(json.loads((job / "dh.json").read_text()).items())
    body = ",\n".join(f'"{k}": {value_text if i == 8 else json.dumps(v)}'
                      for i, (k, v) in enumerate(pairs))
    path = tmp_path / "params.json"
    path.write_text("{\n" + body + "\n}\n")
    return path, pairs[8][0]


def test_a_parameter_integer_of_5000_digits_is_named_by_line(cli, job, tmp_path):
    path, _ = _params_with(job, tmp_path, "1" + "0" * 4999)  # Python's 4300-digit limit
    res = cli("convert", "--from", "dh", "--params", path, "--to", "mdh")
    assert res.exit_code == 2, res.output
    assert f"{path}, line 10, column" in res.output and "an integer of 5000 digits" in \
        res.output


def test_a_parameter_table_nested_100000_deep_is_named_by_line(cli, job, tmp_path):
    path, _ = _params_with(job, tmp_path, "[" * 100_000 + "]" * 100_000)  # RecursionError
    res = cli("convert", "--from", "dh", "--params", path, "--to", "mdh")
    assert res.exit_code == 2, res.output
    assert f"{path}, line 10, column" in res.output and "nested more than" in res.output


def _measurements_json(job, tmp_path, edit=None, replace=None):
    doc = json.loads((job / "m.json").read_text())
    if edit:
        edit(doc, doc["columns"])
    text = json.dumps(doc, indent=1)
    if replace:
        text = text.replace(*replace, 1)
    path = tmp_path / "edited.json"
    path.write_text(text)
    return path


def _set(column, value):
    return lambda doc, cols: doc["rows"][0].__setitem__(cols.index(column), value)


@pytest.mark.parametrize("edit,replace,words", [
    # each accepted before (a string read as a number, true as 1, the last key kept)
    (_set("x", "0.5"), None, "column 7 (x): expected a JSON number, got the string '0.5'"),
    (_set("q2", "1e-3"), None, "column 2 (q2): expected a JSON number, got the string"),
    (_set("weight", "1"), None, "(weight): expected a JSON number, got the string '1'"),
    (lambda doc, cols: doc.__setitem__("schema_version", True), None,
     "schema_version is the integer 1, got true"),
    (None, ('"schema_version": 1', '"schema_version": 1, "schema_version": 2'),
     "key 'schema_version' appears twice in one object"),
    (_set("marker", None), None, "column 10 (marker): empty marker id"),
    (_set("marker", [1]), None, "column 10 (marker): expected a marker id (a string or an "
     "integer), got a list"),
    # tracebacks before, or a message without a place
    (None, ('"schema_version": 1', '"schema_version": 1' + "0" * 5000),
     "line 3, column 20: an integer of 5001 digits"),
    (None, ('"schema_version": 1', '"schema_version": 1, "metadata": {"a": '
            + "[" * 100_000 + "]" * 100_000 + "}"), "line 3, column 71: nested more than 32 deep"),
    (_set("weight", 1e308), None, "column 11 (weight): weight must be positive, between"),
    (_set("x", 1e308), None, "column 7 (x): value 1e+308 is 1e+308 m, beyond any physical"),
])
def test_measurement_json_is_as_strict_as_a_chain_file(cli, job, tmp_path, edit, replace,
                                                       words):
    path = _measurements_json(job, tmp_path, edit, replace)
    res = cli("calibrate", "dh", "--robot", "puma560", "--measurements", path)
    assert res.exit_code == 2, res.output
    assert str(path) in res.output and words in res.output, res.output


@pytest.mark.parametrize("column,value,words", [
    ("weight", "1e308", "line 3, column 11 (weight): weight must be positive"),
    ("x", "1e308", "line 3, column 7 (x): value 1e+308 is 1e+308 m, beyond any physical"),
])
def test_huge_csv_cells_are_refused_at_their_line_and_column(cli, job, tmp_path, column,
                                                             value, words):
    lines = (job / "m.csv").read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[2].split(",")
    cells[header.index(column)] = value
    lines[2] = ",".join(cells)
    path = tmp_path / "edited.csv"
    path.write_text("\n".join(lines) + "\n")
    res = cli("calibrate", "dh", "--robot", "puma560", "--measurements", path)
    assert res.exit_code == 2, res.output
    assert f"{path}, {words}" in res.output, res.output


def test_a_declared_entity_in_a_joint_name_is_read_alike_by_convert_and_simulate(cli, job,
                                                                                  tmp_path):
    """Pinocchio's URDF parser (urdfdom) keeps ``&nm;`` as written; ElementTree, which reads the
    joint limits, expands it: convert wrote a chain with the joint 'j&nm;', and simulate looked
    for that name among the decoded ones ("no joint 'j&nm;'"). Both now refuse the file."""
    urdf = tmp_path / "robot.urdf"
    assert cli("convert", "--robot", "puma560", "--to", "urdf", "-o", urdf).exit_code == 0
    text = urdf.read_text().replace('<robot name="robot">',
                                    '<!DOCTYPE robot [<!ENTITY nm "two">]>\n<robot name="robot">')
    urdf.write_text(text.replace('joint name="j2"', 'joint name="j&nm;"'))
    converted = cli("convert", "--urdf", urdf, "--tip", "tool", "--to", "chain",
                    "-o", tmp_path / "c.json")
    simulated = cli("simulate", "--urdf", urdf, "--tip", "tool", "--count", "5",
                    "-o", tmp_path / "s.csv")
    for res in (converted, simulated):
        assert res.exit_code == 2 and "declares the entity 'nm'" in res.output, res.output


def test_a_string_in_a_json_input_column_is_refused_and_metadata_text_is_not():
    from kinmodels.errors import MeasurementFileError
    from kinmodels.io.measurements import measurements_from_json

    head = ('{"schema": "kinmodels.measurements", "schema_version": 1,\n'
            ' "columns": ["q1", "x", "y", "z", "temperature[K]"],\n')
    with pytest.raises(MeasurementFileError, match=r"t\.json, line 5, column 5 "
                       r"\(temperature\): expected a JSON number, got the string '300'"):
        measurements_from_json(head + ' "rows": [\n [0.1, 0.5, 0, 0, 300],\n'
                               ' [0.2, 0.5, 0, 0, "300"]]}', "t.json")
    meas = measurements_from_json(head.replace(', "temperature[K]"', "") + ' "metadata": '
                                  '{"temperature[K]": "300"},\n "rows": [[0.1, 0.5, 0, 0]]}',
                                  "t.json")
    assert meas.inputs["temperature"].tolist() == pytest.approx([26.85])
