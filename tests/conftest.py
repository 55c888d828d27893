"""Shared fixtures. The registry of the installed plugins is built once per session (per
xdist worker), when a test first asks for it, never at import: a test that changes what is
registered builds its own with ``load_registry``. The command runs in process (``cli``);
``run_cli`` runs the installed command in a subprocess, for the one smoke test per command."""

import compileall
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

# Where PYTHONDONTWRITEBYTECODE is set (some CI images and sandboxes) pytest would rewrite the
# assertions of all ~230 test modules again in every worker of every run (measured: 6 of the
# 12 s of collecting the suite under cProfile); the cache it writes is the one an ordinary
# environment keeps, under the __pycache__ folders .gitignore leaves out.
sys.dont_write_bytecode = False

FIXTURES = Path(__file__).parent / "fixtures"

#: The built-in models by kind, named here so that tests are parametrized over them without a
#: registry built at import; tests/model/test_registry.py checks that the built-in plugins
#: register exactly these.
LOWER_PAIR = ("cpc", "dh", "dh5", "hayati", "hsu_everett", "mdh", "mooring", "poe",
              "sheth_uicker", "stone", "whitney")
HIGHER_PAIR = ("dh+poly2", "mdh+harmonic1", "mdh+poly2")
NON_GEOMETRIC = ("dh+transducer", "mdh+backlash", "mdh+compliance", "mdh+compliance+backlash",
                 "mdh+thermal")
#: A test with one of these arguments runs once for each model of its tuple.
MODEL_NAMES = {
    "lower_pair_name": LOWER_PAIR,
    "higher_pair_name": HIGHER_PAIR,
    # a geometry of lower pairs at neutral inputs: the lower-pair and non-geometric models
    "not_higher_pair_name": tuple(sorted(LOWER_PAIR + NON_GEOMETRIC)),
    "registered_name": tuple(sorted(LOWER_PAIR + HIGHER_PAIR + NON_GEOMETRIC)),
}


def pytest_configure(config):
    """Compile the package's sources once, before the workers start. Where
    PYTHONDONTWRITEBYTECODE is set (some CI images and sandboxes) Python caches no bytecode,
    and each of the suite's subprocesses (commands, conformance workers, the docs' pages)
    would compile the ~130 modules again, ~0.3 s each; compileall writes the same cache an
    ordinary run writes on first import."""
    if hasattr(config, "workerinput"):
        return
    import kinmodels

    for folder in {Path(p) for p in kinmodels.__path__} | {
            Path(importlib.util.find_spec(f"kinmodels.{sub}").submodule_search_locations[0])
            for sub in ("plugins", "conformance")}:
        compileall.compile_dir(folder, quiet=1)


def pytest_generate_tests(metafunc):
    for argname, names in MODEL_NAMES.items():
        if argname in metafunc.fixturenames:
            metafunc.parametrize(argname, names)


@pytest.fixture(scope="session")
def model_names() -> dict[str, tuple[str, ...]]:
    """:data:`MODEL_NAMES`: the built-in models each parametrizing argument runs over."""
    return MODEL_NAMES


@pytest.fixture(scope="session")
def reference():
    """The module tests/_reference.py: independent references (Pinocchio, complex step) the
    tests compare the package against; it lives with the tests, not in the package."""
    spec = importlib.util.spec_from_file_location("kinmodels_tests_reference",
                                                  Path(__file__).parent / "_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: The session's registries, each with the model names it had when loaded.
_SHARED: list[tuple[object, frozenset[str]]] = []


def _shared(registry):
    _SHARED.append((registry, frozenset(registry.models)))
    return registry


@pytest.fixture(scope="session")
def registry():
    """The registry of the installed (entry-point) plugins, shared by the session: tests read
    it, and the models it builds from names (``registry.model("mdh+poly:2")`` caches one in
    ``registry.models``) are forgotten after each test (``_registries_as_loaded``)."""
    from kinmodels.model.registry import load_registry

    return _shared(load_registry(strict=False))


@pytest.fixture(scope="session")
def fixture_registry():
    """The installed plugins and the fixture models of tests/fixtures/conformance_models.py
    (incomplete, redundant and otherwise deliberately flawed conventions), loaded strictly."""
    from kinmodels.model.registry import load_registry

    return _shared(load_registry(strict=True, extra=[str(FIXTURES / "conformance_models.py")]))


@pytest.fixture(autouse=True)
def _registries_as_loaded():
    """After each test the shared registries hold the models they were loaded with, so what a
    test lists from ``registry.models`` never depends on which tests ran before it."""
    yield
    for shared, names in _SHARED:
        for name in set(shared.models) - names:
            del shared.models[name]
            shared.model_plugin.pop(name, None)


@pytest.fixture
def cli():
    """Run the ``kinmodels`` command in process (click's runner) on a terminal ``columns``
    wide; returns click's ``Result``. An uncaught exception is raised, not turned into an exit
    code: the command must never end in a traceback."""
    from click.testing import CliRunner

    from kinmodels.cli.main import main

    def invoke(*args, columns=250, env=None, input=None):
        return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False,
                                  env={"COLUMNS": str(columns), **(env or {})}, input=input)

    return invoke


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
