"""The ``simulate`` command: a thin layer over :mod:`kinmodels.calibration.simulate`.

Every input is read and validated, and every output rendered to text, before the first file
is written; each file is written atomically. Bad input exits with code 2 and writes nothing.
"""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from kinmodels.cli.common import KinmodelsCLIError, guard, registry_of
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
    per_joint,
    read_configurations,
    write_all,
)
from kinmodels.io.measurements import ANGLE_UNITS, LENGTH_UNITS

__all__ = ["simulate_cmd"]


@click.command("simulate")
@click.option("--robot", help="A catalogue robot (see `kinmodels robots`).")
@click.option("--chain", "chain_file", type=click.Path(dir_okay=False), help="A chain file.")
@click.option("--urdf", type=click.Path(dir_okay=False), help="A URDF (with --tip).")
@click.option("--tip", help="The URDF frame ending the chain.")
@click.option("--base", help="The URDF frame starting the chain (default its root); a frame off "
                             "the tip's path walks the joints between them backwards.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Measurement file to write (.csv or .json); the truth is written beside it "
                   "as STEM.truth.json (chain) and STEM.truth-params.json.")
@click.option("--count", type=click.IntRange(1), default=100, show_default=True,
              help="Identification configurations (drawn within the joint limits).")
@click.option("--configurations", "configurations_file", type=click.Path(dir_okay=False),
              help="CSV of identification configurations (header q1..qn, as `kinmodels plan` "
                   "writes), instead of --count random ones; same seed, same true robot.")
@click.option("--test-count", type=click.IntRange(0), default=0, show_default=True,
              help="Held-out configurations (set column 'test').")
@click.option("--kind", type=click.Choice(["pose", "point", "plane"]), default="pose",
              show_default=True, help="What is measured: the marker's pose or point, or its "
                                      "contacts with planes of unknown pose.")
@click.option("--planes", type=click.IntRange(1, 1000), default=3, show_default=True,
              help="Planes touched (--kind plane).")
@click.option("--measure", "components", help="The coordinates measured, some of x,y,z (and "
                                              "orientation for poses): x,y for a camera "
                                              "seeing a plane.")
@click.option("--frame", "frame_text", metavar="POSE",
              help="The true pose of the robot's base in the instrument's frame, " + POSE_HELP)
@click.option("--length-error", default="1mm", show_default=True,
              help="Size of each line shift, prismatic offset and the tool shift.")
@click.option("--angle-error", default="0.1deg", show_default=True,
              help="Size of each axis tilt, revolute offset and the tool turn.")
@click.option("--position-noise", default="0.05mm", show_default=True)
@click.option("--orientation-noise", default="0", show_default=True)
@click.option("--marker", "markers", multiple=True, metavar="ID=x,y,z[,rx,ry,rz]",
              help="A marker's pose in the tool frame: an offset and optionally a rotation "
                   "vector (repeatable; default one at the tool).")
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
    from kinmodels.model.convert import structure_text

    out = Path(output)
    stem = out.with_suffix("")
    checked_outputs({"--chain": chain_file, "--urdf": urdf, "--configurations":
                     configurations_file},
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
    if Path(output).suffix.lower() not in (".csv", ".json"):
        raise KinmodelsCLIError(f"-o: {output!r} must end in .csv or .json (the readings' "
                                "format)")
    sizes = dict(length_error=length_of(length_error, "--length-error"),
                 angle_error=angle_of(angle_error, "--angle-error"),
                 position_noise=length_of(position_noise, "--position-noise"),
                 orientation_noise=angle_of(orientation_noise, "--orientation-noise"))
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
            raise KinmodelsCLIError("--compliance needs joint torques: a catalogue robot or "
                                    "--urdf (its inertias)")
    measured = None if components is None else [c.strip() for c in components.split(",")]
    sim = simulate(chain, count=count, test_count=test_count, kind=kind, markers=marker_map,
                   seed=seed, limits=limits, configurations=configurations,
                   frame=parse_pose(frame_text, "--frame"), components=measured,
                   planes=planes, **sizes, **errors)
    truth = {"schema": "kinmodels.simulation_truth", "schema_version": 1, "seed": seed,
             "sizes_si": sizes, "joint_offsets": sim.joint_offsets.tolist(),
             "markers": {k: v.tolist() for k, v in sim.markers.items()},
             "joint_limits": limits.tolist(), "joint_limits_source": limits_source, "models": {},
             "nongeometric_si": {k: np.asarray(v).tolist()
                                 for k, v in (sim.nongeometric or {}).items()},
             "frame": sim.frame.tolist(),
             "planes": {k: {"normal": n.tolist(), "offset": d}
                        for k, (n, d) in (sim.planes or {}).items()}}
    for name in models or ("dh",):
        model = reg.model(name)
        structure = model.structure_for(sim.true_chain)
        truth["models"][name] = {
            "structure": structure_text(structure),
            "parameters": dict(zip(model.parameter_names(structure),
                                   model.from_screw(sim.true_chain).tolist()))
            | model.error_parameters(structure, sim.nongeometric or {}),
            "nominal_parameters": dict(zip(model.parameter_names(structure),
                                           model.from_screw(chain).tolist()))}
    outputs = [(str(out), measurements_text(sim.measurements, out)),
               (f"{stem}.truth.json", chain_to_json(sim.true_chain) + "\n"),
               (f"{stem}.truth-params.json", json.dumps(truth, indent=2) + "\n")]
    write_all(outputs)
    where = (f"of {configurations_file}" if configurations_file else
             f"within the joint limits of {limits_source}")
    click.echo(f"wrote {sim.measurements.count} readings to {out} (configurations "
               f"{where}); truth in {stem}.truth.json and "
               f"{stem}.truth-params.json")


