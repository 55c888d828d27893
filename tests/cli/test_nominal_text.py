"""The nominal column of ``calibrate``'s table: a zero blurred by the round-off of converting
the chain into the model's convention prints as 0, never ``-0`` or ``-1.9e-16``."""

from __future__ import annotations

import math

import pytest

from kinmodels.calibration.result import NOMINAL_ROUNDOFF
from kinmodels.cli.calibrate_text import nominal_text


@pytest.mark.parametrize("value, shown", [
    (-0.0, "0"), (0.0, "0"), (-1.92367e-16, "0"), (8.2e-17, "0"),
    (-NOMINAL_ROUNDOFF, "0"), (1e-9, "1e-09"), (-1.5707963, "-1.5708"), (0.15005, "0.15005"),
    (math.nan, "nan"), (-math.inf, "-inf")])
def test_nominal_text(value, shown):
    assert nominal_text(value, NOMINAL_ROUNDOFF) == shown


def test_no_tolerance_still_prints_no_negative_zero():
    assert nominal_text(-0.0, 0.0) == "0"
    assert nominal_text(-1e-16, 0.0) == "-1e-16"  # a value beyond the tolerance is shown


def test_puma_dh_table_shows_round_off_as_zero(cli, registry, tmp_path):
    """DH's tool_rx and tool_ry of the PUMA 560 are -1.9e-16 and -0.0 rad as extracted."""
    from kinmodels.calibration.simulate import simulate
    from kinmodels.io.measurements import measurements_to_csv

    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=20, test_count=0, position_noise=5e-5,
                   orientation_noise=5e-5, seed=4, limits=robot.joint_limits())
    job = tmp_path / "job.csv"
    job.write_text(measurements_to_csv(sim.measurements))
    out = cli("calibrate", "dh", "--robot", "puma560", "--measurements", job,
              "--position-noise", "0.05mm", "--orientation-noise", "0.05mrad")
    assert out.exit_code == 0, out.output
    rows = {cells[0]: cells[1] for line in out.stdout.splitlines()
            if len(cells := [c.strip() for c in line.strip("│").split("│")]) == 5}
    assert rows["tool_rx"] == "0" and rows["tool_ry"] == "0", rows
    assert rows["alpha3"] == "-1.5708" and rows["tool_rz"] == "-3.14159"  # signs kept
    nominal = [v for k, v in rows.items() if k != "unknown"]
    assert not any(v.startswith("-0") or "e-1" in v for v in nominal), rows
