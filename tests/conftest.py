"""Shared fixtures. Each test that needs plugins builds its own registry (a fresh pluggy
plugin manager): nothing is shared between tests."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.fixture(scope="session")
def reference():
    """The module tests/_reference.py: independent references (Pinocchio, complex step) the
    tests compare the package against; it lives with the tests, not in the package."""
    spec = importlib.util.spec_from_file_location("kinmodels_tests_reference",
                                                  Path(__file__).parent / "_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def registry():
    """A fresh registry of the installed (entry-point) plugins."""
    from kinmodels.model.registry import load_registry

    return load_registry(strict=False)


@pytest.fixture
def run_cli():
    """Run the ``kinmodels`` command in a subprocess; returns the CompletedProcess."""

    def run(*args, env=None, cwd=None):
        full_env = dict(os.environ, COLUMNS="250", **(env or {}))
        return subprocess.run([sys.executable, "-m", "kinmodels", *map(str, args)],
                              capture_output=True, text=True, env=full_env, cwd=cwd, timeout=300)

    return run


@pytest.fixture
def fixtures_dir() -> Path:
    """The folder of fixture plugins (some broken on purpose)."""
    return FIXTURES


@pytest.fixture
def install_distribution():
    """Install a plugin as pip leaves it: ``install_distribution(site, dist, version, module,
    source, entry_name)`` writes the module and a ``.dist-info`` whose ``entry_points.txt``
    declares it in the ``kinmodels`` group."""
    return _write_distribution


def _write_distribution(site: Path, dist: str, version: str, module: str, source: str,
                        entry_name: str) -> None:
    (site / f"{module}.py").write_text(source)
    info = site / f"{dist.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n")
    (info / "entry_points.txt").write_text(f"[kinmodels]\n{entry_name} = {module}\n")
    (info / "RECORD").write_text("")
