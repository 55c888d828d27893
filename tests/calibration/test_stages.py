"""The calibration as stages over a problem: the nominal robot (kinmodels.robots.resolve_nominal),
the options record (FitOptions, named as scipy.optimize.least_squares names its arguments),
CalibrationProblem.from_measurements, the stages composed as calibrate composes them, and the
solver budget from the command line to the result (--max-nfev, max_nfev, nfev)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner

from kinmodels.calibration import MAX_NFEV, CalibrationProblem, FitOptions, calibrate, stages
from kinmodels.calibration.fit import result as result_of
from kinmodels.calibration.restart import complete_convention
from kinmodels.calibration.simulate import simulate
from kinmodels.cli.main import main
from kinmodels.errors import CalibrationError
from kinmodels.io.chain_io import chain_to_json
from kinmodels.io.measurements import measurements_to_csv
from kinmodels.io.robot_data import robots_directory
from kinmodels.robots import resolve_nominal

SIGMA = 5e-5
UR10_URDF = "ur_description/urdf/ur10_robot.urdf"


def test_a_catalogue_robot_gives_its_chain_limits_and_torques(registry):
    ur10 = registry.robot("ur10")
    nominal = resolve_nominal(ur10)
    assert nominal.chain is ur10.chain() and nominal.label == "ur10"
    np.testing.assert_array_equal(nominal.joint_limits, ur10.joint_limits())
    assert nominal.limits_source == ur10.limits_source and nominal.torques_missing is None
    q = np.zeros((2, 6))
    np.testing.assert_allclose(nominal.torques(q), ur10.torque_function()(q))
    puma = resolve_nominal(registry.robot("puma560"))  # a DH table: no inertias
    assert puma.torques is None and "not read from a URDF" in puma.torques_missing


def test_a_urdf_and_a_chain_file_give_the_same_robot(registry, tmp_path):
    ur10 = resolve_nominal(registry.robot("ur10"))
    urdf = resolve_nominal(urdf=robots_directory() / UR10_URDF, tip="tool0")
    np.testing.assert_allclose(urdf.chain.tool, ur10.chain.tool, atol=1e-12)
    np.testing.assert_array_equal(urdf.joint_limits, ur10.joint_limits)
    q = np.random.default_rng(0).uniform(-1, 1, (3, 6))
    np.testing.assert_allclose(urdf.torques(q, np.full(3, 2.0), np.zeros((3, 3))),
                               ur10.torques(q, np.full(3, 2.0), np.zeros((3, 3))))
    path = tmp_path / "ur10.json"
    path.write_text(chain_to_json(ur10.chain))
    from_file = resolve_nominal(chain=path)
    assert from_file.limits_source == "the chain's joints" and from_file.torques is None
    assert np.isnan(from_file.joint_limits).all() and from_file.label == str(path)
    # a chain from another frame than the root: its torques would need the root's chain
    shoulder = resolve_nominal(urdf=robots_directory() / UR10_URDF, tip="tool0",
                               base="shoulder_link")
    assert shoulder.torques is None and "'shoulder_link'" in shoulder.torques_missing


@pytest.mark.parametrize("kwargs,words", [
    ({}, "exactly one of"),
    ({"chain": "a.json", "urdf": "a.urdf"}, "exactly one of"),
    ({"chain": "a.json", "tip": "tool0"}, "give the URDF too"),
    ({"urdf": "a.urdf"}, "needs the tip frame"),
])
def test_resolve_nominal_refuses_other_combinations(kwargs, words):
    with pytest.raises(CalibrationError, match=words):
        resolve_nominal(**kwargs)


@pytest.mark.parametrize("fields,words", [
    ({"loss": "l2"}, "unknown loss"), ({"level": "all"}, "unknown level"),
    ({"accept": ("unit",)}, "cannot accept"), ({"max_nfev": 0}, "max_nfev"),
    ({"max_nfev": 2.5}, "max_nfev"), ({"exclude_outliers": -1.0}, "exclude_outliers"),
    ({"priors": {"d1": (0.0, 0.0)}}, "prior standard deviations"),
])
def test_fit_options_refuse_what_no_calibration_takes(fields, words):
    with pytest.raises(CalibrationError, match=words):
        FitOptions(**fields)


def test_fit_options_default_and_replace():
    options = FitOptions(fix="frame", max_nfev=None)
    assert options.fix == ("frame",) and options.max_nfev == MAX_NFEV == 2000
    assert options.replace(max_nfev=7).max_nfev == 7 and options.max_nfev == MAX_NFEV
    with pytest.raises(CalibrationError, match="unknown loss"):
        options.replace(loss="l1")


def test_models_are_judged_by_what_they_declare(registry):
    puma = registry.robot("puma560").chain()
    for name, complete in (("dh", True), ("cpc", True), ("mdh+poly2", False),
                           ("mdh+compliance", False), ("mdh+transducer", False)):
        model = registry.model(name)
        assert complete_convention(model, model.structure_for(puma)) is complete, name


@pytest.fixture(scope="module")
def puma_job(registry):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=30, test_count=10, kind="point", seed=2,
                   markers={"t": [0.05, 0.0, 0.1]}, position_noise=SIGMA,
                   limits=robot.joint_limits())
    return robot, sim.measurements


def test_the_stages_compose_into_calibrate(registry, puma_job):
    robot, meas = puma_job
    problem = CalibrationProblem.from_measurements(
        registry.model("mdh"), resolve_nominal(robot), meas,
        FitOptions(sigma_position=SIGMA, markers={"t": [0.05, 0.0, 0.1]}))
    assert problem.train.count == 30 and problem.held.count == 10
    assert problem.x0.shape == (problem.train_problem.size,)
    stages.check(problem)
    frames = stages.frames_fit(problem)
    unknowns = stages.choose_unknowns(problem, frames)
    fitted, note = stages.restart(problem, unknowns, stages.fit(problem, unknowns))
    known = stages.uncertainty(problem, unknowns, fitted, note)
    levels = stages.validate(problem, frames, unknowns, fitted, known.x)
    assert [lv.level for lv in levels] == ["frames", "offsets", "geometric"]
    by_hand = result_of(problem, frames, unknowns, fitted, known, levels, note, (0.0, 0.0))
    composed = calibrate(problem)
    np.testing.assert_array_equal(by_hand.params, composed.params)
    assert by_hand.nfev == composed.nfev
    # the same problem on other readings or options, built again from what it was given
    offsets = calibrate(problem.with_changes(level="offsets"))
    assert offsets.levels[-1].label == "joint offsets"
    with pytest.raises(CalibrationError, match="unknown level"):
        problem.with_changes(level="everything")


def test_a_chain_or_a_start_is_the_nominal(registry, puma_job):
    robot, meas = puma_job
    model = registry.model("dh")
    options = FitOptions(sigma_position=SIGMA, markers={"t": [0.05, 0.0, 0.1]}, max_nfev=3)
    chain = robot.chain()
    from_chain = calibrate(CalibrationProblem.from_measurements(model, chain, meas, options))
    start = (model.from_screw(chain), model.structure_for(chain))
    from_start = calibrate(CalibrationProblem.from_measurements(model, None, meas, options,
                                                                start=start))
    np.testing.assert_array_equal(from_chain.params, from_start.params)
    assert from_chain.nfev <= 3 and from_chain.to_dict()["nfev"] == from_chain.nfev
    assert "iterations" not in from_chain.to_dict()
    with pytest.raises(CalibrationError, match="nominal robot or the model's start"):
        CalibrationProblem.from_measurements(model, None, meas, options)


def test_the_solver_budget_from_the_command_line_to_the_result(puma_job, tmp_path):
    _, meas = puma_job
    path = tmp_path / "job.csv"
    path.write_text(measurements_to_csv(meas))
    base = ["calibrate", "dh", "--robot", "puma560", "--measurements", str(path),
            "--position-noise", "0.05mm", "--marker", "t=50mm,0,100mm"]
    runner = CliRunner()
    for option in ("--max-nfev", "--max-evaluations"):  # the former name still works
        out = tmp_path / f"{option}.json"
        res = runner.invoke(main, [*base, option, "2", "--json", str(out)])
        assert res.exit_code == 0, res.output
        data = json.loads(out.read_text())
        assert data["nfev"] == 2 and not data["converged"]
        assert any("stopped after 2 evaluations" in d and "--max-nfev" in d
                   for d in data["diagnoses"])
    both = runner.invoke(main, [*base, "--max-nfev", "2", "--max-evaluations", "3"])
    assert both.exit_code == 2 and "give one of them" in both.output
    assert "--max-evaluations" not in runner.invoke(main, ["calibrate", "--help"]).output


def test_a_calibration_larger_than_the_machine_is_refused_before_it_allocates(cli, tmp_path,
                                                                                monkeypatch):
    """The memory a job needs (per residual row and Jacobian entry, measured) against what the
    machine has: here a machine of 1 MiB, so that a 40-reading job stands for a million-reading
    one."""
    from kinmodels.calibration import planning

    job = tmp_path / "job.csv"
    assert cli("simulate", "--robot", "puma560", "--count", "40", "-o", job).exit_code == 0
    monkeypatch.setattr(planning, "available_memory", lambda: 1 << 20)
    res = cli("calibrate", "dh", "--robot", "puma560", "--measurements", job,
              "--json", tmp_path / "r.json")
    assert res.exit_code == 2, res.output
    assert "240 residual rows and 48 unknowns would need about 1.52 MiB" in res.output
    assert "more than the 1 MiB available" in res.output
    assert not (tmp_path / "r.json").exists()


def test_each_fold_starts_from_the_rows_of_all_readings(registry, puma_job, monkeypatch):
    """Cross-validation starts each fold's fit from the residuals and Jacobian of all readings
    at the fit's end, cut to the fold's rows: they must be the fold's own, with partial
    readings (rows left out) and prior rows (which depend on no reading)."""
    from kinmodels.calibration import validate

    robot, meas = puma_job
    train = meas.subset(meas.sets == "train")
    partial = np.ones((train.count, 3), bool)
    partial[::4, 2] = False  # every fourth reading without its z
    train = dataclasses.replace(train, position_mask=partial)
    starts = []
    real = validate.solve

    def recording(obj, loss, f_scale, max_nfev, start=None):
        starts.append((obj, start))
        return real(obj, loss, f_scale, max_nfev, start=start)

    monkeypatch.setattr(validate, "solve", recording)
    options = FitOptions(sigma_position=SIGMA, markers={"t": [0.05, 0.0, 0.1]}, kfold=4,
                         priors={"a2": (0.4318, 1e-3)})
    calibrate(CalibrationProblem.from_measurements(registry.model("mdh"),
                                                   resolve_nominal(robot), train, options))
    assert len(starts) >= 3 * 4  # every level's folds
    assert any(obj.extra.count for obj, _ in starts)  # the levels that fit a2 carry its prior
    for obj, (f0, j0) in starts:
        z0 = np.zeros(len(obj.chosen))
        np.testing.assert_allclose(f0, obj.fun(z0), rtol=0, atol=1e-12)
        np.testing.assert_allclose(j0, obj.jac(z0), rtol=0, atol=1e-12)


@pytest.mark.parametrize("f_scale", [0.0, -1.0, float("nan"), 1e-300, 1e300, "3"])
def test_a_robust_loss_scale_outside_its_range_is_refused(f_scale):
    with pytest.raises(CalibrationError, match="f_scale is a number of stated noises"):
        FitOptions(loss="soft_l1", f_scale=f_scale)
