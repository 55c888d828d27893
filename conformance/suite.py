"""The conformance suite as a base test class.

``pytest --pyargs kinmodels.conformance --kinmodels-model NAME`` runs it, measuring the same
cells as ``kinmodels conform`` (both through :func:`~kinmodels.conformance.cells.measure_cell`;
conform in its own worker processes, without pytest); a researcher can also subclass it in
their own test suite::

    from kinmodels.conformance.suite import ConformanceSuite

    class TestMyModel(ConformanceSuite):
        model = MyModel()          # or a registered name: model = "my_model"

Each test measures one property over one geometry family, records the cell for the report,
and fails when any geometry of the sample fails, stating the minimal counterexample (with a
gate, ``--kinmodels-fail-under``/``--kinmodels-require``, it fails exactly when the gate fails
its cell, as ``kinmodels conform`` does).
"""

from __future__ import annotations

import pytest

from .pytest_plugin import CELL, _gate, cell_key, gating

#: The session's gated cells, per model: ``{model: {key: (CellResult, reasons)}}``.
_GATED = pytest.StashKey[dict]()


def _measure(model, prop, family, options, registry):
    """The cell, a crash of the model's code (``SystemExit``, ...) recorded as a crashed cell:
    measured ahead for the gate, one cell's crash must not end another cell's test."""
    from .cells import measure_cell
    from .results import CellResult

    try:
        return measure_cell(model, prop, family, options, registry)
    except (KeyboardInterrupt, pytest.exit.Exception):  # the user's, or pytest's own, stop
        raise
    except BaseException as exc:  # noqa: BLE001 - the model's code ended its cell
        return CellResult.crashed(model.name, prop, family,
                                  f"{type(exc).__name__}: {exc}")


def _gated_cells(request, model, options, registry) -> dict:
    """``{key: (cell, reasons)}`` for every selected cell of ``model`` in the session, measured
    once: the gate scores a model over all its cells, as ``kinmodels conform`` does, and fails
    the cells :func:`~kinmodels.conformance.scoring.failed_cells` names."""
    from .scoring import failed_cells, gate_failures, score_models

    memo = request.config.stash.setdefault(_GATED, {})
    if model.name not in memo:
        keys = [k for k in (cell_key(i) for i in request.session.items)
                if k is not None and k[0] == model.name]
        cells = {k: _measure(model, k[1], k[2], options, registry) for k in dict.fromkeys(keys)}
        scores = score_models(list(cells.values()), [model.name])
        failed = failed_cells(scores, gate_failures(scores, *_gate(request.config)))
        memo[model.name] = {k: (c, failed.get(k, [])) for k, c in cells.items()}
    return memo[model.name]


def _conform_argv(model: str, prop: str, family: str, options, plugins) -> list[str]:
    """The ``kinmodels conform`` command line measuring the same cell as this test (the same
    draws: same seed, samples, structure and robots), which can save its counterexample."""
    argv = ["kinmodels"] + [a for p in plugins for a in ("--plugin", p)]
    argv += ["conform", model, "--property", prop, "--family", family, "--samples",
             str(options.samples), "--seed", str(options.seed)]
    argv += ["--structure", options.structure] if options.structure else []
    return argv + [a for r in options.robots for a in ("--robot", r)]


def _run(prop, model, family, options, registry, request):
    from .cells import set_replay
    from .report import strict_dumps

    request.getfixturevalue("kinmodels_provenance")
    key = (model.name, prop, family)
    gated = _gated_cells(request, model, options, registry) if gating(request.config) else {}
    cell, reasons = gated.get(key) or (_measure(model, prop, family, options, registry), [])
    if cell.geometry:
        plugins = request.config.getoption("--kinmodels-plugin", [])
        set_replay(cell.geometry, model.name, prop, family, seed=options.seed, plugins=plugins,
                   rerun=_conform_argv(model.name, prop, family, options, plugins))
    request.node.stash[CELL] = strict_dumps(cell.to_dict())
    if cell.status == "harness-error":
        raise AssertionError(f"{model.name}: {prop} on {family}: {cell.error}")
    if cell.status == "crashed":
        raise AssertionError(f"{model.name}: {prop} on {family} crashed: {cell.error}")
    held = (f"{model.name}: {prop} holds on {cell.passed} of {cell.total} {family} geometries"
            + (f"; {cell.counterexample}" if cell.counterexample else ""))
    if gating(request.config):
        if reasons:  # the cells the gate fails, exactly as `kinmodels conform` fails them
            raise AssertionError(f"below requirement: {'; '.join(reasons)}; {held}")
        return
    if cell.passed < cell.total:
        raise AssertionError(held)


class ConformanceSuite:
    """Completeness, equivalence and proportionality of ``model``, per geometry family."""

    #: The model to judge: an instance, a registered name, or None for ``--kinmodels-model``.
    model = None

    def test_completeness(self, kinmodels_model, kinmodels_family, kinmodels_options,
                          kinmodels_registry, request):
        _run("completeness", kinmodels_model, kinmodels_family, kinmodels_options,
             kinmodels_registry, request)

    def test_equivalence(self, kinmodels_model, kinmodels_family, kinmodels_options,
                         kinmodels_registry, request):
        _run("equivalence", kinmodels_model, kinmodels_family, kinmodels_options,
             kinmodels_registry, request)

    def test_proportionality(self, kinmodels_model, kinmodels_family, kinmodels_options,
                             kinmodels_registry, request):
        _run("proportionality", kinmodels_model, kinmodels_family, kinmodels_options,
             kinmodels_registry, request)
