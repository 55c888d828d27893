"""What a calibration says of itself: baselines on the same readings in every output,
overfitting named with the level that predicts better, cross-validation where readings are
few, and the gates that make ``calibrate`` exit 1."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from kinmodels.calibration.simulate import simulate
from kinmodels.cli.main import main
from kinmodels.io.measurements import measurements_to_csv
from kinmodels.kinematics.screw import pose_from_vector

#: A motion-capture marker on a 7-joint arm: 1 mm noise, 17 readings (51 equations), the
#: instrument 2 m away; POE's 48 parameters (45 identifiable with the frame and marker).
MOCAP_SIGMA = 1e-3
MOCAP = dict(count=17, position_noise=MOCAP_SIGMA, kind="point", markers={"m": [0, 0.05, 0.1]},
             frame=pose_from_vector([2.0, 0.5, -0.3, 0, 0, 1.0]))


def _strict(text: str):
    """JSON text parsed strictly: ``NaN`` and ``Infinity`` tokens are errors."""
    def refuse(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def mocap(registry):
    robot = registry.robot("panda")

    def job(seed, test_count):
        return robot, simulate(robot.chain(), test_count=test_count, seed=seed,
                               limits=robot.joint_limits(), **MOCAP)

    return job


def test_few_readings_for_many_unknowns_are_called_overfit_with_the_better_level(mocap, fit):
    robot, sim = mocap(seed=3, test_count=30)
    result = fit("poe", robot, sim.measurements, sigma_position=MOCAP_SIGMA,
                 sigma_orientation=None)
    assert len(result.identified) == 45 and result.train_after.count == 17
    offsets = result.levels[1]
    assert offsets.label == "joint offsets"
    assert offsets.held_out.position_rms < result.validation_after.position_rms
    verdict = next(d for d in result.diagnoses if "overfitting" in d)
    assert "joint offsets (14 unknowns) predicts them at least as well" in verdict
    assert "--level offsets" in verdict
    # the fit's own residuals (below the noise) are never called the noise reached
    assert result.residual_scale < 1
    assert not any("confirm the fit" in d for d in result.diagnoses)


def test_without_held_out_readings_few_readings_are_cross_validated(mocap, fit):
    robot, sim = mocap(seed=7, test_count=0)
    result = fit("poe", robot, sim.measurements, sigma_position=MOCAP_SIGMA,
                 sigma_orientation=None)
    # 51 equations for 45 unknowns: fewer than 10 per unknown, so 5-fold by default
    assert result.validation_source == "5-fold"
    assert all(lv.source == "5-fold" for lv in result.levels)
    verdict = next(d for d in result.diagnoses if "overfitting" in d)
    assert "joint offsets (14 unknowns) predicts them at least as well" in verdict
    many = fit("poe", robot, simulate(robot.chain(), seed=3, limits=robot.joint_limits(),
                                      **(MOCAP | {"count": 200})).measurements,
               sigma_position=MOCAP_SIGMA, sigma_orientation=None)
    # 600 equations for 45 unknowns: the fit's residual says enough, and the notes say so
    assert many.validation_after is None
    assert any("no readings were held out" in d for d in many.diagnoses)


#: The camera job's calibration on the command line: the stated noise is 2 mm.
CAMERA_ARGS = ["calibrate", "mdh", "--robot", "ur10", "--position-noise", "2mm",
               "--orientation-noise", "2mrad"]


@pytest.fixture(scope="module")
def camera_file(camera_job, tmp_path_factory):
    _, sim = camera_job()
    meas = tmp_path_factory.mktemp("camera") / "cam.csv"
    meas.write_text(measurements_to_csv(sim.measurements))
    return meas


@pytest.fixture(scope="module")
def passed(camera_file, tmp_path_factory):
    """The camera job calibrated on the command line with gates it meets, writing the
    calibrated robot, the JSON record and the report: ``(result, folder)``."""
    folder = tmp_path_factory.mktemp("passed")
    res = CliRunner().invoke(main, CAMERA_ARGS + [
        "--measurements", str(camera_file), "-o", str(folder / "cal.json"),
        "--json", str(folder / "r.json"), "--report", str(folder / "r.md"),
        "--fail-above", "1.5", "--max-error", "10mm"])
    return res, folder


def test_baselines_reach_the_terminal_the_json_and_the_report(passed):
    res, folder = passed
    assert res.exit_code == 0, res.output
    assert "frames only" in res.output and "joint offsets" in res.output
    data = _strict((folder / "r.json").read_text())
    assert [lv["label"] for lv in data["levels"]] == ["frames only", "joint offsets", "mdh"]
    frames = data["levels"][0]
    assert frames["unknowns"] == 12  # the instrument frame, the camera's offset and turn
    assert data["train"]["before"] == frames["train"]  # "before" is the frames-only fit
    assert any("against frames only" in d for d in data["diagnoses"])
    text = (folder / "r.md").read_text()
    assert "Levels on the same readings" in text and "| frames only |" in text


def test_gates_exit_1_and_keep_the_evidence_not_the_robot(passed, camera_file, tmp_path):
    ok, folder = passed
    assert ok.exit_code == 0 and (folder / "cal.json").exists(), ok.output
    report = (folder / "r.md").read_text()
    assert "## Gates: passed" in report
    assert "(--fail-above 1.5, --max-error 10 mm) is met" in report
    out, rep, report = tmp_path / "cal.json", tmp_path / "r.json", tmp_path / "r.md"
    base = CAMERA_ARGS + ["--measurements", str(camera_file), "-o", str(out), "--json",
                          str(rep)]
    runner = CliRunner()
    # held-out errors of ~1.1 times the stated noise fail a gate of 0.5
    failed = runner.invoke(main, base + ["--fail-above", "0.5", "--report", str(report)])
    assert failed.exit_code == 1, failed.output
    assert "--fail-above 0.5: the held-out errors" in failed.output
    assert "not written" in failed.output and not out.exists()
    text = report.read_text()  # the report says why, first
    assert text.index("## Gates: FAILED") < text.index("## Levels")
    assert "--fail-above 0.5: the held-out errors" in text
    assert f"not written: {out}" in text
    data = _strict(rep.read_text())
    assert data["gates"]["failed"] and data["gates"]["fail_above"] == 0.5
    # the JSON says what the gate kept back, as the report does (its not_written was empty)
    assert list(data["not_written"]) == [str(out)]
    assert data["not_written"][str(out)].startswith("a gate failed: --fail-above 0.5")
    small = runner.invoke(main, base + ["--max-error", "0.5mm"])
    assert small.exit_code == 1 and "--max-error 0.5mm" in small.output
    assert not out.exists()
    for bad in (["--fail-above", "nan"], ["--max-error", "-1mm"], ["--fail-above", "0"]):
        res = runner.invoke(main, base + bad)
        assert res.exit_code == 2, (bad, res.output)


def test_a_gate_without_held_out_readings_cross_validates(camera_job, tmp_path):
    _, sim = camera_job(count=60, test_count=0)
    meas = tmp_path / "cam.csv"
    meas.write_text(measurements_to_csv(sim.measurements))
    rep = tmp_path / "r.json"
    res = CliRunner().invoke(main, ["calibrate", "mdh", "--robot", "ur10", "--measurements",
                                    str(meas), "--position-noise", "2mm",
                                    "--orientation-noise", "2mrad", "--fail-above", "2",
                                    "--json", str(rep)])
    assert res.exit_code == 0, res.output
    data = _strict(rep.read_text())
    assert data["validation"]["source"] == "5-fold"
    assert np.isfinite(data["held_out_scale"]) and data["held_out_scale"] < 2


def test_one_held_out_reading_supports_no_simpler_level(camera_job, fit):
    """One held-out reading gives no standard error: no level is called as good as another
    on it (the frames alone are twice as far from it as the calibration here)."""
    robot, sim = camera_job(count=60, test_count=1)
    result = fit("cpc", robot, sim.measurements)
    assert result.validation_after.count == 1
    assert not any("at least as well" in d for d in result.diagnoses), result.diagnoses
