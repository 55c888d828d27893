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
from kinmodels.kinematics.screw import pose_error, vector_from_pose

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
    from kinmodels.robots import robots_directory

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
