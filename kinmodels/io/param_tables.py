"""Parameter tables: a model's parameter vector as a file, by parameter name.

Two formats, chosen by the file's suffix (``.json`` or ``.csv``; any other suffix: JSON if the
first non-blank character is ``{``, else CSV):

* JSON: one object ``{"name": value, ...}`` with the model's parameter names; the wrapped form
  ``{"structure": ..., "parameters": {"name": value, ...}}`` (what ``kinmodels simulate``
  writes) is read too, its other keys ignored;
* CSV: one ``name,value`` row per parameter; blank lines and lines starting with ``#`` are
  skipped, and a first row ``name,value`` is a header.

Every value must be a finite number (JSON ``true``/``false`` are not numbers), every name one of
the model's, each exactly once, and none missing. A violation raises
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
from kinmodels.numbers import ascii_float

FORMATS = ("json", "csv")


def table_format(path: str | os.PathLike, text: str | None = None) -> str:
    """``"json"`` or ``"csv"`` for a path (by suffix, else by the text's first character)."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix in FORMATS:
        return suffix
    return "json" if text is not None and text.lstrip().startswith("{") else "csv"


def read_parameter_table(path: str | os.PathLike, names) -> np.ndarray:
    """The values ``(k,)`` of a table file in the order of ``names`` (the model's parameter
    names for its structure). Raises :class:`ParameterTableError`."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterTableError(f"cannot read the table: {exc}", file=str(path)) from None
    return parse_parameter_table(text, names, source=str(path),
                                 fmt=table_format(path, text))


def table_names(path: str | os.PathLike) -> tuple[str, ...]:
    """The parameter names a table file holds, in file order. Raises
    :class:`ParameterTableError` for an unreadable or malformed table."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterTableError(f"cannot read the table: {exc}", file=str(path)) from None
    fmt = table_format(path, text)
    entries = _json_entries(text, str(path)) if fmt == "json" else _csv_entries(text, str(path))
    return tuple(str(e[0]) for e in entries)


def parse_parameter_table(text: str, names, *, source: str = "<table>",
                          fmt: str = "json") -> np.ndarray:
    """:func:`read_parameter_table` of a string in format ``fmt`` (``"json"`` or ``"csv"``)."""
    if fmt not in FORMATS:
        raise ParameterError(f"unknown table format {fmt!r}; expected one of {FORMATS}",
                             parameter="fmt")
    entries = _json_entries(text, source) if fmt == "json" else _csv_entries(text, source)
    return _values_in_order(entries, tuple(names), source)


def table_structure(path: str | os.PathLike) -> str | None:
    """The ``"structure"`` string a wrapped JSON table carries, else ``None``."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
        if table_format(path, text) != "json":
            return None
        data = json.loads(text)
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    s = data.get("structure") if isinstance(data, dict) else None
    return s if isinstance(s, str) else None


# ------------------------------------------------------------------------------ reading
def _json_entries(text: str, source: str) -> list[tuple]:
    """``(name, value, line, name column, value column, False)`` of each key of the JSON
    object, in file order (the value's column is the key's: the key starts its entry)."""
    def pairs(items):
        return ("__pairs__", items)

    try:
        data = json.loads(text, object_pairs_hook=pairs)
    except json.JSONDecodeError as exc:
        raise ParameterTableError(f"not valid JSON: {exc.msg}", file=source, line=exc.lineno,
                                  column=exc.colno) from None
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


def _values_in_order(entries, names: tuple[str, ...], source: str) -> np.ndarray:
    index = {n: i for i, n in enumerate(names)}
    values: list[float | None] = [None] * len(names)
    where: dict[str, int | None] = {}
    for name, value, line, name_col, col, text in entries:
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
        values[index[name]] = _number(value, text, name, source, line, col)
    missing = [n for n, v in zip(names, values) if v is None]
    if missing:
        raise ParameterTableError(f"missing {len(missing)} parameter(s): {', '.join(missing)}",
                                  file=source)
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
