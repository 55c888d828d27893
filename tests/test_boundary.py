"""kinmodels/boundary.py: the one place plugin code runs. Its rules, and that the registry,
the model facade and the robots all follow them."""

from __future__ import annotations

import json
import os
import sys

import numpy as np
import pytest

from kinmodels.boundary import PluginExit, call_plugin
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


def test_a_generator_exit_raised_by_a_plugin_is_its_failure_not_a_traceback():
    def raises():
        raise GeneratorExit

    with pytest.raises(ModelContractError, match="raised GeneratorExit"):
        call_plugin("mine", "forward", raises)


def test_os_exit_in_plugin_code_is_its_failure_and_the_process_goes_on():
    """os._exit ends a process at once, past every except and atexit: a plugin calling it
    (at import, or in a partner model's from_screw) ended a gated `conform` with its code."""
    real = os._exit
    with pytest.raises(ModelContractError, match=r"called os\._exit\(0\)") as info:
        call_plugin("mine", "from_screw", lambda: os._exit(0))
    assert isinstance(info.value.raised, PluginExit) and info.value.raised.code == 0
    assert os._exit is real  # restored


def test_a_child_forked_by_plugin_code_still_exits_as_it_asks():
    def forks():
        pid = os.fork()
        if pid == 0:
            os._exit(7)
        return os.waitpid(pid, 0)[1]

    status = call_plugin("mine", "forward", forks)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 7


def test_writes_to_the_stdout_descriptor_while_loading_go_to_stderr(capfd):
    def writes():
        os.write(1, b"raw descriptor write\n")
        print("python print")

    call_plugin("mine", "import", writes, fd_level=True)
    out, err = capfd.readouterr()
    assert out == ""
    assert "raw descriptor write" in err and "python print" in err


def test_prints_of_a_plugin_at_import_never_reach_fk_json(cli, tmp_path, capfd):
    plugin = tmp_path / "fdprint.py"
    plugin.write_text(
        "import ctypes, os\n"
        "os.write(1, b'RAW FD WRITE\\n')\n"
        "ctypes.CDLL(None).printf(b'C PRINTF\\n')\n"
        "from kinmodels.plugins.dh import DH\n"
        "import kinmodels\n"
        "class A(DH):\n    name = 'fdp'\n"
        "@kinmodels.hookimpl\n"
        "def register_models(register):\n    register(A())\n")
    res = cli("--plugin", plugin, "fk", "dh", "--robot", "ur5", "--q", "0,0,0,0,0,0", "--json")
    assert res.exit_code == 0, res.output
    out, err = capfd.readouterr()
    assert "RAW FD WRITE" in err and "C PRINTF" in err and out == ""
    assert json.loads(res.stdout)["model"] == "dh"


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
