"""``kinmodels plan``: choose measurement configurations that maximise an observability index
(:func:`kinmodels.calibration.planning.plan_configurations`) and write them as a CSV of joint
readings
(header ``q1 ... qn``, radians or metres), the configuration columns of a measurement file."""

from __future__ import annotations

import csv
import io

import click
import numpy as np
from rich.table import Table

from kinmodels.calibration.observability import INDEX_NAMES
from kinmodels.cli.common import (
    KinmodelsCLIError,
    chain_of,
    detail,
    guard,
    make_console,
    registry_of,
)
from kinmodels.cli.files import checked_outputs, write_all
from kinmodels.cli.inputs import parse_markers
from kinmodels.cli.options import STDIO, kind_option, marker_option, noise_options, warn


def configurations_csv(q: np.ndarray) -> str:
    """``q`` ``(k, n)`` as CSV with the header ``q1 ... qn`` and round-trip numbers."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([f"q{i + 1}" for i in range(q.shape[1])])
    writer.writerows([[repr(float(v)) for v in row] for row in q])
    return out.getvalue()


def _marker(entries: tuple[str, ...], kind: str) -> np.ndarray | None:
    """The one ``--marker`` of a plan as a ``(4, 4)`` pose in the tool frame (``None`` for
    none). Its former spelling, bare ``x,y,z`` in metres, is read with a warning."""
    from kinmodels.kinematics.screw import pose_from_vector

    if not entries:
        return None
    if len(entries) > 1:
        raise KinmodelsCLIError(f"--marker: a plan measures one marker, got {len(entries)}")
    text = entries[0]
    if "=" not in text:
        warn(f"--marker {text}: a bare x,y,z is deprecated and goes in the next release: use "
             f"--marker 1={text}")
        text = f"1={text}"
    (values,) = parse_markers([text]).values()
    if kind == "point" and values.size == 6:
        raise KinmodelsCLIError("--marker: a marker's rotation is measured by pose readings "
                                "only, not by --kind point: give ID=x,y,z")
    return pose_from_vector(np.concatenate([values, np.zeros(6 - values.size)]))


def _std_text(value: float, unit: str) -> str:
    if not np.isfinite(value):
        return "unidentifiable"
    return f"{value * 1e3:.4g} mm" if unit == "m" else (
        f"{np.degrees(value):.4g} deg" if unit == "rad" else f"{value:.4g}")


@click.command("plan")
@click.argument("model_name", metavar="MODEL")
@click.option("--robot", help="A catalogue robot (see `kinmodels robots`).")
@click.option("--chain", "chain_file", type=click.Path(dir_okay=False),
              help="A chain file (JSON) instead of a catalogue robot.")
@click.option("--urdf", "urdf_file", type=click.Path(dir_okay=False),
              help="A URDF instead (with --tip); its joint limits bound the candidates.")
@click.option("--tip", help="The URDF frame ending the chain.")
@click.option("-k", "--count", "count", type=click.IntRange(1), required=True,
              help="Number of configurations to choose.")
@click.option("--candidates", type=click.IntRange(1), default=500, show_default=True,
              help="Candidate configurations drawn uniformly within the joint limits.")
@click.option("--index", type=click.Choice(INDEX_NAMES), default="O1", show_default=True,
              help="Observability index to maximise (O1 Borm-Menq, O2 Driels-Pathre, O3 "
                   "Nahvi, O4 Nahvi-Hollerbach, O5 Sun-Hollerbach; D, A, E optimal design).")
@kind_option(kinds=("pose", "point"), alias=("--measurement", {"pose": "pose",
                                                                "position": "point"}),
             help="What is measured: the full pose of the marker, or its point.")
@marker_option("The marker measured, in the tool frame (default the tool origin).")
@noise_options(assumed=True, aliases=(None, "--rotation-noise"))
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True)
@click.option("-o", "--output", type=click.Path(dir_okay=False, allow_dash=True),
              required=True, help="CSV of the chosen configurations (header q1..qn), written "
                                  "atomically; '-' is standard output (the tables go to "
                                  "standard error).")
@click.pass_context
@guard
def plan_cmd(ctx, model_name, robot, chain_file, urdf_file, tip, count, candidates, index,
             kind, markers, position_noise, orientation_noise, seed, output) -> None:
    """Choose K measurement configurations for MODEL that maximise an observability index
    (greedy start, then exchanges); print the index and the predicted parameter standard
    deviations for K random candidates (before) and for the chosen ones (after)."""
    from kinmodels.calibration.nominal import drawing_limits
    from kinmodels.calibration.planning import (
        candidate_configurations,
        memory_shortfall,
        plan_configurations,
        plan_memory,
    )
    from kinmodels.robots import resolve_nominal

    checked_outputs({"--chain": chain_file, "--urdf": urdf_file}, {"-o": output})
    marker = _marker(markers, kind)
    for option, value in (("--position-noise", position_noise),
                          ("--orientation-noise", orientation_noise)):
        if value is not None and not value > 0:
            raise KinmodelsCLIError(f"{option}: must be positive, got {value:g}")
    registry = registry_of(ctx)
    model = registry.model(model_name)
    if urdf_file is not None:
        if robot is not None or chain_file is not None or tip is None:
            raise KinmodelsCLIError("--urdf FILE needs --tip FRAME, and no --robot or --chain")
        nominal = resolve_nominal(urdf=urdf_file, tip=tip)
    else:
        chain = chain_of(ctx, robot, chain_file)
        nominal = resolve_nominal(registry.robot(robot)) if robot is not None else \
            resolve_nominal(chain=chain)
    chain = nominal.chain
    if marker is not None:
        chain = chain.with_tool(np.asarray(chain.tool) @ marker)
    if orientation_noise is None:  # as calibrate assumes: position-noise / L
        orientation_noise = position_noise / chain.characteristic_length()
    if position_noise > chain.characteristic_length() or orientation_noise > np.pi:
        raise KinmodelsCLIError(  # calibrate's bounds: no noise larger than the robot
            f"--position-noise {position_noise:g} m and --orientation-noise "
            f"{orientation_noise:g} rad: a noise beyond the robot's size "
            f"({chain.characteristic_length():.3g} m) or half a turn is no measurement; "
            "a unit mistake? (bare numbers are metres and radians)")
    detail(f"noise assumed: {position_noise:g} m per coordinate, {orientation_noise:g} rad per "
           f"component (L = {chain.characteristic_length():g} m)")
    structure = model.structure_for(chain)
    short = memory_shortfall(plan_memory(candidates, len(model.parameter_names(structure)),
                                         6 if kind == "pose" else 3))
    if short:  # before the candidates are drawn
        raise KinmodelsCLIError(f"--candidates {candidates}: a plan of {candidates} candidates "
                                f"{short}")
    params = model.from_screw(chain)
    limits, source = drawing_limits(nominal)
    cand = candidate_configurations(limits, candidates, np.random.default_rng(seed))
    plan = plan_configurations(model, params, structure, cand, count, index=index,
                               measurement="pose" if kind == "pose" else "position",
                               position_sigma=position_noise,
                               rotation_sigma=orientation_noise, seed=seed)
    write_all([(output, configurations_csv(plan.configurations))])

    con = make_console(stderr=output == STDIO)
    con.print(f"{model_name} on {robot or chain_file or urdf_file}: {count} of {candidates} "
              "candidates "
              f"within the joint limits of {source}; {kind} readings")
    table = Table(title="observability (columns scaled by their RMS over the candidates)")
    for col in ("index", f"random {count}", "greedy", "exchange"):
        table.add_column(col, justify="right")
    for name in INDEX_NAMES:
        mark = " *" if name == index else ""
        table.add_row(name + mark, *(f"{d[name]:.4g}" for d in (plan.before, plan.greedy,
                                                                plan.after)))
    con.print(table)
    units = dict(zip(model.parameter_names(structure), model.parameter_units(structure)))
    stds = Table(title=f"predicted standard deviations ({position_noise:g} m, "
                       f"{orientation_noise:g} rad noise)")
    for col in ("parameter", "before", "after"):
        stds.add_column(col, justify="right")
    for name, b, a in zip(plan.parameters, plan.std_before, plan.std_after):
        stds.add_row(name, _std_text(b, units[name]), _std_text(a, units[name]))
    con.print(stds)
    if plan.held:
        con.print(f"held at nominal (not identifiable from the candidates): "
                  f"{', '.join(plan.held)}")
    con.print(f"{index}: {plan.before[index]:.4g} -> {plan.after[index]:.4g} "
              f"({plan.swaps} exchanges after the greedy start); wrote {output}")
