"""The ``calibrate`` command: a thin layer over :mod:`kinmodels.calibration`.

Every input is read and validated, and every output rendered to text, before the first file
is written; each file is written atomically. Bad input exits with code 2 and writes nothing;
a gate (``--fail-above``, ``--max-error``) not met exits with code 1, after writing the
``--json`` and ``--report`` that show why (not the calibrated chain or URDF).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import click
import numpy as np

from kinmodels.calibration.levels import LEVELS
from kinmodels.calibration.sanity import CHECKS
from kinmodels.cli.calibrate_text import gates_failed, print_result, print_selection
from kinmodels.cli.common import CheckFailed, KinmodelsCLIError, guard, make_console, registry_of
from kinmodels.cli.inputs import (
    POSE_HELP,
    angle_of,
    checked_outputs,
    length_of,
    nominal_chain,
    parse_markers,
    parse_payload,
    parse_pose,
    parse_quantity,
    parsed_structure,
    stated_joint_limits,
    structure_from_names,
    torques_if_needed,
    write_all,
)
from kinmodels.numbers import ascii_float

__all__ = ["calibrate_cmd", "parse_quantity"]


def nominal_model(ctx, model, source: dict, params_file, structure, n_joints):
    """The nominal parameters and structure of ``model``, and the nominal robot's joint
    limits ``(n, 2)`` (NaN where none is stated; all NaN for a ``--params`` table), from one of
    ``source``'s ``--robot``, ``--chain``, ``--urdf`` (with ``tip`` and ``base``), or a table."""
    robot, chain_file, urdf = source["robot"], source["chain"], source["urdf"]
    if params_file is None:
        chain = nominal_chain(ctx, robot, chain_file, urdf, source["tip"], source["base"])
        own = model.structure_for(chain)
        if structure and parsed_structure(model, structure) != own:
            raise KinmodelsCLIError(f"--structure {structure!r} differs from the one "
                                    f"{model.name!r} uses for this robot ({own!r}); give "
                                    "--params for a parameter table in that structure")
        limits = stated_joint_limits(ctx, robot, chain, urdf)[0]
        return model.from_screw(chain), own, limits
    if any(x is not None for x in (robot, chain_file, urdf)):
        raise KinmodelsCLIError("give one of --robot, --chain, --urdf or --params")
    from kinmodels.io.param_tables import read_parameter_table, table_structure

    text = (structure or table_structure(params_file)
            or structure_from_names(model, params_file) or "R" * n_joints)
    structure = parsed_structure(model, text)
    n = len(model.joint_kinds(structure))
    return (read_parameter_table(params_file, model.parameter_names(structure)), structure,
            np.full((n, 2), np.nan))


def _parse_priors(entries) -> dict:
    out = {}
    for entry in entries:
        m = re.match(r"^([^=]+)=([^,]+),(.+)$", entry.strip())
        try:
            mean, std = ascii_float(m.group(2)), ascii_float(m.group(3))
            if not (np.isfinite(mean) and np.isfinite(std) and std > 0):
                raise ValueError
        except (AttributeError, ValueError):
            raise KinmodelsCLIError(f"--prior: expected NAME=MEAN,STD (SI units, finite, "
                                    f"STD > 0), got {entry!r}") from None
        out[m.group(1).strip()] = (mean, std)
    return out


def _positive(value, what):
    if value is not None and not (np.isfinite(value) and value > 0):
        raise KinmodelsCLIError(f"{what}: a finite number > 0, got {value!r}")
    return value


@click.command("calibrate")
@click.argument("model_name", metavar="MODEL")
@click.option("--robot", help="Nominal robot from the catalogue.")
@click.option("--chain", "chain_file", type=click.Path(dir_okay=False), help="Nominal chain file.")
@click.option("--urdf", type=click.Path(dir_okay=False), help="Nominal URDF (with --tip).")
@click.option("--tip", help="The URDF frame ending the chain.")
@click.option("--base", help="The URDF frame starting the chain (default its root); a frame off "
                             "the tip's path, such as a head camera's, walks the joints between "
                             "them backwards.")
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="Nominal parameters of MODEL: JSON {name: value} or CSV name,value (SI "
                   "units), as `kinmodels convert` writes.")
@click.option("--structure", help="The model's structure for --params (default R per joint).")
@click.option("--measurements", "meas_file", required=True, type=click.Path(dir_okay=False))
@click.option("--validate", "validate_file", type=click.Path(dir_okay=False),
              help="Held-out readings (besides the 'test' rows of --measurements).")
@click.option("--kfold", type=click.IntRange(2), help="Cross-validate when nothing is held out "
              "(by default 5 folds where the readings are fewer than 10 equations per unknown).")
@click.option("--sigma-position", default="0.1mm", show_default=True,
              help="Position noise per coordinate (a unit: mm, um; bare numbers in metres).")
@click.option("--sigma-orientation", help="Orientation noise per component (rad, mrad, urad, "
                                          "deg; default sigma-position / L).")
@click.option("--frame", "frame_text", metavar="POSE",
              help="Nominal pose of the robot's base in the instrument's frame, " + POSE_HELP
              + "; fitted unless held (--fix frame).")
@click.option("--marker", "markers", multiple=True, metavar="ID=x,y,z[,rx,ry,rz]",
              help="Nominal marker pose in the tool frame (repeatable; default zero): an offset "
                   "and, for pose readings, a rotation vector (a camera turned on the flange).")
@click.option("--fix", "fix", multiple=True, metavar="NAME",
              help="Hold an unknown at its stated value (frame, marker<ID> hold a frame's or "
                   "marker's unknowns at once).")
@click.option("--free", "free", multiple=True, metavar="NAME",
              help="Choose this unknown before any other.")
@click.option("--prior", "priors", multiple=True, metavar="NAME=MEAN,STD")
@click.option("--loss", default="linear", show_default=True,
              type=click.Choice(["linear", "soft_l1", "huber", "cauchy", "arctan"]))
@click.option("--lower-pair", is_flag=True,
              help="Hold unconstrained twists (poe) to unit rotation and no pitch.")
@click.option("--level", type=click.Choice(LEVELS), default="geometric", show_default=True,
              help="What the fit may change: the frames only (the robot nominal), the joint "
                   "offsets too, or MODEL's parameters.")
@click.option("--select", "select_level", is_flag=True,
              help="Choose the level from the data: frames only, joint offsets and MODEL, "
                   "cross-validated; the fewest unknowns within one standard error of the "
                   "best (see also `kinmodels compare`).")
@click.option("--exclude-outliers", type=float, metavar="SIGMAS",
              help="Leave out readings beyond SIGMAS (as a normal deviate) and fit again.")
@click.option("--accept", "accept", multiple=True, type=click.Choice(CHECKS),
              help="Skip one check of the readings against the robot (repeatable).")
@click.option("--fail-above", type=float, metavar="RATIO",
              help="Exit 1 if the held-out errors exceed RATIO times the stated noise "
                   "(cross-validated when nothing is held out).")
@click.option("--max-error", metavar="LENGTH",
              help="Exit 1 if the held-out position RMS exceeds LENGTH (0.5mm).")
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Write the calibrated chain file.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="Write the full result as JSON.")
@click.option("--urdf-out", type=click.Path(dir_okay=False), help="Write a calibrated URDF.")
@click.option("--report", "report_path", type=click.Path(dir_okay=False),
              help="Write a report (.md or .html).")
@click.option("--payload", help="Payload of readings whose file states none: MASS,x,y,z (kg; "
                                "centre of mass in the tool frame, m or [mm]).")
@click.option("--max-evaluations", type=click.IntRange(1),
              help="Limit on the solver's residual evaluations per fit (default "
                   "kinmodels.calibration.MAX_EVALUATIONS, 2000).")
@click.pass_context
@guard
def calibrate_cmd(ctx, model_name, meas_file, validate_file, output, json_path, urdf_out,
                  report_path, select_level, fail_above, max_error, **opts) -> None:
    """Identify MODEL's parameters from measured points, poses or plane contacts."""
    from kinmodels.calibration import calibrate
    from kinmodels.io.chain_io import chain_to_json
    from kinmodels.io.measurements import load_measurements
    from kinmodels.strict_json import strict_dumps

    if report_path and Path(report_path).suffix.lower() not in (".md", ".html", ".htm"):
        raise KinmodelsCLIError(f"--report: {report_path!r} must end in .md or .html")
    source = {k: opts.pop(k) for k in ("robot", "chain_file", "urdf", "tip", "base")}
    source["chain"] = source.pop("chain_file")
    checked_outputs({"--measurements": meas_file, "--validate": validate_file,
                     "--chain": source["chain"], "--urdf": source["urdf"],
                     "--params": opts["params_file"]},
                    {"-o": output, "--json": json_path, "--urdf-out": urdf_out,
                     "--report": report_path})
    gates = {"fail_above": _positive(fail_above, "--fail-above"),
             "max_error": _positive(length_of(max_error, "--max-error"), "--max-error")}
    _positive(opts["exclude_outliers"], "--exclude-outliers")
    registry = registry_of(ctx)
    model = registry.model(model_name)
    meas = load_measurements(meas_file, kind_columns=registry.kind_columns())
    validation = (load_measurements(validate_file, kind_columns=registry.kind_columns())
                  if validate_file else None)
    nominal, structure, limits = nominal_model(ctx, model, source, opts.pop("params_file"),
                                               opts.pop("structure"), meas.joint_count)
    torques = torques_if_needed(ctx, "torque" in model.required_inputs(structure), source)
    payload = parse_payload(opts.pop("payload"), "--payload")
    kw = dict(validation=validation, kfold=opts.pop("kfold"),
              sigma_position=length_of(opts.pop("sigma_position"), "--sigma-position"),
              sigma_orientation=angle_of(opts.pop("sigma_orientation"), "--sigma-orientation"),
              fix=opts.pop("fix"), free=opts.pop("free"), priors=_parse_priors(opts.pop("priors")),
              loss=opts.pop("loss"), markers=parse_markers(opts.pop("markers")),
              frame=parse_pose(opts.pop("frame_text"), "--frame"),
              lower_pair=opts.pop("lower_pair"), payload=payload,
              max_iterations=opts.pop("max_evaluations"), torques=torques,
              joint_limits=limits, accept=opts.pop("accept"),
              kind=registry.reading_kinds.get(meas.kind),
              exclude_outliers=opts.pop("exclude_outliers"))
    level = opts.pop("level")
    console = make_console()
    if select_level and click.get_current_context().get_parameter_source("level").name \
            != "DEFAULT":
        raise KinmodelsCLIError("--select chooses the level from the data: give it or "
                                "--level, not both")
    if select_level:
        from kinmodels.calibration.select import select

        selection = select([(model, nominal, structure)], meas, **kw)
        print_selection(selection, console)
        level = selection.choice.level
        kw["cross_validation"] = True  # the chosen level reports its folds, as chosen
    if any(v is not None for v in gates.values()):
        kw["cross_validation"] = True  # a gate judges readings the fit did not use
    result = calibrate(model, nominal, structure, meas, level=level, **kw)
    failed = gates_failed(result, **gates)
    if (output or urdf_out) and result.chain is None and not failed:
        raise KinmodelsCLIError(f"model {model_name!r}: no lower-pair chain is the calibrated "
                                "robot (its joint corrections vary with the readings): no "
                                "chain or URDF written; --json or --report alone keep its "
                                "parameters")
    outputs = []
    if output and not failed:
        outputs.append((output, chain_to_json(result.chain) + "\n"))
    if json_path:
        data = result.to_dict() | {"command": "kinmodels " + " ".join(sys.argv[1:]),
                                   "measurements": meas_file, "validate": validate_file,
                                   "gates": {"failed": failed, **gates}}
        outputs.append((json_path, strict_dumps(data, indent=2) + "\n"))
    if urdf_out and not failed:
        from kinmodels.io.urdf_out import urdf_from_chain

        outputs.append((urdf_out, urdf_from_chain(result.chain, name=f"{model_name}_calibrated",
                                                  limits=limits)))
    print_result(result, console)
    written = []
    if report_path:  # first: it computes the most, so a failure leaves nothing written
        from kinmodels.calibration.report import write_report

        skipped = [p for p in (output, urdf_out) if p] if failed else []
        written += [str(p) for p in write_report(result, report_path, measurements=meas,
                                                 gates={"failed": failed, **gates,
                                                        "not_written": skipped})]
    write_all(outputs)
    written += [path for path, _ in outputs]
    for path in written:
        click.echo(f"wrote {path}")
    if failed:
        skipped = [p for p in (output, urdf_out) if p]
        raise CheckFailed("; ".join(failed) + (f"; not written: {', '.join(skipped)}"
                                               if skipped else ""))
