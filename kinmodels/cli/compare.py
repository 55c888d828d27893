"""The ``compare`` command: levels and conventions fitted to the same readings and
cross-validated, and the simplest that predicts as well as the best (a thin layer over
:func:`kinmodels.calibration.select.select`)."""

from __future__ import annotations

import click

from kinmodels.calibration.sanity import CHECKS
from kinmodels.cli.calibrate import fit_options
from kinmodels.cli.calibrate_text import print_selection
from kinmodels.cli.common import (
    KinmodelsCLIError,
    detail,
    guard,
    info,
    make_console,
    registry_of,
)
from kinmodels.cli.files import checked_outputs, write_all
from kinmodels.cli.inputs import POSE_HELP, nominal_of
from kinmodels.cli.options import (
    STDIO,
    json_option,
    marker_option,
    measurements_option,
    noise_options,
)

__all__ = ["compare_cmd"]


@click.command("compare")
@click.argument("model_names", metavar="MODEL...", nargs=-1, required=True)
@click.option("--robot", help="Nominal robot from the catalogue.")
@click.option("--chain", "chain_file", type=click.Path(dir_okay=False), help="Nominal chain file.")
@click.option("--urdf", type=click.Path(dir_okay=False), help="Nominal URDF (with --tip).")
@click.option("--tip", help="The URDF frame ending the chain.")
@click.option("--base", help="The URDF frame starting the chain (default its root).")
@measurements_option()
@click.option("--kfold", type=click.IntRange(2), default=5, show_default=True,
              help="Folds of the cross-validation.")
@noise_options(assumed=True, aliases=("--sigma-position", "--sigma-orientation"))
@click.option("--frame", "frame_text", metavar="POSE",
              help="Nominal pose of the robot's base in the instrument's frame, " + POSE_HELP)
@marker_option("Nominal marker pose in the tool frame (repeatable; default zero).")
@click.option("--payload", help="Payload of readings whose file states none: MASS,x,y,z (kg; "
                                "the centre of mass in the tool frame), for models of torques.")
@click.option("--accept", "accept", multiple=True, type=click.Choice(CHECKS),
              help="Skip one check of the readings against the robot (repeatable).")
@json_option("Write the table and the choice as JSON.")
@click.pass_context
@guard
def compare_cmd(ctx, model_names, robot, chain_file, urdf, tip, base, meas_file, kfold,
                position_noise, orientation_noise, frame_text, markers, payload, accept,
                json_path) -> None:
    """Fit frames only, joint offsets and each MODEL to the same readings, cross-validate
    them on the same folds, and name the fewest unknowns within one standard error of the
    best held-out score."""
    from kinmodels.calibration import CalibrationProblem
    from kinmodels.calibration.select import select
    from kinmodels.io.measurements import load_measurements
    from kinmodels.strict_json import strict_dumps

    checked_outputs({"--measurements": meas_file, "--chain": chain_file, "--urdf": urdf},
                    {"--json": json_path})
    if len(set(model_names)) != len(model_names):
        raise KinmodelsCLIError(f"each MODEL once, got {list(model_names)}")
    noise = dict(position_noise=position_noise, orientation_noise=orientation_noise)
    # fit_options reads the noise under calibrate's parameter names, former or new
    options = fit_options(noise | dict(sigma_position=position_noise,
                                       sigma_orientation=orientation_noise, markers=markers,
                                       frame_text=frame_text, payload=payload, accept=accept))
    registry = registry_of(ctx)
    meas = load_measurements(meas_file, kind_columns=registry.kind_columns())
    nominal = nominal_of(registry, dict(robot=robot, chain_file=chain_file, urdf=urdf, tip=tip,
                                        base=base))
    kind = registry.reading_kinds.get(meas.kind)
    problems = [CalibrationProblem.from_measurements(registry.model(name), nominal, meas,
                                                     options, kind=kind)
                for name in model_names]
    stated = problems[0].train_problem
    detail(f"noise assumed: {stated.sigma_position:g} m per coordinate, "
           f"{stated.sigma_orientation:g} rad per component")
    detail(f"{len(problems)} models on {meas.count} {meas.kind} readings of {meas.source}, "
           f"{kfold}-fold cross-validated")
    selection = select(problems, folds=kfold)
    print_selection(selection, make_console(stderr=json_path == STDIO))
    if json_path:
        write_all([(json_path, strict_dumps(selection.to_dict(), indent=2) + "\n")])
        if json_path != STDIO:
            info(f"wrote {json_path}")
