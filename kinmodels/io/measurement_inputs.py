"""Columns of a measurement file that carry per-reading inputs (:mod:`kinmodels.model.inputs`).

* ``tau1 ... taun``: joint torques (``N*m``, the default; ``N`` for a prismatic joint),
  all of them when any is given;
* ``payload_mass`` (``kg``, the default, or ``g``) and its centre of mass ``payload_x``,
  ``payload_y``, ``payload_z`` in the tool frame (lengths, as ``x``): the torques are then
  computed from the robot's URDF;
* ``dir1 ... dirn``: the direction from which each joint reached its reading, ``-1``, ``0``
  (unknown) or ``+1``, all of them when any is given;
* ``temperature`` (``degC``, the default, or ``K``);
* ``sequence``: the order in which the readings were taken (distinct integers), from which
  directions follow when no ``dir`` column is given.

A comment line ``# NAME: VALUE`` (``# payload_mass[kg]: 5``, ``# sequence: true``) before
the header gives a column of one value for every row; ``sequence: true`` means the rows are in
the order they were taken. JSON carries the same as ``"metadata": {NAME: VALUE}``.
"""

from __future__ import annotations

import math
import re

import numpy as np

from kinmodels.errors import MeasurementFileError
from kinmodels.numbers import number_or_none

LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6,
                "in": 0.0254}  # micro as the micro sign and as the Greek mu
TORQUE_UNITS = {"N*m": 1.0, "Nm": 1.0, "N": 1.0, "kN*m": 1e3}
MASS_UNITS = {"kg": 1.0, "g": 1e-3}
TEMPERATURE_UNITS = ("degC", "C", "K")
PAYLOAD = ("payload_mass", "payload_x", "payload_y", "payload_z")
SCALAR_COLUMNS = PAYLOAD + ("temperature", "sequence")
_PER_JOINT = re.compile(r"^(tau|dir)([1-9][0-9]*)$")
_METADATA = re.compile(r"^#\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[\s*([^\]]*?)\s*\])?\s*[:=]\s*"
                       r"(\S+)\s*$")
TRUE = ("true", "yes", "1")


def is_input_column(key: str) -> bool:
    return key in SCALAR_COLUMNS or _PER_JOINT.match(key) is not None


def _units_of(key: str):
    if key.startswith("tau"):
        return TORQUE_UNITS
    if key == "payload_mass":
        return MASS_UNITS
    if key in PAYLOAD:
        return LENGTH_UNITS
    if key == "temperature":
        return dict.fromkeys(TEMPERATURE_UNITS, 1.0)
    return {}


def check_unit(key: str, unit: str | None, source: str, line: int, col: int) -> None:
    """Raise MeasurementFileError if ``unit`` is not one of ``key``'s."""
    if unit in (None, ""):
        return
    units = _units_of(key)
    if unit not in units:
        raise MeasurementFileError(f"unknown unit {unit!r} for column {key!r} (allowed: "
                                   f"{', '.join(units) or 'none'})", file=source, line=line,
                                   column=col, column_name=key)


def _convert(key: str, unit: str | None, value: float) -> float:
    if key == "temperature":
        return value - 273.15 if unit == "K" else value
    return value * _units_of(key).get(unit or "", 1.0)


def metadata_columns(comments: list[tuple[int, str]]) -> list[tuple[int, str, str]]:
    """``(line, header name, value)`` of the comment lines ``# NAME[unit]: VALUE`` naming an
    input column (other comments are ignored)."""
    out = []
    for line, text in comments:
        m = _METADATA.match(text.strip())
        if m and m.group(1).lower() in SCALAR_COLUMNS:
            unit = f"[{m.group(2)}]" if m.group(2) else ""
            out.append((line, m.group(1).lower() + unit, m.group(3)))
    return out


def with_metadata(names: list, rows: list, metadata: list, source: str):
    """The table with a column of one value per metadata entry ``(line, name, value)``
    (``sequence: true``: the rows' order)."""
    if not metadata:  # the table as it is (a copy of a million rows costs a second)
        return list(names), rows
    names, rows = list(names), [(line, list(cells)) for line, cells in rows]
    for line, name, value in metadata:
        key = name.split("[")[0]
        if key in [str(c).split("[")[0].strip().lower() for c in names]:
            raise MeasurementFileError(f"{key!r} given both as a column and as '# {name}: "
                                       "...'", file=source, line=line, column_name=key)
        if key == "sequence":
            if str(value).lower() not in TRUE:
                continue
            values = [str(r) for r in range(len(rows))]
        else:
            values = [value] * len(rows)
        names.append(name)
        for (_, cells), v in zip(rows, values):
            cells.append(v)
    return names, rows



def parse_input_columns(keys, units, rows, n: int, source: str, header_line: int) -> dict:
    """The inputs of a validated table: ``keys``/``units`` per column, ``rows`` as
    ``(line, cells)``; ``n`` joints. Returns ``{"torque": (N, n), "direction": (N, n),
    "payload_mass": (N,), "payload_com": (N, 3), "temperature": (N,), "sequence": (N,)}``,
    only those present."""
    col = {k: i for i, k in enumerate(keys)}
    count = len(rows)

    def column(key):
        i = col[key]
        out = np.empty(count)
        for r, (line, cells) in enumerate(rows):
            cell = cells[i]
            value = number_or_none(cell)
            if value is None or not math.isfinite(value):
                raise MeasurementFileError(f"expected a finite number, got {cell!r}",
                                           file=source, line=line, column=i + 1,
                                           column_name=key)
            if key.startswith("dir") and value not in (-1.0, 0.0, 1.0):
                raise MeasurementFileError(f"a direction is -1, 0 or +1, got {cell!r}",
                                           file=source, line=line, column=i + 1,
                                           column_name=key)
            if key == "payload_mass" and value < 0:
                raise MeasurementFileError(f"a mass is >= 0, got {cell!r}", file=source,
                                           line=line, column=i + 1, column_name=key)
            out[r] = _convert(key, units[i], value)
        return out

    def per_joint(prefix, name):
        have = [k for k in keys if _PER_JOINT.match(k) and k.startswith(prefix)]
        if not have:
            return
        wanted = [f"{prefix}{j}" for j in range(1, n + 1)]
        extra = sorted(set(have) - set(wanted))
        if extra:
            raise MeasurementFileError(f"column {extra[0]!r} but the readings have {n} joints",
                                       file=source, line=header_line,
                                       column=col[extra[0]] + 1, column_name=extra[0])
        missing = [k for k in wanted if k not in col]
        if missing:
            raise MeasurementFileError(f"missing column {missing[0]!r}: {name} columns "
                                       f"{prefix}1..{prefix}{n} come all together",
                                       file=source, line=header_line, column=len(keys) + 1,
                                       column_name=missing[0])
        inputs[name] = np.stack([column(k) for k in wanted], axis=1)

    inputs: dict = {}
    per_joint("tau", "torque")
    per_joint("dir", "direction")
    payload = [k for k in PAYLOAD if k in col]
    if payload and "payload_mass" not in col:
        raise MeasurementFileError("a payload's centre of mass without its mass: add a "
                                   "payload_mass[kg] column (or '# payload_mass[kg]: M')",
                                   file=source, line=header_line, column=col[payload[0]] + 1,
                                   column_name=payload[0])
    if payload:
        missing = [k for k in PAYLOAD if k not in col]
        if missing:
            raise MeasurementFileError(f"a payload mass without its centre of mass: missing "
                                       f"column {missing[0]!r} (the centre of mass in the "
                                       "tool frame)", file=source, line=header_line,
                                       column=len(keys) + 1, column_name=missing[0])
        inputs["payload_mass"] = column("payload_mass")
        inputs["payload_com"] = np.stack([column(k) for k in PAYLOAD[1:]], axis=1)
    if "temperature" in col:
        inputs["temperature"] = column("temperature")
    if "sequence" in col:
        order = column("sequence")
        if np.any(order != np.round(order)) or len(set(order.tolist())) != count:
            raise MeasurementFileError("sequence values are distinct integers (the order the "
                                       "readings were taken in)", file=source,
                                       line=header_line, column=col["sequence"] + 1,
                                       column_name="sequence")
        inputs["sequence"] = np.argsort(np.argsort(order))
    return inputs


def input_table(inputs: dict, n: int, count: int) -> tuple[list[str], np.ndarray]:
    """Header names and values ``(N, m)`` of the input columns of ``inputs`` (SI units,
    degC), for writing."""
    names, cols = [], []
    if "torque" in inputs:
        names += [f"tau{j}[N*m]" for j in range(1, n + 1)]
        cols += list(np.asarray(inputs["torque"]).T)
    if "direction" in inputs:
        names += [f"dir{j}" for j in range(1, n + 1)]
        cols += list(np.asarray(inputs["direction"]).T)
    if "payload_mass" in inputs:
        names += ["payload_mass[kg]", "payload_x[m]", "payload_y[m]", "payload_z[m]"]
        cols += [inputs["payload_mass"]] + list(np.asarray(inputs["payload_com"]).T)
    if "temperature" in inputs:
        names.append("temperature[degC]")
        cols.append(inputs["temperature"])
    if "sequence" in inputs:
        names.append("sequence")
        cols.append(inputs["sequence"])
    return names, (np.stack(cols, axis=1) if cols else np.zeros((count, 0)))
