"""The ``calibrate`` command: a thin layer over :mod:`kinmodels.calibration`.

The command reads its options into the nominal robot
(:func:`~kinmodels.cli.inputs.nominal_of`), the model's start
(:func:`kinmodels.calibration.nominal.nominal_start`) and the
:class:`~kinmodels.calibration.FitOptions`, builds the
:class:`~kinmodels.calibration.CalibrationProblem` and calibrates it. Every input is read and
validated, and every output rendered to text, before the first file is written; each file is
written atomically. Bad input exits with code 2 and writes nothing; a gate (``--fail-above``,
``--max-error``) not met exits with code 1, after writing the ``--json`` and ``--report`` that
show why (not the calibrated chain or URDF).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import click
import numpy as np

from kinmodels.calibration.levels import LEVELS
from kinmodels.calibration.options import LOSSES, FitOptions
from kinmodels.calibration.sanity import CHECKS
from kinmodels.cli.calibrate_text import gates_failed, print_result, print_selection
from kinmodels.cli.common import CheckFailed, KinmodelsCLIError, guard, make_console, registry_of
from kinmodels.cli.inputs import (
    POSE_HELP,
    angle_of,
    checked_outputs,
    length_of,
    nominal_of,
    parse_markers,
    parse_payload,
    parse_pose,
    parse_quantity,
    write_all,
)
from kinmodels.numbers import ascii_float

__all__ = ["calibrate_cmd", "parse_quantity", "fit_options"]

_PRIOR = re.compile(r"^([^=]+)=([^,]+),(.+)$")


def _parse_priors(entries) -> dict:
    out = {}
    for entry in entries:
        m = _PRIOR.match(entry.strip())
        try:
            mean, std = (ascii_float(m.group(2)), ascii_float(m.group(3))) if m else (0.0, 0.0)
        except ValueError:
            mean = std = 0.0
        if not (m and np.isfinite(mean) and np.isfinite(std) and std > 0):
            raise KinmodelsCLIError(f"--prior: expected NAME=MEAN,STD (SI units, finite, "
                                    f"STD > 0), got {entry!r}")
        out[m.group(1).strip()] = (mean, std)
    return out


def _positive(value, what):
    if value is not None and not (np.isfinite(value) and value > 0):
        raise KinmodelsCLIError(f"{what}: a finite number > 0, got {value!r}")
    return value


def _max_nfev(max_nfev, max_evaluations):
    """``--max-nfev``, or its former spelling ``--max-evaluations`` (not both)."""
    if max_evaluations is None:
        return max_nfev
    if max_nfev is not None:
        raise KinmodelsCLIError("--max-evaluations is --max-nfev: give one of them")
    return max_evaluations


def fit_options(opts: dict, *, cross_validation: bool | None = None) -> FitOptions:
    """The :class:`~kinmodels.calibration.FitOptions` of ``calibrate``'s parsed options
    ``opts`` (its click parameters by name; any not given keep their defaults), each read
    with its units and named in its message."""
    def get(name, default=None):
        return opts.get(name, default)

    return FitOptions(
        sigma_position=length_of(get("sigma_position", "0.1mm"), "--sigma-position"),
        sigma_orientation=angle_of(get("sigma_orientation"), "--sigma-orientation"),
        markers=parse_markers(get("markers", ())), frame=parse_pose(get("frame_text"), "--frame"),
        fix=get("fix", ()), free=get("free", ()), priors=_parse_priors(get("priors", ())),
        lower_pair=bool(get("lower_pair", False)), level=get("level", "geometric"),
        loss=get("loss", "linear"),
        max_nfev=_max_nfev(get("max_nfev"), get("max_evaluations")),
        payload=parse_payload(get("payload"), "--payload"), accept=get("accept", ()),
        exclude_outliers=_positive(get("exclude_outliers"), "--exclude-outliers"),
        kfold=get("kfold"), cross_validation=cross_validation)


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
@click.option("--loss", default="linear", show_default=True, type=click.Choice(LOSSES),
              help="The solver's loss (scipy.optimize.least_squares's loss; f_scale 3 sigma).")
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
@click.option("--max-nfev", type=click.IntRange(1),
              help="Limit on the solver's residual evaluations per fit (FitOptions.max_nfev, "
                   "scipy.optimize.least_squares's max_nfev; the result's nfev counts them; "
                   "default kinmodels.calibration.MAX_NFEV, 2000). --max-evaluations, its "
                   "former name, still works.")
@click.option("--max-evaluations", type=click.IntRange(1), hidden=True,
              deprecated="use --max-nfev")
@click.pass_context
@guard
def calibrate_cmd(ctx, model_name, meas_file, validate_file, output, json_path, urdf_out,
                  report_path, select_level, fail_above, max_error, **opts) -> None:
    """Identify MODEL's parameters from measured points, poses or plane contacts."""
    from kinmodels.calibration import CalibrationProblem, calibrate
    from kinmodels.calibration.nominal import nominal_start
    from kinmodels.io.measurements import load_measurements

    if report_path and Path(report_path).suffix.lower() not in (".md", ".html", ".htm"):
        raise KinmodelsCLIError(f"--report: {report_path!r} must end in .md or .html")
    checked_outputs({"--measurements": meas_file, "--validate": validate_file,
                     "--chain": opts["chain_file"], "--urdf": opts["urdf"],
                     "--params": opts["params_file"]},
                    {"-o": output, "--json": json_path, "--urdf-out": urdf_out,
                     "--report": report_path})
    if select_level and ctx.get_parameter_source("level").name != "DEFAULT":
        raise KinmodelsCLIError("--select chooses the level from the data: give it or "
                                "--level, not both")
    limits = {"fail_above": _positive(fail_above, "--fail-above"),
              "max_error": _positive(length_of(max_error, "--max-error"), "--max-error")}
    # the level chosen, and a gate, judge readings the fit did not use
    gated = select_level or any(v is not None for v in limits.values())
    options = fit_options(opts, cross_validation=True if gated else None)
    registry = registry_of(ctx)
    model = registry.model(model_name)
    meas = load_measurements(meas_file, kind_columns=registry.kind_columns())
    validation = (load_measurements(validate_file, kind_columns=registry.kind_columns())
                  if validate_file else None)
    table = opts["params_file"]
    if table is not None and any(opts[k] is not None for k in ("robot", "chain_file", "urdf")):
        raise KinmodelsCLIError("give one of --robot, --chain, --urdf or --params")
    nominal = None if table is not None else nominal_of(registry, opts)
    start = nominal_start(model, nominal, table=table, structure=opts["structure"],
                          joint_count=meas.joint_count)
    problem = CalibrationProblem.from_measurements(model, nominal, meas, options, start=start,
                                                   validation=validation,
                                                   kind=registry.reading_kinds.get(meas.kind))
    console = make_console()
    if select_level:
        from kinmodels.calibration.select import select

        selection = select([problem])
        print_selection(selection, console)
        problem = problem.with_changes(level=selection.choice.level)
    result = calibrate(problem)
    gates = {"failed": gates_failed(result, **limits), **limits}
    paths = {"-o": output, "--json": json_path, "--urdf-out": urdf_out}
    outputs = _outputs(result, problem, paths, gates,
                       {"measurements": meas_file, "validate": validate_file})
    print_result(result, console)
    written = []
    if report_path:  # first: it computes the most, so a failure leaves nothing written
        from kinmodels.calibration.report import write_report

        skipped = [p for p in (output, urdf_out) if p] if gates["failed"] else []
        written += [str(p) for p in write_report(result, report_path, measurements=meas,
                                                 gates=gates | {"not_written": skipped})]
    write_all(outputs)
    for path in written + [path for path, _ in outputs]:
        click.echo(f"wrote {path}")
    if gates["failed"]:
        skipped = [p for p in (output, urdf_out) if p]
        raise CheckFailed("; ".join(gates["failed"]) + (f"; not written: {', '.join(skipped)}"
                                                        if skipped else ""))


def _outputs(result, problem, paths: dict, gates: dict, sources: dict) -> list[tuple[str, str]]:
    """The ``(path, text)`` of the outputs ``paths`` asks for (``{option: path or None}``):
    the calibrated chain and URDF unless a gate failed (``gates["failed"]``), the JSON with the
    input ``sources`` and the gates."""
    from kinmodels.io.chain_io import chain_to_json
    from kinmodels.strict_json import strict_dumps

    failed = gates["failed"]
    output, urdf_out = paths["-o"], paths["--urdf-out"]
    if (output or urdf_out) and result.chain is None and not failed:
        raise KinmodelsCLIError(f"model {result.model_name!r}: no lower-pair chain is the "
                                "calibrated robot (its joint corrections vary with the "
                                "readings): no chain or URDF written; --json or --report alone "
                                "keep its parameters")
    outputs = []
    if output and not failed:
        outputs.append((output, chain_to_json(result.chain) + "\n"))
    if paths["--json"]:
        data = result.to_dict() | {"command": "kinmodels " + " ".join(sys.argv[1:]),
                                   **sources, "gates": gates}
        outputs.append((paths["--json"], strict_dumps(data, indent=2) + "\n"))
    if urdf_out and not failed:
        from kinmodels.io.urdf_out import urdf_from_chain

        outputs.append((urdf_out, urdf_from_chain(result.chain,
                                                  name=f"{result.model_name}_calibrated",
                                                  limits=problem.joint_limits)))
    return outputs
