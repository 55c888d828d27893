"""A measurement table read a column at a time: the fast path of
:func:`kinmodels.io.measurement_table.measurements_from_table`.

A million readings are ten million cells; judged one at a time in Python that takes half a
minute. Here each column is converted by numpy at once and checked by whole-array tests that
accept exactly what the cell-by-cell rules accept. Whenever a column holds anything those rules
would refuse, or anything this path does not handle, :func:`fast_cells` answers ``None`` and
the caller runs the cell-by-cell rules, which name the first bad cell by line and column: the
fast path never decides an error, and never accepts what the slow one refuses.

What a numeric cell may be (``kinmodels.numbers.ascii_float``): an ASCII decimal number of at
most ``MAX_NUMBER_TEXT`` characters. Python's ``float``, which numpy's conversion of text
uses, reads the same numbers and also digits of other scripts and underscores (``1_0``);
text that is not all ASCII, or holds an underscore, goes the slow way.
"""

from __future__ import annotations

import numpy as np

from kinmodels.numbers import MAX_NUMBER_TEXT

__all__ = ["fast_cells"]

_NUMBER_TYPES = {int, float}


def _numbers(col: tuple, optional: bool, json_cells: bool):
    """``(values (N,), empty (N,) bool)`` of one numeric column, or ``None``."""
    types = set(map(type, col))
    empty = None
    if optional and (types & {type(None)} or "" in col):
        empty = np.fromiter((v is None or v == "" for v in col), bool, len(col))
        col = tuple("nan" if e else v for v, e in zip(col, empty)) if types <= {
            str, type(None)} else tuple(float("nan") if e else v for v, e in zip(col, empty))
        types = set(map(type, col))
    if types == {str} and not json_cells:
        joined = "\n".join(col)
        if not joined.isascii() or "_" in joined or max(map(len, col)) > MAX_NUMBER_TEXT:
            return None
    elif not (types <= _NUMBER_TYPES and json_cells):
        return None  # bool is an int to numpy; text in JSON, None, lists: the slow rules
    try:  # float() of each cell in C (numpy's own conversion of text is slower)
        values = np.fromiter(map(float, col), float, len(col))
    except (ValueError, OverflowError, TypeError):
        return None
    empty = np.zeros(len(col), bool) if empty is None else empty
    if not np.all(np.isfinite(values) | empty):
        return None
    return values, empty


def fast_cells(rows: list, width: int, numeric: list[tuple[int, float, str]],
               labels: list[tuple[str, int]], json_cells: bool, sets: tuple,
               physical_limit: float):
    """``(table (N, len(numeric)), {label key: list}, lines)`` of ``rows`` (``(line,
    cells)``), or ``None`` when the cell-by-cell rules must judge them.

    ``numeric``: per numeric column ``(cell index, unit factor, check)``, ``check`` one of
    ``"physical"`` (``|value * factor| <= physical_limit``), ``"turn"`` (an angle without a
    unit within one turn), ``""``, each with ``"?"`` appended for a column whose empty cells
    mean "not measured" (NaN in the table). ``labels``: ``(key, cell index)``; ``marker`` and
    ``plane`` ids must not be empty, ``set`` is lower-cased and one of ``sets``."""
    cells = [c for _, c in rows]
    if set(map(len, cells)) != {width}:
        return None
    columns = list(zip(*cells))
    table = np.empty((len(rows), len(numeric)))
    for c, (i, factor, check) in enumerate(numeric):
        got = _numbers(columns[i], check.endswith("?"), json_cells)
        if got is None:
            return None
        values, empty = got
        check = check.rstrip("?")
        measured = values[~empty]
        if check == "physical" and not np.all(np.abs(measured * factor) <= physical_limit):
            return None
        scaled = values * factor
        if check == "turn" and not np.all(np.abs(scaled[~empty]) <= 2 * np.pi):
            return None
        table[:, c] = scaled
    out = {}
    for key, i in labels:
        col = columns[i]
        types = set(map(type, col))
        if types == {str}:
            text = [v.strip() for v in col]
        elif json_cells and types <= {str, int}:
            text = [str(v).strip() for v in col]
        else:
            return None
        if key in ("marker", "plane") and "" in text:
            return None
        if key == "set":
            lower = {t: t.lower() for t in set(text)}
            if not set(lower.values()) <= set(sets):
                return None
            text = [lower[t] for t in text]
        out[key] = text
    return table, out, [line for line, _ in rows]
