"""kinmodels/calibration/sanity.py: readings implausible for the robot are refused before
anything is fitted, naming the column and the likely unit; an explicit accept skips a check;
the command line exits 2 and writes nothing."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from kinmodels.cli.main import main
from kinmodels.errors import ImplausibleReadingsError
from kinmodels.io.measurements import measurements_from_csv, measurements_to_csv


def _with_units(meas, header_units: dict):
    """``meas`` as a file whose columns carry ``header_units`` ({column: unit}) while its
    values stay those of the SI readings: what a unit written wrong does."""
    text = measurements_to_csv(meas)
    header, rest = text.split("\n", 1)
    cols = [f"{c}[{header_units[c]}]" if c in header_units else c for c in header.split(",")]
    return measurements_from_csv(",".join(cols) + "\n" + rest, "job.csv")


def _scaled(meas, **factors):
    """``meas`` with positions (x, y, z) or joint columns (q1 ...) multiplied by factors: the
    numbers of another unit under the same header."""
    q, pos = meas.q.copy(), meas.positions.copy()
    for name, f in factors.items():
        if name in "xyz":
            pos[:, "xyz".index(name)] *= f
        else:
            q[:, int(name[1:]) - 1] *= f
    return replace(meas, q=q, positions=pos)


def test_positions_in_millimetres_without_a_unit_are_refused(camera_job, fit):
    robot, sim = camera_job()
    with pytest.raises(ImplausibleReadingsError, match=r"millimetres\? write x\[mm\], "
                                                         r"y\[mm\], z\[mm\]") as info:
        fit("cpc", robot, _scaled(sim.measurements, x=1e3, y=1e3, z=1e3))
    assert info.value.check == "units"
    # one column in millimetres among metres: that column is named
    with pytest.raises(ImplausibleReadingsError, match=r"column z .*millimetres\? "
                                                         r"write z\[mm\]"):
        fit("cpc", robot, _scaled(sim.measurements, z=1e3))
    # metres labelled as millimetres: the readings are a thousand times too small
    with pytest.raises(ImplausibleReadingsError, match=r"metres\? write x\[m\], y\[m\]"):
        fit("cpc", robot, _with_units(sim.measurements, {"x": "mm", "y": "mm", "z": "mm"}))


def test_joint_readings_in_degrees_and_wrong_kinds_of_unit_are_refused(camera_job, fit):
    robot, sim = camera_job()
    with pytest.raises(ImplausibleReadingsError,
                       match=r"column q2 spans .* its limits are \[-6.28, 6.28\] rad: "
                             r"degrees\? write q2\[deg\]"):
        fit("cpc", robot, _scaled(sim.measurements, q2=180 / np.pi))
    # a length unit on a revolute joint's column
    with pytest.raises(ImplausibleReadingsError, match=r"column q1\[mm\]: joint 1 is revolute"
                                                         r".*write q1\[deg\] or q1\[rad\]"):
        fit("cpc", robot, _with_units(sim.measurements, {"q1": "mm"}))
    # readings a little beyond the limits: no unit explains them, and none is suggested
    with pytest.raises(ImplausibleReadingsError, match=r"a wrong unit or column, or limits"):
        fit("cpc", robot, sim.measurements,
            joint_limits=np.tile([-0.5, 0.5], (6, 1)))


def _limited(robot, joint: int, low: float, high: float) -> np.ndarray:
    limits = robot.joint_limits()
    limits[joint] = (low, high)
    return limits


def test_a_unit_that_only_the_nominal_prediction_reveals_is_named(camera_job, fit):
    # q6 moving 3 deg either way, written in degrees: as radians within its limits, but the
    # nominal robot then misses the readings by far more than manufacturing errors
    robot = camera_job()[0]
    _, sim = camera_job(seed=5, limits=_limited(robot, 5, -0.05, 0.05))
    assert fit("cpc", robot, sim.measurements).converged  # in radians the readings are fine
    with pytest.raises(ImplausibleReadingsError, match=r"misses them by .*column q6 in "
                                                         r"degrees\? write q6\[deg\]"):
        fit("cpc", robot, _scaled(sim.measurements, q6=180 / np.pi))


def test_a_robot_that_is_not_this_one_is_refused_as_a_misfit(camera_job, fit, registry):
    _, sim = camera_job()
    with pytest.raises(ImplausibleReadingsError, match=r"misses them by .*not this robot") as e:
        fit("cpc", registry.robot("ur5"), sim.measurements)  # UR10 readings, UR5 nominal
    assert e.value.check == "misfit"
    # accepted: a complete convention reaches the UR10 from the UR5, and says how far it went
    result = fit("cpc", registry.robot("ur5"), sim.measurements, accept=("misfit",))
    (said,) = [d for d in result.diagnoses if "moved far beyond any plausible error" in d]
    # the residual scale as it is (the note said "at the stated noise" up to 1.5 times it)
    assert f"(residuals {result.residual_scale:.3g} times the stated noise)" in said


def test_duplicate_rows_and_constant_columns_are_named(camera_job, fit):
    robot, sim = camera_job(test_count=0)
    meas = sim.measurements
    rows = np.r_[np.arange(meas.count), 4]
    doubled = replace(meas.subset(rows), lines=np.arange(2, meas.count + 3))
    with pytest.raises(ImplausibleReadingsError, match=r"lines 6 and 27 are the same reading"):
        fit("cpc", robot, doubled)
    _, locked = camera_job(test_count=0, limits=_limited(robot, 3, 0.25, 0.25))
    with pytest.raises(ImplausibleReadingsError, match=r"column q4 is 0.25 in all 25 readings"):
        fit("cpc", robot, locked.measurements)
    held = fit("cpc", robot, locked.measurements, accept=("constant",))
    assert held.converged  # a joint locked on purpose: accepted, what it hides held


def test_the_command_line_exits_2_naming_the_unit_and_writes_nothing(camera_job, tmp_path):
    _, sim = camera_job()
    path = tmp_path / "mm.csv"
    path.write_text(measurements_to_csv(_scaled(sim.measurements, x=1e3, y=1e3, z=1e3)))
    out, rep = tmp_path / "cal.json", tmp_path / "result.json"
    res = CliRunner().invoke(main, ["calibrate", "cpc", "--robot", "ur10", "--measurements",
                                    str(path), "--position-noise", "2mm", "-o", str(out),
                                    "--json", str(rep)])
    assert res.exit_code == 2 and "millimetres? write x[mm]" in res.output, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mm.csv"]


def test_a_wrist_joint_in_degrees_shows_in_the_orientations(camera_job, fit):
    """Small motions about zero (0.08 rad): q6 in degrees stays within its limits and barely
    moves the camera's position, but turns its orientation by radians; the orientation
    misfit names the column."""
    q = np.random.default_rng(4).uniform(-0.08, 0.08, (50, 6))
    robot, sim = camera_job(configurations=q, test_count=0)
    with pytest.raises(ImplausibleReadingsError,
                       match=r"misses their orientations by .* rad RMS .*column q6 in "
                             r"degrees\? write q6\[deg\]") as info:
        fit("cpc", robot, _scaled(sim.measurements, q6=180 / np.pi))
    assert info.value.check == "misfit"


def test_orientation_angles_in_degrees_without_a_unit_are_refused_on_reading():
    text = "q1,q2,x,y,z,roll,pitch,yaw\n0,0,1,0,0,0.1,0.2,0.3\n0.1,0,1,0,0,96.7,-15.4,49\n"
    with pytest.raises(Exception, match=r"line 3, column 6 \(roll\): roll = 96.7 rad is more "
                                        r"than a turn: degrees\? write roll\[deg\]"):
        measurements_from_csv(text, "job.csv")
    read = measurements_from_csv(text.replace("roll,pitch,yaw", "roll[deg],pitch[deg],yaw[deg]"),
                                 "job.csv")
    assert read.count == 2


def test_one_typing_error_is_named_by_its_line(camera_job, fit):
    """One coordinate off by a metre among 25 good readings: the misfit names that line."""
    robot, sim = camera_job()
    meas = sim.measurements
    pos = meas.positions.copy()
    pos[6, 0] += 1.4
    bad = replace(meas, positions=pos, lines=np.arange(2, meas.count + 2))
    with pytest.raises(ImplausibleReadingsError,
                       match=r"the other readings fit, these do not \(line 8: \d+(\.\d+)? mm "
                             r"off\): typing errors\?"):
        fit("cpc", robot, bad)
    # readings not from a file: named by their index
    with pytest.raises(ImplausibleReadingsError, match=r"do not \(reading 6: "):
        fit("cpc", robot, replace(meas, positions=pos))


def test_a_validation_file_may_hold_a_joint_still(camera_job, fit):
    robot, sim = camera_job()
    q = np.tile([0.3, -1.0, 1.2, 0.25, 0.4, 0.25], (10, 1))
    q[:, [0, 1, 2, 4, 5]] += np.linspace(-0.5, 0.5, 10)[:, None]  # q4 stays at 0.25
    still = camera_job(seed=9, configurations=q, test_count=0)[1].measurements
    result = fit("cpc", robot, sim.measurements, validation=replace(still, source="v.csv"))
    assert result.validation_after is not None


def test_a_validation_file_is_checked_as_the_training_one(camera_job, fit):
    robot, sim = camera_job()
    other = camera_job(seed=9)[1].measurements
    other = replace(_scaled(other, x=1e3, y=1e3, z=1e3), source="check.csv")
    with pytest.raises(ImplausibleReadingsError, match=r"millimetres\? write x\[mm\]") as info:
        fit("cpc", robot, sim.measurements, validation=other)
    assert info.value.file == "check.csv"
    twice = camera_job(seed=9)[1].measurements
    twice = replace(twice.subset(np.r_[np.arange(twice.count), 0]), source="check.csv")
    with pytest.raises(ImplausibleReadingsError, match="the same reading"):
        fit("cpc", robot, sim.measurements, validation=twice)


def test_the_first_repeated_row_is_the_one_a_reading_at_a_time_finds():
    """first_repeated_row sorts once where the check once kept a dictionary of the rows seen:
    the same pair, the earliest row that repeats one before it and that first one, on small
    tables of few values, where repeats, runs of three and interleaved runs are common."""
    from kinmodels.calibration.sanity import first_repeated_row

    def row_at_a_time(keys):
        seen = {}
        for i, row in enumerate(keys):
            if row.tobytes() in seen:
                return seen[row.tobytes()], i
            seen[row.tobytes()] = i
        return None

    rng = np.random.default_rng(0)
    found = 0
    for _ in range(500):
        keys = rng.integers(0, 3, (int(rng.integers(1, 12)), int(rng.integers(1, 4))))
        assert first_repeated_row(keys) == row_at_a_time(keys), keys
        found += first_repeated_row(keys) is not None
    assert 100 < found < 500  # both outcomes were tried
