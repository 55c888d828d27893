"""The command line, in process: listings, fk against its reference, plugin failures on
standard error, and exit code 2 with a clear message (never a traceback). The installed
command itself runs in tests/cli/test_smoke.py."""

import json

import numpy as np
import pytest

from kinmodels.cli.common import EXIT_INTERRUPTED
from kinmodels.cli.kinematics import FK_TOLERANCE
from kinmodels.io.chain_io import chain_to_dict, load_chain
from kinmodels.kinematics.sampling import random_chain
from kinmodels.kinematics.structure import MAX_JOINTS

#: The width `kinmodels models` must fit (issue: readable in 100 columns).
NARROW_COLUMNS = 100
#: Built-in models are exact up to round-off (about n * 1e-16 L for n joints); the PUMA's
#: L is about 1.2 m, so 1e-12 m leaves four orders of margin.
EXACT_FK = 1e-12


def test_models_lists_counts_for_the_structure(cli):
    out = cli("models", "--structure", "RRPRRR")
    assert out.exit_code == 0
    assert "needs 28 independent parameters" in " ".join(out.output.split())
    assert "dh" in out.output and "Paul 1981" in out.output


def test_models_fit_in_100_columns(cli, registry):
    out = cli("models", columns=NARROW_COLUMNS)
    assert out.exit_code == 0, out.output
    lines = out.stdout.splitlines()
    assert max(len(line) for line in lines) <= NARROW_COLUMNS
    cells = [[c.strip() for c in line.split("│")] for line in lines]
    rows = {c[1]: c[3] for c in cells if len(c) > 3 and c[1]}
    for name in registry.models:  # each name whole on its row, with its parameter count
        assert rows[name] == str(registry.models[name].parameter_count("RRRRRR"))
    assert rows["dh"] == "36" and rows["cpc"] == "43"


def test_a_model_whose_parameters_raise_is_listed_with_an_error(cli, fixtures_dir):
    out = cli("--plugin", fixtures_dir / "contract_breakers.py", "models", "--long")
    assert out.exit_code == 0
    assert "mdh_no_parameters: lower-pair, error parameters" in out.stdout
    assert "[not markup]" in out.stdout
    assert "model 'mdh_no_parameters': parameter_count: raised ZeroDivisionError" in out.stderr


def test_models_long_gives_full_references_in_100_columns(cli):
    out = cli("models", "--long", columns=NARROW_COLUMNS)
    assert out.exit_code == 0
    assert max(len(line) for line in out.stdout.splitlines()) <= NARROW_COLUMNS
    text = " ".join(out.stdout.split())
    assert "J. Denavit and R. S. Hartenberg, A kinematic notation" in text
    assert "Denavit-Hartenberg (Paul): Rz(theta) Tz(d) Tx(a) Rx(alpha)" in text


def test_robots_lists_the_catalogue(cli):
    out = cli("robots")
    assert out.exit_code == 0
    for name in ("ur5", "ur10", "panda", "z1", "so100", "kinova", "puma560"):
        assert name in out.output
    assert "RRRRRR" in out.output


def test_fk_json_matches_the_dh_table(cli):
    out = cli("fk", "mdh", "--robot", "puma560", "--q", "0.1,0.2,0.3,0.4,0.5,0.6", "--json")
    assert out.exit_code == 0
    doc = json.loads(out.stdout)
    assert doc["position_error_m"] < EXACT_FK and doc["rotation_error_rad"] < EXACT_FK
    assert np.allclose(doc["pose"], doc["reference_pose"], atol=EXACT_FK)
    assert doc["reference"] == "the DH table's product of link transforms"
    assert doc["within_tolerance"] is True and doc["rotation_tolerance_rad"] == FK_TOLERANCE


def test_fk_of_a_urdf_robot_is_checked_against_the_urdf_itself(cli):
    out = cli("fk", "cpc", "--robot", "kinova", "--q", "0.1,0.2,0.3,0.4,0.5,0.6", "--json")
    doc = json.loads(out.stdout)
    assert doc["reference"] == "Pinocchio on the URDF"
    assert doc["position_error_m"] < EXACT_FK and doc["rotation_error_rad"] < EXACT_FK


def test_fk_table_and_export_round_trip(cli, tmp_path):
    path = tmp_path / "ur5.json"
    assert cli("export", "ur5", "-o", path).exit_code == 0
    assert load_chain(path).structure == "RRRRRR"
    out = cli("fk", "poe", "--chain", path, "--q", "0 0 0 0 0 0")
    assert out.exit_code == 0 and "difference from Pinocchio" in out.output


def test_fk_beyond_its_tolerance_exits_1(cli, fixtures_dir):
    out = cli("--plugin", fixtures_dir / "contract_breakers.py", "fk", "poe_off_by_a_km",
              "--robot", "ur5", "--q", "3.1,0,0,0,0,0", "--json")
    assert out.exit_code == 1
    doc = json.loads(out.stdout)  # the report is still printed, and says why
    assert doc["within_tolerance"] is False and doc["position_error_m"] > 999
    assert "beyond the tolerance" in out.stderr and "poe_off_by_a_km" in out.stderr


@pytest.mark.parametrize("model,method", [
    ("mdh_short_links", "link_constants"),
    ("mdh_index_error", "IndexError"),
    ("mdh_exits", "SystemExit"),
])
def test_a_model_breaking_its_contract_exits_2_naming_it(cli, fixtures_dir, model, method):
    out = cli("--plugin", fixtures_dir / "contract_breakers.py", "fk", model, "--robot", "ur5")
    assert out.exit_code == 2
    assert f"model {model!r}" in out.stderr and method in out.stderr
    assert "Traceback" not in out.output


def test_an_interrupt_is_neither_success_nor_a_failed_check(cli, fixtures_dir):
    out = cli("--plugin", fixtures_dir / "contract_breakers.py", "fk", "mdh_interrupts",
              "--robot", "ur5")
    assert out.exit_code == EXIT_INTERRUPTED and "interrupted" in out.stderr


@pytest.mark.parametrize("command", [
    ("models",), ("robots",), ("plugins",), ("fk", "dh", "--robot", "ur5"),
    ("export", "ur5", "-o", "never-written.json"),
])
@pytest.mark.parametrize("fixture,says", [
    ("broken_import.py", "ModuleNotFoundError"),
    ("exits_at_import.py", "SystemExit(0)"),
    ("exits_in_register.py", "failed at register_models"),
])
def test_a_plugin_that_fails_to_load_is_reported_by_every_command(cli, fixtures_dir, tmp_path,
                                                                 monkeypatch, command, fixture,
                                                                 says):
    monkeypatch.chdir(tmp_path)
    out = cli("--plugin", fixtures_dir / fixture, *command)
    assert out.exit_code == 2
    assert f"plugin {fixture[:-3]!r}" in out.stderr and says in out.stderr
    assert not (tmp_path / "never-written.json").exists()


@pytest.mark.parametrize("command", [("models",), ("fk", "dh", "--robot", "ur5")])
def test_an_interrupt_while_plugins_load_exits_130(cli, fixtures_dir, command):
    out = cli("--plugin", fixtures_dir / "interrupts_at_import.py", *command)
    assert out.exit_code == EXIT_INTERRUPTED and "interrupted" in out.stderr
    assert "Traceback" not in out.output


def test_plugin_prints_do_not_corrupt_json(cli, fixtures_dir, tmp_path):
    plugin = tmp_path / "prints_at_import.py"  # a path of its own: imported afresh, so it prints
    plugin.write_text((fixtures_dir / "prints_at_import.py").read_text())
    out = cli("--plugin", plugin, "fk", "printing_demo",
              "--robot", "puma560", "--json")
    assert out.exit_code == 0, out.output
    assert json.loads(out.stdout)["model"] == "printing_demo"
    assert "hello from prints_at_import" in out.stderr
    assert "computing forward kinematics" in out.stderr


@pytest.mark.parametrize("args,message", [
    (("fk", "dhh", "--robot", "ur5"), "unknown model 'dhh'; did you mean"),
    (("fk", "dh", "--robot", "ur6"), "unknown robot 'ur6'"),
    (("fk", "dh", "--robot", "ur5", "--q", "1,2"), "has 6 joints, got 2"),
    (("fk", "dh", "--robot", "ur5", "--q", "a,b"), "expected 6 numbers"),
    (("fk", "dh", "--robot", "ur5", "--q", "0,0,0,0,0,nan"), "must be finite"),
    (("fk", "dh"), "exactly one of --robot NAME or --chain FILE"),
    (("models", "--structure", "RXR"), "neither 'R'"),
    (("export", "ur5", "-o", "no/such/folder/ur5.json"), "cannot write"),
])
def test_bad_input_exits_2_with_a_message(cli, args, message):
    out = cli(*args)
    assert out.exit_code == 2
    assert message in out.stderr


def test_malformed_chain_file_names_file_and_line(cli, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": "kinmodels.chain",\n "joints": [}\n')
    out = cli("fk", "dh", "--chain", bad)
    assert out.exit_code == 2 and "bad.json: line 2" in out.stderr


def test_non_utf8_chain_file_is_a_message_not_a_traceback(cli, tmp_path):
    bad = tmp_path / "latin1.json"
    bad.write_bytes(b'{"schema": "kinmodels.chain",\n "name": "Gr\xfcn"}\n')
    out = cli("fk", "dh", "--chain", bad)
    assert out.exit_code == 2 and "latin1.json: line 2" in out.stderr and "UTF-8" in out.stderr


def test_joint_limit_error_names_the_chain_file(cli, tmp_path):
    path = tmp_path / "long.json"
    doc = chain_to_dict(random_chain(np.random.default_rng(3), "RR"))
    doc["joints"] = [dict(doc["joints"][0], name=f"j{i}") for i in range(MAX_JOINTS + 1)]
    path.write_text(json.dumps(doc))
    out = cli("fk", "dh", "--chain", path)
    assert out.exit_code == 2
    assert "long.json" in out.stderr and f"at most {MAX_JOINTS}" in out.stderr


def test_plugins_lists_builtins_with_distribution(cli):
    out = cli("plugins")
    assert out.exit_code == 0 and out.stderr == ""
    for name in ("dh", "poe", "robots", "entry point"):
        assert name in out.stdout
    assert "kinmodels" in out.stdout and "0.1.0" in out.stdout


def test_loose_plugin_file_on_the_command_line(cli, fixtures_dir):
    out = cli("--plugin", fixtures_dir / "demo_third_party.py", "fk", "demo_zero_reference",
              "--robot", "demo_planar_2r", "--q", "0.3,0.4")
    assert out.exit_code == 0, out.output
    assert "difference from Pinocchio" in out.stdout


def test_tables_to_a_pipe_are_log_wide_unless_columns_say(monkeypatch):
    """rich's 80 columns for a stream that is no terminal cut the levels table's chi-square
    (``5.8636e…``) in CI logs."""
    import io

    from kinmodels.cli.common import LOG_WIDTH, make_console

    monkeypatch.setattr("sys.stdout", io.StringIO())  # no terminal
    monkeypatch.delenv("COLUMNS", raising=False)
    assert make_console().width == LOG_WIDTH
    monkeypatch.setenv("COLUMNS", "100")
    assert make_console().width == 100
