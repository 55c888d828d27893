"""What the ``simulate``, ``calibrate``, ``compare`` and ``plan`` commands read from their
options: numbers with units, markers, payloads, the nominal robot (its options' combination:
the robot itself is :func:`kinmodels.robots.resolve_nominal`'s), and the check that no output
would overwrite an input or another output.

Every reader raises :class:`~kinmodels.cli.common.KinmodelsCLIError` (exit 2) naming the option.
``structure_from_names`` is :func:`kinmodels.calibration.nominal.structure_from_names`.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import click
import numpy as np

from kinmodels.calibration.nominal import structure_from_names
from kinmodels.cli.common import KinmodelsCLIError, registry_of
from kinmodels.io.measurements import ANGLE_UNITS, LENGTH_UNITS
from kinmodels.numbers import ascii_float

__all__ = ["parse_quantity", "length_of", "angle_of", "finite_option", "has_units", "POSE_HELP",
           "parse_pose", "parse_markers", "parse_payload", "per_joint", "nominal_of",
           "stated_joint_limits", "structure_from_names", "read_configurations",
           "checked_outputs", "write_all"]

_QUANTITY = re.compile(r"^\s*([-+0-9.eE]+)\s*([a-z]*)\s*$")


def parse_quantity(text: str, units: dict, what: str) -> float:
    """``"0.05mm"``, ``"0.1deg"`` or a bare number (metres, radians) as SI."""
    m = _QUANTITY.match(str(text))
    unit = m.group(2) if m else None
    if m is None or (unit and unit not in units):
        unit_text = f" with an optional unit ({', '.join(units)})" if units else ""
        raise KinmodelsCLIError(f"{what}: expected a finite number{unit_text}, got {text!r}")
    try:
        value = float(m.group(1))
    except ValueError:
        raise KinmodelsCLIError(f"{what}: expected a number, got {text!r}") from None
    if not np.isfinite(value):
        raise KinmodelsCLIError(f"{what}: must be finite, got {text!r}")
    return value * (units[unit] if unit else 1.0)


def length_of(text, what):
    return None if text is None else parse_quantity(text, LENGTH_UNITS, what)


def angle_of(text, what):
    return None if text is None else parse_quantity(text, ANGLE_UNITS, what)


def finite_option(ctx, param, value):
    """Click callback refusing NaN and infinity (``click.FloatRange`` lets NaN through: every
    comparison with it is false)."""
    if value is not None and not np.isfinite(value):
        raise click.BadParameter(f"must be a finite number, got {value!r}")
    return value


def _values_with_units(text: str, units: list[dict], what: str) -> list[float]:
    """Comma-separated quantities, the i-th in ``units[i]``, a bare number in SI (metres,
    radians). Within a group of one kind (the lengths, the angles) either every nonzero value
    carries its unit or none does: ``1.5,-0.8,400mm`` could mean metres or millimetres for
    the bare ones, so it is refused, naming both readings."""
    parts = [v.strip() for v in str(text).split(",")]
    if len(parts) != len(units):
        raise KinmodelsCLIError(f"{what}: expected {len(units)} comma-separated values, got "
                                f"{text!r}")
    out = [parse_quantity(v, u, what) for v, u in zip(parts, units)]
    for group, kind, si in ((LENGTH_UNITS, "length", "metres"), (ANGLE_UNITS, "angle",
                                                                   "radians")):
        idx = [i for i, u in enumerate(units) if u is group]
        with_unit = [parts[i] for i in idx if _QUANTITY.match(parts[i]).group(2)]
        bare = [parts[i] for i in idx if not _QUANTITY.match(parts[i]).group(2)
                and out[i] != 0.0]
        if with_unit and bare:
            unit = _QUANTITY.match(with_unit[0]).group(2)
            raise KinmodelsCLIError(
                f"{what}: the {kind}s {', '.join(bare)} have no unit while "
                f"{', '.join(with_unit)} has one: in {si} or in {unit}? Give every nonzero "
                f"{kind} its unit, or none ({si})")
    return out


def has_units(text: str) -> bool:
    """Whether any comma-separated value of ``text`` carries a unit."""
    return any(m and m.group(2) for m in (_QUANTITY.match(v) for v in str(text).split(",")))


POSE_HELP = ("x,y,z,rx,ry,rz: a translation and a rotation vector (axis times angle); bare "
             "numbers in metres and radians, or a unit on every nonzero length or angle "
             "(1200mm,0,400mm,0,0,90deg)")


def parse_pose(text, what: str):
    """``x,y,z,rx,ry,rz`` (lengths, then a rotation vector; units per value) as ``(4, 4)``;
    ``None`` for ``None``."""
    if text is None:
        return None
    from kinmodels.kinematics.screw import pose_from_vector

    values = _values_with_units(text, [LENGTH_UNITS] * 3 + [ANGLE_UNITS] * 3, what)
    if np.linalg.norm(values[3:]) > 4 * np.pi:
        raise KinmodelsCLIError(f"{what}: a rotation vector of {np.linalg.norm(values[3:]):.3g}"
                                " rad is more than two turns: angles in degrees need a unit "
                                "(90deg)")
    return pose_from_vector(np.array(values))


def parse_markers(entries) -> dict:
    """``ID=x,y,z`` or ``ID=x,y,z,rx,ry,rz`` (a marker's offset in the tool frame and, for
    pose readings, its rotation vector; bare numbers in metres and radians, a unit on every
    nonzero value of a kind, or one length unit for all three offsets as ``ID=x,y,z[mm]``) as
    ``{id: (3,) or (6,)}`` in metres and radians."""
    out = {}
    for entry in entries:
        m = re.match(r"^([^=]+)=([^\[]+)(?:\[(\w+)\])?$", str(entry).strip())
        count = len(m.group(2).split(",")) if m else 0
        unit = m.group(3) if m else None
        if m is None or count not in (3, 6) or (unit and unit not in LENGTH_UNITS):
            raise KinmodelsCLIError(f"--marker: expected ID=x,y,z or ID=x,y,z,rx,ry,rz (metres "
                                    f"and radians, or a unit per value: 50mm, 90deg; or "
                                    f"ID=x,y,z[mm]), got {entry!r}")
        if unit and has_units(",".join(m.group(2).split(",")[:3])):
            raise KinmodelsCLIError(f"--marker {entry!r}: [{unit}] and units on the values: "
                                    f"give one or the other")
        units = [LENGTH_UNITS] * 3 + [ANGLE_UNITS] * (count - 3)
        values = np.array(_values_with_units(m.group(2), units, f"--marker {entry!r}"))
        if unit:
            values[:3] *= LENGTH_UNITS[unit]
        out[m.group(1).strip()] = values
    return out


def parse_payload(text, what: str):
    """``MASS,x,y,z`` (kg; the centre of mass in the tool frame in metres, or ``[mm]`` ...) as
    ``(mass, (3,))``; ``None`` for ``None``."""
    if text is None:
        return None
    m = re.match(r"^([^,]+),(.+)$", text.strip())
    try:
        mass = ascii_float(m.group(1)) if m else np.nan
    except ValueError:
        mass = np.nan
    if not (np.isfinite(mass) and mass >= 0):
        raise KinmodelsCLIError(f"{what}: expected MASS,x,y,z (kg >= 0, then the centre of "
                                f"mass in the tool frame, m or [mm] ...), got {text!r}")
    try:
        com = parse_markers([f"com={m.group(2)}"])["com"]
        if com.size != 3:
            raise KinmodelsCLIError("a centre of mass has three coordinates")
        return mass, com
    except KinmodelsCLIError:
        raise KinmodelsCLIError(f"{what}: expected MASS,x,y,z (the centre of mass three "
                                f"finite numbers, m or [mm] ...), got {text!r}") from None


def per_joint(text, what, units, n):
    """A value for every joint: one ``"0.01deg"`` or ``n`` comma-separated."""
    if text is None:
        return None
    values = [parse_quantity(v, units, what) for v in str(text).split(",")]
    if len(values) not in (1, n):
        raise KinmodelsCLIError(f"{what}: one value or {n} (one per joint), got {text!r}")
    return np.array(values * n if len(values) == 1 else values)


def nominal_of(registry, source: dict):
    """The nominal robot (:func:`kinmodels.robots.resolve_nominal`) of exactly one of the
    options in ``source`` (click's parsed options by name, others ignored): ``robot`` (a name
    in ``registry``), ``chain_file``, ``urdf`` (with ``tip``, and ``base`` for a chain that
    starts elsewhere than the URDF's root)."""
    from kinmodels.robots import resolve_nominal

    robot, chain_file, urdf, tip, base = (source.get(k) for k in ("robot", "chain_file", "urdf",
                                                                  "tip", "base"))

    if sum(x is not None for x in (robot, chain_file, urdf)) != 1:
        raise KinmodelsCLIError("give exactly one of --robot NAME, --chain FILE or --urdf FILE")
    if base is not None and not urdf:
        raise KinmodelsCLIError("--base names a frame of a URDF: give --urdf FILE --tip FRAME")
    if urdf and not tip:
        raise KinmodelsCLIError("--urdf needs --tip FRAME")
    if robot is not None:
        return resolve_nominal(registry.robot(robot))
    if chain_file is not None:
        return resolve_nominal(chain=chain_file)
    return resolve_nominal(urdf=urdf, tip=tip, base=base)


def stated_joint_limits(ctx, robot, chain, urdf_file=None) -> tuple[np.ndarray, str]:
    """Limits ``(n, 2)`` of the chain's joints as the nominal robot's source states them
    (:func:`kinmodels.robots.stated_limits`; ``robot`` a name in the session's registry), a
    row of NaN where it states none; and that source in words."""
    from kinmodels.robots import stated_limits

    entry = registry_of(ctx).robot(robot) if robot is not None and urdf_file is None else None
    return stated_limits(chain, entry, urdf_file)


def read_configurations(path, n: int) -> np.ndarray:
    """Joint readings ``(k, n)`` from a CSV whose header names ``q1 ... qn`` (what ``kinmodels
    plan`` writes; radians or metres; other columns ignored, so a measurement file serves too).
    Raises :class:`~kinmodels.errors.MeasurementFileError` naming the file, line and column."""
    import csv
    import io

    from kinmodels.errors import MeasurementFileError

    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise MeasurementFileError(f"cannot read: {getattr(exc, 'strerror', None) or exc}",
                                   file=str(path)) from None
    rows = [(ln, cells) for ln, cells in enumerate(csv.reader(io.StringIO(text)), start=1)
            if any(c.strip() for c in cells) and not cells[0].lstrip().startswith("#")]
    if not rows:
        raise MeasurementFileError("empty file: expected a header q1 ... qn", file=str(path))
    (header_line, header), rows = rows[0], rows[1:]
    names = [c.strip() for c in header]
    wanted = [f"q{i}" for i in range(1, n + 1)]
    missing = [w for w in wanted if w not in names]
    if missing:
        raise MeasurementFileError(f"the robot has {n} joints: no column {', '.join(missing)} "
                                   f"(header {names})", file=str(path), line=header_line)
    if not rows:
        raise MeasurementFileError("no configurations after the header", file=str(path),
                                   line=header_line)
    cols = [names.index(w) for w in wanted]
    out = np.empty((len(rows), n))
    for r, (line, cells) in enumerate(rows):
        if len(cells) != len(names):
            raise MeasurementFileError(f"{len(cells)} cells, the header has {len(names)}",
                                       file=str(path), line=line)
        for j, c in enumerate(cols):
            try:
                out[r, j] = ascii_float(cells[c])
            except ValueError:
                out[r, j] = np.nan
            if not np.isfinite(out[r, j]):
                raise MeasurementFileError(f"expected a finite number, got {cells[c]!r}",
                                           file=str(path), line=line, column=c + 1,
                                           column_name=names[c])
    return out


def _same_file(a: str, b: str) -> bool:
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        pass
    return Path(a).resolve() == Path(b).resolve()


def checked_outputs(inputs: dict, outputs: dict) -> None:
    """Refuse, before anything runs, an output path (``{option: path}``; None skipped) that
    cannot be written, is one of the ``inputs`` (``{option: path}``) or another output
    (writing it would lose the input, or one result would replace another), and a
    ``--validate`` file that is the ``--measurements`` file."""
    from kinmodels.io.chain_io import unwritable_reason

    ins = [(k, str(v)) for k, v in inputs.items() if v is not None]
    outs = [(k, str(v)) for k, v in outputs.items() if v is not None]
    for name, path in outs:  # before the run: nothing written, nothing lost after it
        reason = unwritable_reason(path)
        if reason:
            raise KinmodelsCLIError(f"{name} {path!r}: {reason}")
    if "--validate" in inputs and inputs["--validate"] is not None and \
            inputs.get("--measurements") is not None and \
            _same_file(str(inputs["--validate"]), str(inputs["--measurements"])):
        raise KinmodelsCLIError("--validate is the --measurements file: its readings would be "
                                "held out and fitted at once; give readings not used in the fit")
    for i, (name, path) in enumerate(outs):
        for other, ipath in ins:
            if _same_file(path, ipath):
                raise KinmodelsCLIError(f"{name} {path!r} is also the input {other}: it would "
                                        "be overwritten; choose another output path")
        for other, opath in outs[:i]:
            if _same_file(path, opath):
                raise KinmodelsCLIError(f"{name} and {other} are the same file {path!r}; "
                                        "give each output its own path")


def write_all(outputs: list[tuple[str, str]]) -> None:
    """Write each ``(path, text)`` atomically."""
    from kinmodels.io.chain_io import write_atomic

    for path, text in outputs:
        write_atomic(path, text)
