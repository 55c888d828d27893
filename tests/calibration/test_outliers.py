"""Outliers: how far out a reading is (a normal deviate of the same tail probability), and
``exclude_outliers`` refitting without those beyond a number of sigmas, listed by line."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from click.testing import CliRunner

from kinmodels.calibration.simulate import simulate
from kinmodels.cli.main import main
from kinmodels.io.measurements import measurements_to_csv

SIGMA = 5e-5
BAD = [7, 40, 99]


def _job(registry):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=120, kind="point", markers={"1": [0.05, 0, 0.1]},
                   position_noise=SIGMA, seed=1, limits=robot.joint_limits())
    meas = sim.measurements
    pos = meas.positions.copy()
    pos[BAD] += 5e-3  # 100 sigma
    return robot, replace(meas, positions=pos, lines=np.arange(2, meas.count + 2))


def test_readings_beyond_the_bound_are_left_out_and_the_fit_repeated(registry, fit):
    robot, meas = _job(registry)
    plain = fit("mdh", robot, meas, sigma_position=SIGMA, sigma_orientation=None,
                markers={"1": [0.05, 0, 0.1]})
    assert {o.index for o in plain.outliers} >= set(BAD)
    assert all(o.sigmas > 20 for o in plain.outliers if o.index in BAD)
    clean = fit("mdh", robot, meas, sigma_position=SIGMA, sigma_orientation=None,
                markers={"1": [0.05, 0, 0.1]}, exclude_outliers=5.0)
    excluded = [o for o in clean.outliers if o.excluded]
    assert [o.index for o in excluded] == BAD and [o.line for o in excluded] == [9, 42, 101]
    assert clean.train_after.count == 117 and clean.residual_scale < 1.2
    assert any("left out and the fit repeated" in d for d in clean.diagnoses)
    # a bound no reading passes leaves everything in, and says so
    none = fit("mdh", robot, meas.subset(np.setdiff1d(np.arange(meas.count), BAD)),
               sigma_position=SIGMA, sigma_orientation=None, markers={"1": [0.05, 0, 0.1]},
               exclude_outliers=8.0)
    assert any("none was left out" in d for d in none.diagnoses)


def test_exclude_outliers_on_the_command_line(registry, tmp_path):
    _, meas = _job(registry)
    path = tmp_path / "job.csv"
    path.write_text(measurements_to_csv(meas))
    res = CliRunner().invoke(main, ["calibrate", "mdh", "--robot", "puma560", "--measurements",
                                    str(path), "--position-noise", "0.05mm", "--marker",
                                    "1=50mm,0,100mm", "--exclude-outliers", "5"])
    assert res.exit_code == 0, res.output
    assert "3 reading(s) beyond 5 sigma were left out" in res.output
    bad = CliRunner().invoke(main, ["calibrate", "mdh", "--robot", "puma560", "--measurements",
                                    str(path), "--exclude-outliers", "-1"])
    assert bad.exit_code == 2 and "--exclude-outliers" in bad.output
