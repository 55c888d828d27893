"""kinmodels/calibration/restart.py: no silent local minimum. Complete conventions reach the
same chi-square on the same readings; a fit that stopped short restarts from the pilot, for
models of per-reading inputs too; their scaled parameters are judged in their own units."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

import kinmodels.calibration.stages as stages_module
from kinmodels.calibration.simulate import simulate
from kinmodels.cli.main import main

#: Two complete conventions at the same minimum: equal chi-squares to the solver's
#: tolerance (relative steps of 1e-7 leave the cost at ~1e-10 relative; 1e-6 is margin).
SAME_CHI2_RTOL = 1e-6


@pytest.fixture
def no_restart(monkeypatch):
    """Calibration with the restart switched off: the fit from the nominal as it stops."""
    def off():
        monkeypatch.setattr(stages_module, "restart",
                            lambda problem, unknowns, fitted: (fitted, None))
    return off


def test_cpc_stopped_short_reaches_hayatis_chi_square(camera_job, fit, no_restart):
    # the instrument frame held where it is not (the base taken for the tracker's origin):
    # every model's base must turn 2.2 rad, and CPC's line frames pass their pole on the way
    robot, sim = camera_job(count=23, test_count=0, seed=2)
    kw = dict(fix=["frame"], accept=("misfit",), baselines=False)
    hayati = fit("hayati", robot, sim.measurements, **kw)
    cpc = fit("cpc", robot, sim.measurements, **kw)
    assert hayati.residual_scale < 1.2
    assert cpc.levels[-1].chi2 == pytest.approx(hayati.levels[-1].chi2, rel=SAME_CHI2_RTOL)
    assert any("restarted from a proportional pilot fit" in d for d in cpc.diagnoses)
    no_restart()
    stuck = fit("cpc", robot, sim.measurements, **kw)
    assert stuck.residual_scale > 100 * cpc.residual_scale  # from the nominal it stops short


@pytest.fixture(scope="module")
def compliance_job(registry):
    """The UR10 with joint compliance and backlash, 5 kg in its gripper for identification
    and 12 kg held out, seed 4: MDH's shoulder parameters run far (axes 0.1 deg from
    parallel), and the fit from the nominal walks a long valley."""

    robot = registry.robot("ur10")
    torques = robot.torque_function()
    sim = simulate(robot.chain(), count=150, test_count=100, position_noise=2e-5,
                   orientation_noise=2e-5, kind="pose", markers={"t": [0, 0, 0.1]}, seed=4,
                   compliance=np.array([1, 1, 1.5, 2, 2, 2]) * 1e-6,
                   backlash=np.full(6, np.deg2rad(0.01)), torques=torques,
                   payload=(5.0, np.array([0.05, 0, 0.1])),
                   test_payload=(12.0, np.array([0, 0.05, 0.15])), limits=robot.joint_limits())
    return robot, sim, torques


#: An evaluation limit that stops the fit from the nominal far short (MDH walks ~100
#: evaluations along its valley on this job) and leaves a fit from the pilot's robot room.
SHORT_LIMIT = 6


def test_a_model_of_per_reading_inputs_restarts_too(compliance_job, fit, no_restart):
    robot, sim, _ = compliance_job  # the robot's own torques, as the simulation's
    kw = dict(sigma_position=2e-5, sigma_orientation=2e-5, markers={"t": [0, 0, 0.1]},
              baselines=False, max_nfev=SHORT_LIMIT)
    result = fit("mdh+compliance+backlash", robot, sim.measurements, **kw)
    floor = np.sqrt(3) * 2e-5
    assert result.validation_after.position_rms < 1.1 * floor
    assert any("stalled at" in d and "restarted" in d for d in result.diagnoses)
    # compliances in urad/(N m) and the backlash are of order one in their own units: never
    # "moved far", and labelled with their units
    far = next((d for d in result.diagnoses if "moved far" in d), "")
    assert "compliance" not in far and "backlash" not in far
    assert result.estimate("compliance2").label == "urad/(N*m)"
    assert json.dumps(result.to_dict()).count('"unit": "urad/(N*m)"') == 6
    no_restart()
    stalled = fit("mdh+compliance+backlash", robot, sim.measurements, **kw)
    assert stalled.validation_after.position_rms > 10 * floor


def test_the_truth_file_holds_non_geometric_errors_in_the_models_own_parameters(tmp_path):
    out = tmp_path / "job.csv"
    res = CliRunner().invoke(main, ["simulate", "--robot", "ur10", "--count", "10", "-o",
                                    str(out), "--compliance", "2e-6", "--backlash", "0.01deg",
                                    "--payload", "5,0,0,0.1", "--model",
                                    "mdh+compliance+backlash"])
    assert res.exit_code == 0, res.output
    truth = json.loads((tmp_path / "job.truth-params.json").read_text())
    params = truth["models"]["mdh+compliance+backlash"]["parameters"]
    assert params["compliance3"] == pytest.approx(2.0)  # urad/(N m), the model's unit
    assert params["backlash1"] == pytest.approx(np.deg2rad(0.01))
    assert truth["nongeometric_si"]["compliance"][2] == pytest.approx(2e-6)


def test_convert_writes_a_table_of_a_non_geometric_model(tmp_path):
    table = tmp_path / "ng.json"
    res = CliRunner().invoke(main, ["convert", "--robot", "ur10", "--to",
                                    "mdh+compliance+backlash", "-o", str(table)])
    assert res.exit_code == 0, res.output
    values = json.loads(table.read_text())
    assert values["compliance1"] == 0.0 and "d1" in values
    back = CliRunner().invoke(main, ["convert", "--from", "mdh+compliance+backlash",
                                     "--params", str(table), "--to", "cpc",
                                     "-o", str(tmp_path / "cpc.json")])
    assert back.exit_code == 0, back.output
