"""What the ``simulate``, ``calibrate``, ``compare`` and ``plan`` commands read from their
options: numbers with units, markers, payloads, the nominal robot (its options' combination:
the robot itself is :func:`kinmodels.robots.resolve_nominal`'s). Files in and out are
:mod:`kinmodels.cli.files`'.

Every reader raises :class:`~kinmodels.cli.common.KinmodelsCLIError` (exit 2) naming the option.
``structure_from_names`` is :func:`kinmodels.calibration.nominal.structure_from_names`, and
a table whose base and tool entries are omitted, or whose names fit no structure (then named).
"""

from __future__ import annotations

import re

import click
import numpy as np

from kinmodels.calibration.nominal import structure_from_names as _exact_structure
from kinmodels.cli.common import KinmodelsCLIError, registry_of
from kinmodels.io.measurement_table import PHYSICAL_LIMIT
from kinmodels.io.measurements import ANGLE_UNITS, LENGTH_UNITS
from kinmodels.numbers import ascii_float

__all__ = ["parse_quantity", "length_of", "angle_of", "finite_option", "has_units", "POSE_HELP",
           "parse_pose", "parse_markers", "parse_priors", "prior_units", "check_prior_units",
           "check_link_name", "parse_payload", "per_joint", "nominal_of", "stated_joint_limits",
           "structure_from_names"]

#: A number and its unit, as ``0.05mm``, ``0.05 mm`` or ``0.05[mm]`` (the brackets of column
#: names and ``--marker ID=x,y,z[mm]``); micro as the micro sign or the Greek mu.
_QUANTITY = re.compile(r"^\s*([-+0-9.eE]+)\s*(?:\[\s*([a-zµμ]+)\s*\]|([a-zµμ]*))\s*$")


def _unit(match) -> str:
    """The unit of a :data:`_QUANTITY` match, ``""`` for none."""
    return match.group(2) or match.group(3)
#: Largest magnitude of a length (m) or an angle (rad) an option takes: the bound of
#: measurement files (10 km of travel, 1600 turns is no robot's); beyond it a value is a unit
#: mistake, and near 1e308 its squares and products overflow to inf inside the fit.
MAX_QUANTITY = PHYSICAL_LIMIT
#: Smallest standard deviation of a prior (m or rad): below double round-off (2.2e-16) of a
#: metre-scale parameter by four decades; a prior that narrow is a held value (--fix), and
#: 1e-300 made the weighted residuals overflow.
MIN_PRIOR_STD = 1e-12


def _kind_words(units: dict) -> str:
    return {id(LENGTH_UNITS): "a length", id(ANGLE_UNITS): "an angle"}.get(
        id(units), "a length or an angle")


def structure_from_names(model, table, what: str = "--params") -> str:
    """The structure of ``model`` whose parameter names the table file ``table`` holds
    (:func:`kinmodels.calibration.nominal.structure_from_names`), else the all-revolute one
    whose names it holds with base and tool entries omitted. A table no structure fits is an
    error naming its unknown and missing names against the closest all-revolute structure."""
    from kinmodels.errors import KinmodelsError
    from kinmodels.io.param_tables import mismatch, names_fit, table_names
    from kinmodels.kinematics.structure import MAX_JOINTS
    from kinmodels.model.convert import structure_text

    found = _exact_structure(model, table)
    if found is not None:
        return found
    names = table_names(table)
    closest = None
    for n in range(1, MAX_JOINTS + 1):
        try:
            struct = model.make_structure("R" * n)
        except KinmodelsError:
            continue
        own = model.parameter_names(struct)
        if names_fit(names, own):
            return structure_text(struct)
        wrong = len(set(names) - set(own)) + len(set(own) - set(names) - {
            o for o in own if o.startswith(("base_", "tool_"))})
        if closest is None or wrong < closest[0]:
            closest = (wrong, struct, mismatch(names, own))
    if closest is None:
        raise KinmodelsCLIError(f"{what} {table}: give --structure (joint kinds such as RRRRRR)")
    _, struct, why = closest
    raise KinmodelsCLIError(f"{what} {table}: the names are not {model.name}'s: {why} (against "
                            f"{structure_text(struct)}); for another structure give --structure")


def parse_quantity(text: str, units: dict, what: str, *, bounded: bool = True) -> float:
    """``"0.05mm"``, ``"0.1deg"``, ``"2 mrad"`` or a bare number (metres, radians) as SI; a
    unit not in ``units`` is an error naming ``what`` and the units it takes, and so is a
    length or angle beyond :data:`MAX_QUANTITY` (unless not ``bounded``)."""
    m = _QUANTITY.match(str(text))
    unit = _unit(m) if m else None
    if m is not None and unit and unit not in units:
        raise KinmodelsCLIError(f"{what}: unknown unit {unit!r} in {str(text)!r}: "
                                f"{_kind_words(units)} takes {', '.join(units)}")
    if m is None:
        unit_text = f" with an optional unit ({', '.join(units)})" if units else ""
        raise KinmodelsCLIError(f"{what}: expected a finite number{unit_text}, got {text!r}")
    try:
        value = float(ascii_float(m.group(1)))
    except ValueError:
        raise KinmodelsCLIError(f"{what}: expected a number, got {text!r}") from None
    if not np.isfinite(value):
        raise KinmodelsCLIError(f"{what}: must be finite, got {text!r}")
    si = value * (units[unit] if unit else 1.0)
    return _bounded(si, units, what) if bounded else si


def _bounded(si: float, units: dict, what: str) -> float:
    si_unit = _si_unit(units)
    if si_unit and not abs(si) <= MAX_QUANTITY:
        raise KinmodelsCLIError(f"{what}: {si:g} is beyond {MAX_QUANTITY:g} {si_unit} (10 km, "
                                "or 1600 turns, is no robot's): a unit mistake?")
    return si


def _si_unit(units: dict) -> str:
    """The SI unit of a table of length or angle units; ``""`` for one of neither (a number
    without units, such as an expansion coefficient, has no physical bound here)."""
    kinds = [si for group, si in ((LENGTH_UNITS, "m"), (ANGLE_UNITS, "rad"))
             if any(u in units for u in group)]
    return " or ".join(kinds)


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
    carries its unit, or none does, or only the group's last value does and its unit holds
    for the whole group (``50,0,100mm`` as a drawing's "50 x 0 x 100 mm"). Any other mix
    (``400mm,1.5,-0.8``) could mean metres or millimetres for the bare ones: it is refused,
    naming both readings."""
    parts = [v.strip() for v in str(text).split(",")]
    if len(parts) != len(units):
        raise KinmodelsCLIError(f"{what}: expected {len(units)} comma-separated values, got "
                                f"{text!r}")
    out = [parse_quantity(v, u, what, bounded=False) for v, u in zip(parts, units)]
    for group, kind, si in ((LENGTH_UNITS, "length", "metres"), (ANGLE_UNITS, "angle",
                                                                   "radians")):
        idx = [i for i, u in enumerate(units) if u is group]
        unit_of = {i: _unit(_QUANTITY.match(parts[i])) for i in idx}
        with_unit = [i for i in idx if unit_of[i]]
        bare = [i for i in idx if not unit_of[i] and out[i] != 0.0]
        if len(idx) > 1 and with_unit == [idx[-1]]:  # one unit after the group
            factor = group[unit_of[idx[-1]]]
            for i in idx[:-1]:
                out[i] *= factor
        elif with_unit and bare:
            unit = unit_of[with_unit[0]]
            raise KinmodelsCLIError(
                f"{what}: the {kind}s {', '.join(parts[i] for i in bare)} have no unit while "
                f"{', '.join(parts[i] for i in with_unit)} has one: in {si} or in {unit}? "
                f"Give every nonzero {kind} its unit, one unit after the last ({unit} for "
                f"all), or none ({si})")
    return [_bounded(v, u, what) for v, u in zip(out, units)]  # after a group's unit


def has_units(text: str) -> bool:
    """Whether any comma-separated value of ``text`` carries a unit."""
    return any(m and _unit(m) for m in (_QUANTITY.match(v) for v in str(text).split(",")))


POSE_HELP = ("x,y,z,rx,ry,rz: a translation and a rotation vector (axis times angle); bare "
             "numbers in metres and radians, a unit on every nonzero length or angle "
             "(1200mm,0,400mm,0,0,90deg), or one after a group (1200,0,400mm,0,0,90deg)")


def parse_pose(text, what: str):
    """``x,y,z,rx,ry,rz`` (lengths, then a rotation vector; units per value) as ``(4, 4)``;
    ``None`` for ``None``."""
    if text is None:
        return None
    from kinmodels.kinematics.screw import pose_from_vector

    values = _values_with_units(text, [LENGTH_UNITS] * 3 + [ANGLE_UNITS] * 3, what)
    _within_two_turns(values[3:], what)
    return pose_from_vector(np.array(values))


def _within_two_turns(rotation, what: str) -> None:
    """A rotation vector (rad) longer than two turns is no rotation anyone means: degrees
    written without their unit (``90`` for ``90deg``)."""
    size = float(np.linalg.norm(rotation)) if len(rotation) else 0.0
    if size > 4 * np.pi:
        raise KinmodelsCLIError(f"{what}: a rotation vector of {size:.3g} rad is more than two "
                                "turns: angles in degrees need a unit (90deg)")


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
                                    f"and radians, a unit per value: 50mm, 90deg, or one "
                                    f"after a group: 50,0,100mm), got {entry!r}")
        if unit and has_units(",".join(m.group(2).split(",")[:3])):
            raise KinmodelsCLIError(f"--marker {entry!r}: [{unit}] and units on the values: "
                                    f"give one or the other")
        units = [LENGTH_UNITS] * 3 + [ANGLE_UNITS] * (count - 3)
        values = np.array(_values_with_units(m.group(2), units, f"--marker {entry!r}"))
        if unit:
            values[:3] *= LENGTH_UNITS[unit]
        _within_two_turns(values[3:], f"--marker {entry!r}")
        if m.group(1).strip() in out:
            raise KinmodelsCLIError(f"--marker {m.group(1).strip()} given twice: give each "
                                    "marker one pose")
        out[m.group(1).strip()] = values
    return out


_PRIOR = re.compile(r"^([^=]+)=([^,]+),(.+)$")


def _prior_group(parts: tuple[str, str], what: str):
    """The units (``LENGTH_UNITS`` or ``ANGLE_UNITS``) a prior's MEAN and STD are stated in,
    ``None`` for bare numbers; refused when they mix the two."""
    units = {_unit(_QUANTITY.match(v)) for v in parts} - {""}
    group = next((g for g in (LENGTH_UNITS, ANGLE_UNITS) if units and units <= set(g)), None)
    if units and group is None:
        raise KinmodelsCLIError(f"{what}: MEAN and STD are one kind: both lengths or both "
                                "angles")
    return group


def prior_units(entries, what: str = "--prior") -> dict[str, str]:
    """The SI unit (``"m"`` or ``"rad"``) each ``NAME=MEAN,STD`` entry (as
    :func:`parse_priors` took it) states by its units; entries of bare numbers are left out
    (they are in the unknown's own unit)."""
    out = {}
    for entry in entries:
        m = _PRIOR.match(str(entry).strip())
        group = _prior_group((m.group(2).strip(), m.group(3).strip()), f"{what} {entry!r}")
        if group is not None:
            out[m.group(1).strip()] = "m" if group is LENGTH_UNITS else "rad"
    return out


def parse_priors(entries, what: str = "--prior") -> dict:
    """``NAME=MEAN,STD`` entries as ``{name: (mean, std)}`` in SI: both values a length or
    both an angle, each with its unit (``d1=400mm,0.5mm``), one unit after the pair
    (``d1=400,0.5mm``), or bare (SI); ``STD > 0``; one entry per name."""
    out = {}
    both = LENGTH_UNITS | ANGLE_UNITS
    for entry in entries:
        m = _PRIOR.match(str(entry).strip())
        if m is None:
            raise KinmodelsCLIError(f"{what}: expected NAME=MEAN,STD (lengths or angles with "
                                    f"units, 400mm,0.5mm; bare numbers in SI), got {entry!r}")
        parts = (m.group(2).strip(), m.group(3).strip())
        for v in parts:  # a malformed value or an unknown unit, named
            parse_quantity(v, both, f"{what} {entry!r}", bounded=False)
        group = _prior_group(parts, f"{what} {entry!r}")
        mean, std = _values_with_units(",".join(parts), [group or both] * 2,
                                       f"{what} {entry!r}")
        if not std > 0:
            raise KinmodelsCLIError(f"{what} {entry!r}: STD must be > 0")
        if std < MIN_PRIOR_STD:
            raise KinmodelsCLIError(f"{what} {entry!r}: STD {std:g} is below {MIN_PRIOR_STD:g} "
                                    "(m or rad), beneath double round-off: to hold the unknown "
                                    "at its value, use --fix")
        name = m.group(1).strip()
        if name in out:  # keeping either would drop the other without a word
            raise KinmodelsCLIError(f"{what} {name} given twice: give each unknown one prior")
        out[name] = (mean, std)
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


def limits_for_a_urdf(chain, stated) -> tuple[np.ndarray, str]:
    """Joint limits ``(n, 2)`` for a URDF made of ``chain``: ``stated`` ``(n, 2)`` (NaN rows:
    none stated, or ``None``), and where a joint has none and is not stated continuous (its
    ``continuous`` attribute, a URDF's joint type carried by a chain file), [-pi, pi] for a
    revolute one and [-L/2, L/2] for a prismatic one
    (:func:`kinmodels.calibration.simulate.default_limits`): a joint is one configuration
    entry unless its source says it turns without end (two in Pinocchio); and a note naming
    those joints ("" when there are none)."""
    from kinmodels.calibration.simulate import default_limits

    stated = np.full((chain.n, 2), np.nan) if stated is None else np.asarray(stated, float)
    endless = np.array([bool(getattr(j, "continuous", False)) for j in chain.joints])
    missing = np.isnan(stated).any(axis=1) & ~endless
    if not missing.any():
        return stated, ""
    names = ", ".join(np.array(chain.names)[missing])
    return (np.where(missing[:, None], default_limits(chain), stated),
            f"no limits stated for {names}: written revolute in [-pi, pi] (prismatic in "
            "[-L/2, L/2])")


def check_prior_units(problem, entries) -> None:
    """A prior stated in lengths on an angle (or the other way) is refused: its numbers were
    read in the wrong unit (``theta2=500mm,1mm`` would be 500 rad)."""
    names, units = problem.train_problem.names(), problem.train_problem.units()
    words = {"m": "a length", "rad": "an angle"}
    for name, unit in prior_units(entries).items():
        if name in names and units[names.index(name)] in words and \
                units[names.index(name)] != unit:
            raise KinmodelsCLIError(f"--prior {name}: {name} is {words[units[names.index(name)]]}"
                                    f", the prior is given as {words[unit]}")


def check_link_name(name: str, what: str) -> None:
    """A link name every URDF reader takes: as a joint's name must be (not empty, no control
    characters, UTF-8; :func:`kinmodels.kinematics.chain.check_joint_name`)."""
    from kinmodels.errors import ChainError
    from kinmodels.kinematics.chain import check_joint_name

    try:
        check_joint_name(name)
    except ChainError as exc:
        raise KinmodelsCLIError(f"{what} {name!r}: "
                                f"{str(exc).replace('joint name', 'a link name')}") from None
