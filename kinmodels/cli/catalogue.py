"""The listing commands: ``plugins``, ``models`` and ``robots``."""

from __future__ import annotations

import functools
import textwrap

import click
from rich.console import Console
from rich.table import Table

from kinmodels.citation import short_citation
from kinmodels.cli.common import (
    KinmodelsCLIError,
    guard,
    make_console,
    raise_if_named_plugin_failed,
    registry_of,
)
from kinmodels.errors import KinmodelsError


@click.command("plugins")
@click.option("--strict", is_flag=True, help="Exit with code 2 if any plugin failed.")
@click.pass_context
def plugins_cmd(ctx: click.Context, strict: bool) -> None:
    """List plugins, their distribution and version, and any failure."""
    reg = registry_of(ctx, listing=True)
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
    make_console(result=True).print(table)
    raise_if_named_plugin_failed(reg)
    if strict and reg.failures:
        raise KinmodelsCLIError(f"{len(reg.failures)} plugin(s) failed: "
                                + "; ".join(str(f) for f in reg.failures))


@click.command("models")
@click.option("--structure", default="RRRRRR", show_default=True,
              help="Joint structure for the parameter counts.")
@click.option("--long", "long_form", is_flag=True,
              help="Each model's plugin, summary and full references.")
@click.pass_context
@guard
def models_cmd(ctx: click.Context, structure: str, long_form: bool) -> None:
    """List models: name, parameter count for a structure, short citation."""
    from kinmodels.kinematics.structure import check_structure, complete_parameter_count

    check_structure(structure)
    reg = registry_of(ctx)
    # wraps at the terminal's width (or $COLUMNS); plugin text is shown as is, never as markup
    console = Console(highlight=False, markup=False)
    title = (f"models (structure {structure}; a complete model needs "
             f"{complete_parameter_count(structure)} independent parameters)")
    rows, problems = [], []
    for name, model in sorted(reg.models.items()):
        try:
            count = str(model.parameter_count(structure))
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


@click.command("robots")
@click.pass_context
@guard
def robots_cmd(ctx: click.Context) -> None:
    """List the robot catalogue."""
    reg = registry_of(ctx)
    table = Table(title="robots")
    for col in ("robot", "structure", "summary", "source"):
        table.add_column(col, overflow="fold")
    for name, robot in sorted(reg.robots.items()):
        try:
            structure = robot.chain().structure
        except KinmodelsError as exc:  # a faulty robot must not break the listing
            structure = f"[red]error: {exc}[/red]"
        table.add_row(name, structure, robot.summary, robot.source)
    make_console(result=True).print(table)


