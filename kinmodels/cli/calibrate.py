"""The ``calibrate`` command: a thin layer over :mod:`kinmodels.calibration`.

The command reads its options into the nominal robot
(:func:`~kinmodels.cli.inputs.nominal_of`), the model's start
(:func:`kinmodels.calibration.nominal.nominal_start`) and the
:class:`~kinmodels.calibration.FitOptions`, builds the
:class:`~kinmodels.calibration.CalibrationProblem` and calibrates it. Every input is read and
validated, and every output rendered to text, before the first file is written; the outputs
are written as a set (each to a temporary beside it, then all renamed: a full disk leaves every
file as it was). Bad input exits with code 2 and writes nothing; a gate (``--fail-above``,
``--max-error``) not met exits with code 1, after writing the ``--json`` and ``--report`` that
show why (not the calibrated chain or URDF); so does an output that cannot be made (POE's
unconstrained twists, which no lower-pair chain holds; a URDF the chain does not fit), the
reason in both. ``-o`` or ``--urdf-out`` of a higher-pair model, whose corrections vary with the
readings, is refused before the fit (exit 2).

``--urdf-out`` writes the calibration into the nominal URDF (``--urdf``, or the URDF of a
catalogue robot read from one; :func:`kinmodels.io.urdf_into.calibrated_urdf`): only the
calibrated joints' origins change. The instrument frame stays out of the robot unless
``--world-link NAME`` adds it as a fixed joint from the link NAME to the URDF's root.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import click
import numpy as np

from kinmodels.calibration.levels import LEVELS
from kinmodels.calibration.options import LOSSES, FitOptions
from kinmodels.calibration.sanity import CHECKS
from kinmodels.cli.calibrate_outputs import calibrate_outputs, urdf_target, world_link_clash
from kinmodels.cli.calibrate_text import gates_failed, print_result, print_selection
from kinmodels.cli.common import (
    ArgvCommand,
    CheckFailed,
    KinmodelsCLIError,
    guard,
    info,
    invocation_argv,
    make_console,
    registry_of,
)
from kinmodels.cli.files import checked_outputs, refuse_to_replace_a_non_chain
from kinmodels.cli.inputs import (
    POSE_HELP,
    angle_of,
    length_of,
    nominal_of,
    parse_markers,
    parse_payload,
    parse_pose,
    check_link_name,
    check_prior_units,
    parse_priors,
    parse_quantity,
)
from kinmodels.cli.options import (
    DEFAULT_POSITION_NOISE,
    STDIO,
    json_option,
    marker_option,
    measurements_option,
    noise_options,
)
from kinmodels.io.write_set import commit_staged, discard_staged, stage_atomic

__all__ = ["calibrate_cmd", "parse_quantity", "fit_options"]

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
        sigma_position=length_of(get("position_noise", DEFAULT_POSITION_NOISE),
                                 "--position-noise"),
        sigma_orientation=angle_of(get("orientation_noise"), "--orientation-noise"),
        markers=parse_markers(get("markers", ())), frame=parse_pose(get("frame_text"), "--frame"),
        fix=get("fix", ()), free=get("free", ()), priors=parse_priors(get("priors", ())),
        lower_pair=bool(get("lower_pair", False)), level=get("level", "geometric"),
        loss=get("loss", "linear"),
        max_nfev=_max_nfev(get("max_nfev"), get("max_evaluations")),
        payload=parse_payload(get("payload"), "--payload"), accept=get("accept", ()),
        exclude_outliers=_positive(get("exclude_outliers"), "--exclude-outliers"),
        kfold=get("kfold"), cross_validation=cross_validation)


@click.command("calibrate", cls=ArgvCommand)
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
@measurements_option()
@click.option("--validate", "validate_file", type=click.Path(dir_okay=False),
              help="Held-out readings (besides the 'test' rows of --measurements).")
@click.option("--kfold", type=click.IntRange(2), help="Cross-validate when nothing is held out "
              "(by default 5 folds where the readings are fewer than 10 equations per unknown).")
@noise_options(assumed=True, aliases=("--sigma-position", "--sigma-orientation"))
@click.option("--frame", "frame_text", metavar="POSE",
              help="Nominal pose of the robot's base in the instrument's frame, " + POSE_HELP
              + "; fitted unless held (--fix frame).")
@marker_option("Nominal marker pose in the tool frame (repeatable; default zero; a camera "
               "turned on the flange has a rotation).")
@click.option("--fix", "fix", multiple=True, metavar="NAME",
              help="Hold an unknown at its stated value (frame, marker_<ID> hold a frame's or "
                   "marker's unknowns at once).")
@click.option("--free", "free", multiple=True, metavar="NAME",
              help="Choose this unknown before any other.")
@click.option("--prior", "priors", multiple=True, metavar="NAME=MEAN,STD",
              help="A Gaussian prior on an unknown: both values lengths or angles with units "
                   "(d1=400mm,0.5mm), bare in SI (repeatable).")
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
              help="Write the calibrated chain file (an existing file that is not a chain "
                   "file is left alone, exit 2).")
@json_option("Write the full result as JSON.")
@click.option("--urdf-out", type=click.Path(dir_okay=False),
              help="Write the calibrated URDF: the nominal URDF (--urdf, or a catalogue "
                   "robot's) with only its calibrated joints' origins changed; otherwise one "
                   "made of the chain, with its joint names and limits.")
@click.option("--world-link", metavar="LINK",
              help="With --urdf-out: add the link LINK (the instrument's frame) and a fixed "
                   "joint from it to the URDF's root at the fitted frame; without it the "
                   "instrument frame is only reported (--json 'frame').")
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
                  world_link, report_path, select_level, fail_above, max_error,
                  **opts) -> None:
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
    if output:  # the calibrated chain, as export writes one
        refuse_to_replace_a_non_chain(output, "-o")
    if world_link is not None:
        check_link_name(world_link, "--world-link")
    if world_link is not None and not urdf_out:
        raise KinmodelsCLIError("--world-link names a link of the calibrated URDF: give "
                                "--urdf-out FILE")
    if urdf_out and opts.get("base") is not None:
        raise KinmodelsCLIError("--urdf-out writes the chain from the URDF's root; a chain "
                                "from --base has no place in it (leave out --base)")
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
    if model.higher_pair and (output or urdf_out):
        asked = " and ".join(o for o, path in (("-o", output), ("--urdf-out", urdf_out)) if path)
        raise KinmodelsCLIError(
            f"{asked}: {model_name!r} is a higher-pair model, whose joint corrections vary with "
            "the joint readings, so no chain or URDF is the calibrated robot; --json and "
            "--report keep its parameters (its lower-pair base calibrates to a chain)")
    meas = load_measurements(meas_file, kind_columns=registry.kind_columns())
    validation = (load_measurements(validate_file, kind_columns=registry.kind_columns())
                  if validate_file else None)
    table = opts["params_file"]
    if table is not None and any(opts[k] is not None for k in ("robot", "chain_file", "urdf")):
        raise KinmodelsCLIError("give one of --robot, --chain, --urdf or --params")
    nominal = None if table is not None else nominal_of(registry, opts)
    notes: list[str] = []
    start = nominal_start(model, nominal, table=table, structure=opts["structure"],
                          joint_count=meas.joint_count, notes=notes)
    for note in notes:
        click.echo(f"note: {note}", err=True)
    problem = CalibrationProblem.from_measurements(model, nominal, meas, options, start=start,
                                                   validation=validation,
                                                   kind=registry.reading_kinds.get(meas.kind))
    provenance = None
    if json_path or report_path:  # the inputs' digests, as read, for the records that keep them
        from kinmodels.io.provenance import provenance_record

        inputs = {"--measurements": meas_file, "--validate": validate_file,
                  "--chain": opts["chain_file"], "--urdf": opts["urdf"],
                  "--params": opts["params_file"]}
        if opts["robot"] is not None:  # a catalogue robot read from a URDF: that file
            urdf_of = registry.robot(opts["robot"]).urdf_path()
            inputs["--robot"] = None if urdf_of is None else str(urdf_of)
        provenance = provenance_record(invocation_argv(ctx), inputs, robot=opts["robot"],
                                       model=model_name)
    check_prior_units(problem, opts.get("priors") or ())
    target = urdf_target(registry, opts, nominal) if urdf_out else {}
    if world_link is not None and (clash := world_link_clash(world_link, target, model_name)):
        raise KinmodelsCLIError(clash)
    console = make_console(stderr=json_path == STDIO)
    if select_level:
        from kinmodels.calibration.select import select

        selection = select([problem])
        print_selection(selection, console)
        problem = problem.with_changes(level=selection.choice.level)
    result = calibrate(problem)
    gates = {"failed": gates_failed(result, **limits), **limits}
    paths = {"-o": output, "--json": json_path, "--urdf-out": urdf_out}
    outputs, unwritten, notes = calibrate_outputs(result, problem, paths, gates,
                                           {"measurements": meas_file, "validate": validate_file,
                                            "provenance": provenance and provenance.to_dict(),
                                            "command": provenance and provenance.command},
                                           target | {"world_link": world_link})
    if unwritten:
        result = dataclasses.replace(result, diagnoses=list(result.diagnoses) + [
            f"not written: {option} {paths[option]}: {why}" for option, why in unwritten.items()])
    print_result(result, console)
    to_stdout = [text for path, text in outputs if path == STDIO]
    outputs = [(path, text) for path, text in outputs if path != STDIO]
    staged = stage_atomic(outputs)  # every output to a temporary first: all or none
    written = []
    try:
        if report_path:
            from kinmodels.calibration.report import write_report

            skipped = [p for p in (output, urdf_out) if p] if gates["failed"] else []
            written += [str(p) for p in write_report(result, report_path, measurements=meas,
                                                     gates=gates | {"not_written": skipped},
                                                     provenance=provenance)]
    except BaseException:
        discard_staged(staged)
        raise
    commit_staged(staged)
    for text in to_stdout:  # --json -
        click.echo(text, nl=False)
    for path in written + [path for path, _ in outputs]:
        info(f"wrote {path}", stderr=bool(to_stdout))
    for note in notes:
        info(note, stderr=bool(to_stdout))
    if gates["failed"]:
        skipped = [p for p in (output, urdf_out) if p]
        raise CheckFailed("; ".join(gates["failed"]) + (f"; not written: {', '.join(skipped)}"
                                                        if skipped else ""))
    if unwritten:
        raise CheckFailed("; ".join(f"{option} {paths[option]} not written: {why}"
                                    for option, why in unwritten.items()))
