"""``kinmodels conform``: judge models, a thin layer over
:func:`kinmodels.conformance.conform.conform`."""

from __future__ import annotations

import click

from kinmodels.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_TERMINATED,
    STDIO,
    ArgvCommand,
    guard,
    invocation_argv,
    make_console,
)
from kinmodels.cli.options import json_option


def _conform_number(check):
    """A click callback for conform's numeric gates and limits (click's ranges let NaN pass)."""

    def callback(ctx, param, value):
        if value is None:
            return None
        from kinmodels.conformance.conform import UsageError

        try:
            return check(value)
        except UsageError as exc:
            raise click.BadParameter(str(exc).partition(": ")[2] or str(exc)) from None

    return callback


def _conform_score(value):
    from kinmodels.conformance.conform import check_score

    return check_score("--fail-under", value)


def _conform_timeout(value):
    from kinmodels.conformance.conform import check_timeout

    return check_timeout(value)


@click.command("conform", cls=ArgvCommand)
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
@json_option("Write the scored report as JSON ('-': standard output, the tables on standard "
             "error).")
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
@guard
def conform_cmd(ctx, targets, all_models, robots, structure, families, properties, chains, seed,
                samples, workers, scheduler, check_timeout, json_path, junitxml, markdown, plot,
                save_counterexamples, fail_under, requirements) -> None:
    """Judge models: completeness, equivalence and proportionality, scored per family."""
    from kinmodels.conformance.conform import ConformRequest, conform

    request = ConformRequest(
        targets=list(targets), all_models=all_models, plugins=list(ctx.find_root().obj["plugins"]),
        robots=list(robots), structure=structure, seed=seed, samples=samples,
        families=list(families), properties=list(properties), chains=list(chains),
        workers=workers, scheduler=scheduler, check_timeout=check_timeout,
        json_path=json_path, junitxml=junitxml, markdown=markdown, plot=plot,
        save_counterexamples=save_counterexamples, fail_under=fail_under,
        requirements=_requirements(requirements),
        argv=invocation_argv(ctx))
    try:
        code = conform(request, make_console(stderr=json_path == STDIO))
    except KeyboardInterrupt as exc:
        from kinmodels.conformance.pool import Terminated

        click.echo("conform: interrupted; no report written", err=True)
        # the shell's code for SIGINT (SIGTERM: 128 + 15): never a verdict
        code = EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    ctx.exit(code)


def _requirements(texts) -> dict[str, float]:
    """``--require PROPERTY=SCORE`` options by property. A property given twice is refused
    (exit 2), whatever the scores: keeping either would let the later option switch off the
    gate the earlier one set."""
    from kinmodels.conformance.conform import parse_requirement

    out: dict[str, float] = {}
    for text in texts:
        prop, score = parse_requirement(text)
        if prop in out:
            raise click.UsageError(f"--require {prop} given twice ({out[prop]:g} and "
                                   f"{score:g}): give each property once")
        out[prop] = score
    return out
