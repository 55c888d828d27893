"""Measurement files: joint readings with what was measured there, one row per reading.

CSV: a header naming the columns, then one row per reading::

    q1,q2,q3[deg],...,qn,x[mm],y[mm],z[mm],qw,qx,qy,qz,marker,weight,set

* ``q1 ... qn``: joint readings (radians, or metres for a prismatic joint), all of 1..n.
* ``x, y, z``: a measured point (a marker on the tool), any subset of the three, an empty
  cell for a coordinate not measured in that row; with an orientation (``qw, qx, qy, qz``, a
  unit quaternion, scalar first; ``roll, pitch, yaw``; or ``euler1..3`` with ``# euler:
  ORDER``) a measured pose.
* ``plane``: instead of a point, the id of a plane the tool touched (plane contacts).
* ``marker``: the marker's id, for several markers (default: one marker, ``"1"``).
* ``weight``: a positive weight of the row (default 1); ``set``: ``train`` or ``test``
  (default ``train``).
* A unit in brackets converts a column to metres/radians: lengths ``m, cm, mm, um, in``;
  angles ``rad, mrad, urad, deg``. Quaternion components take no unit. Numbers are ASCII.
* Per-reading inputs of models of non-geometric errors (joint torques ``tau1..taun``, a
  payload ``payload_mass, payload_x..z``, directions ``dir1..dirn``, ``temperature``,
  ``sequence``; also as ``# NAME: VALUE`` lines before the header): see
  :mod:`kinmodels.io.measurement_inputs`.

The columns and cells in detail: :mod:`kinmodels.io.measurement_table`. Blank lines and lines
starting with ``#`` are skipped. JSON carries the same table (``"metadata"`` for the ``#``
lines)::

    {"schema": "kinmodels.measurements", "schema_version": 1,
     "columns": ["q1", ..., "x[mm]", ...], "rows": [[...], ...]}

Everything is validated before a reading is returned: an error is a
:class:`~kinmodels.errors.MeasurementFileError` naming the file, the line and the column.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from pathlib import Path

import numpy as np

from kinmodels.errors import MeasurementFileError
from kinmodels.io import measurement_inputs as _inputs
from kinmodels.io.input_files import LARGE_INPUT_BYTES, read_input_as
from kinmodels.io.measurement_table import (  # noqa: F401 - the file format's
    ANGLE_UNITS,
    LENGTH_UNITS,
    POSITION_COLUMNS,
    QUATERNION_COLUMNS,
    QUATERNION_NORM_TOLERANCE,
    SETS,
    measurements_from_table,
)
from kinmodels.io.readings import Measurements  # noqa: F401 - the readings of a file
from kinmodels.kinematics.quaternions import quaternion_from_rotation, rotation_from_quaternion  # noqa: F401
from kinmodels.strict_json import strict_loads

SCHEMA = "kinmodels.measurements"
SCHEMA_VERSION = 1



_EULER = re.compile(r"^#\s*euler\s*[:=]\s*(\S+)\s*$", re.IGNORECASE)


def _euler_order(comments, source: str = "<csv>") -> str | None:
    """The order of the ``# euler: ORDER`` line among the comment lines ``(line, text)``;
    two such lines are refused (which one would hold?)."""
    found = [(line, m.group(1)) for line, text in comments
             if (m := _EULER.match(text.strip()))]
    if len(found) > 1:
        raise MeasurementFileError(f"two '# euler:' lines (lines {found[0][0]} and "
                                   f"{found[1][0]}): keep the one that holds", file=source,
                                   line=found[1][0])
    return found[0][1] if found else None


def measurements_from_csv(text: str, source: str = "<csv>", *,
                          kind_columns: dict | None = None) -> Measurements:
    """Parse CSV text (see the module docstring; ``kind_columns`` as
    :func:`~kinmodels.io.measurement_table.measurements_from_table` takes them)."""
    kept, comments = [], []
    for number, raw in enumerate(io.StringIO(text), start=1):
        stripped = raw.strip()
        if stripped and not stripped.startswith("#"):
            kept.append((number, stripped))
        elif stripped and not kept:
            comments.append((number, stripped))
    if not kept:
        raise MeasurementFileError("empty file: expected a header line", file=source)
    # one reader over every line (a reader per line costs seconds a million rows); without a
    # quote, a line's cells are what str.split gives, and the csv module's rules for quotes
    # are not needed
    split = ((line.split(",") for _, line in kept) if '"' not in text
             else csv.reader([line for _, line in kept]))
    entries = [(number, cells) for (number, _), cells in zip(kept, split)]
    (header_line, names), rows = entries[0], entries[1:]
    if " " in text or "\t" in text:  # cells padded with spaces: stripped, as a reader wants
        rows = [(ln, [c.strip() for c in cells]) for ln, cells in rows]
    names, rows = _inputs.with_metadata([c.strip() for c in names], rows,
                                        _inputs.metadata_columns(comments), source)
    return measurements_from_table(names, rows, source=source, header_line=header_line,
                                   euler_order=_euler_order(comments, source),
                                   kind_columns=kind_columns)


def _row_lines(text: str, count: int) -> list[int]:
    """The line of each element of the ``"rows"`` array of a JSON document (1-based)."""
    m = re.search(r'"rows"\s*:\s*\[', text)
    if m is None:
        return [0] * count
    decoder, pos, out = json.JSONDecoder(), m.end(), []
    line, counted = text.count("\n", 0, pos) + 1, pos  # counted up to ``counted``: linear
    for _ in range(count):
        while pos < len(text) and text[pos] in " \t\r\n,":
            pos += 1
        line += text.count("\n", counted, pos)
        counted = pos
        out.append(line)
        try:
            _, pos = decoder.raw_decode(text, pos)
        except json.JSONDecodeError:
            return out + [0] * (count - len(out))
    return out


def _numbers_not_text(names: list, table: list, source: str) -> None:
    """Refuse a string in a per-reading input column of a JSON table (``tau1``,
    ``temperature``, ...): JSON has numbers, and a CSV reader's leniency (every cell is text)
    would read ``"0.5"`` as one. The pose columns are checked by ``measurements_from_table``."""
    for i, name in enumerate(names):
        key = str(name).split("[")[0].strip().lower()
        if not _inputs.is_input_column(key):
            continue
        for line, row in table:
            if i < len(row) and isinstance(row[i], str):
                raise MeasurementFileError(f"expected a JSON number, got the string "
                                           f"{row[i][:20]!r}", file=source, line=line,
                                           column=i + 1, column_name=key)


def measurements_from_json(text: str, source: str = "<json>", *,
                           kind_columns: dict | None = None) -> Measurements:
    """Parse a JSON measurement document (see the module docstring)."""
    def error(message, line, column):
        return MeasurementFileError(message, file=source, line=line, column=column)

    data = strict_loads(text, error)
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise MeasurementFileError(f"expected a JSON object with \"schema\": {SCHEMA!r}",
                                   file=source, line=1)
    version = data.get("schema_version")
    if type(version) is not int or version != SCHEMA_VERSION:  # true == 1 in Python
        got = json.dumps(version) if isinstance(version, (bool, type(None))) else repr(version)
        raise MeasurementFileError(f"schema_version is the integer {SCHEMA_VERSION}, got "
                                   f"{got} (this kinmodels reads schema_version "
                                   f"{SCHEMA_VERSION})", file=source)
    names, rows = data.get("columns"), data.get("rows")
    if not isinstance(names, list) or not isinstance(rows, list):
        raise MeasurementFileError("expected \"columns\" (a list of names) and \"rows\" (a "
                                   "list of lists)", file=source)
    lines = _row_lines(text, len(rows))
    header_line = text.count("\n", 0, max(text.find('"columns"'), 0)) + 1
    table = []
    for line, row in zip(lines, rows):
        if not isinstance(row, list):
            raise MeasurementFileError(f"a row must be a list, got {type(row).__name__}",
                                       file=source, line=line)
        table.append((line, row))
    _numbers_not_text(names, table, source)
    metadata = data.get("metadata", {})
    if not isinstance(metadata, dict):
        raise MeasurementFileError("\"metadata\" is an object {name: value}", file=source)
    entries = [(0, f"# {k}: {v}") for k, v in metadata.items()]
    names, table = _inputs.with_metadata(names, table, _inputs.metadata_columns(entries), source)
    return measurements_from_table(names, table, source=source, header_line=header_line,
                                   euler_order=_euler_order(entries, source),
                                   kind_columns=kind_columns, json_cells=True)


#: The path that names standard input: CSV, or JSON when its first non-blank character is
#: ``{``.
STDIN = "-"


def load_measurements(path: str | os.PathLike, *,
                      kind_columns: dict | None = None) -> Measurements:
    """Read a ``.csv`` or ``.json`` measurement file (UTF-8, a byte-order mark allowed, as
    spreadsheet programs write one); ``path`` ``"-"`` reads standard input (CSV, or JSON when
    it starts with ``{``), named ``<stdin>`` in messages. ``kind_columns``: the columns of
    third-party reading kinds (:meth:`kinmodels.model.registry.Registry.kind_columns`)."""
    source = "<stdin>" if str(path) == STDIN else str(path)

    def error(reason, line, column):
        return MeasurementFileError(reason, file=source, line=line, column=column)

    text = read_input_as(path, "measurement file", LARGE_INPUT_BYTES, error)
    if str(path) == STDIN:
        reader = measurements_from_json if text.lstrip().startswith("{") else \
            measurements_from_csv
        return reader(text, source, kind_columns=kind_columns)
    path = Path(path)
    if path.suffix.lower() == ".json":
        return measurements_from_json(text, str(path), kind_columns=kind_columns)
    return measurements_from_csv(text, str(path), kind_columns=kind_columns)


# ------------------------------------------------------------------------- writing
def measurement_table(meas: Measurements) -> tuple[list[str], list[list]]:
    """Header and rows (metres, radians) of ``meas``; floats kept at full precision, a
    coordinate or orientation not measured as an empty cell (``None``)."""
    n = meas.joint_count
    names = [f"q{i}" for i in range(1, n + 1)]
    pos_mask, rot_mask = meas.position_measured(), meas.orientation_measured()
    axes = [a for a in range(3) if pos_mask[:, a].any()] if meas.kind in ("point", "pose") \
        else []
    names += [POSITION_COLUMNS[a] for a in axes]
    if meas.kind == "pose":
        names += list(QUATERNION_COLUMNS)
    labels = [k for k, v in meas.extra.items() if np.asarray(v).dtype == object]
    numbers = [k for k in meas.extra if k not in labels]
    names += numbers + labels
    written = {k: v for k, v in meas.inputs.items() if k != "torque" or
               "payload_mass" not in meas.inputs}  # torques of a payload: the payload is written
    extra, columns = _inputs.input_table(written, n, meas.count)
    names += extra + ["marker", "weight", "set"]

    def masked(values: np.ndarray, mask: np.ndarray) -> list:
        out = values.tolist()  # Python floats, all at once (a loop per cell is 30x slower)
        return out if mask.all() else [v if m else None for v, m in zip(out, mask.tolist())]

    cols = [meas.q[:, j].tolist() for j in range(n)]
    cols += [masked(meas.positions[:, a], pos_mask[:, a]) for a in axes]
    if meas.kind == "pose":
        cols += [masked(meas.quaternions[:, c], rot_mask) for c in range(4)]
    cols += [np.asarray(meas.extra[k], dtype=float).tolist() for k in numbers]
    cols += [[str(v) for v in meas.extra[k]] for k in labels]
    for j, name in enumerate(extra):
        values = np.asarray(columns[:, j])
        cols.append(values.astype(int).tolist() if name.startswith(("dir", "sequence"))
                    else values.astype(float).tolist())
    cols += [[str(m) for m in meas.markers], np.asarray(meas.weights, dtype=float).tolist(),
             [str(v) for v in meas.sets]]
    rows = [list(r) for r in zip(*cols)]
    return names, rows


def measurements_to_csv(meas: Measurements) -> str:
    names, rows = measurement_table(meas)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(names)
    # the csv module writes a float as repr does (shortest round-trip) and None as empty
    writer.writerows(rows)
    return out.getvalue()


def measurements_to_json(meas: Measurements) -> str:
    names, rows = measurement_table(meas)
    body = ",\n    ".join(json.dumps(r) for r in rows)
    return (f'{{"schema": "{SCHEMA}", "schema_version": {SCHEMA_VERSION},\n'
            f' "columns": {json.dumps(names)},\n "rows": [\n    {body}\n ]}}\n')


def measurements_text(meas: Measurements, path: str | os.PathLike) -> str:
    """The file text of ``meas`` for ``path``: JSON for ``.json``, else CSV."""
    return (measurements_to_json(meas) if Path(path).suffix.lower() == ".json"
            else measurements_to_csv(meas))
