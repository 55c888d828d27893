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
from kinmodels.io.table_columns import PARALLEL_ROWS, TextRows, in_two_processes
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
    plain = _plain(text)
    if plain is not None and not _inputs.metadata_columns(plain[2]):
        header_line, header, comments, rows = plain
        return measurements_from_table([c.strip() for c in header.split(",")], rows,
                                       source=source, header_line=header_line,
                                       euler_order=_euler_order(comments, source),
                                       kind_columns=kind_columns)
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


#: What makes the lines after a header no plain table (:class:`TextRows`): a character
#: ``str.strip`` removes (besides the newline), a quote, a comment mark.
_NOT_PLAIN = (" ", "\t", "\r", "\x0b", "\x0c", "\x1c", "\x1d", "\x1e", "\x1f", "\x00", "#")


def _plain(text: str):
    """``(header line, header text, comments, TextRows)`` of CSV text whose lines after the
    header are plain (:class:`~kinmodels.io.table_columns.TextRows`), or ``None``: such a
    table is read without a list of its rows (that list alone took 6 s and 1 GB for a
    million readings). Windows line ends are read as the newlines they end in, as the
    general reader strips them."""
    if '"' in text:
        return None
    if "\r" in text:
        text = text.replace("\r\n", "\n")
    comments, start, number = [], 0, 1
    while True:  # the lines before the header, as the general reader sees them
        end = text.find("\n", start)
        if end < 0:
            return None
        stripped = text[start:end].strip()
        if stripped and not stripped.startswith("#"):
            break
        if stripped:
            comments.append((number, stripped))
        start, number = end + 1, number + 1
    start, end = end + 1, len(text) - text.endswith("\n")
    # single characters are searched at memory speed; the slice (a copy) only when needed
    if (start >= end or text[start] == "\n" or text.find("\n\n", start) >= 0
            or any(text.find(c, start) >= 0 for c in _NOT_PLAIN)
            or not (text.isascii() or text[start:end].isascii())):
        return None
    return number, stripped, comments, TextRows(text, start, end, number + 1)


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
def measurement_columns(meas: Measurements) -> tuple[list[str], list]:
    """Header and columns (metres, radians) of ``meas``: a column of numbers as ``(values,
    measured)`` (a numpy array; a bool array, or ``None`` when every row is measured), one
    of labels as a list of strings. :func:`column_values` makes Python values of them."""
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

    def masked(values: np.ndarray, mask: np.ndarray):
        return values, None if mask.all() else mask

    cols = [(meas.q[:, j], None) for j in range(n)]
    cols += [masked(meas.positions[:, a], pos_mask[:, a]) for a in axes]
    if meas.kind == "pose":
        cols += [masked(meas.quaternions[:, c], rot_mask) for c in range(4)]
    cols += [(np.asarray(meas.extra[k], dtype=float), None) for k in numbers]
    cols += [list(map(str, meas.extra[k])) for k in labels]
    for j, name in enumerate(extra):
        values = np.asarray(columns[:, j])
        cols.append((values.astype(int) if name.startswith(("dir", "sequence"))
                     else values.astype(float), None))
    cols += [list(map(str, meas.markers)), (np.asarray(meas.weights, dtype=float), None),
             list(map(str, meas.sets))]
    return names, cols


def column_values(col, start: int = 0, stop: int | None = None) -> list:
    """Python values of rows ``start:stop`` of a column of :func:`measurement_columns`
    (floats at full precision, ``None`` where not measured)."""
    if isinstance(col, list):
        return col[start:stop]
    values, mask = col
    out = values[start:stop].tolist()  # all at once: a loop per cell is 30x slower
    if mask is None:
        return out
    return [v if m else None for v, m in zip(out, mask[start:stop].tolist())]


def measurement_table(meas: Measurements) -> tuple[list[str], list[list]]:
    """Header and rows of ``meas`` (:func:`measurement_columns` a row at a time)."""
    names, cols = measurement_columns(meas)
    return names, [list(r) for r in zip(*map(column_values, cols))]


#: Characters for which the csv module quotes a cell.
_QUOTED = (",", '"', "\r", "\n")


def _cells(col, start: int, stop: int) -> list[str]:
    """Rows ``start:stop`` of a column as the csv module writes them: ``str`` of a value (of
    a float its repr, the shortest text that reads back as the same float), an empty cell
    for ``None``. A column of one number (the weights of a simulation) is formatted once: a
    float's repr costs ~0.8 us, a million of them most of a second."""
    if isinstance(col, list):
        return col[start:stop]
    values, mask = col[0][start:stop], col[1]
    if (mask is None and values.size and np.all(values == values[0])
            and values[0] != 0):  # 0.0 == -0.0, but they are two texts
        return [str(values[:1].tolist()[0])] * values.size
    if mask is None:
        return list(map(str, values.tolist()))
    return ["" if v is None else str(v) for v in column_values(col, start, stop)]


def measurements_to_csv(meas: Measurements) -> str:
    names, cols = measurement_columns(meas)
    if any(c in text for text in names + ["".join(col) for col in cols
                                          if isinstance(col, list)] for c in _QUOTED):
        out = io.StringIO()  # a cell the csv module quotes: its rules, a row at a time
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(names)
        writer.writerows(zip(*map(column_values, cols)))
        return out.getvalue()
    count = meas.count

    def text(span):
        start, stop = span
        if start == stop:
            return ""
        cells = [_cells(col, start, stop) for col in cols]
        return "\n".join(map(",".join, zip(*cells))) + "\n"

    # two cores format a million rows (ten million floats) in about half the time
    first, second = in_two_processes(text, (0, count // 2), (count // 2, count),
                                     count >= PARALLEL_ROWS)
    return ",".join(names) + "\n" + first + second


def measurements_to_json(meas: Measurements) -> str:
    names, rows = measurement_table(meas)
    body = ",\n    ".join(json.dumps(r) for r in rows)
    return (f'{{"schema": "{SCHEMA}", "schema_version": {SCHEMA_VERSION},\n'
            f' "columns": {json.dumps(names)},\n "rows": [\n    {body}\n ]}}\n')


def measurements_text(meas: Measurements, path: str | os.PathLike) -> str:
    """The file text of ``meas`` for ``path``: JSON for ``.json``, else CSV."""
    return (measurements_to_json(meas) if Path(path).suffix.lower() == ".json"
            else measurements_to_csv(meas))
