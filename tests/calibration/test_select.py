"""kinmodels/calibration/select.py, ``kinmodels compare`` and ``calibrate --select``: levels and
conventions cross-validated on the same folds, the fewest unknowns within one standard error
of the best, and a note where two complete conventions do not agree."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

import kinmodels.calibration.stages as stages_module
from kinmodels.calibration import CalibrationProblem, FitOptions
from kinmodels.calibration.select import select
from kinmodels.calibration.simulate import simulate
from kinmodels.cli.main import main
from kinmodels.io.measurements import measurements_to_csv
from kinmodels.robots import resolve_nominal


def _problems(registry, robot, names, meas, **options):
    """One problem per model named, from ``robot``'s nominal, on the same readings."""
    return [CalibrationProblem.from_measurements(registry.model(n), resolve_nominal(robot),
                                                 meas, FitOptions(**options)) for n in names]


def test_complete_conventions_tie_and_the_first_fewest_is_chosen(registry):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=100, kind="point", markers={"t": [0.05, 0.03, 0.1]},
                   position_noise=5e-5, seed=1, limits=robot.joint_limits())
    sel = select(_problems(registry, robot, ["dh", "mdh", "cpc"], sim.measurements,
                           sigma_position=5e-5, markers={"t": [0.05, 0.03, 0.1]}))
    labels = [c.label for c in sel.candidates]
    assert labels == ["frames only", "joint offsets", "dh", "mdh", "cpc"]
    geometric = sel.candidates[2:]
    # the same robots, the same readings: the same chi-square and held-out score
    assert np.ptp([c.chi2 for c in geometric]) < 1e-6 * geometric[0].chi2
    assert np.ptp([c.score for c in geometric]) < 1e-3 * geometric[0].score
    assert sel.choice.label == "dh" and sel.choice.unknowns == 27
    assert len(sel.notes) == 1  # the choice; no disagreement
    assert sel.candidates[0].score > 100 * sel.choice.score  # the errors were real


def test_with_few_readings_the_simpler_level_is_chosen(registry):
    robot = registry.robot("panda")
    from kinmodels.kinematics.screw import pose_from_vector

    sim = simulate(robot.chain(), count=17, kind="point", markers={"m": [0, 0.05, 0.1]},
                   position_noise=1e-3, seed=7, limits=robot.joint_limits(),
                   frame=pose_from_vector([2.0, 0.5, -0.3, 0, 0, 1.0]))
    sel = select(_problems(registry, robot, ["poe", "cpc"], sim.measurements,
                           sigma_position=1e-3))
    assert sel.choice.level in ("frames", "offsets")
    assert sel.choice.unknowns < min(c.unknowns for c in sel.candidates[2:])


def test_two_complete_conventions_that_disagree_are_named(registry, camera_job, monkeypatch):
    robot, sim = camera_job(count=23, test_count=0, seed=2)
    monkeypatch.setattr(stages_module, "restart",
                        lambda problem, unknowns, fitted: (fitted, None))
    # the note compares the two fits of all training readings (their chi-squares), not the
    # folds' scores: the fewest folds a split allows
    sel = select(_problems(registry, robot, ["hayati", "cpc"], sim.measurements,
                           sigma_position=2e-3, sigma_orientation=2e-3, fix=["frame"],
                           accept=("misfit",)), folds=2)
    assert any("cpc and hayati are complete conventions of the same robots" in n
               for n in sel.notes), sel.notes


def test_compare_and_select_on_the_command_line(camera_job, tmp_path):
    _, sim = camera_job()
    meas = tmp_path / "cam.csv"
    meas.write_text(measurements_to_csv(sim.measurements))
    out = tmp_path / "sel.json"
    runner = CliRunner()
    res = runner.invoke(main, ["compare", "mdh", "cpc", "--robot", "ur10", "--measurements",
                               str(meas), "--position-noise", "2mm", "--orientation-noise",
                               "2mrad", "--json", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert [c["label"] for c in data["candidates"]] == ["frames only", "joint offsets", "mdh",
                                                        "cpc"]
    assert data["chosen"] in ("mdh", "cpc") and "one standard error" in data["rule"]
    res = runner.invoke(main, ["calibrate", "cpc", "--robot", "ur10", "--measurements",
                               str(meas), "--position-noise", "2mm", "--orientation-noise",
                               "2mrad", "--select"])
    assert res.exit_code == 0, res.output
    assert "5-fold cross-validated" in res.output and "chosen: cpc" in res.output
    bad = runner.invoke(main, ["compare", "cpc", "cpc", "--robot", "ur10", "--measurements",
                               str(meas)])
    assert bad.exit_code == 2 and "each MODEL once" in bad.output
    both = runner.invoke(main, ["calibrate", "cpc", "--robot", "ur10", "--measurements",
                                str(meas), "--select", "--level", "frames"])
    assert both.exit_code == 2 and "give it or --level, not both" in both.output


def test_compare_computes_the_torques_a_model_of_compliance_needs(registry, tmp_path):
    """The robot's URDF gives every model its joint torques, as calibrate does."""
    robot = registry.robot("ur5")
    sim = simulate(robot.chain(), count=20, test_count=0, position_noise=1e-4,
                   orientation_noise=1e-4, seed=2, limits=robot.joint_limits())
    meas = tmp_path / "ur5.csv"
    meas.write_text(measurements_to_csv(sim.measurements))
    res = CliRunner().invoke(main, ["compare", "mdh", "mdh+compliance", "--robot", "ur5",
                                    "--measurements", str(meas), "--position-noise", "0.1mm",
                                    "--orientation-noise", "0.1mrad", "--kfold", "3"])
    assert res.exit_code == 0, res.output
    assert "mdh+com" in res.output and "chosen: " in res.output
