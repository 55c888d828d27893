"""The ``fk`` and ``export`` commands: a model's forward kinematics against a reference, and a
catalogue robot's canonical chain written to a file. Registered on
:func:`kinmodels.cli.main.main`."""

from __future__ import annotations

import json
import re

import click
import numpy as np
from rich.table import Table

from kinmodels.cli.common import (
    CheckFailed,
    KinmodelsCLIError,
    chain_of,
    guard,
    info,
    make_console,
    registry_of,
)
from kinmodels.cli.files import checked_outputs, refuse_to_replace_a_non_chain, write_all
from kinmodels.cli.options import STDIO, json_option
from kinmodels.errors import quoted
from kinmodels.kinematics.chain import SAME_ROBOT_TOLERANCE
from kinmodels.numbers import ascii_float

#: ``fk`` fails (exit 1) when the model's pose differs from the reference by more than this,
#: in position relative to the chain's characteristic length L (and in radians): every
#: conversion is exact up to round-off, about n * 1e-16 L for n joints, so 1e-9 L (the
#: library's "same robot" tolerance) leaves six orders of margin and still catches a misfit.
FK_TOLERANCE = SAME_ROBOT_TOLERANCE

#: Largest joint reading ``fk --q`` takes (rad, or m): 10^4 rad is 1592 turns and 10^4 m no
#: robot's stroke. A model's round-off grows as |q| * 1e-16 per joint and reaches
#: FK_TOLERANCE near 10^6, where a correct model would fail the comparison; this keeps two
#: decades of margin.
MAX_JOINT_READING = 1e4
#: One decimal number as a person types it (no ``inf``/``nan``, underscores or non-ASCII
#: digits, which Python's ``float`` would also take).
_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)


_UNIT = re.compile(r"([a-zµμ]+)$")  # micro sign, mu


def _parse_q(text: str | None, n: int, kinds: str | None = None) -> np.ndarray:
    """``--q`` as ``(n,)`` readings in SI: decimal numbers separated by commas or spaces, each
    with an optional unit (an angle unit on a revolute joint of ``kinds``, a length unit on a
    prismatic one: ``90deg``, ``200mm``) and at most :data:`MAX_JOINT_READING` in magnitude;
    zeros when not given."""
    from kinmodels.io.measurements import ANGLE_UNITS, LENGTH_UNITS

    if text is None:
        return np.zeros(n)
    shown = quoted(text)
    tokens = text.replace(",", " ").split()
    units = [m.group(1) if (m := _UNIT.search(t)) and not _NON_FINITE.fullmatch(t) else None
             for t in tokens]
    numbers = [t[:-len(u)] if u else t for t, u in zip(tokens, units)]
    bad = next((t for t in numbers if not _DECIMAL.fullmatch(t)), None)
    if bad is not None and _NON_FINITE.fullmatch(bad):
        raise KinmodelsCLIError(f"--q: joint readings must be finite, got {shown}")
    if bad is not None:
        raise KinmodelsCLIError(f"--q: expected {n} numbers separated by commas, got "
                                f"{quoted(bad, 20)} in {shown}")
    if len(tokens) != n:
        raise KinmodelsCLIError(f"--q: the chain has {n} joints, got {len(tokens)} values")
    factors = []
    for j, unit in enumerate(units):
        kind = kinds[j] if kinds else None
        table = ANGLE_UNITS if kind == "R" else LENGTH_UNITS if kind == "P" else \
            ANGLE_UNITS | LENGTH_UNITS
        if unit is not None and unit not in table:
            what = {"R": "revolute: an angle", "P": "prismatic: a length"}.get(kind, "")
            raise KinmodelsCLIError(f"--q: unknown unit {unit!r} on joint {j + 1} ({what} "
                                    f"takes {', '.join(table)})")
        factors.append(table[unit] if unit else 1.0)
    values = np.array([ascii_float(t) * f for t, f in zip(numbers, factors)])
    if not np.all(np.abs(values) <= MAX_JOINT_READING):
        raise KinmodelsCLIError(f"--q: joint readings must be at most {MAX_JOINT_READING:g} "
                                f"(rad or m) in magnitude, got {shown}")
    return values


@click.command("fk")
@click.argument("model_name", metavar="MODEL")
@click.option("--robot", help="A catalogue robot (see `kinmodels robots`).")
@click.option("--chain", "chain_file", type=click.Path(dir_okay=False),
              help="A chain file (JSON) instead of a catalogue robot.")
@click.option("--q", "q_text", help="Joint readings, comma separated, each with an optional "
                                    "unit (90deg, 200mm; bare in rad or m); default zero.")
@json_option("Write the pose and its difference from the reference as JSON instead of a "
             "table.")
@click.pass_context
@guard
def fk_cmd(ctx, model_name, robot, chain_file, q_text, json_path) -> None:
    """Forward kinematics of MODEL for a robot, and its difference from a reference (the
    robot's own source, else Pinocchio on the chain). Exit 1 if the difference is beyond
    1e-9 of the chain's length scale (1e-9 rad in rotation)."""
    from kinmodels.io.pinocchio_bridge import pinocchio_forward
    from kinmodels.kinematics.screw import pose_error

    model = registry_of(ctx).model(model_name)
    chain = chain_of(ctx, robot, chain_file)
    q = _parse_q(q_text, chain.n, "".join(j.kind for j in chain.joints))
    structure = model.structure_for(chain)
    params = model.from_screw(chain)
    pose = model.forward(params, q, structure)
    entry = registry_of(ctx).robot(robot) if robot else None
    if entry is not None and entry.reference is not None:
        ref, against = entry.reference_poses(q), entry.reference_label
    else:
        ref, against = pinocchio_forward(chain, q), "Pinocchio"
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        dp, dr = (float(v) for v in pose_error(pose, ref))
    if not (np.isfinite(dp) and np.isfinite(dr)):  # poses too large to compare in floats
        raise CheckFailed(f"{model_name}: the difference from {against} overflows "
                          f"(position {dp} m, rotation {dr} rad)")
    position_tol = FK_TOLERANCE * chain.characteristic_length()
    within = dp <= position_tol and dr <= FK_TOLERANCE
    if json_path is not None:
        checked_outputs({"--chain": chain_file}, {"--json": json_path})
        write_all([(json_path, json.dumps({"model": model_name, "structure": str(structure),
                               "q": q.tolist(), "pose": pose.tolist(), "reference": against,
                               "reference_pose": ref.tolist(), "position_error_m": dp,
                               "rotation_error_rad": dr, "position_tolerance_m": position_tol,
                               "rotation_tolerance_rad": FK_TOLERANCE,
                               "within_tolerance": within}, indent=2, allow_nan=False)
                    + "\n")])
        if json_path != STDIO:
            info(f"wrote {json_path}")
    else:
        table = Table(title=f"{model_name}: tool pose at q = {np.array2string(q, precision=4)}")
        for c in range(4):
            table.add_column(f"col {c}", justify="right")
        for row in pose:
            table.add_row(*[f"{v: .9f}" for v in row])
        con = make_console()
        con.print(table)
        con.print(f"{len(params)} parameters ({structure}); difference from {against}: "
                  f"position {dp:.3e} m, rotation {dr:.3e} rad")
    if not within:
        raise CheckFailed(f"{model_name}: the difference from {against} (position {dp:.3e} m, "
                          f"rotation {dr:.3e} rad) is beyond the tolerance "
                          f"({position_tol:.3e} m, {FK_TOLERANCE:.0e} rad)")


@click.command("export")
@click.argument("robot")
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="Chain file to write (JSON, written atomically).")
@click.pass_context
@guard
def export_cmd(ctx, robot: str, output: str) -> None:
    """Write a catalogue robot's canonical chain to a JSON file ('-': standard output), with
    the joint limits its source states (and a URDF's effort and velocity). An existing chain
    file is replaced (atomically); any other existing file is left alone, exit 2."""
    from kinmodels.io.chain_io import chain_to_json, save_chain
    from kinmodels.io.joint_limits import with_names_and_limits

    entry = registry_of(ctx).robot(robot)
    chain = entry.chain()
    ratings = None
    if entry.urdf is not None:
        from kinmodels.io.urdf_frames import urdf_ratings

        ratings = urdf_ratings(entry.urdf_path().read_text(encoding="utf-8"), chain.names)
    chain = with_names_and_limits(chain, chain.names, entry.joint_limits(), ratings)
    if output == STDIO:  # `-o -`: the chain on standard output
        click.echo(chain_to_json(chain), nl=False)
        return
    try:
        refuse_to_replace_a_non_chain(output, "-o")
        save_chain(chain, output)
    except OSError as exc:
        raise KinmodelsCLIError(f"{output}: cannot write: {exc.strerror or exc}") from None
    info(f"wrote {output}")
