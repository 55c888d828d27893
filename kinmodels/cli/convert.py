"""``kinmodels convert``: the same robot in another convention, as a chain file or as a URDF
(a thin layer over :func:`kinmodels.model.convert.convert`).

Exit codes: 0 converted and checked; 1 the target convention cannot express the robot exactly
(its extraction refuses) or what would be written misses the source's forward kinematics by
more than :data:`~kinmodels.model.convert.CONVERT_TOLERANCE` L: nothing is written; 2 bad input (an
unreadable or malformed table, chain file or URDF, an unknown model or parameter name, a wrong
structure): nothing is written.
"""

from __future__ import annotations

from pathlib import Path

import click

from kinmodels.cli.common import (
    STDIO,
    CheckFailed,
    KinmodelsCLIError,
    chain_of,
    guard,
    info,
    registry_of,
)
from kinmodels.cli.options import renamed_option
from kinmodels.errors import ExtractionError


def _source(ctx, from_model, params_file, structure, chain_file, urdf, tip, robot):
    from kinmodels.cli.inputs import structure_from_names
    from kinmodels.io.param_tables import read_parameter_table, table_structure
    from kinmodels.model.convert import Table, parse_structure

    given = [x is not None for x in (params_file, chain_file, urdf, robot)]
    if sum(given) != 1:
        raise KinmodelsCLIError("give exactly one source: --from MODEL --params FILE, "
                                "--chain FILE, --urdf FILE --tip FRAME or --robot NAME")
    if (from_model is None) != (params_file is None):
        raise KinmodelsCLIError("--from MODEL and --params FILE go together")
    if structure is not None and params_file is None:
        raise KinmodelsCLIError("--structure describes a --params table; a chain or URDF has "
                                "its own")
    if params_file is not None:
        model = registry_of(ctx).model(from_model)
        text = structure or table_structure(params_file) or structure_from_names(model, params_file)
        if text is None:
            raise KinmodelsCLIError(f"--params {params_file}: give --structure (joint kinds "
                                    "such as RRRRRR, with per-joint options as "
                                    "RRRRRR:2=beta)")
        struct = parse_structure(model, text)
        notes: list[str] = []
        values = read_parameter_table(params_file, model.parameter_names(struct),
                                      units=model.parameter_units(struct), notes=notes)
        for note in notes:
            click.echo(f"note: {note}", err=True)
        return Table(model, values, struct), f"{from_model} table {params_file}"
    if urdf is not None:
        if not tip:
            raise KinmodelsCLIError("--urdf needs --tip FRAME")
        from kinmodels.io.pinocchio_bridge import chain_from_urdf

        return chain_from_urdf(urdf, tip), f"URDF {urdf} (tip {tip})"
    if tip is not None:
        raise KinmodelsCLIError("--tip goes with --urdf")
    chain = chain_of(ctx, robot, chain_file)
    return chain, (f"chain file {chain_file}" if chain_file else f"robot {robot}")


@click.command("convert")
@click.option("--from", "from_model", metavar="MODEL",
              help="The convention of the --params table.")
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="Parameter table: JSON {\"name\": value} or CSV name,value rows.")
@click.option("--structure", help="Joint kinds of the --params table (RRRRRR; per-joint "
                                  "options as RRRRRR:2=beta). Default: the table's own.")
@click.option("--chain", "chain_file", type=click.Path(dir_okay=False),
              help="Source: a chain file.")
@renamed_option("--urdf", "urdf", old="--from-urdf", type=click.Path(dir_okay=False),
                help="Source: a URDF, with --tip.")
@click.option("--tip", help="The URDF frame ending the chain.")
@click.option("--robot", help="Source: a catalogue robot (see `kinmodels robots`).")
@click.option("--to", "target", required=True, metavar="MODEL|chain|urdf",
              help="Target: a registered convention, a chain file or a URDF.")
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Write the result here (atomically); default (or '-'): standard output.")
@click.option("--format", "fmt", type=click.Choice(["json", "csv"]),
              help="Table format of a convention target (default: by the -o suffix, JSON).")
@click.option("--samples", type=click.IntRange(1), default=None,
              help="Random readings of the forward-kinematics check (default 64).")
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True)
@click.pass_context
@guard
def convert_cmd(ctx, from_model, params_file, structure, chain_file, urdf, tip, robot, target,
                output, fmt, samples, seed) -> None:
    """Convert a robot to another convention (--to MODEL), a chain file (--to chain) or a URDF
    (--to urdf), and check it: the forward kinematics of the result against the source's at
    random readings, within 1e-9 L (L the chain's characteristic length)."""
    from kinmodels.cli.files import checked_outputs
    from kinmodels.io.chain_io import write_atomic
    from kinmodels.model.convert import (
        CHECK_SAMPLES,
        CONVERT_TOLERANCE,
        OUTPUT_KINDS,
        convert,
        source_chain,
        structure_text,
    )

    output = None if output == STDIO else output  # `-o -`: standard output, as without -o
    checked_outputs({"--params": params_file, "--chain": chain_file, "--urdf": urdf},
                    {"-o": output})
    source, described = _source(ctx, from_model, params_file, structure, chain_file, urdf, tip,
                                robot)
    model = None if target in OUTPUT_KINDS else registry_of(ctx).model(target)
    fmt = fmt or ("csv" if output and Path(output).suffix.lower() == ".csv" else "json")
    if model is None and fmt == "csv":
        raise KinmodelsCLIError(f"--to {target} writes {'JSON' if target == 'chain' else 'XML'}"
                                "; --format csv is for a parameter table")
    if output and not Path(output).resolve().parent.is_dir():
        raise KinmodelsCLIError(f"-o {output}: no such folder {Path(output).parent}")
    name = Path(output).stem if output else "robot"
    limits, note = None, ""
    if target == "urdf":
        limits, note = _urdf_limits(ctx, robot, source_chain(source), urdf)
    try:
        result = convert(source, model or target, fmt=fmt, urdf_name=name,
                         samples=samples or CHECK_SAMPLES, seed=seed, limits=limits)
    except ExtractionError as exc:
        raise CheckFailed(f"{exc}; nothing written") from None
    report = (f"{described} -> {result.target}"
              + (f" (structure {structure_text(result.structure)})"
                 if result.structure is not None else "")
              + f": forward-kinematics difference {result.position_deviation:.3g} L, "
                f"{result.rotation_deviation:.3g} rad at {result.samples} random readings "
                f"(L = {result.length:.6g}; tolerance {CONVERT_TOLERANCE:g} L)")
    if not result.within_tolerance:
        why = ""
        if params_file is not None and source.model.inapplicable_properties():
            why = (f" ({from_model!r} is not a lower-pair convention: joint corrections that "
                   "are not zero move the robot off any lower-pair chain)")
        raise CheckFailed(report + f"; beyond the tolerance{why}: nothing written")
    text = result.text
    into, into_tip = (urdf, tip) if urdf is not None else (None, None)
    if target == "urdf" and robot is not None:  # a catalogue robot read from its URDF
        entry = registry_of(ctx).robot(robot)
        if getattr(entry, "urdf", None) is not None:
            into, into_tip = str(entry.urdf_path()), entry.tip
    if target == "urdf" and into is not None:  # back into the source URDF, all else kept
        from kinmodels.io.urdf_into import calibrated_urdf

        made = calibrated_urdf(Path(into).read_text(encoding="utf-8"), result.chain, into_tip,
                               source=into)
        text = made.text
        report += (f"; the URDF is {into} with {len(made.changed)} of its joints' origins "
                   "rewritten (those the chain moves beyond round-off)")
        if made.tip != into_tip:
            report += (f"; the tool is the new link {made.tip!r}, on a fixed joint from "
                       f"{into_tip!r} (the tip is a moving joint's own link)")
    else:  # limits filled in only where the URDF is made of the chain
        report += note
    if output:
        write_atomic(output, text)
        info(report + f"; wrote {output}")
    else:
        click.echo(report, err=True)
        click.echo(text, nl=False)


def _urdf_limits(ctx, robot, chain, urdf):
    """Joint limits ``(n, 2)`` for a URDF of ``chain``: those its source states (a catalogue
    robot's, the URDF's, the chain's joints' own), filled where it states none
    (:func:`kinmodels.cli.inputs.limits_for_a_urdf`); and the note naming those."""
    from kinmodels.cli.inputs import limits_for_a_urdf, stated_joint_limits

    limits, note = limits_for_a_urdf(chain, stated_joint_limits(ctx, robot, chain, urdf)[0])
    return limits, (f"; {note}" if note else "")
