"""``simulate``: sizes refused before anything is allocated or written, and messages that say
what is true (the robot's torques, the models that cannot express the true robot)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinmodels.io.chain_io import chain_to_json

#: A billion readings: terabytes at the ~3 kB a reading measured, more than any machine here.
HUGE = 1_000_000_000
#: Tilt (rad) between the PUMA's second and third axes that leaves them nearly parallel: dh's
#: common normal then meets the axis ~L / 1e-10 away (d3 ~ 1e9 m), past what dh reproduces
#: to its 1e-9 L tolerance, while Hayati's parallel-axis parameters stay small.
NEAR_PARALLEL_TILT = 1e-10


@pytest.mark.parametrize("option", ["--count", "--test-count"])
def test_a_billion_readings_are_refused_before_allocating(cli, tmp_path, option):
    out = cli("simulate", "--robot", "puma560", option, HUGE, "-o", tmp_path / "job.csv")
    assert out.exit_code == 2, out.output
    assert option in out.stderr and "TiB of memory" in out.stderr
    assert "available on this machine" in out.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_memory_shortfall_names_need_and_availability(monkeypatch):
    from kinmodels.calibration import planning

    monkeypatch.setattr(planning, "available_memory", lambda: 2 * 1024 ** 3)
    assert planning.memory_shortfall(1024 ** 3) is None
    text = planning.memory_shortfall(3 * 1024 ** 3)
    assert text == ("would need about 3 GiB of memory, more than the 2 GiB available on this "
                    "machine")
    monkeypatch.setattr(planning, "available_memory", lambda: None)  # unknown: no refusal
    assert planning.memory_shortfall(1e30) is None


def test_the_machine_memory_is_read():
    from kinmodels.calibration.planning import available_memory

    have = available_memory()
    assert have is None or have > 0


# 100 m: past the PUMA's 1.2 m, short of the option's own 10 km sanity bound (1e300 is
# refused there); 3 rad: past a quarter turn
@pytest.mark.parametrize("option,value,name", [("--length-error", "100", "length_error"),
                                               ("--angle-error", "3", "angle_error"),
                                               ("--length-error", "1e300", "--length-error")])
def test_an_error_larger_than_the_robot_is_refused_before_writing(cli, tmp_path, option,
                                                                  value, name):
    out = cli("simulate", "--robot", "puma560", "--count", 5, option, value,
              "-o", tmp_path / "job.csv")
    assert out.exit_code == 2, out.output
    assert name in out.stderr and ("exceeds" in out.stderr or "beyond" in out.stderr)
    assert list(tmp_path.iterdir()) == []


def test_compliance_on_a_dh_table_robot_says_why_it_has_no_torques(cli, tmp_path):
    out = cli("simulate", "--robot", "puma560", "--count", 5, "--compliance", "1e-4",
              "-o", tmp_path / "job.csv")
    assert out.exit_code == 2
    assert "a catalogue robot" not in out.stderr  # puma560 is one
    assert "'puma560' is not read from a URDF" in out.stderr
    assert "ur5" in out.stderr and "--urdf FILE" in out.stderr


@pytest.fixture
def near_parallel_chain(registry, tmp_path):
    """The PUMA 560 with its third axis tilted :data:`NEAR_PARALLEL_TILT` off its second."""
    data = json.loads(chain_to_json(registry.robot("puma560").chain()))
    second = np.array(data["joints"][1]["axis"])
    third = second + NEAR_PARALLEL_TILT * np.array([1.0, 0.0, 1.0])
    data["joints"][2]["axis"] = (third / np.linalg.norm(third)).tolist()
    path = tmp_path / "near.json"
    path.write_text(json.dumps(data))
    return path


def test_a_robot_dh_cannot_express_falls_back_and_says_so(cli, tmp_path, near_parallel_chain):
    out = cli("simulate", "--chain", near_parallel_chain, "--count", 5,
              "-o", tmp_path / "job.csv")
    assert out.exit_code == 0, out.output
    assert "the true parameters of dh are not written" in out.stderr
    assert "wrote those of hayati instead" in out.stderr
    truth = json.loads((tmp_path / "job.truth-params.json").read_text())
    assert list(truth["models"]) == ["hayati"]
    assert "cannot express this geometry" in truth["models_not_written"]["dh"]


def test_a_model_asked_for_that_cannot_express_the_robot_is_refused(cli, tmp_path,
                                                                    near_parallel_chain):
    out = cli("simulate", "--chain", near_parallel_chain, "--count", 5, "--model", "dh",
              "-o", tmp_path / "job.csv")
    assert out.exit_code == 2
    assert "no true parameters can be written" in out.stderr and "hayati" in out.stderr
    assert not (tmp_path / "job.csv").exists()


def test_the_models_that_can_are_written_beside_one_that_cannot(cli, tmp_path,
                                                                near_parallel_chain):
    out = cli("simulate", "--chain", near_parallel_chain, "--count", 5, "--model", "dh",
              "--model", "poe", "-o", tmp_path / "job.csv")
    assert out.exit_code == 0, out.output
    assert "the true parameters of dh are not written" in out.stderr
    truth = json.loads((tmp_path / "job.truth-params.json").read_text())
    assert list(truth["models"]) == ["poe"] and list(truth["models_not_written"]) == ["dh"]
