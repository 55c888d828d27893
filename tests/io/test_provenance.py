"""The provenance record: the command line as given, every input file's SHA-256, the names,
version and date; a record that survives JSON, and typed errors naming the file."""

import hashlib
import json
import re
import shlex
import sys

import pytest

from kinmodels.errors import ReportError
from kinmodels.io.provenance import Provenance, provenance_record, sha256_of


def test_inputs_are_hashed_and_options_not_given_left_out(tmp_path):
    first, second = tmp_path / "a.csv", tmp_path / "b c.json"
    first.write_bytes(b"q1,q2\n0,1\n")
    second.write_bytes(b"{}" * 700_000)  # over a megabyte: hashed in chunks
    prov = provenance_record(["kinmodels", "calibrate", "dh"],
                             {"--measurements": first, "--chain": [second], "--validate": None,
                              "--params": "-"}, robot="puma560", model="dh")
    assert [(i.option, i.path, i.size) for i in prov.inputs] == [
        ("--measurements", str(first), 10), ("--chain", str(second), 1_400_000),
        ("--params", "-", 0)]
    assert prov.inputs[0].sha256 == hashlib.sha256(first.read_bytes()).hexdigest()
    assert prov.inputs[1].sha256 == hashlib.sha256(second.read_bytes()).hexdigest()
    assert prov.inputs[2].sha256 == ""  # standard input: nothing left to hash
    assert prov.robot == ("puma560",) and prov.model == ("dh",)


def test_the_command_line_is_the_argv_given_never_sys_argv(monkeypatch):
    monkeypatch.setattr(sys, "argv", ["something", "else"])
    argv = ["kinmodels", "conform", "my model.py", "--samples", "2"]
    prov = provenance_record(argv)
    assert prov.argv == tuple(argv)
    assert shlex.split(prov.command) == argv  # quoted: a shell runs it as given
    assert "something" not in prov.command


def test_version_and_date(monkeypatch):
    from importlib import metadata

    prov = provenance_record(["kinmodels"])
    assert prov.version == metadata.version("kinmodels")
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", prov.date)
    assert provenance_record(["kinmodels"], date="2026-01-02T03:04:05Z").date == \
        "2026-01-02T03:04:05Z"


def test_the_record_survives_json(tmp_path):
    path = tmp_path / "in.txt"
    path.write_text("x")
    prov = provenance_record(["kinmodels", "x"], {"--chain": path}, robot=["ur5", "puma560"],
                             model="mdh", extra={"seed": 3})
    doc = json.loads(json.dumps(prov.to_dict()))
    assert doc["schema"] == "kinmodels.provenance" and doc["schema_version"] == 1
    assert doc["inputs"][0]["sha256"] == hashlib.sha256(b"x").hexdigest()
    assert Provenance.from_dict(doc) == prov
    props = dict(prov.properties())
    assert props["provenance.input.0.path"] == str(path)
    assert props["provenance.robot"] == "ur5,puma560"
    with pytest.raises(ReportError, match="lacks or misstates 'argv'"):
        Provenance.from_dict({"inputs": []})


def test_an_unreadable_input_is_a_typed_error_naming_option_and_file(tmp_path):
    missing = tmp_path / "gone.csv"
    with pytest.raises(ReportError, match=rf"--measurements {re.escape(str(missing))}: cannot "
                                          r"read it to record its SHA-256"):
        provenance_record(["kinmodels"], {"--measurements": missing})
    with pytest.raises(ReportError, match="--chain"):
        sha256_of(tmp_path, "--chain")  # a folder is no file
