"""kinmodels/model/kinds.py: readings of any subset of the coordinates, plane contacts,
orientations as Euler or RPY angles, and a third-party kind registered by a plugin: each
calibrated at its noise, with what it cannot identify named."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from kinmodels.calibration.simulate import simulate
from kinmodels.cli.main import main
from kinmodels.io.measurements import measurements_from_csv, measurements_to_csv

#: Held-out RMS of a calibration at its noise: within 15% of the floor (100 held-out
#: readings scatter it by ~5-7%, and 30 fitted unknowns add ~5% more).
FLOOR_MARGIN = 1.15
SIGMA = 5e-5


def test_readings_of_x_and_y_only_calibrate_at_their_floor(registry, fit):
    robot = registry.robot("ur10")
    sim = simulate(robot.chain(), count=100, test_count=100, position_noise=SIGMA,
                   kind="point", markers={"1": [0.05, 0, 0.1]}, seed=1,
                   limits=robot.joint_limits(), components=["x", "y"])
    meas = sim.measurements
    assert meas.position_measured()[:, :2].all() and not meas.position_measured()[:, 2].any()
    result = fit("cpc", robot, meas, sigma_position=SIGMA, sigma_orientation=None)
    floor = np.sqrt(2) * SIGMA  # two coordinates measured per reading
    assert result.validation_after.position_rms < FLOOR_MARGIN * floor
    # what x and y alone cannot see is named: the frame's height, among others
    assert "does not move the measurements" in result.estimate("frame_z").note
    # the file keeps only the columns measured, and reads back the same
    text = measurements_to_csv(meas)
    assert text.splitlines()[0].startswith("q1,q2,q3,q4,q5,q6,x,y,marker")
    back = measurements_from_csv(text, "xy.csv")
    np.testing.assert_array_equal(back.position_measured(), meas.position_measured())


def test_a_row_may_miss_some_coordinates_and_its_orientation(registry, fit):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=60, test_count=0, position_noise=SIGMA,
                   orientation_noise=SIGMA, kind="pose", seed=2, limits=robot.joint_limits())
    lines = measurements_to_csv(sim.measurements).splitlines()
    header = lines[0].split(",")
    cells = [row.split(",") for row in lines[1:]]
    for i, row in enumerate(cells):  # every third row without z, every other one no turn
        if i % 3 == 0:
            row[header.index("z")] = ""
        if i % 2 == 0:
            for c in ("qw", "qx", "qy", "qz"):
                row[header.index(c)] = ""
    meas = measurements_from_csv("\n".join([lines[0]] + [",".join(r) for r in cells]), "p.csv")
    assert meas.orientation_measured().sum() == 30 and (~meas.position_measured()[:, 2]).sum() \
        == 20
    result = fit("mdh", robot, meas, sigma_position=SIGMA, sigma_orientation=SIGMA)
    assert result.converged and result.residual_scale < 1.2


#: Relative scale error allowed of a plane-contact calibration (see the test).
SCALE_TOL = 5e-3


def test_plane_contacts_calibrate_at_their_noise_with_the_scale_held(registry, fit):
    robot = registry.robot("ur10")
    sim = simulate(robot.chain(), count=300, test_count=100, position_noise=SIGMA,
                   kind="plane", markers={"tip": [0, 0, 0.15]}, seed=2,
                   limits=robot.joint_limits(), planes=4)
    result = fit("cpc", robot, sim.measurements, sigma_position=SIGMA,
                 sigma_orientation=None)
    # the error is a distance, one row per touch: the floor is the noise drawn on the
    # held-out touches (the true robot's distances to its planes), about sigma
    from kinmodels.kinematics.chain import forward_kinematics

    test = sim.measurements.subset(sim.measurements.sets == "test")
    pose = forward_kinematics(sim.true_chain, test.q)
    tip = pose[:, :3, 3] + pose[:, :3, :3] @ np.array([0, 0, 0.15])
    drawn = np.sqrt(np.mean([(sim.planes[pid][0] @ p - sim.planes[pid][1]) ** 2
                             for pid, p in zip(test.extra["plane"], tip)]))
    assert result.validation_after.position_rms < FLOOR_MARGIN * drawn
    assert result.levels[0].held_out.position_rms > 10 * result.validation_after.position_rms
    assert any("do not fix the robot's scale" in d for d in result.diagnoses)
    # the planes are located; what contacts cannot see of the base is named
    assert all(result.estimate(f"plane_{k}_d").status == "identified" for k in "1234")
    assert "frame_x" in result.held
    # the scale, with the marker never stated: distances between tip positions at other
    # readings, fitted against true. The size row holds the nominal robot's size, itself off
    # by its manufacturing errors (~1e-3; 0.12% here): SCALE_TOL is four times that, and five
    # times below the 2.6% of a size taken with the marker at zero
    q = np.random.default_rng(5).uniform(-2, 2, (200, 6))

    def gaps(chain, marker):
        t = forward_kinematics(chain, q)
        p = t[:, :3, 3] + t[:, :3, :3] @ marker
        return np.linalg.norm(p[::2] - p[1::2], axis=1)

    fitted = gaps(result.chain, np.asarray(result.markers["tip"]))
    scale = np.median(fitted / gaps(sim.true_chain, np.array([0, 0, 0.15])))
    assert abs(scale - 1) < SCALE_TOL


@pytest.mark.parametrize("form", ["rpy", "euler-ZYX", "euler-xyz"])
def test_orientations_as_roll_pitch_yaw_or_stated_euler_angles(registry, fit, form):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=60, test_count=40, position_noise=SIGMA,
                   orientation_noise=SIGMA, kind="pose", seed=3, limits=robot.joint_limits())
    meas = sim.measurements
    rot = Rotation.from_quat(meas.quaternions[:, [1, 2, 3, 0]])
    order = "xyz" if form == "rpy" else form.split("-")[1]
    angles = np.degrees(rot.as_euler(order))
    cols = ("roll", "pitch", "yaw") if form == "rpy" else ("euler1", "euler2", "euler3")
    head = "" if form == "rpy" else f"# euler: {order}\n"
    lines = [head + ",".join([f"q{i}" for i in range(1, 7)] + ["x", "y", "z"]
                             + [f"{c}[deg]" for c in cols] + ["set"])]
    for q, p, a, s in zip(meas.q, meas.positions, angles, meas.sets):
        lines.append(",".join(repr(float(v)) for v in (*q, *p, *a)) + f",{s}")
    read = measurements_from_csv("\n".join(lines) + "\n", f"{form}.csv")
    np.testing.assert_allclose(read.rotations(), meas.rotations(), atol=1e-12)
    result = fit("mdh", robot, read, sigma_position=SIGMA, sigma_orientation=SIGMA)
    assert result.validation_after.orientation_rms < FLOOR_MARGIN * np.sqrt(3) * SIGMA


def test_a_third_party_reading_kind_is_a_plugin(registry, fixtures_dir, tmp_path):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=80, test_count=40, position_noise=0.0, kind="point",
                   markers={"1": [0.05, 0, 0.1]}, seed=4, limits=robot.joint_limits())
    rng = np.random.default_rng(0)
    lines = [",".join([f"q{i}" for i in range(1, 7)] + ["range[mm]", "set"])]
    for q, p, s in zip(sim.measurements.q, sim.measurements.positions, sim.measurements.sets):
        r = np.linalg.norm(p) + rng.normal(scale=SIGMA)
        lines.append(",".join(repr(float(v)) for v in q) + f",{float(r) * 1e3!r},{s}")
    path = tmp_path / "range.csv"
    path.write_text("\n".join(lines) + "\n")
    plugin = str(fixtures_dir / "range_kind.py")
    res = CliRunner().invoke(main, ["--plugin", plugin, "calibrate", "cpc", "--robot",
                                    "puma560", "--measurements", str(path),
                                    "--position-noise", "0.05mm", "--marker",
                                    "1=50mm,0,100mm"])
    assert res.exit_code == 0, res.output
    assert "confirm the fit" in res.output
    plugins = CliRunner().invoke(main, ["--plugin", plugin, "plugins"])
    assert "kind:range" in plugins.output
    # without the plugin the column is unknown: named, exit 2
    bare = CliRunner().invoke(main, ["calibrate", "cpc", "--robot", "puma560",
                                     "--measurements", str(path)])
    assert bare.exit_code == 2 and "unknown column 'range'" in bare.output


def test_a_kind_of_positions_alone_is_spared_the_rotation_rates(registry, monkeypatch):
    """Point readings' Jacobian needs no rotation rates (ReadingKind.rotation_rates): it is the
    same computed without them; a third-party kind that does not say is given them."""
    from kinmodels.calibration import CalibrationProblem, FitOptions
    from kinmodels.model.checked_kind import CheckedKind
    from kinmodels.robots import resolve_nominal

    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=30, test_count=0, position_noise=SIGMA, kind="point",
                   markers={"1": [0.05, 0, 0.1]}, seed=2, limits=robot.joint_limits())
    setup = CalibrationProblem.from_measurements(
        registry.model("mdh"), resolve_nominal(robot), sim.measurements,
        FitOptions(sigma_position=SIGMA, markers={"1": [0.05, 0, 0.1]}))
    problem = setup.train_problem
    assert problem.kind.rotation_rates is False
    spared, _ = problem.jacobian(setup.x0)
    monkeypatch.setattr(problem.kind, "rotation_rates", True)  # the rates computed, unread
    given, _ = problem.jacobian(setup.x0)
    np.testing.assert_array_equal(spared, given)

    class Silent:
        name, rows, row_units, orientation, columns, scale_free = "s", ("d",), ("m",), False, \
            {}, False

    assert CheckedKind(Silent()).rotation_rates is True
