"""Hostile options of `simulate`, `calibrate`, `plan` and `convert`: non-finite numbers and
outputs that are also inputs are refused with exit 2 before anything runs; planned
configurations feed `simulate --configurations`."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from click.testing import CliRunner

from kinmodels.cli.files import read_configurations
from kinmodels.cli.main import main
from kinmodels.errors import MeasurementFileError
from kinmodels.io.chain_io import load_chain
from kinmodels.io.measurements import load_measurements


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile")
    res = CliRunner().invoke(main, ["simulate", "--robot", "puma560", "--kind", "point",
                                    "--count", "30", "-o", str(folder / "job.csv")])
    assert res.exit_code == 0, res.output
    return folder


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()}


@pytest.mark.parametrize("args,words", [
    (["plan", "dh", "--robot", "puma560", "-k", "5", "--position-noise", "nan"],
     "--position-noise"),
    (["plan", "dh", "--robot", "puma560", "-k", "5", "--rotation-noise", "inf"],
     "--rotation-noise"),
    (["plan", "dh", "--robot", "puma560", "-k", "5", "--seed", "-1"], "--seed"),
    (["simulate", "--robot", "puma560", "--seed", "-1"], "--seed"),
    (["simulate", "--robot", "puma560", "--temperature", "30,20"], "LOW <= HIGH"),
    (["simulate", "--robot", "ur10", "--payload", "5,nan,0,0"], "--payload"),
    (["simulate", "--robot", "puma560", "--angle-error", "infdeg"], "--angle-error"),
    (["simulate", "--robot", "ur10", "--compliance", "-1e-6"], ">= 0"),
    (["convert", "--robot", "puma560", "--to", "cpc", "--seed", "-1"], "--seed"),
])
def test_non_finite_and_negative_numbers_exit_2_and_write_nothing(tmp_path, args, words):
    res = CliRunner().invoke(main, [*args, "-o", str(tmp_path / "out.csv")])
    assert res.exit_code == 2 and words in res.output, res.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args,words", [
    (["--prior", "d1=nan,1"], "--prior"),
    (["--prior", "d1=0.6,inf"], "--prior"),
    (["--payload", "inf,0,0,0"], "--payload"),
    (["--orientation-noise", "nan"], "--orientation-noise"),
    (["--max-evaluations", "0"], "--max-evaluations"),
])
def test_calibrate_refuses_non_finite_options(job, tmp_path, args, words):
    res = CliRunner().invoke(main, ["calibrate", "dh", "--robot", "puma560", "--measurements",
                                    str(job / "job.csv"), "-o", str(tmp_path / "c.json"),
                                    *args])
    assert res.exit_code == 2 and words in res.output, res.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("outputs,words", [
    (["-o", "{meas}"], "is also the input --measurements"),
    (["--json", "{meas}"], "is also the input --measurements"),
    (["--report", "r.html", "--json", "r.html"], "are the same file"),
    (["-o", "c.json", "--json", "./c.json"], "are the same file"),
])
def test_calibrate_refuses_an_output_that_is_an_input(job, outputs, words, monkeypatch):
    monkeypatch.chdir(job)
    before = _snapshot(job)
    args = [a.format(meas="job.csv") for a in outputs]
    res = CliRunner().invoke(main, ["calibrate", "dh", "--robot", "puma560",
                                    "--measurements", "job.csv", *args])
    assert res.exit_code == 2 and words in res.output, res.output
    assert _snapshot(job) == before  # nothing lost, nothing written


def test_urdf_out_over_the_chain_file_and_convert_over_its_source(job, tmp_path):
    chain_file = job / "job.truth.json"
    before = _snapshot(job)
    res = CliRunner().invoke(main, ["calibrate", "dh", "--chain", str(chain_file),
                                    "--measurements", str(job / "job.csv"),
                                    "--urdf-out", str(chain_file)])
    assert res.exit_code == 2 and "is also the input --chain" in res.output, res.output
    res = CliRunner().invoke(main, ["convert", "--chain", str(chain_file), "--to", "chain",
                                    "-o", str(chain_file)])
    assert res.exit_code == 2 and "is also the input --chain" in res.output, res.output
    res = CliRunner().invoke(main, ["plan", "dh", "--chain", str(chain_file), "-k", "3",
                                    "-o", str(chain_file)])
    assert res.exit_code == 2 and "is also the input --chain" in res.output, res.output
    assert _snapshot(job) == before


def test_simulate_at_planned_configurations(tmp_path):
    runner = CliRunner()
    plan = tmp_path / "plan.csv"
    res = runner.invoke(main, ["plan", "dh", "--robot", "puma560", "-k", "8", "--candidates",
                               "40", "--measurement", "position", "-o", str(plan)])
    assert res.exit_code == 0, res.output
    res = runner.invoke(main, ["simulate", "--robot", "puma560", "--configurations", str(plan),
                               "--test-count", "5", "--kind", "point", "-o",
                               str(tmp_path / "at.csv")])
    assert res.exit_code == 0, res.output
    meas = load_measurements(tmp_path / "at.csv")
    train = meas.subset(meas.sets == "train")
    np.testing.assert_array_equal(train.q, read_configurations(plan, 6))
    assert meas.count == 13
    # the true robot is drawn before the configurations: the same seed, the same robot
    res = runner.invoke(main, ["simulate", "--robot", "puma560", "--count", "3", "-o",
                               str(tmp_path / "random.csv")])
    assert res.exit_code == 0, res.output
    a, b = load_chain(tmp_path / "at.truth.json"), load_chain(tmp_path / "random.truth.json")
    np.testing.assert_array_equal(a.tool, b.tool)
    truth = json.loads((tmp_path / "at.truth-params.json").read_text())
    assert truth["joint_limits_source"].startswith("Corke")
    # and the plan is never overwritten by the simulation it feeds
    res = runner.invoke(main, ["simulate", "--robot", "puma560", "--configurations", str(plan),
                               "-o", str(plan)])
    assert res.exit_code == 2 and "--configurations" in res.output


@pytest.mark.parametrize("text,where", [
    ("q1,q2\n0,0\n", "no column q3"),
    ("q1,q2,q3\n", "no configurations after the header"),
    ("q1,q2,q3\n0,1,nan\n", "line 2, column 3 (q3)"),
    ("q1,q2,q3\n0,1\n", "line 2: 2 cells"),
    ("", "empty file"),
])
def test_bad_configuration_files_name_file_line_and_column(tmp_path, text, where):
    path = tmp_path / "plan.csv"
    path.write_text(text)
    with pytest.raises(MeasurementFileError, match=re.escape(where)):
        read_configurations(path, 3)


def test_configurations_with_a_bom_and_crlf(tmp_path):
    path = tmp_path / "plan.csv"
    path.write_bytes("q1,q2,q3\r\n0,1,2\r\n\r\n3,4,5\r\n\r\n".encode("utf-8-sig"))
    np.testing.assert_array_equal(read_configurations(path, 3), [[0, 1, 2], [3, 4, 5]])


# ----------------------------------------------------------------------------- poses, markers
@pytest.mark.parametrize("text, expected", [
    ("1.5,-0.8,0.4,0,0,0", [1.5, -0.8, 0.4]),                 # bare: metres
    ("1500mm,-800mm,400mm,0,0,0", [1.5, -0.8, 0.4]),          # every nonzero length united
    ("0,60mm,50mm,0,0,0", [0.0, 0.06, 0.05]),                 # a bare zero is zero in any unit
])
def test_pose_lengths_are_si_or_each_united(text, expected):
    from kinmodels.cli.inputs import parse_pose
    np.testing.assert_allclose(parse_pose(text, "--frame")[:3, 3], expected, atol=1e-15)


def test_pose_angles_are_radians_or_each_united():
    from kinmodels.cli.inputs import parse_pose
    a = parse_pose("0,0,0,0,0,90deg", "--frame")
    b = parse_pose("0,0,0,0,0,1.5707963267948966", "--frame")
    np.testing.assert_allclose(a, b, atol=1e-15)


@pytest.mark.parametrize("text, words", [
    ("400mm,1.5,-0.8,0,0,0", "the lengths 1.5, -0.8 have no unit while 400mm has one: in "
                             "metres or in mm?"),
    ("1.5,400mm,-0.8,0,0,0", "the lengths 1.5, -0.8 have no unit while 400mm has one: in "
                             "metres or in mm?"),
    ("0,0,0,90deg,0.3,-0.2", "the angles 0.3, -0.2 have no unit while 90deg has one: in "
                             "radians or in deg?"),
])
def test_a_group_mixing_bare_and_united_values_is_refused(text, words):
    from kinmodels.cli.common import KinmodelsCLIError
    from kinmodels.cli.inputs import parse_pose
    with pytest.raises(KinmodelsCLIError, match=re.escape(words)) as info:
        parse_pose(text, "--frame")
    assert str(info.value).startswith("--frame: ")


def test_marker_group_unit_and_per_value_units_do_not_mix():
    from kinmodels.cli.common import KinmodelsCLIError
    from kinmodels.cli.inputs import parse_markers
    np.testing.assert_allclose(parse_markers(["t=50,0,100[mm]"])["t"], [0.05, 0, 0.1])
    np.testing.assert_allclose(parse_markers(["t=50mm,0,100mm"])["t"], [0.05, 0, 0.1])
    with pytest.raises(KinmodelsCLIError, match=r"\[mm\] and units on the values"):
        parse_markers(["t=50mm,0,100[mm]"])
    with pytest.raises(KinmodelsCLIError, match="have no unit while"):
        parse_markers(["cam=0,60mm,50,0,0,90deg"])


# ----------------------------------------------------------------------------- parameter tables
def test_a_table_without_base_and_tool_with_units_converts(cli, tmp_path):
    full = tmp_path / "dh.json"
    assert cli("convert", "--robot", "puma560", "--to", "dh", "-o", full).exit_code == 0
    table = json.loads(full.read_text())
    lengths = {k for k in table if k[0] in "ad" and not k.startswith("alpha")}
    short = {(f"{k}[mm]" if k in lengths else f"{k}[deg]" if k.startswith("alpha") else k):
             (v * 1e3 if k in lengths else math.degrees(v) if k.startswith("alpha") else v)
             for k, v in table.items() if not k.startswith(("base_", "tool_"))}
    (tmp_path / "short.json").write_text(json.dumps(short))
    out = cli("convert", "--from", "dh", "--params", tmp_path / "short.json", "--to", "mdh",
              "-o", tmp_path / "mdh.json")
    assert out.exit_code == 0, out.output
    short["a_2[mm]"] = short.pop("a2[mm]")
    (tmp_path / "bad.json").write_text(json.dumps(short))
    out = cli("convert", "--from", "dh", "--params", tmp_path / "bad.json", "--to", "mdh",
              "-o", tmp_path / "mdh2.json")
    assert out.exit_code == 2
    assert "unknown a_2 (did you mean 'a2'?); missing a2 (against RRRRRR)" in out.stderr
    assert "give --structure (joint kinds" not in out.stderr


@pytest.mark.parametrize("args", [
    ["simulate", "--robot", "puma560", "--count", "5", "-o", "{loop}"],
    ["simulate", "--robot", "puma560", "--count", "5", "-o", "{dir}/s.csv",
     "--configurations", "{loop}"],
    ["calibrate", "dh", "--robot", "puma560", "--measurements", "{job}/job.csv", "-o",
     "{loop}"],
    ["calibrate", "dh", "--robot", "puma560", "--measurements", "{job}/job.csv", "--json",
     "{loop}"],
    ["convert", "--robot", "puma560", "--to", "dh", "-o", "{loop}"],
    ["plan", "dh", "--robot", "puma560", "-k", "6", "-o", "{loop}"],
])
def test_a_symlink_loop_as_a_path_is_named_not_a_traceback(cli, job, tmp_path, args):
    loop = tmp_path / "loop"
    loop.symlink_to("loop")  # Path.resolve raised RuntimeError("Symlink loop") before
    res = cli(*[a.format(loop=loop, dir=tmp_path, job=job) for a in args])
    assert res.exit_code == 2, res.output
    assert f"{loop}" in res.output and "symbolic link" in res.output, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["loop"]
