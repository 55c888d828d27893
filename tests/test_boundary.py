"""kinmodels/boundary.py: the one place plugin code runs. Its rules, and that the registry,
the model facade and the robots all follow them."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from kinmodels.boundary import call_plugin
from kinmodels.errors import ExtractionError, ModelContractError, RobotContractError
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.robots import Robot


def test_a_plugin_exception_is_charged_to_it_with_fields_and_cause():
    with pytest.raises(ModelContractError) as info:
        call_plugin("mine", "from_screw", lambda: [0][3])
    error = info.value
    assert error.model == "mine" and error.method == "from_screw"
    assert isinstance(error.__cause__, IndexError) and error.raised is error.__cause__
    assert str(error).startswith("model 'mine': from_screw: raised IndexError")


def test_a_plugin_exit_is_its_failure_and_an_interrupt_passes():
    with pytest.raises(ModelContractError, match=r"SystemExit\(3\)"):
        call_plugin("mine", "forward", sys.exit, 3)

    def interrupted():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        call_plugin("mine", "forward", interrupted)


def test_kinmodels_errors_pass_as_raised():
    def refuses():
        raise ExtractionError("not this geometry")

    with pytest.raises(ExtractionError, match="^not this geometry$"):
        call_plugin("mine", "from_screw", refuses)


def test_what_plugin_code_prints_goes_to_standard_error(capsys):
    assert call_plugin("mine", "forward", lambda: print("chatter") or 7) == 7
    out, err = capsys.readouterr()
    assert out == "" and "chatter" in err


def _chain():
    return Chain((Joint("R", np.array([0.0, 0.0, 1.0]), np.zeros(3), "j1"),), np.eye(4))


def test_a_robot_s_loaders_run_in_the_boundary():
    def broken():
        raise OSError("disk")

    robot = Robot("r", "a robot", "test", broken)
    with pytest.raises(RobotContractError, match="robot 'r': chain: raised OSError") as info:
        robot.chain()
    assert info.value.robot == "r" and info.value.method == "chain"
    wrong = Robot("w", "a robot", "test", lambda: "not a chain")
    with pytest.raises(RobotContractError, match="not a Chain"):
        wrong.chain()
    bad_reference = Robot("b", "a robot", "test", _chain, reference=lambda q: np.eye(3))
    with pytest.raises(RobotContractError, match="reference"):
        bad_reference.reference_poses(np.zeros(1))
