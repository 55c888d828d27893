"""``plan``: a candidate count the machine cannot hold is refused before it is drawn."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.errors import ParameterError

#: A billion candidates: tens of TiB at the ~31 kB a candidate measured for dh on puma560.
HUGE = 1_000_000_000


def test_a_billion_candidates_are_refused_before_drawing(cli, tmp_path):
    out = cli("plan", "dh", "--robot", "puma560", "-k", 10, "--candidates", HUGE,
              "-o", tmp_path / "plan.csv")
    assert out.exit_code == 2, out.output
    assert f"--candidates {HUGE}" in out.stderr and "TiB of memory" in out.stderr
    assert not (tmp_path / "plan.csv").exists()


def test_the_library_refuses_too_many_candidates(monkeypatch, registry):
    from kinmodels.calibration import planning

    robot = registry.robot("puma560")
    with pytest.raises(ParameterError, match="drawing them would need"):
        planning.candidate_configurations(robot.joint_limits(), HUGE, np.random.default_rng(0))
    model = registry.model("dh")
    chain = robot.chain()
    structure = model.structure_for(chain)
    cand = planning.candidate_configurations(robot.joint_limits(), 20, np.random.default_rng(0))
    monkeypatch.setattr(planning, "available_memory", lambda: 1024)  # 1 KiB: any plan is more
    with pytest.raises(ParameterError, match="a plan of them would need") as err:
        planning.plan_configurations(model, model.from_screw(chain), structure, cand, 10)
    assert err.value.parameter == "candidates"


def test_the_plan_memory_estimate_matches_its_measurement():
    from kinmodels.calibration.planning import plan_memory

    # dh on puma560, 30 parameters, pose rows: measured 31 kB a candidate (see plan_memory)
    per_candidate = plan_memory(1, 30, 6)
    assert 25_000 < per_candidate < 40_000
