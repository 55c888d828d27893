"""Parameter tables: a model's parameter vector as a file, by parameter name.

Two formats, chosen by the file's suffix (``.json`` or ``.csv``; any other suffix: JSON if the
first non-blank character is ``{``, else CSV):

* JSON: one object ``{"name": value, ...}`` with the model's parameter names; the wrapped form
  ``{"structure": ..., "parameters": {"name": value, ...}}`` (what ``kinmodels simulate``
  writes) is read too, its other keys ignored;
* CSV: one ``name,value`` row per parameter; blank lines and lines starting with ``#`` are
  skipped, and a first row ``name,value`` is a header.

A name may carry a unit in brackets, ``d1[mm]`` or ``alpha2[deg]`` (lengths ``m, cm, mm, um,
µm, in``; angles ``rad, mrad, urad, µrad, deg``; micro also as the Greek μ); the
value is converted to SI (metres, radians); without one it is SI. The path ``-`` reads
standard input (read once, so the names and the values come from the same text).

Every value must be a finite number (JSON ``true``/``false`` are not numbers), every name one of
the model's, each exactly once. Omitted ``base_*`` and ``tool_*`` entries are zero (the base and
tool frames at identity), with a note; any other name missing is an error naming it. A
violation raises
:class:`ParameterTableError` naming the file, the 1-based line and column where it can, and
the parameter. Pure Python and numpy; the names come from the caller (``model.parameter_names``).
"""

from __future__ import annotations

import csv
import difflib
import io
import json
import math
import os
import re
from pathlib import Path

import numpy as np

from kinmodels.errors import ParameterError, ParameterTableError, ShapeError
from kinmodels.io.chain_io import write_atomic
from kinmodels.io.input_files import SMALL_INPUT_BYTES, read_input_as
from kinmodels.io.measurement_table import ANGLE_UNITS, LENGTH_UNITS
from kinmodels.numbers import ascii_float
from kinmodels.strict_json import strict_loads

FORMATS = ("json", "csv")
#: The path of standard input.
STDIN = "-"
#: The prefixes of the base and tool frames' parameters, zero when a table omits them.
FRAME_PREFIXES = ("base_", "tool_")
_UNIT = re.compile(r"^(.*?)\s*\[([^\]]*)\]$")
#: Standard input as read once: ``[stream, text]`` (the stream held, so a new stream is
#: never taken for it).
_STDIN_TEXT: list = [None, ""]


def _text_of(path) -> str:
    """The text of the table file ``path`` (standard input for ``-``, read once per stream)."""
    def error(reason, line, column):
        return ParameterTableError(reason, file=_source(path), line=line, column=column)

    if str(path) == STDIN:
        import sys

        if _STDIN_TEXT[0] is not sys.stdin:
            text = read_input_as(STDIN, "parameter table", SMALL_INPUT_BYTES, error)
            _STDIN_TEXT[:] = [sys.stdin, text]
        return _STDIN_TEXT[1]
    return read_input_as(path, "parameter table", SMALL_INPUT_BYTES, error)


def _source(path) -> str:
    return "<stdin>" if str(path) == STDIN else str(path)


def split_unit(name: str) -> tuple[str, str | None]:
    """``"d1[mm]"`` as ``("d1", "mm")``; a name without brackets as ``(name, None)``."""
    m = _UNIT.match(name)
    return (m.group(1).strip(), m.group(2).strip()) if m else (name, None)


def names_fit(table: set | tuple, names) -> bool:
    """Whether a table holding the parameter names ``table`` (units stripped) is one of
    ``names``: none unknown, and none missing but ``base_*`` and ``tool_*`` ones."""
    table, names = set(table), set(names)
    return table <= names and all(n.startswith(FRAME_PREFIXES) for n in names - table)


def mismatch(table, names) -> str | None:
    """In words, the names of a table (``table``) that are not ``names`` and the ``names``
    missing from it (``base_*`` and ``tool_*`` may be); ``None`` if they fit."""
    table, names = list(table), tuple(names)
    unknown = [n for n in table if n not in names]
    missing = [n for n in names if n not in table and not n.startswith(FRAME_PREFIXES)]
    parts = []
    if unknown:
        parts.append("unknown " + ", ".join(
            n + (f" (did you mean {close[0]!r}?)" if (close := difflib.get_close_matches(
                n, names, n=1)) else "") for n in unknown))
    if missing:
        parts.append("missing " + ", ".join(missing))
    return "; ".join(parts) or None


def table_format(path: str | os.PathLike, text: str | None = None) -> str:
    """``"json"`` or ``"csv"`` for a path (by suffix, else by the text's first character)."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix in FORMATS:
        return suffix
    return "json" if text is not None and text.lstrip().startswith("{") else "csv"


def read_parameter_table(path: str | os.PathLike, names, *, units=None,
                         notes: list | None = None) -> np.ndarray:
    """The values ``(k,)`` of a table file in the order of ``names`` (the model's parameter
    names for its structure), in SI. ``units`` (the model's ``parameter_units``, ``"m"`` or
    ``"rad"`` per name), if given, checks that a name's unit is of its kind. ``notes``, if
    given, receives what was assumed (omitted base and tool entries). Raises
    :class:`ParameterTableError`."""
    text = _text_of(path)
    return parse_parameter_table(text, names, source=_source(path),
                                 fmt=table_format(path, text), units=units, notes=notes)


def table_names(path: str | os.PathLike) -> tuple[str, ...]:
    """The parameter names a table file holds, in file order, without their units. Raises
    :class:`ParameterTableError` for an unreadable or malformed table."""
    text = _text_of(path)
    fmt = table_format(path, text)
    entries = (_json_entries(text, _source(path)) if fmt == "json"
               else _csv_entries(text, _source(path)))
    return tuple(split_unit(str(e[0]))[0] for e in entries)


def parse_parameter_table(text: str, names, *, source: str = "<table>",
                          fmt: str = "json", units=None, notes: list | None = None) -> np.ndarray:
    """:func:`read_parameter_table` of a string in format ``fmt`` (``"json"`` or ``"csv"``)."""
    if fmt not in FORMATS:
        raise ParameterError(f"unknown table format {fmt!r}; expected one of {FORMATS}",
                             parameter="fmt")
    entries = _json_entries(text, source) if fmt == "json" else _csv_entries(text, source)
    return _values_in_order(entries, tuple(names), source,
                            None if units is None else tuple(units), notes)


def table_structure(path: str | os.PathLike) -> str | None:
    """The ``"structure"`` string a wrapped JSON table carries, else ``None``."""
    try:
        text = _text_of(path)
        if table_format(path, text) != "json":
            return None
        data = strict_loads(text, lambda message, line, column: ParameterTableError(
            message, file=_source(path), line=line, column=column))
    except ParameterTableError:
        return None
    s = data.get("structure") if isinstance(data, dict) else None
    return s if isinstance(s, str) else None


# ------------------------------------------------------------------------------ reading
def _json_entries(text: str, source: str) -> list[tuple]:
    """``(name, value, line, name column, value column, False)`` of each key of the JSON
    object, in file order (the value's column is the key's: the key starts its entry)."""
    def pairs(items):
        return ("__pairs__", items)

    def error(message, line, column):
        return ParameterTableError(message.replace("invalid JSON", "not valid JSON"),
                                   file=source, line=line, column=column)

    data = strict_loads(text, error, object_pairs_hook=pairs)
    if not (isinstance(data, tuple) and data[0] == "__pairs__"):
        raise ParameterTableError("expected a JSON object {\"name\": value, ...}",
                                  file=source, line=1, column=1)
    items = data[1]
    wrapped = dict(items).get("parameters")
    if isinstance(wrapped, tuple) and wrapped[0] == "__pairs__":
        items = wrapped[1]
    out, seen = [], {}
    for name, value in items:
        k = seen.get(name, 0)
        seen[name] = k + 1
        line, col = _locate_key(text, name, k)
        out.append((name, value, line, col, col, False))
    return out


def _locate_key(text: str, name: str, occurrence: int) -> tuple[int | None, int | None]:
    """1-based line and column of the ``occurrence``-th (0-based) ``"name":`` in ``text``."""
    pattern = re.compile(re.escape(json.dumps(name)) + r"\s*:")
    for k, m in enumerate(pattern.finditer(text)):
        if k == occurrence:
            line = text.count("\n", 0, m.start()) + 1
            return line, m.start() - (text.rfind("\n", 0, m.start()) + 1) + 1
    return None, None


def _csv_entries(text: str, source: str) -> list[tuple]:
    out, first = [], True
    for lineno, raw in enumerate(io.StringIO(text), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        try:
            row = next(csv.reader([raw]))
        except csv.Error as exc:
            raise ParameterTableError(f"not a CSV row: {exc}", file=source,
                                      line=lineno) from None
        cells = [c.strip() for c in row]
        if first and [c.lower() for c in cells] == ["name", "value"]:
            first = False
            continue
        first = False
        if len(cells) != 2:
            raise ParameterTableError(f"expected 2 cells 'name,value', got {len(cells)}",
                                      file=source, line=lineno,
                                      column=3 if len(cells) > 2 else None)
        if not cells[0]:
            raise ParameterTableError("empty parameter name", file=source, line=lineno,
                                      column=1)
        out.append((cells[0], cells[1], lineno, 1, 2, True))
    if not out:
        raise ParameterTableError("no 'name,value' rows", file=source)
    return out


def _number(value, text: bool, name: str, source: str, line, column) -> float:
    """A finite float from a CSV cell (``text``) or a JSON value (a JSON string is no number)."""
    if text:
        try:
            x = ascii_float(value)
        except ValueError:
            raise ParameterTableError(f"expected a number, got {value!r}", file=source,
                                      line=line, column=column, parameter=name) from None
    elif isinstance(value, bool) or not isinstance(value, (int, float)):
        shown = "a JSON object" if isinstance(value, tuple) else repr(value)
        raise ParameterTableError(f"expected a number, got {shown}", file=source, line=line,
                                  column=column, parameter=name)
    else:
        try:
            x = float(value)
        except OverflowError:  # a JSON integer beyond float range
            x = math.inf
    if not math.isfinite(x):
        raise ParameterTableError(f"expected a finite number, got {value!r}", file=source,
                                  line=line, column=column, parameter=name)
    return x


def _unit_factor(unit: str, kind: str | None, name: str, source, line, column) -> float:
    """The SI factor of ``unit`` on parameter ``name`` of unit ``kind`` (``"m"``, ``"rad"``, or
    ``None``: any length or angle unit)."""
    allowed = {"m": LENGTH_UNITS, "rad": ANGLE_UNITS}.get(kind, LENGTH_UNITS | ANGLE_UNITS)
    if unit not in allowed:
        what = {"m": "a length", "rad": "an angle"}.get(kind, "a length or an angle")
        raise ParameterTableError(f"unknown unit [{unit}]: {name} is {what}, in "
                                  f"{', '.join(allowed)}", file=source, line=line,
                                  column=column, parameter=name)
    return allowed[unit]


#: Largest magnitude of a table's value (SI). Not the 10 km of measurement files: DH's ``d``
#: across nearly parallel axes reaches hundreds of metres legitimately. Beyond 1e12 the
#: round-off of the value itself (1e12 x 2.2e-16) passes 0.2 mm or 0.2 mrad, and near
#: 1e308 forward kinematics overflows to inf.
TABLE_LIMIT = 1e12


def _values_in_order(entries, names: tuple[str, ...], source: str, units=None,
                     notes: list | None = None) -> np.ndarray:
    index = {n: i for i, n in enumerate(names)}
    values: list[float | None] = [None] * len(names)
    where: dict[str, int | None] = {}
    for given, value, line, name_col, col, text in entries:
        name, unit = split_unit(given)
        if name not in index:
            close = difflib.get_close_matches(name, names, n=3)
            hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
            raise ParameterTableError(f"unknown parameter name{hint} (the model's names: "
                                      f"{', '.join(names)})", file=source, line=line,
                                      column=name_col, parameter=name)
        if values[index[name]] is not None:
            first = where[name]
            raise ParameterTableError(
                "given twice" + (f" (first on line {first})" if first is not None else ""),
                file=source, line=line, column=name_col, parameter=name)
        where[name] = line
        factor = 1.0 if unit is None else _unit_factor(
            unit, None if units is None else units[index[name]], name, source, line, name_col)
        values[index[name]] = _number(value, text, given, source, line, col) * factor
        if not abs(values[index[name]]) <= TABLE_LIMIT:
            raise ParameterTableError(
                f"{given} = {values[index[name]]:g} is beyond {TABLE_LIMIT:g} in SI units, where "
                "the round-off of the value alone passes 0.2 mm or 0.2 mrad: a unit or a cell "
                "gone wrong?", file=source, line=line, column=col, parameter=name)
    missing = [n for n, v in zip(names, values) if v is None]
    frames = [n for n in missing if n.startswith(FRAME_PREFIXES)]
    missing = [n for n in missing if n not in frames]
    if missing:
        raise ParameterTableError(f"missing {len(missing)} parameter(s): {', '.join(missing)}",
                                  file=source)
    if frames:
        for n in frames:
            values[index[n]] = 0.0
        if notes is not None:
            notes.append(f"{source}: {', '.join(frames)} not given: zero (the "
                         f"{' and '.join(sorted({n.split('_')[0] for n in frames}))} frame at "
                         "identity)")
    return np.array(values, dtype=float)


# ------------------------------------------------------------------------------ writing
def table_text(names, values, fmt: str = "json") -> str:
    """A table's text: JSON object or ``name,value`` CSV with a header; values in full
    precision (``repr`` of the float, which reads back exactly)."""
    names, values = tuple(names), np.asarray(values, dtype=float)
    if values.shape != (len(names),):
        raise ShapeError(f"{len(names)} names but values of shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ParameterError("a parameter table holds finite values only")
    if not np.all(np.abs(values) <= TABLE_LIMIT):  # what reading it back would refuse
        name = names[int(np.argmax(np.abs(values)))]
        raise ParameterError(f"a parameter table holds values within {TABLE_LIMIT:g} only: "
                             f"{name} is {float(values[names.index(name)]):g}", parameter=name)
    if fmt == "json":
        return json.dumps({n: float(v) for n, v in zip(names, values)}, indent=2) + "\n"
    if fmt == "csv":
        return "name,value\n" + "".join(f"{n},{float(v)!r}\n" for n, v in zip(names, values))
    raise ParameterError(f"unknown table format {fmt!r}; expected one of {FORMATS}",
                         parameter="fmt")


def write_parameter_table(path: str | os.PathLike, names, values, fmt: str | None = None) -> None:
    """Write a table atomically (format from the suffix unless given; other suffixes JSON)."""
    fmt = fmt or ("csv" if Path(path).suffix.lower() == ".csv" else "json")
    write_atomic(path, table_text(names, values, fmt))
