"""Run docs/writing-a-model.md exactly as the page shows it: its files, then its commands."""

import os
import re
import shlex
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "writing-a-model.md"
BLOCK = re.compile(r"```(\w+)(?: file=(\S+))?\n(.*?)```", re.S)


def blocks():
    return [(m.group(1), m.group(2), m.group(3)) for m in BLOCK.finditer(DOC.read_text())]


def run_console(block: str, cwd: Path, env: dict) -> list[subprocess.CompletedProcess]:
    results = []
    for line in block.splitlines():
        if not line.startswith("$ "):
            continue
        proc = subprocess.run(shlex.split(line[2:]), cwd=cwd, env=env, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, f"{line!r} failed:\n{proc.stdout}\n{proc.stderr}"
        results.append(proc)
    return results


def run_in_process(block: str, cli) -> list:
    """The block's ``kinmodels`` commands through the command's own entry point in this
    process (the working folder is the page's): a loose plugin file is loaded by the command
    itself, so a fresh interpreter would only add its start-up."""
    results = []
    for line in block.splitlines():
        if not line.startswith("$ "):
            continue
        program, *args = shlex.split(line[2:])
        assert program == "kinmodels", line
        result = cli(*args, columns=200)
        assert result.exit_code == 0, f"{line!r} failed:\n{result.output}"
        results.append(result)
    return results


def test_writing_a_model_page_runs_as_written(tmp_path, cli, monkeypatch):
    # A child venv that sees this environment's packages (kinmodels included), so that the
    # page's `pip install .` installs only the example and leaves this environment untouched.
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    child_site = next(env_dir.glob("lib/python*/site-packages"))
    parent_site = [p for p in sys.path if p.endswith("site-packages") and Path(p).is_dir()]
    (child_site / "_parent_env.pth").write_text(
        "".join(f"import site; site.addsitedir({p!r})\n" for p in parent_site))
    bindir = env_dir / "bin"
    for tool, module in (("pip", "pip"), ("kinmodels", "kinmodels")):
        (bindir / tool).write_text(f"#!/bin/sh\nexec {bindir / 'python'} -m {module} \"$@\"\n")
        (bindir / tool).chmod(0o755)
    # PIP_NO_BUILD_ISOLATION=0 builds the example with this environment's setuptools (the
    # test extras hold one recent enough for the page's pyproject.toml) instead of installing
    # one into an isolated folder first: the page's `pip install .` as written, seconds faster
    env = dict(os.environ, PATH=f"{bindir}{os.pathsep}{os.environ['PATH']}",
               VIRTUAL_ENV=str(env_dir), COLUMNS="200", PIP_DISABLE_PIP_VERSION_CHECK="1",
               PIP_NO_BUILD_ISOLATION="0")
    env.pop("PYTHONPATH", None)
    work = tmp_path / "urdf-style-model"
    work.mkdir()
    monkeypatch.chdir(work)
    outputs = []
    for lang, name, text in blocks():
        if name:
            (work / name).write_text(text)
        elif lang == "console" and "pip install" in text:
            # installing changes what a new interpreter finds: these run as a user runs them
            outputs.append(run_console(text, work, env))
        elif lang == "console":
            outputs.append(run_in_process(text, cli))
    assert {p.name for p in work.iterdir()} >= {"urdf_style.py", "pyproject.toml"}
    loose, judged, packaged = outputs
    assert "urdf_style (lower-pair)" in judged[0].stdout, judged[0].stdout
    # the page's words about its quick command: a complete model, with 12 redundant parameters
    assert "urdf_style (lower-pair): overall 100%" in judged[0].stdout, judged[0].stdout
    assert "42 parameters, rank 30 of the 30 a complete model needs" in judged[0].stdout
    assert "12 redundant" in judged[0].stdout
    models_out = loose[0].stdout
    assert re.search(r"urdf_style\s.*\b42\b", models_out), models_out
    assert re.search(r"\bdh\b", models_out)  # the built-ins are still there
    for fk in (loose[1], packaged[2]):
        err = re.search(r"position ([0-9.e+-]+) m, rotation ([0-9.e+-]+) rad", fk.stdout)
        assert err, fk.stdout
        assert float(err.group(1)) < 1e-10 and float(err.group(2)) < 1e-10
    plugins_out = packaged[1].stdout
    assert re.search(r"urdf_style.*urdf-style-model.*0\.1\.0", plugins_out), plugins_out


#: The page calls its extraction exact: a few 3x3 products and atan2 of O(1) values, so ulps;
#: an extraction that reads roll and yaw each from its own entries loses ~1e-8 at a pitch
#: 1e-8 from gimbal lock, decades above this.
EXACT_TOL = 1e-14


def page_module(tmp_path):
    """The page's urdf_style.py, imported as written."""
    import importlib.util

    (text,) = [t for lang, name, t in blocks() if name == "urdf_style.py"]
    path = tmp_path / "urdf_style.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("urdf_style_page", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def near_gimbal_lock(page, rng, gap, sign):
    """A transform at pitch ``sign * (pi/2 - gap)`` with rounding-level noise in every entry,
    as a composed transform has (``origin`` alone computes the tiny entries exactly)."""
    from kinmodels.kinematics.screw import inverse_transform, pose_from_vector

    p = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3)])
    p[4] = sign * (np.pi / 2 - gap)
    a = pose_from_vector(rng.uniform(-2, 2, 6))
    return inverse_transform(a) @ (a @ page.origin(p))


@pytest.mark.parametrize("gap", [0.0, 1e-12, 1e-8, 1e-4])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_page_extraction_is_exact_near_gimbal_lock(tmp_path, gap, sign):
    page = page_module(tmp_path)
    rng = np.random.default_rng(3)
    for _ in range(20):
        t = near_gimbal_lock(page, rng, gap, sign)
        assert np.max(np.abs(page.origin(page.origin_params(t)) - t)) <= EXACT_TOL


def test_page_model_expresses_a_tool_near_gimbal_lock(tmp_path):
    """from_screw checks its own result, so an extraction losing 1e-8 would raise here (the
    joint frame is the identity, so the tool parameters are origin_params of the tool)."""
    from kinmodels.kinematics.chain import Chain, forward_kinematics

    page = page_module(tmp_path)
    model = page.UrdfStyle()
    rng = np.random.default_rng(5)
    for _ in range(10):
        tool = near_gimbal_lock(page, rng, 1e-8, 1.0)
        chain = Chain.from_arrays("R", [[0, 0, 1]], [[0, 0, 0]], tool)
        params = model.from_screw(chain)
        q = rng.uniform(-np.pi, np.pi, (6, 1))
        assert np.max(np.abs(model.forward(params, q, "R") - forward_kinematics(chain, q))) \
            <= EXACT_TOL


def test_page_and_command_help_say_a_hanging_plugin_hangs_the_command():
    """Nothing in process can time out an import, so the docs must say what happens."""
    import kinmodels.cli.main

    page = " ".join(DOC.read_text().split())
    assert "a plugin that hangs while importing or registering hangs every command" in page
    assert "--check-timeout` bounds the checks, not the import" in page
    assert "a plugin that hangs at import hangs the command" in " ".join(
        kinmodels.cli.main.__doc__.split())
