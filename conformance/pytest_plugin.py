"""pytest plugin of the conformance suite (entry point ``pytest11``).

Adds ``--kinmodels-model NAME`` (repeatable, or ``all``) and the other ``--kinmodels-*``
options, the fixtures the suite uses, and a collector that writes every measured cell to
``--kinmodels-report FILE`` (JSON, atomically) at the end of the session, including from
pytest-xdist workers. A test that crashes is recorded as a crashed cell, identified by the
test's parameters (model, property, family), never by parsing its name. With
``--kinmodels-fail-under X`` (and ``--kinmodels-require PROPERTY=X``) the session gates like
``kinmodels conform``, cell by cell: a model's first test measures all of that model's selected
cells, scores them, and each test fails exactly when the gate fails its cell (the cells
``kinmodels conform --junitxml`` fails), stating the requirement it misses. Cells travel to
the collector on the test reports' own attributes, not as JUnit properties (which the default
``xunit2`` family does not allow); the run's provenance goes into the JUnit testsuite's
properties (``record_testsuite_property``; pytest records none from xdist workers). It imports
nothing heavy until a conformance test is collected, so it costs nothing in other test runs::

    pytest --pyargs kinmodels.conformance --kinmodels-model mymodel
"""

from __future__ import annotations

import json

import pytest

#: Report attributes (JSON text, so that pytest-xdist carries them to the controller): the
#: measured cell of a test's call, and the [model, property, family] of a conformance test.
CELL_ATTRIBUTE = "kinmodels_cell"
CELL_KEY_ATTRIBUTE = "kinmodels_cell_key"
CELL_KEY = pytest.StashKey[str]()
CELL = pytest.StashKey[str]()
REPORT_SCHEMA = "kinmodels.conformance.cells"
REPORT_VERSION = 1


def pytest_addoption(parser):
    group = parser.getgroup("kinmodels", "kinmodels conformance suite")
    group.addoption("--kinmodels-model", action="append", default=[], metavar="NAME",
                    help="model to judge (repeatable); 'all' for every registered model")
    group.addoption("--kinmodels-plugin", action="append", default=[], metavar="MODULE|FILE",
                    help="load a kinmodels plugin from a module or .py file (repeatable)")
    group.addoption("--kinmodels-samples", type=int, default=None, metavar="N",
                    help="geometries per family and property")
    group.addoption("--kinmodels-seed", type=int, default=0, metavar="S")
    group.addoption("--kinmodels-structure", default=None, metavar="RRPRRR",
                    help="draw the generic/near/special families with this joint structure")
    group.addoption("--kinmodels-robot", action="append", default=[], metavar="NAME",
                    help="narrow the catalogue family to these robots (repeatable)")
    group.addoption("--kinmodels-family", action="append", default=[], metavar="FAMILY",
                    help="measure only these geometry families (repeatable)")
    group.addoption("--kinmodels-report", default=None, metavar="FILE",
                    help="write the measured cells as JSON")
    group.addoption("--kinmodels-fail-under", default=None, metavar="SCORE",
                    help="fail the session if a model's overall score is below SCORE (0-1)")
    group.addoption("--kinmodels-require", action="append", default=[],
                    metavar="PROPERTY=SCORE",
                    help="fail the session if a property score is below SCORE (repeatable)")


class _Collector:
    """Gathers the cells recorded by conformance tests (on the xdist controller too), writes
    them to ``path`` if given, and applies the gate if one is set."""

    def __init__(self, path: str | None, gate):
        self.path = path
        self.gate = gate  # (fail_under, requirements) or None
        self.cells: list[dict] = []
        self.failures: list[str] = []

    @pytest.hookimpl
    def pytest_runtest_logreport(self, report):
        cell = getattr(report, CELL_ATTRIBUTE, None) if report.when == "call" else None
        if cell is not None:
            self.cells.append(json.loads(cell))
        key = getattr(report, CELL_KEY_ATTRIBUTE, None)
        if report.failed and cell is None and key and report.when in ("setup", "call"):
            from .results import CellResult

            model, prop, family = json.loads(key)
            self.cells.append(CellResult.crashed(
                model, prop, family, f"crashed at {report.when}: {_short_error(report)}"
            ).to_dict())

    @pytest.hookimpl(trylast=True)
    def pytest_sessionfinish(self, session):
        from .results import CellResult

        records = [CellResult.from_dict(c) for c in self.cells]
        if self.gate is not None:
            from .scoring import gate_failures, score_models

            self.failures = [f.text for f in gate_failures(score_models(records), *self.gate)]
            if self.failures and session.exitstatus == pytest.ExitCode.OK:
                session.exitstatus = pytest.ExitCode.TESTS_FAILED
        if self.path:
            from kinmodels.io.chain_io import write_atomic

            from .report import strict_dumps

            doc = {"schema": REPORT_SCHEMA, "schema_version": REPORT_VERSION,
                   "provenance": session_provenance(session.config).to_dict(),
                   "cells": self.cells,
                   "errors": [{k: c[k] for k in ("model", "property", "family", "status",
                                                 "error")}
                              for c in self.cells if c["status"] != "measured"
                              and c["status"] != "not-applicable"],
                   "gate_failures": self.failures}
            write_atomic(self.path, strict_dumps(doc, indent=1))

    @pytest.hookimpl
    def pytest_terminal_summary(self, terminalreporter):
        for text in self.failures:
            terminalreporter.write_line(f"kinmodels: below requirement: {text}", red=True)


def _gate(config):
    """(fail_under, requirements) from the options, or None without a gate."""
    fail_under = config.getoption("--kinmodels-fail-under", None)
    requires = config.getoption("--kinmodels-require", [])
    if fail_under is None and not requires:
        return None
    from kinmodels.errors import KinmodelsError

    from .conform import check_score, parse_requirement

    try:
        score = None if fail_under is None else check_score("--kinmodels-fail-under",
                                                             fail_under)
        return score, dict(parse_requirement(r) for r in requires)
    except KinmodelsError as exc:
        raise pytest.UsageError(str(exc).replace("--require", "--kinmodels-require")) from None


def _is_path(name: str) -> bool:
    return name.endswith(".py") or "/" in name or "\\" in name


def _short_error(report) -> str:
    crash = getattr(report.longrepr, "reprcrash", None)
    return crash.message if crash is not None else str(report.longrepr)[-2000:]


def pytest_configure(config):
    names = [n for n in config.getoption("--kinmodels-model", []) if n != "all"]
    files = [n for n in names if _is_path(n)]
    if files:
        raise pytest.UsageError(
            f"--kinmodels-model {files[0]}: a file, not a model name; load it with "
            f"--kinmodels-plugin {files[0]} and name the model it registers with "
            f"--kinmodels-model NAME")
    path = config.getoption("--kinmodels-report", None)
    gate = _gate(config)
    if (path or gate) and not hasattr(config, "workerinput"):  # xdist controller, or no xdist
        config.pluginmanager.register(_Collector(path, gate), "kinmodels-collector")
    if names or config.getoption("--kinmodels-plugin", []):
        from kinmodels.errors import KinmodelsError

        registry = _context(config)[0]
        try:
            for name in names:
                registry.model(name)  # UnknownModelError names close matches
        except KinmodelsError as exc:
            raise pytest.UsageError(str(exc)) from None
        for target in config.getoption("--kinmodels-plugin"):
            failure = next((f for f in registry.failures if f.target == target), None)
            if failure:
                raise pytest.UsageError(str(failure))


def _context(config):
    """Registry and options, built once per session on first use."""
    ctx = getattr(config, "_kinmodels_context", None)
    if ctx is None:
        from kinmodels.conformance.cells import DEFAULT_SAMPLES, Options, equivalence_partners
        from kinmodels.conformance.strategies import FAMILIES

        from kinmodels.errors import KinmodelsError, StructureError
        from kinmodels.kinematics.structure import check_structure
        from kinmodels.model.registry import load_registry

        structure = config.getoption("--kinmodels-structure")
        if structure is not None:
            try:
                check_structure(structure)
            except StructureError as exc:
                raise pytest.UsageError(f"--kinmodels-structure: {exc}") from None
        registry = load_registry(extra=config.getoption("--kinmodels-plugin"), strict=False)
        families = tuple(config.getoption("--kinmodels-family")) or FAMILIES
        bad = [f for f in families if f not in FAMILIES]
        if bad:
            raise pytest.UsageError(f"--kinmodels-family: unknown {bad}; known: {FAMILIES}")
        from .conform import check_samples  # the CLI's bound on --samples, with its reason

        samples = config.getoption("--kinmodels-samples") or DEFAULT_SAMPLES
        try:
            check_samples(samples)
        except KinmodelsError as exc:
            raise pytest.UsageError(str(exc).replace("--samples", "--kinmodels-samples")
                                    ) from None
        options = Options(
            samples=samples,
            seed=config.getoption("--kinmodels-seed"),
            structure=config.getoption("--kinmodels-structure"),
            robots=tuple(config.getoption("--kinmodels-robot")),
            families=families,
            others=equivalence_partners(registry.models),
        )
        ctx = config._kinmodels_context = (registry, options)
    return ctx


def selected_models(config, cls=None) -> list[str]:
    """Model names the suite runs on: the test class's ``model``, else the options."""
    if cls is not None and getattr(cls, "model", None) is not None:
        model = cls.model
        return [model if isinstance(model, str) else model.name]
    registry, _ = _context(config)
    names = config.getoption("--kinmodels-model")
    if "all" in names:
        return sorted(registry.models)
    if not names:
        raise pytest.UsageError("the kinmodels conformance suite needs --kinmodels-model NAME "
                                "(repeatable, or 'all'), or a test class with a `model`")
    return names


def pytest_generate_tests(metafunc):
    if "kinmodels_model_name" not in metafunc.fixturenames:
        return
    from kinmodels.errors import KinmodelsError

    try:
        names = selected_models(metafunc.config, metafunc.cls)
    except KinmodelsError as exc:
        raise pytest.UsageError(str(exc)) from None
    _, options = _context(metafunc.config)
    metafunc.parametrize("kinmodels_model_name", names, ids=names)
    if "kinmodels_family" in metafunc.fixturenames:
        metafunc.parametrize("kinmodels_family", options.families, ids=options.families)


def cell_key(item) -> tuple[str, str, str] | None:
    """The (model, property, family) a conformance test measures, from its parameters."""
    params = getattr(getattr(item, "callspec", None), "params", {})
    name = getattr(item, "originalname", "") or ""
    if "kinmodels_model_name" in params and name.startswith("test_"):
        return (params["kinmodels_model_name"], name[len("test_"):],
                params.get("kinmodels_family", ""))
    return None


def pytest_collection_modifyitems(items):
    """Each conformance test carries its cell's identity, so a crash is charged exactly."""
    for item in items:
        key = cell_key(item)
        if key is not None:
            item.stash[CELL_KEY] = json.dumps(list(key))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    key = item.stash.get(CELL_KEY, None)
    if key is not None:
        setattr(report, CELL_KEY_ATTRIBUTE, key)
        if call.when == "call" and CELL in item.stash:
            setattr(report, CELL_ATTRIBUTE, item.stash[CELL])
    return report


def session_provenance(config):
    """The session's :class:`~kinmodels.io.provenance.Provenance`: pytest's arguments, the
    plugin files (hashed), robots and models asked for."""
    from kinmodels.io.provenance import provenance_record

    cached = getattr(config, "_kinmodels_provenance", None)
    if cached is None:
        files = [t for t in config.getoption("--kinmodels-plugin", []) if _is_path(t)]
        models = config.getoption("--kinmodels-model", [])
        if "all" in models:
            models = sorted(_context(config)[0].models)
        cached = config._kinmodels_provenance = provenance_record(
            ["pytest", *config.invocation_params.args], {"--kinmodels-plugin": files},
            robot=config.getoption("--kinmodels-robot", []), model=models)
    return cached


def gating(config) -> bool:
    """Whether the session gates on scores (the tests then record without failing)."""
    return config.getoption("--kinmodels-fail-under", None) is not None or bool(
        config.getoption("--kinmodels-require", []))


@pytest.fixture(scope="session")
def kinmodels_provenance(request, record_testsuite_property):
    """The session's provenance, recorded once as JUnit testsuite properties."""
    provenance = session_provenance(request.config)
    for name, value in provenance.properties():
        record_testsuite_property(name, value)
    return provenance


@pytest.fixture
def kinmodels_registry(request):
    """The registry of the session (entry-point plugins plus ``--kinmodels-plugin``)."""
    return _context(request.config)[0]


@pytest.fixture
def kinmodels_options(request):
    """The :class:`kinmodels.conformance.cells.Options` of the session."""
    return _context(request.config)[1]


@pytest.fixture
def kinmodels_model(request, kinmodels_model_name, kinmodels_registry, kinmodels_options):
    """The model under test: the test class's ``model`` instance, or the registered one."""
    model = getattr(request.cls, "model", None)
    if model is not None and not isinstance(model, str):
        kinmodels_options.others.setdefault(model.name, model)
        return model
    return kinmodels_registry.model(kinmodels_model_name)
