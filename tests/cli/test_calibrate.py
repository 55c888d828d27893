"""`kinmodels simulate` and `kinmodels calibrate`, in process: outputs, and exit 2 with
nothing written on bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from kinmodels.cli.calibrate import parse_quantity
from kinmodels.cli.main import main
from kinmodels.io.chain_io import load_chain
from kinmodels.io.measurements import LENGTH_UNITS, load_measurements
from kinmodels.kinematics.chain import forward_kinematics

#: The calibrated chain predicts held-out positions at the noise: RMS within 20% of
#: sqrt(3) * 0.05 mm on this 60 + 60 job (30 unknowns from 360 equations).
NOISE_MARGIN = 1.2
SIGMA = 5e-5


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    folder = tmp_path_factory.mktemp("job")
    runner = CliRunner()
    res = runner.invoke(main, ["simulate", "--robot", "puma560", "-o", str(folder / "job.csv"),
                               "--count", "60", "--test-count", "60", "--marker",
                               "t=50,0,100[mm]", "--orientation-noise", "5e-5", "--model", "dh",
                               "--seed", "2"])
    assert res.exit_code == 0, res.output
    return folder


def test_simulate_writes_readings_and_truth(job):
    meas = load_measurements(job / "job.csv")
    assert meas.count == 120 and meas.kind == "pose" and meas.marker_ids == ("t",)
    truth = load_chain(job / "job.truth.json")
    params = json.loads((job / "job.truth-params.json").read_text())
    assert set(params["models"]["dh"]["parameters"]) >= {"d1", "theta6"}
    np.testing.assert_allclose(params["markers"]["t"], [0.05, 0, 0.1])
    # the readings are the truth's, up to the stated noise (5 sigma bound)
    pose = forward_kinematics(truth, meas.q)
    predicted = pose[:, :3, 3] + pose[:, :3, :3] @ np.array([0.05, 0, 0.1])
    assert np.max(np.abs(meas.positions - predicted)) < 5 * SIGMA


def test_calibrate_writes_chain_and_json_report(job, tmp_path):
    out, rep = tmp_path / "cal.json", tmp_path / "rep.json"
    res = CliRunner().invoke(main, [
        "calibrate", "mdh", "--robot", "puma560", "--measurements", str(job / "job.csv"),
        "--position-noise", "0.05mm", "--orientation-noise", "5e-5", "--marker",
        "t=0.05,0,0.1", "-o", str(out), "--json", str(rep)])
    assert res.exit_code == 0, res.output
    assert "held out (set column), calibrated" in res.output
    assert "held out (set column), frames only" in res.output  # the baseline
    data = json.loads(rep.read_text())
    assert data["identification_time_s"] > 0 and data["model"] == "mdh"
    assert data["validation"]["after"]["position_rms"] < NOISE_MARGIN * np.sqrt(3) * SIGMA
    calibrated = load_chain(out)
    test = load_measurements(job / "job.csv")
    test = test.subset(test.sets == "test")
    frame = np.array(data["frame"])
    pose = frame @ forward_kinematics(calibrated, test.q)
    marker = np.array(data["markers"]["t"])  # its offset, then its rotation (pose readings)
    assert marker.shape == (6,)
    predicted = pose[:, :3, 3] + pose[:, :3, :3] @ marker[:3]
    rms = np.sqrt(np.mean(np.sum((predicted - test.positions) ** 2, axis=1)))
    assert rms < NOISE_MARGIN * np.sqrt(3) * SIGMA


def test_calibrate_from_a_parameter_table(job, tmp_path):
    params = json.loads((job / "job.truth-params.json").read_text())["models"]["dh"]
    table = tmp_path / "nominal.json"
    table.write_text(json.dumps(params["nominal_parameters"]))
    res = CliRunner().invoke(main, ["calibrate", "dh", "--params", str(table),
                                    "--measurements", str(job / "job.csv"), "--marker",
                                    "t=0.05,0,0.1", "--position-noise", "0.05mm"])
    assert res.exit_code == 0, res.output
    # 45 unknowns: 36 of DH, 6 of the frame, the marker's offset and, for poses, its turn
    assert "identified unknowns (30 of 48)" in res.output


BAD_FILES = {
    "missing.csv": ("q1,q2,q4,q5,q6,x,y,z\n" + "0,0,0,0,0,1,2,3\n", "line 1", "missing column"),
    # the last joint's column left out: counted, not named, before
    "five.csv": ("q1,q2,q3,q4,q5,x,y,z\n" + "0,0,0,0,0,1,2,3\n", "line 1",
                 "readings have 5 joints, the robot 6 (no column q6"),
    "nan.csv": ("q1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,nan,3\n", "line 2, column 8",
                "not finite"),
    "unit.csv": ("q1,q2,q3,q4,q5,q6,x[yd],y,z\n0,0,0,0,0,0,1,2,3\n", "line 1, column 7",
                 "unknown unit"),
    "length.csv": ("q1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,2\n", "line 2, column 9",
                   "row has 8 values"),
    "duplicate.csv": ("q1,q2,q3,q4,q5,q6,x,y,z,z\n0,0,0,0,0,0,1,2,3,4\n", "line 1, column 10",
                      "duplicate column"),
    # a spreadsheet's export in another locale: the separator named
    "semicolon.csv": ("q1;q2;q3;q4;q5;q6;x;y;z\n0;0;0;0;0;0;1;2;3\n", "line 1, column 1",
                      "the columns are separated by ';'"),
    # three readings of the PUMA itself (made in the test: plausible, only too few)
    "few.csv": (None, "few.csv", "need at least"),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_measurements_exit_2_and_write_nothing(tmp_path, name):
    text, where, words = BAD_FILES[name]
    if text is None:
        from kinmodels.calibration.simulate import simulate
        from kinmodels.io.measurements import measurements_to_csv
        from kinmodels.robots import BY_NAME

        puma = BY_NAME["puma560"]
        text = measurements_to_csv(simulate(puma.chain(), count=3, kind="point", seed=0,
                                            limits=puma.joint_limits()).measurements)
    path = tmp_path / name
    path.write_text(text)
    outputs = [tmp_path / "cal.json", tmp_path / "rep.json"]
    res = CliRunner().invoke(main, ["calibrate", "dh", "--robot", "puma560", "--measurements",
                                    str(path), "-o", str(outputs[0]), "--json", str(outputs[1])])
    assert res.exit_code == 2, res.output
    assert where in res.output and words in res.output
    assert not any(p.exists() for p in outputs)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.mark.parametrize("args,words", [
    (["--robot", "puma560", "--fix", "nope"], "cannot fix 'nope'"),
    (["--robot", "puma560", "--position-noise", "3parsecs"], "--position-noise"),
    (["--robot", "puma560", "--marker", "t=1,2"], "--marker"),
    (["--robot", "puma560", "--prior", "d1=1"], "--prior"),
    ([], "give exactly one of"),
])
def test_bad_options_exit_2(job, tmp_path, args, words):
    res = CliRunner().invoke(main, ["calibrate", "dh", "--measurements", str(job / "job.csv"),
                                    "-o", str(tmp_path / "c.json"), *args])
    assert res.exit_code == 2 and words in res.output, res.output
    assert not (tmp_path / "c.json").exists()


def test_quantities():
    assert parse_quantity("0.05mm", LENGTH_UNITS, "x") == pytest.approx(5e-5)
    assert parse_quantity("2", LENGTH_UNITS, "x") == 2.0


@pytest.fixture(scope="module")
def hayati_run(job, tmp_path_factory):
    """One calibration writing every output (chain, URDF, Markdown report with its figures,
    JSON), read by the tests below and never changed: ``(folder, click result)``."""
    folder = tmp_path_factory.mktemp("hayati")
    res = CliRunner().invoke(main, [
        "calibrate", "hayati", "--robot", "puma560", "--measurements", str(job / "job.csv"),
        "--marker", "t=0.05,0,0.1", "--position-noise", "0.05mm", "-o", str(folder / "cal.json"),
        "--urdf-out", str(folder / "cal.urdf"), "--report", str(folder / "rep.md"),
        "--json", str(folder / "r.json")])
    return folder, res


def test_calibrated_urdf_and_report(hayati_run):
    pytest.importorskip("kinmodels.io.urdf_out")
    pytest.importorskip("kinmodels.calibration.report")
    from kinmodels.io.pinocchio_bridge import chain_from_urdf
    from kinmodels.io.urdf_out import urdf_joint_limits
    from kinmodels.robots import BY_NAME

    folder, res = hayati_run
    out, urdf, report = folder / "cal.json", folder / "cal.urdf", folder / "rep.md"
    assert res.exit_code == 0, res.output
    assert report.exists() and "wrote" in res.output
    # hayati's per-joint structure, as text in the JSON report
    assert json.loads((folder / "r.json").read_text())["structure"].startswith("RRRRRR")
    # the nominal robot's joint limits, not continuous joints
    assert "continuous" not in urdf.read_text()
    np.testing.assert_allclose(urdf_joint_limits(urdf, chain_from_urdf(urdf, "tool").names),
                               BY_NAME["puma560"].joint_limits())
    chain, back = load_chain(out), chain_from_urdf(urdf, "tool")
    q = np.random.default_rng(0).uniform(-3, 3, (20, 6))
    # the URDF's joint origins carry the calibrated geometry (issue: within 1e-9 m)
    np.testing.assert_allclose(forward_kinematics(back, q), forward_kinematics(chain, q),
                               atol=1e-9)


def test_the_json_and_the_report_say_where_they_came_from(job, hayati_run):
    import hashlib

    folder, res = hayati_run
    meas = job / "job.csv"
    assert res.exit_code == 0, res.output
    prov = json.loads((folder / "r.json").read_text())["provenance"]
    assert prov["argv"][:3] == ["kinmodels", "calibrate", "hayati"]
    assert prov["robot"] == ["puma560"] and prov["model"] == ["hayati"]
    (entry,) = prov["inputs"]
    assert entry["option"] == "--measurements"
    assert entry["sha256"] == hashlib.sha256(meas.read_bytes()).hexdigest()
    report = (folder / "rep.md").read_text()
    assert "## Provenance" in report and entry["sha256"] in report


def test_standard_input_and_a_catalogue_urdf_are_in_the_provenance(tmp_path):
    """`--measurements -` was recorded with an empty hash, and a `--robot` read from a URDF
    without that file."""
    import hashlib

    from kinmodels.robots import BY_NAME

    meas, record = tmp_path / "u.csv", tmp_path / "c.json"
    assert CliRunner().invoke(main, ["simulate", "--robot", "ur5", "--count", "20", "--kind",
                                     "pose", "-o", str(meas)]).exit_code == 0
    res = CliRunner().invoke(main, ["calibrate", "cpc", "--robot", "ur5", "--measurements", "-",
                                    "--json", str(record)], input=meas.read_bytes())
    assert res.exit_code == 0, res.output
    entries = {e["option"]: e for e in json.loads(record.read_text())["provenance"]["inputs"]}
    data = meas.read_bytes()
    assert entries["--measurements"] == {"option": "--measurements", "path": "-", "sha256":
                                         hashlib.sha256(data).hexdigest(), "size": len(data)}
    urdf = BY_NAME["ur5"].urdf_path()
    assert entries["--robot"]["path"] == str(urdf)
    assert entries["--robot"]["sha256"] == hashlib.sha256(urdf.read_bytes()).hexdigest()


def test_bad_report_suffix_writes_nothing(job, tmp_path):
    res = CliRunner().invoke(main, ["calibrate", "dh", "--robot", "puma560", "--measurements",
                                    str(job / "job.csv"), "-o", str(tmp_path / "c.json"),
                                    "--report", str(tmp_path / "r.pdf")])
    assert res.exit_code == 2 and ".md or .html" in res.output
    assert list(tmp_path.iterdir()) == []


def test_simulate_draws_within_the_urdf_limits(tmp_path):
    res = CliRunner().invoke(main, ["simulate", "--robot", "panda", "-o",
                                    str(tmp_path / "p.json"), "--count", "300", "--kind",
                                    "point"])
    assert res.exit_code == 0, res.output
    truth = json.loads((tmp_path / "p.truth-params.json").read_text())
    limits = np.array(truth["joint_limits"])
    assert "URDF" in truth["joint_limits_source"]
    assert limits[3, 1] < 0  # the Panda's elbow (joint 4) stays below zero
    q = load_measurements(tmp_path / "p.json").q
    assert np.all(q >= limits[:, 0]) and np.all(q <= limits[:, 1])


# ------------------------------------------------------------------ non-geometric errors
#: Held-out RMS of the compliance + backlash model within NOISE_MARGIN of the floor on this
#: smaller job (80 + 60 readings, 41 unknowns; measured 0.98), and the geometric model alone
#: several (3) times the floor (measured 4.7).
NG_SIGMA = 2e-5
NG_SEVERAL = 3.0


@pytest.fixture(scope="module")
def ng_job(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ngjob")
    res = CliRunner().invoke(main, [
        "simulate", "--robot", "ur10", "-o", str(folder / "job.csv"), "--count", "80",
        "--test-count", "60", "--marker", "t=0,0,100[mm]", "--position-noise", "0.02mm",
        "--orientation-noise", "2e-5", "--seed", "3", "--payload", "5,50,0,100[mm]",
        "--test-payload", "12,0,50,150[mm]", "--compliance", "1e-6,1e-6,1.5e-6,2e-6,2e-6,2e-6",
        "--backlash", "0.01deg", "--model", "mdh"])
    assert res.exit_code == 0, res.output
    return folder


def test_simulate_writes_payload_and_directions(ng_job):
    meas = load_measurements(ng_job / "job.csv")
    assert set(meas.inputs) == {"direction", "payload_mass", "payload_com"}
    assert sorted(set(meas.inputs["payload_mass"].tolist())) == [5.0, 12.0]
    truth = json.loads((ng_job / "job.truth-params.json").read_text())
    np.testing.assert_allclose(truth["nongeometric_si"]["backlash"], np.deg2rad(0.01))


def test_calibrate_identifies_compliance_and_backlash(ng_job, tmp_path):
    def run(model, *report):
        out = tmp_path / f"{model}.json"
        res = CliRunner().invoke(main, [
            "calibrate", model, "--robot", "ur10", "--measurements", str(ng_job / "job.csv"),
            "--marker", "t=0,0,100[mm]", "--position-noise", "0.02mm",
            "--orientation-noise", "2e-5", "--json", str(out), *report])
        assert res.exit_code == 0, res.output
        return json.loads(out.read_text())

    floor = np.sqrt(3) * NG_SIGMA
    # the report recomputes per-reading errors: it needs the readings' torques too
    full = run("mdh+compliance+backlash", "--report", str(tmp_path / "full.html"))
    assert (tmp_path / "full.html").exists()
    geometric = run("mdh")
    assert full["validation"]["after"]["position_rms"] < NOISE_MARGIN * floor
    assert geometric["validation"]["after"]["position_rms"] > NG_SEVERAL * floor


@pytest.mark.parametrize("model,text,words", [
    ("mdh+compliance", "q1,q2,q3,q4,q5,q6,x,y,z,payload_x,payload_y,payload_z\n"
     + "0.1,0.2,0.3,0.4,0.5,0.6,1,2,3,0,0,0.1\n" * 30, "centre of mass without its mass"),
    ("mdh+backlash", "q1,q2,q3,q4,q5,q6,x,y,z\n" + "0.1,0.2,0.3,0.4,0.5,0.6,1,2,3\n" * 30,
     "missing columns dir1..dir6"),
    ("mdh+backlash", "q1,q2,q3,q4,q5,q6,x,y,z,dir1,dir2\n"
     + "0.1,0.2,0.3,0.4,0.5,0.6,1,2,3,1,1\n" * 30, "missing column 'dir3'"),
    ("mdh+thermal", "q1,q2,q3,q4,q5,q6,x,y,z\n" + "0.1,0.2,0.3,0.4,0.5,0.6,1,2,3\n" * 30,
     "missing column temperature"),
])
def test_bad_inputs_exit_2_and_write_nothing(tmp_path, model, text, words):
    path = tmp_path / "in.csv"
    path.write_text(text)
    res = CliRunner().invoke(main, ["calibrate", model, "--robot", "ur10", "--measurements",
                                    str(path), "--json", str(tmp_path / "r.json")])
    assert res.exit_code == 2, res.output
    assert "in.csv" in res.output and words in res.output
    assert not (tmp_path / "r.json").exists()


def test_torques_without_a_urdf_exit_2(registry, ng_job, tmp_path):
    params = tmp_path / "p.json"
    model = registry.model("mdh+compliance")
    chain = registry.robot("ur10").chain()
    s = model.structure_for(chain)
    params.write_text(json.dumps(dict(zip(model.parameter_names(s),
                                          model.from_screw(chain).tolist()))))
    res = CliRunner().invoke(main, ["calibrate", "mdh+compliance", "--params", str(params),
                                    "--measurements", str(ng_job / "job.csv")])
    assert res.exit_code == 2 and "'torque'" in res.output and "tau1..tau6" in res.output, \
        res.output


def test_calibrate_from_a_csv_table_that_convert_wrote(job, tmp_path):
    # hayati's table carries no structure: its names (beta on joint 2) decide it
    table = tmp_path / "nominal.csv"
    res = CliRunner().invoke(main, ["convert", "--robot", "puma560", "--to", "hayati", "-o",
                                    str(table)])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(main, ["calibrate", "hayati", "--params", str(table),
                                    "--measurements", str(job / "job.csv"), "--marker",
                                    "t=0.05,0,0.1", "--position-noise", "0.05mm",
                                    "--orientation-noise", "5e-5", "--json",
                                    str(tmp_path / "r.json")])
    assert res.exit_code == 0, res.output
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["structure"] == "RRRRRR:2=beta"
    assert data["validation"]["after"]["position_rms"] < NOISE_MARGIN * np.sqrt(3) * SIGMA
