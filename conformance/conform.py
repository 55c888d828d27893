"""``kinmodels conform``: resolve what to judge, measure the cells, score, report, gate.

The cells are measured in worker processes (:mod:`kinmodels.conformance.pool`), never in the
process that decides the gate; pytest is not involved. Exit codes: 0 scores at or above the
requirements; 1 a score below ``fail_under`` or a per-property requirement; 2 usage errors,
unknown names, plugins that fail to load, output paths that cannot be written, and harness
errors (a bug in kinmodels: no verdict).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from kinmodels.errors import PluginError, UsageError
from kinmodels.io.chain_io import load_chain, write_atomic
from kinmodels.io.provenance import Provenance, provenance_record
from kinmodels.kinematics.structure import check_structure
from kinmodels.model.plugin_files import is_file_target
from kinmodels.model.registry import load_registry

from . import outputs, report
from .cells import (
    CHAIN_FAMILY,
    DEFAULT_CHECK_TIMEOUT,
    DEFAULT_SAMPLES,
    MAX_CHECK_TIMEOUT,
    Options,
    counterexample_file,
    equivalence_partners,
    is_joint_error_model,
    set_replay,
)
from .junit import write_junit
from .outputs import Output, check_outputs
from .pool import available_cores, plan_cells, run_dask, run_local
from .results import PROPERTIES
from .scoring import failed_cells, gate_failures, score_models
from .strategies import FAMILIES

EXIT_OK, EXIT_BELOW, EXIT_ERROR = 0, 1, 2


@dataclass
class ConformRequest:
    targets: list[str] = field(default_factory=list)  # model names, modules or .py files
    all_models: bool = False
    plugins: list[str] = field(default_factory=list)
    robots: list[str] = field(default_factory=list)
    structure: str | None = None
    seed: int = 0
    samples: int | None = None
    families: list[str] = field(default_factory=list)
    properties: list[str] = field(default_factory=list)  # default: all three
    chains: list[str] = field(default_factory=list)  # chain files: the "chain" family
    workers: int | None = None  # default: the cores available
    scheduler: str | None = None  # a Dask scheduler's address
    check_timeout: float | None = DEFAULT_CHECK_TIMEOUT
    json_path: str | None = None
    junitxml: str | None = None
    markdown: str | None = None
    plot: str | None = None
    save_counterexamples: str | None = None
    fail_under: float | None = None
    requirements: dict = field(default_factory=dict)
    #: the command line as the CLI received it, program first (a Python caller's own words
    #: otherwise): the reports' provenance and the Markdown's "Measured by"
    argv: list[str] = field(default_factory=lambda: ["kinmodels", "conform"])

    @property
    def command(self) -> str:
        import shlex

        return shlex.join(self.argv)


def check_score(option: str, value) -> float:
    """A gate's threshold: a finite number in [0, 1] (NaN would switch the gate off)."""
    try:
        score = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{option}: {value!r} is not a number") from None
    if not math.isfinite(score) or not 0 <= score <= 1:
        raise UsageError(f"{option}: {value!r} is not a score between 0 and 1")
    return score


#: Most geometries per family and property. Hypothesis draws them one after the other: at
#: the 4.5 ms measured per completeness sample of dh (``--samples 5``: 1.45 s, ``105``:
#: 1.90 s), 10**5 samples take about 8 minutes per cell, 10**9 would take 52 days.
MAX_SAMPLES = 100_000


def check_timeout(value) -> float:
    """A time limit in seconds: finite, positive and at most :data:`MAX_CHECK_TIMEOUT`."""
    try:
        seconds = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"--check-timeout: {value!r} is not a number of seconds") from None
    if not math.isfinite(seconds) or seconds <= 0:
        raise UsageError(f"--check-timeout: {value!r} is not a finite number of seconds > 0")
    if seconds > MAX_CHECK_TIMEOUT:
        raise UsageError(f"--check-timeout: {value!r} s is more than a day "
                         f"({MAX_CHECK_TIMEOUT:g} s), the longest limit a check takes: one "
                         "check measures one geometry in milliseconds")
    return seconds


def check_samples(value: int) -> int:
    """Geometries per family and property: between 1 and :data:`MAX_SAMPLES`."""
    if value < 1:
        raise UsageError(f"--samples {value}: at least 1")
    if value > MAX_SAMPLES:
        raise UsageError(f"--samples {value}: at most {MAX_SAMPLES} (at a few milliseconds a "
                         f"geometry, {MAX_SAMPLES} already take minutes per cell; {value} "
                         "would run for days)")
    return value


def parse_requirement(text: str) -> tuple[str, float]:
    """``completeness=0.9`` -> ("completeness", 0.9)."""
    prop, sep, value = text.partition("=")
    if not sep or prop not in PROPERTIES:
        raise UsageError(f"--require {text!r}: expected PROPERTY=SCORE with PROPERTY one of "
                         f"{', '.join(PROPERTIES)}")
    return prop, check_score(f"--require {text!r}", value)


def workers_for(requested: int | None, cells: int) -> int:
    """Worker processes: as requested, at most the cores available and the cells to run."""
    if requested is not None and requested < 1:
        raise UsageError(f"--workers {requested}: at least 1")
    cores = available_cores()
    return max(1, min(requested or cores, cores, cells))


def resolve_models(request: ConformRequest):
    """The registry and the model names to judge. A target is a registered model name, a
    ``.py`` file or an importable module; a plugin named as a target must load and register a
    model."""
    if request.structure is not None:
        check_structure(request.structure)  # StructureError: exit 2, naming the character
    # a plugin that exits while it loads is a failed plugin: the registry records it
    registry = load_registry(extra=request.plugins, strict=False)
    for target in request.plugins:
        _raise_if_failed(registry, target)
    names: list[str] = []
    for target in request.targets:
        if not is_file_target(target) and (target in registry.models or "+" in target
                                           or "." not in target):
            # a model name (BASE+FAMILY builds a higher-pair model); UnknownModelError, with
            # close matches, if there is none
            registry.model(target)
            names.append(target)
            continue
        info = registry.load_target(target)
        _raise_if_failed(registry, target)
        if info is None or not info.models:
            raise UsageError(f"plugin {target!r} registers no model")
        names += info.models
    if request.all_models:
        names = sorted(registry.models)
    if not names:
        raise UsageError("name a model, module or .py file to judge, or pass --all")
    for r in request.robots:
        registry.robot(r)  # UnknownRobotError
    return registry, list(dict.fromkeys(names))


def _raise_if_failed(registry, target: str) -> None:
    failure = next((f for f in registry.failures if f.target in (target, str(Path(target)))),
                   None)
    if failure:
        raise PluginError(str(failure))


def _outputs(request: ConformRequest) -> list[Output]:
    named = [("--json", request.json_path), ("--junitxml", request.junitxml),
             ("--markdown", request.markdown), ("--plot", request.plot)]
    # `--json -` goes to standard output: no file to check
    outs = [Output(option, str(path)) for option, path in named if path and path != "-"]
    if request.save_counterexamples:
        outs.append(Output("--save-counterexamples", str(request.save_counterexamples), True))
    return outs


def _inputs(request: ConformRequest) -> list[str]:
    return ([t for t in request.targets + request.plugins if is_file_target(t)]
            + list(request.chains))


def plugin_files(registry) -> list[str]:
    """The source files of the loaded plugins (a report must not overwrite one)."""
    files = []
    for info in registry.plugins.values():
        if info.source == "file":
            files.append(info.target)
            continue
        module = sys.modules.get(info.target.partition(":")[0])
        if getattr(module, "__file__", None):
            files.append(module.__file__)
    return files


def _families(request: ConformRequest) -> tuple[str, ...]:
    known = FAMILIES + (CHAIN_FAMILY,)
    bad = [f for f in request.families if f not in known]
    if bad:
        raise UsageError(f"--family: unknown {', '.join(bad)}; known: {', '.join(known)}")
    families = tuple(dict.fromkeys(request.families))
    if request.chains and CHAIN_FAMILY not in families:
        families += (CHAIN_FAMILY,)
    if CHAIN_FAMILY in families and not request.chains:
        raise UsageError(f"--family {CHAIN_FAMILY}: give the geometries with --chain FILE")
    return families or FAMILIES


def validate(request: ConformRequest) -> None:
    """Every check that needs no plugin loaded, before anything runs."""
    if request.fail_under is not None:
        request.fail_under = check_score("--fail-under", request.fail_under)
    request.requirements = {p: check_score(f"--require {p}", v)
                            for p, v in request.requirements.items()}
    bad = [p for p in request.properties if p not in PROPERTIES]
    if bad:
        raise UsageError(f"--property: unknown {', '.join(bad)}; one of {', '.join(PROPERTIES)}")
    if request.check_timeout is not None:
        request.check_timeout = check_timeout(request.check_timeout)
    if request.samples is not None:
        request.samples = check_samples(request.samples)
    if request.scheduler:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError("--scheduler: needs Dask distributed; pip install "
                             "'kinmodels[dask]'") from None
    dashes = [option for option, path in (("--junitxml", request.junitxml),
                                          ("--markdown", request.markdown),
                                          ("--plot", request.plot),
                                          ("--save-counterexamples",
                                           request.save_counterexamples))
              if path is not None and str(path) == "-"]
    if dashes:  # files only: standard output carries the tables (or --json -)
        raise UsageError(f"{', '.join(dashes)} -: write to a file (standard output is the "
                         "tables', or the JSON report's with --json -)")
    check_outputs(_outputs(request), _inputs(request))


def replay_plugins(request: ConformRequest, registry) -> list[str]:
    """The plugins a replay must load, as given: every ``--plugin`` and every target that is
    a plugin (a ``.py`` file, a module) rather than a model name."""
    return request.plugins + [t for t in request.targets if is_file_target(t) or (
        t not in registry.models and "+" not in t and "." in t)]


def save_counterexamples(folder, scores, plugins=(), seed: int = 0) -> list[Path]:
    """One chain file per failing cell in ``folder`` (None: none written); each
    counterexample's replay runs as printed on its file, loading ``plugins``, or says how to
    get the file."""
    written = []
    for s in scores.values():
        for c in s.cells:
            if not c.geometry:
                continue
            path = None
            if folder is not None:
                Path(folder).mkdir(exist_ok=True)
                path = Path(folder) / counterexample_file(c.model, c.property, c.family)
                write_atomic(path, report.strict_dumps(c.geometry["chain"], indent=2) + "\n")
                written.append(path)
            set_replay(c.geometry, c.model, c.property, c.family, chain_file=path,
                       plugins=plugins, seed=seed)
    return written


def run_provenance(request: ConformRequest, registry, names) -> Provenance:
    """The run's provenance: its command line, the plugin and chain files it read (hashed),
    the robots and models."""
    files = {"--plugin": [t for t in request.plugins if is_file_target(t)],
             "target": [t for t in request.targets if is_file_target(t)],
             "--chain": list(request.chains)}
    return provenance_record(request.argv, files, robot=request.robots, model=names)


def _progress(console: Console) -> Progress:
    return Progress(TextColumn("[bold]conform[/bold] {task.description}"), BarColumn(),
                    MofNCompleteColumn(), TextColumn("cells,"), TimeElapsedColumn(),
                    TextColumn("elapsed,"), TimeRemainingColumn(), TextColumn("left"),
                    console=console,
                    transient=True, auto_refresh=False, disable=not console.is_terminal)


def conform(request: ConformRequest, console: Console | None = None) -> int:
    console = console or Console(highlight=False)
    validate(request)
    families = _families(request)
    chains = tuple((path, load_chain(path)) for path in request.chains)
    registry, names = resolve_models(request)
    check_outputs(_outputs(request), _inputs(request) + plugin_files(registry))
    for failure in registry.failures:  # an installed plugin that failed: said, not fatal
        if failure.source == "entry point":
            print(f"warning: {failure} (see `kinmodels plugins`)", file=sys.stderr)
    options = Options(samples=request.samples or DEFAULT_SAMPLES, seed=request.seed,
                      structure=request.structure, robots=tuple(request.robots),
                      families=families, others=equivalence_partners(registry.models),
                      check_timeout=request.check_timeout, chains=chains)
    tasks = plan_cells(registry, names, options, tuple(request.properties) or PROPERTIES)
    # what a Dask worker loads to find the models: the plugins and the targets that are
    # plugins (files, modules), not model names
    plugins = replay_plugins(request, registry)
    seconds: dict = {}  # cell key -> wall time, for the JUnit report
    with _progress(console) as bar:
        task = bar.add_task(escape(", ".join(names)[:50]), total=len(tasks))

        def done(record):
            bar.advance(task)
            bar.refresh()

        bar.refresh()
        if request.scheduler:
            records = run_dask(tasks, request.scheduler, plugins, options, on_done=done)
        else:
            workers = workers_for(request.workers, len(tasks))
            if request.workers and request.workers > available_cores():
                print(f"note: --workers {request.workers}: this machine offers "
                      f"{available_cores()} cores; using {workers}", file=sys.stderr)
            records = run_local(tasks, registry, options, workers=workers, on_done=done,
                                on_poll=bar.refresh, seconds=seconds)
    scores = score_models(_in_order(records, names, options), names)
    for name, s in scores.items():
        s.category = registry.model(name).category
    provenance = run_provenance(request, registry, names)
    save_counterexamples(request.save_counterexamples, scores, plugins, request.seed)
    return _report_and_gate(request, console, registry, names, scores, seconds, provenance)


def _in_order(records, names, options):
    """Records ordered as the tables show them: by model, property, family."""
    rank = {(n, p, f): k for k, (n, p, f) in enumerate(
        (n, p, f) for n in names for p in PROPERTIES for f in options.families)}
    return sorted(records, key=lambda r: rank.get(r.key, len(rank)))


def _report_and_gate(request, console, registry, names, scores, seconds, provenance) -> int:
    if len(scores) == 1 or not request.all_models:
        for s in scores.values():
            report.print_model(console, s)
    if len(scores) > 1:
        console.print(report.side_by_side(scores))
    failures = gate_failures(scores, request.fail_under, request.requirements)
    meta = {"command": request.command, "seed": request.seed,
            "samples": request.samples or DEFAULT_SAMPLES, "structure": request.structure,
            "robots": request.robots, "families": request.families or None,
            "properties": request.properties or None, "fail_under": request.fail_under,
            "requirements": request.requirements or None,
            "gate_failures": [f.text for f in failures], "provenance": provenance.to_dict()}
    if request.json_path:
        report.write_json(request.json_path, scores, meta)
    if request.junitxml:
        write_junit(request.junitxml, scores, failed_cells(scores, failures), seconds,
                    provenance)
    if request.markdown:
        outputs.update_markdown(request.markdown, report.markdown_table(scores, provenance))
    if request.plot:
        from .plot import write_plot

        write_plot(request.plot, {n: registry.model(n) for n in names
                                  if not is_joint_error_model(registry.model(n))})
    for f in failures:
        console.print(f"[red]below requirement:[/red] {escape(f.text)}")
    unmeasured = [e for s in scores.values() for e in s.errors
                  if e["status"] == "partner-failed"]
    if unmeasured:  # a plugin's fault, not the judged model's, and no verdict to gate on
        names = sorted({e["model"] for e in unmeasured})
        console.print(f"[yellow]{len(unmeasured)} cell(s) of {', '.join(names)} not measured: "
                      "a partner model's code crashed or hung (see its error); no verdict on "
                      f"them: exit code {EXIT_ERROR}[/yellow]")
        return EXIT_ERROR
    harness = [e for s in scores.values() for e in s.errors if e["status"] == "harness-error"]
    if harness:
        console.print(f"[magenta]{len(harness)} cell(s) met a harness error (a bug in "
                      f"kinmodels; no verdict on the model): exit code {EXIT_ERROR}[/magenta]")
        return EXIT_ERROR
    return EXIT_BELOW if failures else EXIT_OK
