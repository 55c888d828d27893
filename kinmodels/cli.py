"""The ``kinmodels`` command: a thin layer over the library.

Exit codes: 0 success; 1 a check did not pass (``conform``'s gates, ``fk``'s difference from
its reference beyond :data:`kinmodels.cli_kinematics.FK_TOLERANCE`); 2 usage errors, bad input, plugin errors and
models that break their contract (with a one-line message naming what was wrong, never a
traceback); 130 interrupted (``KeyboardInterrupt``).

Loading a plugin runs its code, in this process: a plugin that hangs at import hangs the
command (no time limit can interrupt an import in process). A plugin named with ``--plugin``
that fails to load is an error (exit 2, the failure on standard error) for every command; an
installed plugin that fails is a warning on standard error, and ``kinmodels plugins`` lists
it.
"""

from __future__ import annotations

import contextlib
import functools
import sys
import textwrap

import click
from rich.console import Console
from rich.table import Table

from . import __version__
from .citation import short_citation
from .errors import ChainFileError, KinmodelsError, ModelContractError

EXIT_CHECK_FAILED = 1
EXIT_USAGE = 2
#: Exit code of a command stopped by KeyboardInterrupt (128 + SIGINT, as a shell reports it):
#: neither success nor a failed check, whoever raised it (the user's Ctrl-C or plugin code).
EXIT_INTERRUPTED = 130



class KinmodelsCLIError(click.ClickException):
    exit_code = EXIT_USAGE


class CheckFailed(click.ClickException):
    """A check the command makes did not pass (exit 1)."""

    exit_code = EXIT_CHECK_FAILED


def _console() -> Console:
    return Console(highlight=False, soft_wrap=True)


def _registry(ctx: click.Context, *, listing: bool = False):
    """The registry of the installed plugins and those named with ``--plugin``.

    A ``--plugin`` that failed to load is a usage error naming it; an installed one that failed
    is a warning on standard error. ``listing`` (the ``plugins`` command, which shows failures
    itself) skips both."""
    from .registry import load_registry

    obj = ctx.find_root().obj
    if obj.get("registry") is None:
        try:
            obj["registry"] = load_registry(extra=obj["plugins"])
        except KinmodelsError as exc:
            raise KinmodelsCLIError(str(exc)) from None
        if not listing:
            for f in _installed_failures(obj["registry"]):
                click.echo(f"warning: {f} (see `kinmodels plugins`)", err=True)
    reg = obj["registry"]
    if not listing:
        _raise_if_named_plugin_failed(reg)
    return reg


def _installed_failures(reg) -> list:
    return [f for f in reg.failures if f.source == "entry point"]


def _raise_if_named_plugin_failed(reg) -> None:
    named = [f for f in reg.failures if f.source != "entry point"]
    if named:
        raise KinmodelsCLIError("; ".join(str(f) for f in named))


def _guard(fn):
    """Turn library errors into exit code 2 with their message."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except KinmodelsError as exc:
            raise KinmodelsCLIError(str(exc)) from None

    return wrapper


def _plugin_call(fn, *args, model: str | None = None, method: str, what: str | None = None):
    """``fn(*args)``, plugin code: what it prints goes to standard error, and an exception of
    its own (not a :class:`KinmodelsError`; ``SystemExit`` included, so a plugin cannot end the
    command with a code of its choice) becomes a :class:`ModelContractError` naming the model
    (or ``what``, such as ``"robot 'ur5'"``) and the method."""
    try:
        with contextlib.redirect_stdout(sys.stderr):
            return fn(*args)
    except KinmodelsError:
        raise
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - any failure of plugin code
        message = f"raised {type(exc).__name__}: {exc}"
        if what is not None:
            raise ModelContractError(f"{what}: {method}: {message}") from exc
        raise ModelContractError(message, model=model, method=method) from exc


class _KinmodelsGroup(click.Group):
    """The command group: a KeyboardInterrupt ends any command with :data:`EXIT_INTERRUPTED`
    (click's default, 1, would read as a failed check)."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            click.echo("kinmodels: interrupted", err=True)
            raise click.exceptions.Exit(EXIT_INTERRUPTED) from None


@click.group(cls=_KinmodelsGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--plugin", "plugins", multiple=True, metavar="MODULE|FILE.py",
              help="Load a plugin from a module or a .py file (repeatable). Loading a plugin "
                   "runs its code.")
@click.version_option(__version__, prog_name="kinmodels")
@click.pass_context
def main(ctx: click.Context, plugins: tuple[str, ...]) -> None:
    """Kinematic conventions for robot calibration, as plugins, judged by a harness."""
    ctx.obj = {"plugins": plugins, "registry": None}


@main.command("plugins")
@click.option("--strict", is_flag=True, help="Exit with code 2 if any plugin failed.")
@click.pass_context
def plugins_cmd(ctx: click.Context, strict: bool) -> None:
    """List plugins, their distribution and version, and any failure."""
    reg = _registry(ctx, listing=True)
    table = Table(title="kinmodels plugins")
    for col in ("plugin", "distribution", "version", "source", "registers", "status"):
        table.add_column(col)
    for info in reg.plugins.values():
        regs = ", ".join(info.models + [f"robot:{r}" for r in info.robots]
                         + [f"kind:{k}" for k in info.kinds]) or "-"
        table.add_row(info.name, info.distribution or "-", info.version or "-", info.source,
                      regs, "[green]ok[/green]")
    for f in reg.failures:
        table.add_row(f.name, f.distribution or "-", f.version or "-", f.source, "-",
                      f"[red]failed at {f.stage}: {f.error}[/red]")
    _console().print(table)
    _raise_if_named_plugin_failed(reg)
    if strict and reg.failures:
        raise KinmodelsCLIError(f"{len(reg.failures)} plugin(s) failed: "
                                + "; ".join(str(f) for f in reg.failures))


@main.command("models")
@click.option("--structure", default="RRRRRR", show_default=True,
              help="Joint structure for the parameter counts.")
@click.option("--long", "long_form", is_flag=True,
              help="Each model's plugin, summary and full references.")
@click.pass_context
@_guard
def models_cmd(ctx: click.Context, structure: str, long_form: bool) -> None:
    """List models: name, parameter count for a structure, short citation."""
    from .structure import check_structure, complete_parameter_count

    check_structure(structure)
    reg = _registry(ctx)
    # wraps at the terminal's width (or $COLUMNS); plugin text is shown as is, never as markup
    console = Console(highlight=False, markup=False)
    title = (f"models (structure {structure}; a complete model needs "
             f"{complete_parameter_count(structure)} independent parameters)")
    rows, problems = [], []
    for name, model in sorted(reg.models.items()):
        try:
            count = str(_plugin_call(model.parameter_count, structure, model=name,
                                     method="parameter_count"))
        except KinmodelsError as exc:  # a faulty plugin must not break the listing
            count = "error"
            problems.append(str(exc))
        rows.append((name, model, count))
    if long_form:
        width = max(console.width, 40)
        para = functools.partial(textwrap.fill, width=width, initial_indent="    ",
                                 subsequent_indent="    ")
        click.echo(textwrap.fill(title, width=width))
        for name, model, count in rows:
            click.echo(f"\n{name}: {model.category}, {count} parameters, plugin "
                       f"{reg.model_plugin[name]}")
            click.echo(para(model.summary))
            click.echo(para("Reference: " + model.reference))
    else:
        table = Table(title=title, title_justify="left")
        table.add_column("model", no_wrap=True)
        table.add_column("kind", no_wrap=True)
        table.add_column("parameters", justify="right", no_wrap=True)
        table.add_column("reference (--long for the full text)", overflow="fold")
        for name, model, count in rows:
            table.add_row(name, model.category, count, short_citation(model.reference))
        console.print(table)
    for problem in problems:
        click.echo(textwrap.fill(problem, width=max(console.width, 40)), err=True)


@main.command("robots")
@click.pass_context
@_guard
def robots_cmd(ctx: click.Context) -> None:
    """List the robot catalogue."""
    reg = _registry(ctx)
    table = Table(title="robots")
    for col in ("robot", "structure", "summary", "source"):
        table.add_column(col, overflow="fold")
    for name, robot in sorted(reg.robots.items()):
        try:
            structure = _plugin_call(robot.chain, what=f"robot {name!r}", method="chain").structure
        except KinmodelsError as exc:  # a faulty robot must not break the listing
            structure = f"[red]error: {exc}[/red]"
        table.add_row(name, structure, robot.summary, robot.source)
    _console().print(table)


def _chain_of(ctx, robot: str | None, chain_file: str | None):
    from .chain_io import load_chain
    from .structure import MAX_JOINTS

    if (robot is None) == (chain_file is None):
        raise KinmodelsCLIError("give exactly one of --robot NAME or --chain FILE")
    if chain_file:
        chain = load_chain(chain_file)
        if chain.n > MAX_JOINTS:
            raise ChainFileError(f"{chain_file}: joints: {chain.n} joints; models take at most "
                                 f"{MAX_JOINTS}")
        return chain
    return _plugin_call(_registry(ctx).robot(robot).chain, what=f"robot {robot!r}",
                        method="chain")


def _conform_number(check):
    """A click callback for conform's numeric gates and limits (click's ranges let NaN pass)."""

    def callback(ctx, param, value):
        if value is None:
            return None
        from .conformance.conform import UsageError

        try:
            return check(value)
        except UsageError as exc:
            raise click.BadParameter(str(exc).partition(": ")[2] or str(exc)) from None

    return callback


def _conform_score(value):
    from .conformance.conform import check_score

    return check_score("--fail-under", value)


def _conform_timeout(value):
    from .conformance.conform import check_timeout

    return check_timeout(value)


@main.command("conform")
@click.argument("targets", nargs=-1, metavar="[MODEL|MODULE|FILE.py]...")
@click.option("--all", "all_models", is_flag=True, help="Judge every registered model.")
@click.option("--robot", "robots", multiple=True, help="Narrow the catalogue family (repeatable).")
@click.option("--structure", help="Draw the other families with this joint structure.")
@click.option("--family", "families", multiple=True, help="Measure only these families.")
@click.option("--property", "properties", multiple=True,
              type=click.Choice(["completeness", "equivalence", "proportionality"]),
              help="Measure only these properties (repeatable).")
@click.option("--chain", "chains", multiple=True, type=click.Path(dir_okay=False),
              help="Measure on the geometry of this chain file (repeatable): replays a "
                   "counterexample.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--samples", type=click.IntRange(1), help="Geometries per family and property.")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Worker processes measuring the cells (default and maximum: the cores "
                   "available).")
@click.option("--scheduler", metavar="ADDRESS",
              help="Measure on this Dask distributed scheduler (needs kinmodels[dask]).")
@click.option("--check-timeout", type=float, default=60.0, show_default=True,
              callback=_conform_number(_conform_timeout), metavar="SECONDS",
              help="Time limit of one check; past it the check fails as timed out.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="Write the scored report as JSON.")
@click.option("--junitxml", type=click.Path(dir_okay=False),
              help="Write JUnit XML: a testcase per cell, failed where the gate fails it.")
@click.option("--markdown", type=click.Path(dir_okay=False),
              help="Write the side-by-side table into this Markdown file (between markers).")
@click.option("--plot", type=click.Path(dir_okay=False),
              help="Plot the largest parameter against the misalignment of parallel axes.")
@click.option("--save-counterexamples", type=click.Path(file_okay=False), metavar="DIR",
              help="Write each failing cell's counterexample as a chain file in DIR.")
@click.option("--fail-under", type=float, callback=_conform_number(_conform_score),
              help="Exit 1 if a model's overall score is below this (0-1).")
@click.option("--require", "requirements", multiple=True, metavar="PROPERTY=SCORE",
              help="Exit 1 if a property score is below SCORE (repeatable).")
@click.pass_context
@_guard
def conform_cmd(ctx, targets, all_models, robots, structure, families, properties, chains, seed,
                samples, workers, scheduler, check_timeout, json_path, junitxml, markdown, plot,
                save_counterexamples, fail_under, requirements) -> None:
    """Judge models: completeness, equivalence and proportionality, scored per family."""
    from .conformance.conform import ConformRequest, conform, parse_requirement

    request = ConformRequest(
        targets=list(targets), all_models=all_models, plugins=list(ctx.find_root().obj["plugins"]),
        robots=list(robots), structure=structure, seed=seed, samples=samples,
        families=list(families), properties=list(properties), chains=list(chains),
        workers=workers, scheduler=scheduler, check_timeout=check_timeout,
        json_path=json_path, junitxml=junitxml, markdown=markdown, plot=plot,
        save_counterexamples=save_counterexamples, fail_under=fail_under,
        requirements=dict(parse_requirement(r) for r in requirements),
        command="kinmodels conform " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["conform"]
        else "kinmodels conform")
    try:
        code = conform(request, _console())
    except KeyboardInterrupt:
        click.echo("conform: interrupted; no report written", err=True)
        code = 130  # the shell's code for SIGINT: never a verdict
    ctx.exit(code)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

from .cli_kinematics import FK_TOLERANCE, export_cmd, fk_cmd  # noqa: E402,F401 - imports this module

main.add_command(fk_cmd)
main.add_command(export_cmd)

from .cli_plan import plan_cmd  # noqa: E402 - registered last: cli_plan imports this module

main.add_command(plan_cmd)

from .cli_calibration import calibrate_cmd  # noqa: E402 - imports this module
from .cli_compare import compare_cmd  # noqa: E402 - imports this module
from .cli_simulate import simulate_cmd  # noqa: E402 - imports this module

main.add_command(simulate_cmd)
main.add_command(calibrate_cmd)
main.add_command(compare_cmd)

from .cli_convert import convert_cmd  # noqa: E402 - imports this module

main.add_command(convert_cmd)
