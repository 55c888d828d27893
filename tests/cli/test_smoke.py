"""One subprocess per command: the installed ``kinmodels`` run for real (entry point, standard
output and error, exit code), on the smallest job that shows the command did its work. Every
other test of the command line runs it in process (the ``cli`` fixture)."""

from __future__ import annotations

import csv
import json
import sys

import click
import numpy as np
import pytest

from kinmodels.cli.main import main
from kinmodels.io.chain_io import load_chain
from kinmodels.io.measurements import load_measurements, measurements_to_csv

#: Built-in models are exact up to round-off (about n * 1e-16 L for n joints); the PUMA's
#: L is about 1.2 m, so 1e-12 m leaves four orders of margin.
EXACT_FK = 1e-12
#: The commands with a smoke test here.
SMOKED = {"calibrate", "compare", "conform", "convert", "export", "fk", "models", "plan",
          "plugins", "robots", "simulate"}


@pytest.fixture(scope="module")
def puma_job(registry, tmp_path_factory):
    """20 simulated PUMA 560 poses at 0.05 mm and 0.05 mrad of noise, as a measurement file."""
    from kinmodels.calibration.simulate import simulate

    path = tmp_path_factory.mktemp("smoke") / "job.csv"
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=20, test_count=0, position_noise=5e-5,
                   orientation_noise=5e-5, seed=4, limits=robot.joint_limits())
    path.write_text(measurements_to_csv(sim.measurements))
    return path


def test_every_command_has_its_smoke_test():
    assert set(main.list_commands(click.Context(main))) == SMOKED


def test_models(run_cli):
    out = run_cli("models", "--structure", "RRPRRR")
    assert out.returncode == 0, out.stderr
    assert "needs 28 independent parameters" in " ".join(out.stdout.split())


def test_robots(run_cli):
    out = run_cli("robots")
    assert out.returncode == 0, out.stderr
    assert "puma560" in out.stdout and "kinova" in out.stdout


def test_plugins(run_cli):
    out = run_cli("plugins")
    assert out.returncode == 0, out.stderr
    rows = [line.split() for line in out.stdout.splitlines()]
    assert ["│", "dh", "│", "kinmodels"] in [row[:4] for row in rows], out.stdout


def test_export(run_cli, registry, tmp_path):
    out = run_cli("export", "ur5", "-o", tmp_path / "ur5.json")
    assert out.returncode == 0, out.stderr
    chain = load_chain(tmp_path / "ur5.json")
    assert chain.structure == registry.robot("ur5").chain().structure


def test_fk(run_cli, fixtures_dir):
    """A loose plugin that prints while it loads: its words on standard error, the JSON alone
    on standard output."""
    out = run_cli("--plugin", fixtures_dir / "prints_at_import.py", "fk", "printing_demo",
                  "--robot", "puma560", "--q", "0.1,0.2,0.3,0.4,0.5,0.6", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["within_tolerance"] is True and doc["position_error_m"] < EXACT_FK
    assert "hello from prints_at_import" in out.stderr


def test_convert(run_cli, tmp_path):
    out = run_cli("convert", "--robot", "puma560", "--to", "mdh", "-o", tmp_path / "mdh.json")
    assert out.returncode == 0, out.stderr
    assert "forward-kinematics difference" in out.stdout
    # Craig's PUMA 560 (his table 3.4): a2 = 0.4318 m
    assert json.loads((tmp_path / "mdh.json").read_text())["a2"] == pytest.approx(0.4318)


def test_simulate(run_cli, tmp_path):
    out = run_cli("simulate", "--robot", "puma560", "--count", "8", "--test-count", "4",
                  "-o", tmp_path / "job.csv")
    assert out.returncode == 0, out.stderr
    assert load_measurements(tmp_path / "job.csv").count == 12


def test_calibrate(run_cli, puma_job, tmp_path):
    out = run_cli("calibrate", "dh", "--robot", "puma560", "--measurements", puma_job,
                  "--position-noise", "0.05mm", "--orientation-noise", "0.05mrad",
                  "-o", tmp_path / "cal.json", "--json", tmp_path / "r.json")
    assert out.returncode == 0, out.stderr
    assert load_chain(tmp_path / "cal.json").structure == "RRRRRR"
    assert json.loads((tmp_path / "r.json").read_text())


def test_compare(run_cli, puma_job):
    out = run_cli("compare", "dh", "mdh", "--robot", "puma560", "--measurements", puma_job,
                  "--position-noise", "0.05mm", "--orientation-noise", "0.05mrad",
                  "--kfold", "2")
    assert out.returncode == 0, out.stderr
    assert "chosen: " in out.stdout


def test_plan(run_cli, tmp_path):
    out_file = tmp_path / "poses.csv"
    out = run_cli("plan", "mdh", "--robot", "panda", "-k", "10", "--candidates", "30",
                  "--index", "O3", "-o", out_file)
    assert out.returncode == 0, out.stderr
    rows = list(csv.reader(out_file.read_text().splitlines()))
    assert rows[0] == [f"q{i}" for i in range(1, 8)] and len(rows) == 11
    q = np.array(rows[1:], dtype=float)
    assert q[:, 3].max() < -0.0697 and q[:, 3].min() > -3.0719  # panda_joint4's URDF limits
    assert "the URDF panda_description/urdf/panda.urdf" in out.stdout
    assert "O3: " in out.stdout and "predicted standard deviations" in out.stdout


def test_conform(tmp_path):
    """pytest and xdist are test tools, not what conform needs: it runs with both made
    unimportable."""
    import subprocess

    script = ("import sys; sys.modules['pytest'] = sys.modules['xdist'] = None\n"
              "from kinmodels.cli.main import main\n"
              "main(['conform', 'poe', '--samples', '1', '--family', 'generic', "
              f"'--fail-under', '1', '--json', {str(tmp_path / 'r.json')!r}])\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / "r.json").read_text())["models"][0]["overall"] == 1.0
