"""A measurement table's header and cells, validated into :class:`~kinmodels.io.measurements.
Measurements` (the file formats are in :mod:`kinmodels.io.measurements`).

Columns (names case-insensitive, an optional unit in brackets):

* ``q1 ... qn``: joint readings, all of them (a length or an angle unit; which one fits the
  joint is checked by calibration, which knows the joint kinds).
* ``x, y, z``: a measured point, any subset of the three (a laser sheet measuring x and y, a
  plane-distance sensor z); an empty cell is a coordinate not measured in that row.
* An orientation, in one of three forms: ``qw, qx, qy, qz`` (a unit quaternion, scalar
  first); ``roll, pitch, yaw`` (URDF's and ROS's fixed axes: ``R = Rz(yaw) Ry(pitch)
  Rx(roll)``); ``euler1, euler2, euler3`` with the order on a line ``# euler: ORDER`` before
  the header (three of x, y, z: lower case for rotations about the fixed axes, upper case for
  the moving ones, in the order applied; scipy's convention). Empty cells in every
  orientation column of a row: no orientation measured there.
* ``plane``: the id of a plane the tool touched (plane-contact readings: no point or
  orientation columns then).
* ``marker``, ``weight``, ``set``, and the per-reading inputs of :mod:`.measurement_inputs`.
* Columns of a third-party reading kind (:mod:`kinmodels.model.kinds`), passed as
  ``kind_columns``.
"""

from __future__ import annotations

import math
import re

import numpy as np

from kinmodels.errors import MeasurementFileError
from kinmodels.io import measurement_inputs as _inputs
from kinmodels.io.table_columns import fast_cells
from kinmodels.kinematics.quaternions import rotation_from_quaternion
from kinmodels.numbers import ascii_float

#: Factors to metres and radians of the units a column may name.
#: Micro as the micro sign (U+00B5) and as the Greek letter mu (U+03BC): keyboards and
#: spreadsheets type either, and the two look alike.
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6,
                "in": 0.0254}
ANGLE_UNITS = {"rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "µrad": 1e-6, "μrad": 1e-6,
               "deg": math.pi / 180}
#: A measured quaternion may deviate this much from unit norm (files written with 6 digits
#: deviate by ~1e-6); it is then normalised. Larger deviations are a wrong column, not round-off.
QUATERNION_NORM_TOLERANCE = 1e-3
#: Largest magnitude of a length (m) or angle (rad) in a file: 10 km of travel or 1600 turns
#: is no robot's; a larger value is a unit or a corrupt cell, refused before anything is fitted.
PHYSICAL_LIMIT = 1e4
#: Weights are relative: a weight beyond this ratio to 1 (either way) makes the other
#: readings vanish from the fit in double precision, so it is refused as a mistake.
WEIGHT_LIMIT = 1e6

POSITION_COLUMNS = ("x", "y", "z")
QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")
RPY_COLUMNS = ("roll", "pitch", "yaw")
EULER_COLUMNS = ("euler1", "euler2", "euler3")
ORIENTATION_FORMS = {"quaternion": QUATERNION_COLUMNS, "rpy": RPY_COLUMNS,
                     "euler": EULER_COLUMNS}
LABEL_COLUMNS = ("marker", "set", "plane")
SETS = ("train", "test")
_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")
_JOINT = re.compile(r"^q([1-9][0-9]*)$")
#: Three axes of x, y, z, lower case (fixed axes) or upper (moving ones), no axis twice in a
#: row (a rotation about z then z again is one rotation: not three angles).
_ORDER = re.compile(r"^(?:[xyz]{3}|[XYZ]{3})$")


def _valid_order(order) -> bool:
    return bool(order and _ORDER.match(order) and order[0].lower() != order[1].lower()
                and order[1].lower() != order[2].lower())


def _unit_factor(key: str, unit, kind_columns: dict, source, line, col) -> float:
    """The factor to SI of ``unit`` on column ``key``; MeasurementFileError if not allowed."""
    if unit in (None, ""):
        return 1.0
    joint = _JOINT.match(key) is not None
    kind = kind_columns.get(key, (None,))[0]
    if key in POSITION_COLUMNS or kind == "length":
        allowed = LENGTH_UNITS
    elif key in RPY_COLUMNS + EULER_COLUMNS or kind == "angle":
        allowed = ANGLE_UNITS
    elif joint:
        allowed = LENGTH_UNITS | ANGLE_UNITS
    else:
        allowed = {}
    if unit not in allowed:
        words = ("lengths " + ", ".join(LENGTH_UNITS) if allowed is LENGTH_UNITS else
                 "angles " + ", ".join(ANGLE_UNITS) if allowed is ANGLE_UNITS else
                 "lengths " + ", ".join(LENGTH_UNITS) + "; angles " + ", ".join(ANGLE_UNITS)
                 if joint else "none")
        raise MeasurementFileError(f"unknown unit {unit!r} for column {key!r} (allowed: "
                                   f"{words})", file=source, line=line, column=col,
                                   column_name=key)
    return allowed[unit]


def builtin_column(name: str) -> bool:
    """Whether ``name`` is a column this module or the readings' inputs already read (a
    reading kind's own columns must be others): joints, coordinates, orientations, labels,
    weights, inputs."""
    known = (POSITION_COLUMNS + QUATERNION_COLUMNS + RPY_COLUMNS + EULER_COLUMNS
             + LABEL_COLUMNS + ("weight",))
    return (name in known or _JOINT.match(name) is not None
            or _inputs.is_input_column(name))


def parse_header(names: list, source: str, line: int, kind_columns: dict | None = None):
    """Column keys, their factors to SI and their units as written; validates names, units,
    duplicates and which columns come together."""
    kind_columns = kind_columns or {}
    keys, factors, units, seen = [], [], [], {}
    known = (POSITION_COLUMNS + QUATERNION_COLUMNS + RPY_COLUMNS + EULER_COLUMNS
             + LABEL_COLUMNS + ("weight",))
    for col, raw in enumerate(names, start=1):
        m = _HEADER.match(str(raw)) if isinstance(raw, str) else None
        if m is None:
            # a spreadsheet's export in another locale: one column holding the whole header
            sep = next((s for s in (";", "\t", "|") if isinstance(raw, str) and s in raw), None)
            hint = (f"; the columns are separated by {sep!r}: a measurement CSV separates "
                    "them by commas" if sep and len(names) == 1 else "")
            raise MeasurementFileError(f"cannot read column name {raw!r} (expected a name "
                                       f"such as q1, x or x[mm]){hint}", file=source,
                                       line=line, column=col)
        key, unit = m.group(1).lower(), m.group(2)
        if key in seen:
            raise MeasurementFileError(f"duplicate column {key!r} (also column {seen[key]})",
                                       file=source, line=line, column=col, column_name=key)
        seen[key] = col
        units.append(unit)
        keys.append(key)
        if _inputs.is_input_column(key):
            _inputs.check_unit(key, unit, source, line, col)
            factors.append(1.0)  # converted by measurement_inputs
            continue
        if _JOINT.match(key) is None and key not in known and key not in kind_columns:
            extra = "".join(f", {k}" for k in kind_columns)
            raise MeasurementFileError(
                f"unknown column {key!r} (expected q1..qn, x, y, z, qw, qx, qy, qz, roll, "
                f"pitch, yaw, euler1..3, marker, weight, set, plane{extra}, or the inputs "
                "tau1..taun, dir1..dirn, payload_mass, payload_x, payload_y, payload_z, "
                "temperature, sequence)", file=source, line=line, column=col, column_name=key)
        factors.append(_unit_factor(key, unit, kind_columns, source, line, col))
    joints = sorted(int(_JOINT.match(k).group(1)) for k in keys if _JOINT.match(k))
    missing = [f"q{i}" for i in range(1, (joints[-1] if joints else 1) + 1) if f"q{i}" not in keys]
    forms = [f for f, cols in ORIENTATION_FORMS.items() if any(c in keys for c in cols)]
    if len(forms) > 1:
        raise MeasurementFileError(f"orientation given in {len(forms)} forms ({', '.join(forms)}"
                                   "): give one", file=source, line=line)
    for form in forms:
        missing += [c for c in ORIENTATION_FORMS[form] if c not in keys]
    features = [k for k in keys if k == "plane" or k in kind_columns]
    measured = [k for k in keys if k in POSITION_COLUMNS] + forms
    if features and measured:
        raise MeasurementFileError(f"columns {features} name another kind of reading than a "
                                   f"measured point or pose: drop {measured}", file=source,
                                   line=line)
    if not features and not measured:
        missing += list(POSITION_COLUMNS)
    if missing:
        # the header line, no column: a column that is not there has no place in it
        raise MeasurementFileError(f"missing column(s) {missing} (have {keys})", file=source,
                                   line=line)
    return keys, factors, units


def _number(cell, source, line, col, key, json_cells: bool = False) -> float:
    if json_cells and isinstance(cell, str):  # JSON has numbers: text is no number there
        shown = cell if len(cell) <= 20 else cell[:20] + "..."
        raise MeasurementFileError(f"expected a JSON number, got the string {shown!r}",
                                   file=source, line=line, column=col, column_name=key)
    if isinstance(cell, bool) or not isinstance(cell, (int, float, str)):
        raise MeasurementFileError(f"expected a number, got {cell!r}", file=source, line=line,
                                   column=col, column_name=key)
    try:
        value = ascii_float(cell) if isinstance(cell, str) else float(cell)
    except (ValueError, OverflowError):
        raise MeasurementFileError(f"expected a number (ASCII digits, as 0.25 or 1e-3), got "
                                   f"{cell!r}", file=source, line=line, column=col,
                                   column_name=key) from None
    if not math.isfinite(value):
        raise MeasurementFileError(f"value {cell!r} is not finite", file=source, line=line,
                                   column=col, column_name=key)
    return value


def _json_kind(value) -> str:
    return {bool: "a boolean", float: "a number", list: "a list", dict: "an object"}.get(
        type(value), type(value).__name__)


def _empty(cell) -> bool:
    return cell is None or (isinstance(cell, str) and not cell.strip())


def _physical(value: float, factor: float, unit, key, source, line, col) -> None:
    """Refuse a length or angle beyond :data:`PHYSICAL_LIMIT` in SI, with a likely unit."""
    si = value * factor
    if abs(si) <= PHYSICAL_LIMIT:
        return
    joint = key not in POSITION_COLUMNS
    what = "rad or m" if joint else "m"
    # a joint's column may be either kind (the file does not say which joint is prismatic)
    scales = (("mm", "millimetres", "mrad", "milliradians"),
              ("um", "micrometres", "urad", "microradians"))
    hint = ""
    if unit in (None, "", "m", "rad"):
        for length_unit, length_name, angle_unit, angle_name in scales:
            if abs(si * LENGTH_UNITS[length_unit]) <= PHYSICAL_LIMIT:
                hint = (f": {length_name} or {angle_name}? write {key}[{length_unit}] (a "
                        f"prismatic joint) or {key}[{angle_unit}] (a revolute one)" if joint
                        else f": {length_name}? write {key}[{length_unit}]")
                break
    raise MeasurementFileError(f"value {value:.6g} is {abs(si):.3g} {what}, beyond any physical "
                               f"size (limit {PHYSICAL_LIMIT:g}){hint}", file=source,
                               line=line, column=col, column_name=key)


def _angle_in_a_turn(value: float, unit, key: str, source, line: int, col: int) -> None:
    """An orientation angle with no unit is in radians: beyond a turn either way it is no
    angle of a pose in radians (every orientation has angles within one), most likely
    degrees."""
    if not unit and abs(value) > 2 * np.pi:
        raise MeasurementFileError(
            f"{key} = {value:.6g} rad is more than a turn: degrees? write {key}[deg]",
            file=source, line=line, column=col, column_name=key)


def _orientation(form, values, order, source, line_of, col):
    """Rotations ``(N, 3, 3)`` of the orientation cells ``values`` ``(N, 3 or 4)`` (SI)."""
    if form == "quaternion":
        norms = np.linalg.norm(values, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1) > QUATERNION_NORM_TOLERANCE)
        if bad.size:
            r = int(bad[0])
            raise MeasurementFileError(
                f"quaternion (qw, qx, qy, qz) has norm {norms[r]:.6g}, not 1 (tolerance "
                f"{QUATERNION_NORM_TOLERANCE:g})", file=source, line=line_of(r), column=col,
                column_name="qw")
        return rotation_from_quaternion(values / norms[:, None])
    from scipy.spatial.transform import Rotation

    if form == "rpy":  # roll about x, then pitch about y, then yaw about z, all fixed axes
        return Rotation.from_euler("xyz", values).as_matrix().reshape(-1, 3, 3)
    return Rotation.from_euler(order, values).as_matrix().reshape(-1, 3, 3)


def measurements_from_table(names: list, rows: list[tuple[int, list]], *, source: str,
                            header_line: int = 1, euler_order: str | None = None,
                            kind_columns: dict | None = None, json_cells: bool = False):
    """Validate a table (header ``names``; ``rows`` as ``(line, cells)``) into
    :class:`~kinmodels.io.measurements.Measurements`. ``euler_order``: the order of ``euler1..3``
    columns; ``kind_columns``: ``{column: (type, kind)}`` of a third-party reading kind
    (``type`` ``"length"``, ``"angle"``, ``"number"`` or ``"label"``); ``json_cells``: the
    cells are JSON values, so a number must be a JSON number (not a string) and a label a
    string or an integer. Raises
    :class:`MeasurementFileError` on the first bad cell."""
    from kinmodels.io.readings import Measurements
    from kinmodels.kinematics.quaternions import quaternion_from_rotation

    kind_columns = kind_columns or {}
    keys, factors, units = parse_header(names, source, header_line, kind_columns)
    if not rows:
        raise MeasurementFileError("no readings after the header", file=source,
                                   line=header_line)
    col_of = {k: i for i, k in enumerate(keys)}
    n = max(int(_JOINT.match(k).group(1)) for k in keys if _JOINT.match(k))
    form = next((f for f, cols in ORIENTATION_FORMS.items() if cols[0] in col_of), None)
    if form == "euler" and not _valid_order(euler_order):
        got = ("no '# euler:' line" if euler_order is None else
               f"'# euler: {euler_order}'")
        raise MeasurementFileError(
            "euler1..euler3 need their order: a line '# euler: ORDER' before the header (three "
            "of x, y, z, no axis twice in a row: lower case about fixed axes, upper case about "
            f"moving ones, as 'ZYX' or 'zyz'), got {got}", file=source, line=header_line)
    joints = [f"q{i}" for i in range(1, n + 1)]
    optional = [c for c in POSITION_COLUMNS if c in col_of] + list(
        ORIENTATION_FORMS[form] if form else ())
    numeric = joints + optional + (["weight"] if "weight" in col_of else []) + [
        k for k, (t, _) in kind_columns.items() if k in col_of and t != "label"]
    table = np.full((len(rows), len(numeric)), np.nan)
    labels: dict[str, list] = {k: [] for k in LABEL_COLUMNS + tuple(kind_columns)
                               if k in col_of and k not in numeric}
    checks = [("physical" if key in joints or key in POSITION_COLUMNS else
               "turn" if form in ("rpy", "euler") and key in ORIENTATION_FORMS[form]
               and not units[col_of[key]] else "") + ("?" if key in optional else "")
              for key in numeric]
    fast = fast_cells(rows, len(keys),
                      [(col_of[k], factors[col_of[k]], ch) for k, ch in zip(numeric, checks)],
                      [(k, col_of[k]) for k in labels], json_cells, SETS, PHYSICAL_LIMIT)
    if fast is not None:  # every cell passed the rules, judged a column at a time
        table, labels, lines = fast
    else:
        lines = _cell_by_cell(rows, keys, numeric, col_of, optional, factors, units, joints,
                              form, table, labels, source, json_cells)
    count = len(rows)
    line_of = lines.__getitem__
    pos_cols = [c for c in POSITION_COLUMNS if c in col_of]
    position_mask = np.zeros((count, 3), bool)
    positions = np.zeros((count, 3))
    for c in pos_cols:
        j, a = numeric.index(c), POSITION_COLUMNS.index(c)
        position_mask[:, a] = ~np.isnan(table[:, j])
        positions[:, a] = np.nan_to_num(table[:, j])
    quats, orientation_mask = None, None
    if form:
        cols = [numeric.index(c) for c in ORIENTATION_FORMS[form]]
        values = table[:, cols]
        given = ~np.isnan(values)
        partial = np.flatnonzero(given.any(axis=1) & ~given.all(axis=1))
        if partial.size:
            raise MeasurementFileError("an orientation needs every one of its columns "
                                       f"{list(ORIENTATION_FORMS[form])} (or none, for no "
                                       "orientation in this row)", file=source,
                                       line=line_of(int(partial[0])))
        orientation_mask = given.all(axis=1)
        rot = np.tile(np.eye(3), (count, 1, 1))
        if orientation_mask.any():
            rows_with = np.flatnonzero(orientation_mask)
            rot[rows_with] = _orientation(form, values[rows_with], euler_order, source,
                                          lambda k: line_of(int(rows_with[k])),
                                          col_of[ORIENTATION_FORMS[form][0]] + 1)
        quats = quaternion_from_rotation(rot)
    kind = "plane" if "plane" in labels else next(
        (owner for k, (_, owner) in kind_columns.items() if k in col_of),
        "pose" if form else "point")
    if kind in ("point", "pose"):
        empty = np.flatnonzero(~position_mask.any(axis=1) & (
            ~orientation_mask if orientation_mask is not None else True))
        if empty.size:
            raise MeasurementFileError("nothing measured in this row (every coordinate and "
                                       "orientation cell is empty)", file=source,
                                       line=line_of(int(empty[0])))
    weights = np.ones(count)
    if "weight" in col_of:
        weights = table[:, numeric.index("weight")].copy()
        bad = np.flatnonzero(~((weights >= 1 / WEIGHT_LIMIT) & (weights <= WEIGHT_LIMIT)))
        if bad.size:
            r = int(bad[0])
            raise MeasurementFileError(
                f"weight must be positive, between {1 / WEIGHT_LIMIT:g} and {WEIGHT_LIMIT:g} "
                f"(weights are relative to 1), got {rows[r][1][col_of['weight']]!r}", file=source,
                line=line_of(r), column=col_of["weight"] + 1, column_name="weight")
    extra = {k: table[:, numeric.index(k)].copy() for k in kind_columns if k in numeric}
    extra.update({k: np.array(v, dtype=object) for k, v in labels.items()
                  if k not in ("marker", "set")})
    inputs = _inputs.parse_input_columns(keys, units, rows, n, source, header_line)
    return Measurements(
        q=table[:, :n].copy(), kind=kind, positions=positions, quaternions=quats,
        markers=np.array(labels.get("marker") or ["1"] * count, dtype=object), weights=weights,
        sets=np.array(labels.get("set") or ["train"] * count, dtype=object),
        lines=np.array(lines), source=source, inputs=inputs, header_line=header_line,
        position_mask=None if position_mask.all() else position_mask,
        orientation_mask=None if orientation_mask is None or orientation_mask.all()
        else orientation_mask, extra=extra,
        column_units={k: u for k, u in zip(keys, units)})


def _cell_by_cell(rows, keys, numeric, col_of, optional, factors, units, joints, form, table,
                  labels, source, json_cells) -> list:
    """The rules a cell at a time, filling ``table`` and ``labels``: the line of each row;
    raises :class:`MeasurementFileError` naming the first bad cell."""
    lines = []
    for r, (line, cells) in enumerate(rows):
        if len(cells) != len(keys):
            raise MeasurementFileError(f"row has {len(cells)} values, the header {len(keys)}",
                                       file=source, line=line,
                                       column=min(len(cells), len(keys)) + 1)
        for c, key in enumerate(numeric):
            i = col_of[key]
            if key in optional and _empty(cells[i]):
                continue  # a coordinate or orientation not measured in this row
            table[r, c] = _number(cells[i], source, line, i + 1, key, json_cells) * factors[i]
            if key in joints or key in POSITION_COLUMNS:
                _physical(table[r, c] / factors[i], factors[i], units[i], key, source, line,
                          i + 1)
            elif form in ("rpy", "euler") and key in ORIENTATION_FORMS[form]:
                _angle_in_a_turn(table[r, c], units[i], key, source, line, i + 1)
        for key, out in labels.items():
            i = col_of[key]
            if json_cells and not (cells[i] is None or type(cells[i]) in (str, int)):
                raise MeasurementFileError(f"expected a {key} id (a string or an integer), "
                                           f"got {_json_kind(cells[i])}", file=source,
                                           line=line, column=i + 1, column_name=key)
            text = str(cells[i]).strip() if cells[i] is not None else ""
            if key in ("marker", "plane") and not text:
                raise MeasurementFileError(f"empty {key} id", file=source, line=line,
                                           column=i + 1, column_name=key)
            out.append(text.lower() if key == "set" else text)
        if "set" in labels and labels["set"][-1] not in SETS:
            raise MeasurementFileError(f"set must be 'train' or 'test', got "
                                       f"{labels['set'][-1]!r}", file=source, line=line,
                                       column=col_of["set"] + 1, column_name="set")
        lines.append(line)
    return lines
