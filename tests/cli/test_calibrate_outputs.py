"""`kinmodels calibrate`'s outputs, in process: checked before the fit, the calibrated URDF
written into the nominal one, and the outputs written as a set."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from kinmodels.cli.main import main
from kinmodels.io.chain_io import load_chain
from kinmodels.kinematics.chain import forward_kinematics


def invoke(*args):
    """The CLI in process, arguments as strings."""
    return CliRunner().invoke(main, [str(a) for a in args])


def test_outputs_and_validation_are_checked_before_the_fit(tmp_path):
    meas = tmp_path / "job.csv"
    res = invoke("simulate", "--robot", "puma560", "--count", "40", "-o", meas)
    assert res.exit_code == 0, res.output
    report = tmp_path / "r.md"
    res = invoke("calibrate", "cpc", "--robot", "puma560", "--measurements", meas,
                 "--report", report, "-o", tmp_path / "nodir" / "x.json")
    assert res.exit_code == 2 and "does not exist" in res.output, res.output
    assert not report.exists()  # refused before anything ran or was written
    res = invoke("calibrate", "cpc", "--robot", "puma560", "--measurements", meas,
                 "--validate", meas)
    assert res.exit_code == 2 and "--validate is the --measurements file" in res.output


def test_calibrate_o_leaves_a_file_that_is_not_a_chain_alone(tmp_path):
    """`-o` replaced a measurement CSV by the calibrated chain; as export, it now refuses
    any existing file that is not a chain file, before the fit."""
    meas, other = tmp_path / "job.csv", tmp_path / "other.csv"
    assert invoke("simulate", "--robot", "puma560", "--count", "12", "--kind", "point",
                  "-o", meas).exit_code == 0
    other.write_bytes(meas.read_bytes())
    res = invoke("calibrate", "cpc", "--robot", "puma560", "--measurements", meas,
                 "-o", other, "--json", tmp_path / "c.json")
    assert res.exit_code == 2 and "-o " in res.output and "not a kinmodels chain file" in \
        res.output, res.output
    assert other.read_bytes() == meas.read_bytes() and not (tmp_path / "c.json").exists()


def test_a_fit_without_degrees_of_freedom_is_refused(tmp_path):
    meas = tmp_path / "few.csv"
    # 5 pose readings: 30 equations for the 30 unknowns a 6R arm has
    res = invoke("simulate", "--robot", "ur10", "--count", "5", "--orientation-noise", "5e-5",
                 "-o", meas)
    assert res.exit_code == 0, res.output
    res = invoke("calibrate", "mdh", "--robot", "ur10", "--measurements", meas)
    assert res.exit_code == 2 and "need at least" in res.output, res.output


@pytest.fixture(scope="module")
def ur5_job(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ur5")
    res = CliRunner().invoke(main, ["simulate", "--robot", "ur5", "-o", str(folder / "j.csv"),
                                    "--count", "40", "--test-count", "10", "--frame",
                                    "1,0,0.5,0,0,90deg", "--seed", "3"])
    assert res.exit_code == 0, res.output
    return folder


def test_calibrated_urdf_replaces_the_nominal_one(ur5_job, tmp_path, reference):
    """The issue's ur5 run: the calibration is written into ur5's own URDF, the instrument
    frame as a fixed joint from the named world link."""
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    from kinmodels.robots import BY_NAME

    nominal = BY_NAME["ur5"].urdf_path()
    cal, rep, urdf = tmp_path / "c.json", tmp_path / "r.json", tmp_path / "cal.urdf"
    res = CliRunner().invoke(main, [
        "calibrate", "cpc", "--urdf", str(nominal), "--tip", "tool0", "--measurements",
        str(ur5_job / "j.csv"), "-o", str(cal), "--json", str(rep), "--urdf-out", str(urdf),
        "--world-link", "camera"])
    assert res.exit_code == 0, res.output
    before, after = ET.parse(nominal).getroot(), ET.parse(urdf).getroot()
    # the nominal joints and links, in order, with their names, types and limits, then the two
    # added elements
    assert [(e.tag, e.get("name"), e.get("type")) for e in after][:len(before)] == \
        [(e.tag, e.get("name"), e.get("type")) for e in before]
    assert [(e.tag, e.get("name")) for e in after][len(before):] == [("link", "camera"),
                                                                      ("joint", "camera_joint")]
    for a, b in zip(before.iter("limit"), after.iter("limit")):
        assert a.attrib == b.attrib
    assert len(list(after.iter("visual"))) == len(list(before.iter("visual"))) > 0
    chain = load_chain(cal)
    assert chain.names == BY_NAME["ur5"].chain().names  # the URDF's names, not j1..
    frame = np.array(json.loads(rep.read_text())["frame"])
    model = pin.buildModelFromXML(urdf.read_text())
    assert model.nq == 6 and list(model.names)[1:] == list(chain.names)
    data, fid = model.createData(), model.getFrameId("tool0")
    q = np.random.default_rng(1).uniform(-3, 3, (20, 6))
    for cfg, expected in zip(reference.pinocchio_configurations(model, chain.names, q),
                             frame @ forward_kinematics(chain, q)):
        pin.framesForwardKinematics(model, data, cfg)
        np.testing.assert_allclose(data.oMf[fid].homogeneous, expected, rtol=0, atol=1e-9)


@pytest.fixture(scope="module")
def poe_run(ur5_job, tmp_path_factory):
    """POE without --lower-pair asked for every output, read by the tests below and never
    changed: ``(folder, click result)``."""
    folder = tmp_path_factory.mktemp("poe")
    res = CliRunner().invoke(main, [
        "calibrate", "poe", "--robot", "ur5", "--measurements", str(ur5_job / "j.csv"), "-o",
        str(folder / "c.json"), "--json", str(folder / "r.json"), "--urdf-out",
        str(folder / "c.urdf"), "--report", str(folder / "r.md")])
    return folder, res


def test_poe_without_lower_pair_says_why_and_keeps_json(poe_run):
    folder, res = poe_run
    out, rep = folder / "c.json", folder / "r.json"
    assert res.exit_code == 1
    assert "--lower-pair" in res.output and "unconstrained twists" in res.output
    assert not out.exists()
    data = json.loads(rep.read_text())
    assert "--lower-pair" in data["not_written"][str(out)]
    assert any("not written" in d for d in data["diagnoses"])


@pytest.mark.parametrize("outputs", [["-o", "c.json"], ["--urdf-out", "c.urdf"]])
def test_a_higher_pair_model_is_refused_a_chain_before_the_fit(ur5_job, tmp_path, outputs,
                                                               monkeypatch):
    import kinmodels.calibration
    from kinmodels.calibration import fit

    def no_fit(problem):  # the refusal comes before any fit
        raise AssertionError("fitted")

    # the package's lazy export first: read while fit's is patched, it would cache no_fit,
    # and monkeypatch would then put no_fit back at the end, for every later test
    monkeypatch.setattr(kinmodels.calibration, "calibrate", no_fit, raising=False)
    monkeypatch.setattr(fit, "calibrate", no_fit)
    option, name = outputs
    res = CliRunner().invoke(main, ["calibrate", "mdh+poly2", "--robot", "ur5",
                                    "--measurements", str(ur5_job / "j.csv"), option,
                                    str(tmp_path / name)])
    assert res.exit_code == 2, res.output
    assert f"{option}: 'mdh+poly2' is a higher-pair model" in res.output
    assert "--json and --report keep its parameters" in res.output
    assert not (tmp_path / name).exists()


def test_outputs_are_all_or_nothing(ur5_job, tmp_path, monkeypatch):
    import os

    stale = tmp_path / "c.urdf"
    stale.write_text("stale")
    real = os.fsync
    calls = []

    def full_disk(fd):  # the third output's write fails, as on a full disk
        calls.append(fd)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(fd)

    monkeypatch.setattr(os, "fsync", full_disk)
    res = CliRunner().invoke(main, [
        "calibrate", "cpc", "--robot", "ur5", "--measurements", str(ur5_job / "j.csv"),
        "-o", str(tmp_path / "c.json"), "--json", str(tmp_path / "r.json"), "--urdf-out",
        str(stale)])
    assert res.exit_code != 0 and "No space left" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.urdf"]
    assert stale.read_text() == "stale"


def test_an_exported_chain_s_names_and_limits_reach_the_outputs(ur5_job, tmp_path):
    """`export` wrote no limits, so a calibration from its chain file wrote continuous joints
    (Pinocchio nq 12 for 6 joints); the URDF's effort and velocity travel too."""
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    from kinmodels.robots import BY_NAME

    robot = BY_NAME["ur5"]
    nominal, out, urdf = tmp_path / "nominal.json", tmp_path / "c.json", tmp_path / "c.urdf"
    assert invoke("export", "ur5", "-o", nominal).exit_code == 0
    res = invoke("calibrate", "cpc", "--chain", nominal, "--measurements", ur5_job / "j.csv",
                 "-o", out, "--urdf-out", urdf)
    assert res.exit_code == 0, res.output
    assert "no limits stated" not in res.output
    chain = load_chain(out)
    assert list(chain.names) == list(robot.chain().names)
    # the UR5's own URDF, read here without kinmodels: its <limit> of each joint
    stated = {el.get("name"): el.find("limit").attrib
              for el in ET.parse(robot.urdf_path()).getroot().iter("joint")
              if el.find("limit") is not None}
    expected = [tuple(float(stated[n][k]) for k in ("lower", "upper", "effort", "velocity"))
                for n in robot.chain().names]
    assert [(j.lower, j.upper, j.effort, j.velocity) for j in chain.joints] == expected
    joints = [el for el in ET.parse(urdf).getroot().iter("joint") if el.get("type") != "fixed"]
    assert [el.get("name") for el in joints] == list(robot.chain().names)
    assert {el.get("type") for el in joints} == {"revolute"}
    assert [tuple(float(el.find("limit").get(k)) for k in ("lower", "upper", "effort",
                                                           "velocity"))
            for el in joints] == expected
    assert pin.buildModelFromUrdf(str(urdf)).nq == 6


def test_a_chain_without_limits_gives_revolute_joints_as_convert_does(ur5_job, tmp_path):
    import xml.etree.ElementTree as ET

    from kinmodels.io.chain_io import save_chain
    from kinmodels.robots import BY_NAME

    nominal, urdf, converted = tmp_path / "bare.json", tmp_path / "c.urdf", tmp_path / "v.urdf"
    save_chain(BY_NAME["ur5"].chain(), nominal)  # no limits
    res = invoke("calibrate", "cpc", "--chain", nominal, "--measurements", ur5_job / "j.csv",
                 "--urdf-out", urdf)
    assert res.exit_code == 0, res.output
    assert "--urdf-out: no limits stated for shoulder_pan_joint" in res.output
    conv = invoke("convert", "--chain", nominal, "--to", "urdf", "-o", converted)
    assert conv.exit_code == 0 and "no limits stated for shoulder_pan_joint" in conv.output
    for path in (urdf, converted):
        joints = [el for el in ET.parse(path).getroot().iter("joint")
                  if el.get("type") != "fixed"]
        assert {el.get("type") for el in joints} == {"revolute"}, path
        assert {(el.find("limit").get("lower"), el.find("limit").get("upper"))
                for el in joints} == {(repr(-np.pi), repr(np.pi))}, path


def test_continuous_joints_stay_continuous_through_an_exported_chain(tmp_path):
    import pinocchio as pin

    from kinmodels.robots import BY_NAME

    nominal, meas, urdf = tmp_path / "k.json", tmp_path / "k.csv", tmp_path / "k.urdf"
    assert invoke("export", "kinova", "-o", nominal).exit_code == 0
    assert invoke("simulate", "--robot", "kinova", "--count", "30", "--kind", "pose",
                  "-o", meas).exit_code == 0
    res = invoke("calibrate", "cpc", "--chain", nominal, "--measurements", meas,
                 "--urdf-out", urdf)
    assert res.exit_code == 0, res.output
    assert "no limits stated" not in res.output
    own = pin.buildModelFromUrdf(str(BY_NAME["kinova"].urdf_path()))
    made = pin.buildModelFromUrdf(str(urdf))
    assert (made.nq, made.nv) == (own.nq, own.nv) == (9, 6)  # three (cos, sin) joints


def test_a_tool_on_a_new_link_is_announced(tmp_path):
    meas, urdf, record = tmp_path / "z1.csv", tmp_path / "z1.urdf", tmp_path / "c.json"
    assert invoke("simulate", "--robot", "z1", "--count", "30", "--kind", "pose",
                  "--orientation-noise", "5e-5", "-o", meas).exit_code == 0
    res = invoke("calibrate", "cpc", "--robot", "z1", "--measurements", meas,
                 "--urdf-out", urdf, "--json", record)
    assert res.exit_code == 0, res.output
    tip = json.loads(record.read_text())["urdf"]["tip"]
    assert tip != "link06" and f"the calibrated tool is the new link {tip!r}" in res.output


def test_the_report_says_why_an_output_is_missing(poe_run):
    folder, res = poe_run
    assert res.exit_code == 1
    assert not (folder / "c.urdf").exists()
    text = (folder / "r.md").read_text()
    assert "not written: --urdf-out" in text and "--lower-pair" in text


@pytest.mark.parametrize("args, message", [
    (["--world-link", "camera"], "give --urdf-out"),
    (["--world-link", "world", "--urdf-out", "c.urdf"], "already has a link or joint 'world'"),
])
def test_world_link_mistakes_exit_2_before_the_fit(ur5_job, tmp_path, args, message):
    from kinmodels.robots import BY_NAME

    args = [str(tmp_path / a) if a.endswith(".urdf") else a for a in args]
    res = CliRunner().invoke(main, ["calibrate", "cpc", "--urdf",
                                    str(BY_NAME["ur5"].urdf_path()), "--tip", "tool0",
                                    "--measurements", str(ur5_job / "j.csv"), *args])
    assert res.exit_code == 2 and message in res.output
    assert list(tmp_path.iterdir()) == []


def test_a_world_link_clashing_with_the_urdf_made_of_a_chain_exits_2_before_the_fit(
        ur5_job, tmp_path):
    """The UR5 from its chain file: the URDF written is made of the chain, whose root link is
    base_link."""
    from kinmodels.io.chain_io import chain_to_json
    from kinmodels.robots import BY_NAME

    chain = tmp_path / "ur5.json"
    chain.write_text(chain_to_json(BY_NAME["ur5"].chain()))
    res = CliRunner().invoke(main, ["calibrate", "cpc", "--chain", str(chain),
                                    "--measurements", str(ur5_job / "j.csv"), "--world-link",
                                    "base_link", "--urdf-out", str(tmp_path / "c.urdf")])
    assert res.exit_code == 2, res.output
    assert "the URDF made of the nominal chain already has a link or joint 'base_link'" in \
        res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ur5.json"]
