"""kinmodels/calibration/frames.py and the setups a lab has: an instrument frame far from the
base, a camera turned on the flange, nominal frames and markers stated with units, held or
free, and a chain whose base is off the tip's path (a head camera)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from kinmodels.cli.main import main
from kinmodels.io.measurements import measurements_to_csv
from kinmodels.kinematics.screw import pose_error, pose_from_vector, vector_from_pose

#: The frames-only fit finds the instrument frame and the camera's turn to the robot's own
#: errors (1 mm and 0.1 deg on every axis, at the UR10's 1.2 m: a few mm, a few mrad).
FRAME_TOLERANCE_M, FRAME_TOLERANCE_RAD = 0.02, 0.02


@pytest.mark.parametrize("name", ["cpc", "mdh", "hayati"])
def test_a_camera_turned_on_the_flange_calibrates_without_moved_far_notes(camera_job, fit,
                                                                          name):
    robot, sim = camera_job()
    result = fit(name, robot, sim.measurements)
    far = next((d for d in result.diagnoses if "moved far" in d), "")
    if name == "mdh":  # MDH across the UR10's parallel shoulder axes: its d's, never the tool
        moved = far.split("error (", 1)[1].split(")", 1)[0]
        assert "d3" in moved and "tool_" not in moved and "base_" not in moved
    else:
        assert not far, far
    assert result.validation_after.scale < 1.3
    # the instrument frame and the camera's pose are found, not folded into the robot
    dp, dr = pose_error(result.frame, sim.frame)
    assert dp < FRAME_TOLERANCE_M and dr < FRAME_TOLERANCE_RAD
    turn = np.array([result.estimate(f"marker_cam_r{c}").value for c in "xyz"])
    assert np.linalg.norm(turn - [0, 0, np.pi / 2]) < FRAME_TOLERANCE_RAD
    held = [e for e in result.estimates if e.kind == "frame" and e.status == "held"]
    assert held and all("frames-only fit's value" in e.note for e in held)


#: A stated frame guessed 100 mm and 0.3 rad off, and a marker 20 mm off: ten times more than
#: a robot's own base and tool errors (stages.STATED_FRAME_LENGTH), within the 0.1 L and
#: 0.3 rad that "moved far" means.
GUESSES = {"frame": [1.6, -0.8, 0.4, 0.0, 0.0, 2.1],
           "marker": {"cam": [0.0, 0.08, 0.05, 0.0, 0.0, np.pi / 2]}}
#: The calibrated robot's first joint and its tool stay within the robot's own errors of the
#: nominal's (1 mm and 0.1 deg on every axis, at the UR10's 1.2 m: a few mm).
OWN_ERROR_M = 0.01


@pytest.mark.parametrize("guessed", ["frame", "marker"])
def test_a_guessed_frame_or_marker_stays_out_of_the_calibrated_robot(camera_job, fit, guessed):
    """CPC's base and tool cannot be told from the frame and the markers: started at a stated
    guess, they took its error into the robot (the first joint moved 100 mm), silently."""
    from kinmodels.kinematics.chain import forward_kinematics

    robot, sim = camera_job()
    stated = {"frame": pose_from_vector(GUESSES["frame"])} if guessed == "frame" else {
        "markers": GUESSES["marker"]}
    result = fit("cpc", robot, sim.measurements, **stated)
    nominal = robot.chain()
    first = np.cross(result.chain.points[0] - nominal.points[0], nominal.axes[0])
    assert np.linalg.norm(first) < OWN_ERROR_M
    q = sim.measurements.q[:5]
    tips = forward_kinematics(result.chain, q)[:, :3, 3] - forward_kinematics(nominal, q)[:, :3, 3]
    assert np.max(np.linalg.norm(tips, axis=1)) < OWN_ERROR_M
    what = "--frame" if guessed == "frame" else "--marker cam"
    (said,) = [d for d in result.diagnoses if d.startswith(f"{what}: the readings put it")]
    assert "from the stated value" in said
    # stated right, nothing is said
    right = fit("cpc", robot, sim.measurements, frame=sim.frame,
                markers={"cam": [0.0, 0.06, 0.05, 0.0, 0.0, np.pi / 2]})
    assert not [d for d in right.diagnoses if "the readings put it" in d]


def test_stated_frames_and_markers_are_read_with_units_and_held_on_request(camera_job, tmp_path):
    _, sim = camera_job()
    meas = tmp_path / "cam.csv"
    meas.write_text(measurements_to_csv(sim.measurements))
    rep = tmp_path / "r.json"
    frame = "1500mm,-800mm,400mm,0.3,-0.2,2.1"
    res = CliRunner().invoke(main, ["calibrate", "cpc", "--robot", "ur10", "--measurements",
                                    str(meas), "--position-noise", "2mm",
                                    "--orientation-noise", "2mrad", "--frame", frame,
                                    "--marker", "cam=0,60mm,50mm,0,0,90deg",
                                    "--fix", "marker_cam", "--json", str(rep)])
    assert res.exit_code == 0, res.output
    # the terminal shows where a frame or marker the fit does not identify stays (only
    # --json and the report did)
    assert "fixed: marker_cam at 0 mm, 60 mm, 50 mm, 0 deg, 0 deg, 90 deg" in res.output
    assert "held: frame at 1500 mm, -800 mm, 400 mm" in res.output
    data = json.loads(rep.read_text())
    est = {e["name"]: e for e in data["estimates"]}
    assert est["marker_cam_y"]["status"] == "fixed" and est["marker_cam_y"]["value"] == 0.06
    assert est["marker_cam_rz"]["value"] == pytest.approx(np.pi / 2)
    assert est["frame_x"]["nominal"] == pytest.approx(1.5)
    np.testing.assert_allclose(vector_from_pose(np.array(data["frame"])),
                               vector_from_pose(sim.frame), atol=FRAME_TOLERANCE_M)
    for bad, words in ((["--frame", "1,2,3"], "expected 6 comma-separated values"),
                       (["--frame", "0,0,0,0,0,90"], "more than two turns"),
                       (["--marker", "cam=1,2"], "expected ID=x,y,z"),
                       (["--orientation-noise", "4mrad", "--fix", "nothing"],
                        "cannot fix 'nothing'")):
        res = CliRunner().invoke(main, ["calibrate", "cpc", "--robot", "ur10",
                                        "--measurements", str(meas), *bad])
        assert res.exit_code == 2 and words in res.output, (bad, res.output)


def test_a_chain_from_a_head_camera_to_the_hand_calibrates(tmp_path):
    """TIAGo's head camera sees its gripper: the chain climbs the neck against its joints'
    direction, then descends the arm (example-robot-data's tiago.urdf)."""
    from kinmodels.io.robot_data import robots_directory

    urdf = robots_directory() / "tiago_description" / "robots" / "tiago.urdf"
    common = ["--urdf", str(urdf), "--tip", "arm_tool_link", "--base",
              "xtion_rgb_optical_frame"]
    meas = tmp_path / "tiago.csv"
    runner = CliRunner()
    res = runner.invoke(main, ["simulate", *common, "--count", "80", "--test-count", "40",
                               "--position-noise", "0.5mm", "--orientation-noise", "0.5mrad",
                               "--model", "cpc", "-o", str(meas)])
    assert res.exit_code == 0, res.output
    rep = tmp_path / "r.json"
    res = runner.invoke(main, ["calibrate", "cpc", *common, "--measurements", str(meas),
                               "--position-noise", "0.5mm", "--orientation-noise", "0.5mrad",
                               "--json", str(rep)])
    assert res.exit_code == 0, res.output
    data = json.loads(rep.read_text())
    assert data["validation"]["after"]["scale"] < 1.2
    # 9 joints (two of the neck walked backwards, seven of the arm): 4 x 9 + 6
    assert len(data["identified"]) == 42
    res = runner.invoke(main, ["calibrate", "cpc", "--robot", "ur10", "--base", "head",
                               "--measurements", str(meas)])
    assert res.exit_code == 2 and "--base names a frame of a URDF" in res.output
