"""The ``simulate`` command: a thin layer over :mod:`kinmodels.calibration.simulate`.

Every input is read and validated, and every output rendered to text, before the first file
is written; each file is written atomically. Bad input exits with code 2 and writes nothing.
"""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from kinmodels.cli.common import KinmodelsCLIError, detail, guard, info, registry_of
from kinmodels.cli.files import checked_outputs, read_configurations, write_all
from kinmodels.cli.inputs import (
    POSE_HELP,
    nominal_of,
    parse_markers,
    parse_payload,
    parse_pose,
    parse_quantity,
    per_joint,
)
from kinmodels.cli.options import (
    ANGLE,
    LENGTH,
    STDIO,
    kind_option,
    marker_option,
    noise_options,
    warn,
)
from kinmodels.errors import ParameterError
from kinmodels.io.measurements import ANGLE_UNITS, LENGTH_UNITS

__all__ = ["simulate_cmd"]

#: The models whose true parameters are written when no ``--model`` is given, in order: dh,
#: and where dh cannot express the robot (axes nearly parallel, whose common normal runs off
#: to a huge ``d``), Hayati's parallel-axis parameters and the product of exponentials.
DEFAULT_MODELS = ("dh",)
FALLBACK_MODELS = ("hayati", "poe")


@click.command("simulate")
@click.option("--robot", help="A catalogue robot (see `kinmodels robots`).")
@click.option("--chain", "chain_file", type=click.Path(dir_okay=False), help="A chain file.")
@click.option("--urdf", type=click.Path(dir_okay=False), help="A URDF (with --tip).")
@click.option("--tip", help="The URDF frame ending the chain.")
@click.option("--base", help="The URDF frame starting the chain (default its root); a frame off "
                             "the tip's path walks the joints between them backwards.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, allow_dash=True),
              help="Measurement file to write (.csv or .json); the truth is written beside it "
                   "as STEM.truth.json (chain) and STEM.truth-params.json. '-' writes CSV to "
                   "standard output, and no truth.")
@click.option("--count", type=click.IntRange(1), default=100, show_default=True,
              help="Identification configurations (drawn within the joint limits).")
@click.option("--configurations", "configurations_file",
              type=click.Path(dir_okay=False, allow_dash=True),
              help="CSV of identification configurations (header q1..qn, as `kinmodels plan` "
                   "writes; '-' reads standard input), instead of --count random ones; same "
                   "seed, same true robot.")
@click.option("--test-count", type=click.IntRange(0), default=0, show_default=True,
              help="Held-out configurations (set column 'test').")
@kind_option(help="What is measured: the marker's pose or point, or its contacts with "
                  "planes of unknown pose.")
@click.option("--planes", type=click.IntRange(1, 1000), default=3, show_default=True,
              help="Planes touched (--kind plane).")
@click.option("--measure", "components", help="The coordinates measured, some of x,y,z (and "
                                              "orientation for poses): x,y for a camera "
                                              "seeing a plane.")
@click.option("--frame", "frame_text", metavar="POSE",
              help="The true pose of the robot's base in the instrument's frame, " + POSE_HELP)
@click.option("--length-error", type=LENGTH, default="1mm", show_default=True,
              help="Size of each line shift, prismatic offset and the tool shift.")
@click.option("--angle-error", type=ANGLE, default="0.1deg", show_default=True,
              help="Size of each axis tilt, revolute offset and the tool turn.")
@noise_options(assumed=False)
@marker_option("A marker's pose in the tool frame (repeatable; default one at the tool).")
@click.option("--model", "models", multiple=True,
              help="Write the true parameters of this model (repeatable; default dh).")
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True)
@click.option("--payload", help="Payload of the training readings: MASS,x,y,z (kg; centre of "
                                "mass in the tool frame, m or [mm]).")
@click.option("--test-payload", help="Payload of the held-out readings (default --payload).")
@click.option("--compliance", help="Joint compliance, rad/(N m): one value or one per joint "
                                   "(torques from the robot's URDF).")
@click.option("--backlash", help="Backlash width per joint (one or one per joint; 0.01deg).")
@click.option("--temperature", help="LOW,HIGH: temperatures drawn per reading (degC).")
@click.option("--expansion", default="0", show_default=True,
              help="Thermal expansion coefficient (1/K) of every length.")
@click.pass_context
@guard
def simulate_cmd(ctx, robot, chain_file, urdf, tip, base, output, count, configurations_file,
                 test_count, kind, planes, components, frame_text,
                 length_error, angle_error, position_noise, orientation_noise, markers, models,
                 seed, payload, test_payload, compliance, backlash, temperature,
                 expansion) -> None:
    """Simulate a calibration job: a true robot near the nominal one, and noisy readings."""
    from kinmodels.calibration.nominal import drawing_limits
    from kinmodels.calibration.simulate import simulate
    from kinmodels.io.chain_io import chain_to_json
    from kinmodels.io.measurements import measurements_text

    out = Path(output)
    stem = out.with_suffix("")
    to_stdout = output == STDIO
    checked_outputs({"--chain": chain_file, "--urdf": urdf, "--configurations":
                     configurations_file},
                    {"-o": output} if to_stdout else
                    {"-o": output, "the truth": f"{stem}.truth.json",
                     "the true parameters": f"{stem}.truth-params.json"})
    reg = registry_of(ctx)
    nominal = nominal_of(reg, dict(robot=robot, chain_file=chain_file, urdf=urdf, tip=tip,
                                   base=base))
    chain = nominal.chain
    configurations = (None if configurations_file is None
                      else read_configurations(configurations_file, chain.n))
    limits, limits_source = drawing_limits(nominal)
    marker_map = parse_markers(markers)
    if kind != "pose" and any(len(v) == 6 for v in marker_map.values()):
        raise KinmodelsCLIError(f"--marker: a marker's rotation is measured by pose readings "
                                f"only, not by --kind {kind}: give ID=x,y,z")
    if kind != "plane" and ctx.get_parameter_source("planes").name != "DEFAULT":
        raise KinmodelsCLIError(f"--planes: the planes of --kind plane, not of --kind {kind}")
    if not to_stdout and Path(output).suffix.lower() not in (".csv", ".json"):
        raise KinmodelsCLIError(f"-o: {output!r} must end in .csv or .json (the readings' "
                                "format)")
    if orientation_noise is None:  # what calibrate assumes when it is not stated
        orientation_noise = position_noise / chain.characteristic_length()
    sizes = dict(length_error=length_error, angle_error=angle_error,
                 position_noise=position_noise, orientation_noise=orientation_noise)
    detail(f"noise drawn: {position_noise:g} m per coordinate, {orientation_noise:g} rad per "
           f"component (L = {chain.characteristic_length():g} m)")
    n = chain.n
    errors = dict(payload=parse_payload(payload, "--payload"),
                  test_payload=parse_payload(test_payload, "--test-payload"),
                  compliance=per_joint(compliance, "--compliance", {}, n),
                  backlash=per_joint(backlash, "--backlash", ANGLE_UNITS | LENGTH_UNITS, n),
                  expansion=parse_quantity(expansion, {}, "--expansion"))
    if temperature is not None:
        span = per_joint(temperature, "--temperature", {}, 2)
        if span[0] > span[1]:
            raise KinmodelsCLIError(f"--temperature: expected LOW,HIGH with LOW <= HIGH, got "
                                    f"{temperature!r}")
        errors["temperature"] = (float(span[0]), float(span[1]))
    if errors["compliance"] is not None:
        if base is not None:
            raise KinmodelsCLIError("--compliance: joint torques come from a chain from the "
                                    "URDF's root, not from --base")
        errors["torques"] = nominal.torques
        if errors["torques"] is None:
            read = sorted(name for name, r in reg.robots.items()
                          if getattr(r, "urdf", None) is not None)
            why = nominal.torques_missing or "no inertias"
            raise KinmodelsCLIError(f"--compliance needs joint torques from the robot's "
                                    f"inertias, and {why}: give a robot read from a URDF "
                                    f"({', '.join(read) or 'none registered'}) or --urdf FILE "
                                    "--tip FRAME")
    measured = None if components is None else [c.strip() for c in components.split(",")]
    try:
        sim = simulate(chain, count=count, test_count=test_count, kind=kind,
                       markers=marker_map, seed=seed, limits=limits,
                       configurations=configurations, frame=parse_pose(frame_text, "--frame"),
                       components=measured, planes=planes, **sizes, **errors)
    except ParameterError as exc:  # the library's bound, named as the option that set it
        if exc.parameter not in ("count", "test_count"):
            raise
        reason = str(exc).removeprefix(f"parameter {exc.parameter!r}: ")
        raise KinmodelsCLIError(f"--{exc.parameter.replace('_', '-')}: {reason}") from None
    truth = {"schema": "kinmodels.simulation_truth", "schema_version": 1, "seed": seed,
             "sizes_si": sizes, "joint_offsets": sim.joint_offsets.tolist(),
             "markers": {k: v.tolist() for k, v in sim.markers.items()},
             "joint_limits": limits.tolist(), "joint_limits_source": limits_source, "models": {},
             "nongeometric_si": {k: np.asarray(v).tolist()
                                 for k, v in (sim.nongeometric or {}).items()},
             "frame": sim.frame.tolist(),
             "planes": {k: {"normal": n.tolist(), "offset": d}
                        for k, (n, d) in (sim.planes or {}).items()}}
    truth["models"], missing = _true_parameters(reg, models, sim, chain)
    if missing:
        truth["models_not_written"] = missing
    outputs = [(str(out), measurements_text(sim.measurements, out))]
    if not to_stdout:
        outputs += [(f"{stem}.truth.json", chain_to_json(sim.true_chain) + "\n"),
                    (f"{stem}.truth-params.json", json.dumps(truth, indent=2) + "\n")]
    write_all(outputs)
    shown = "standard input" if configurations_file == STDIO else configurations_file
    where = (f"of {shown}" if configurations_file else
             f"within the joint limits of {limits_source}")
    truth_text = ("no truth written (it needs -o FILE)" if to_stdout else
                  f"truth in {stem}.truth.json and {stem}.truth-params.json")
    info(f"wrote {sim.measurements.count} readings to {'standard output' if to_stdout else out}"
         f" (configurations {where}); {truth_text}", stderr=to_stdout)


def _true_parameters(reg, models, sim, chain) -> tuple[dict, dict]:
    """The true and nominal parameters by model (``--model``'s, or :data:`DEFAULT_MODELS`
    falling back to :data:`FALLBACK_MODELS` where they cannot express the robot), and by
    model the reason it could not. Raises when no model asked for can be written."""
    from kinmodels.errors import KinmodelsError
    from kinmodels.model.convert import structure_text

    written, missing = {}, {}
    for name in models or DEFAULT_MODELS + FALLBACK_MODELS:
        if not models and written:  # the default needs one model that expresses the robot
            break
        model = reg.model(name)
        try:
            structure = model.structure_for(sim.true_chain)
            names = model.parameter_names(structure)
            true = dict(zip(names, model.from_screw(sim.true_chain).tolist()))
            nominal = dict(zip(names, model.from_screw(chain).tolist()))
            errors = model.error_parameters(structure, sim.nongeometric or {})
        except KinmodelsError as exc:
            missing[name] = str(exc)
            continue
        written[name] = {"structure": structure_text(structure),
                         "parameters": true | errors, "nominal_parameters": nominal}
    if not written:
        raise KinmodelsCLIError("--model: no true parameters can be written, as "
                                + "; ".join(f"{k}: {v}" for k, v in missing.items())
                                + " (give a --model that can express this robot: "
                                  f"{', '.join(FALLBACK_MODELS)} take nearly parallel axes)")
    for name, why in missing.items():
        warn(f"the true parameters of {name} are not written: {why}"
             + ("" if models else f"; wrote those of {', '.join(written)} instead"))
    return written, missing
