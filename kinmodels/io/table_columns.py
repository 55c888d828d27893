"""A measurement table read a column at a time: the fast path of
:func:`kinmodels.io.measurement_table.measurements_from_table`.

A million readings are ten million cells; judged one at a time in Python that takes half a
minute. Here each column is converted by numpy at once and checked by whole-array tests that
accept exactly what the cell-by-cell rules accept. Whenever a column holds anything those rules
would refuse, or anything this path does not handle, :func:`fast_cells` answers ``None`` and
the caller runs the cell-by-cell rules, which name the first bad cell by line and column: the
fast path never decides an error, and never accepts what the slow one refuses.

Plain CSV text (:class:`TextRows`) is read without a list of its rows: a piece of text at a
time, its numbers by numpy's ``loadtxt``, half of the pieces in a second process
(:func:`in_two_processes`).

What a numeric cell may be (``kinmodels.numbers.ascii_float``): an ASCII decimal number of at
most ``MAX_NUMBER_TEXT`` characters. Python's ``float``, which numpy's conversion of text
uses, reads the same numbers and also digits of other scripts and underscores (``1_0``);
text that is not all ASCII, or holds an underscore, goes the slow way.
"""

from __future__ import annotations

import io
import os
import pickle
import select
import signal
import sys
import time

import numpy as np

from kinmodels.numbers import MAX_NUMBER_TEXT

__all__ = ["fast_cells", "TextRows", "in_two_processes"]

#: Below this many rows a second process saves too little to be worth one (a fork, answer
#: and wait of a process holding a million readings and their text took 17 ms).
PARALLEL_ROWS = 50_000
#: How long the child of :func:`in_two_processes` may take: this factor times the time this
#: process took for its half, plus these seconds (its half is as large: it takes about as
#: long).
CHILD_WAIT = (4.0, 5.0)
#: Characters of CSV text judged at a time (~22 000 rows of 12 cells): a million readings
#: parsed with 0.5 GB peak, where a list of every row's cells took 1.9 GB.
PIECE_CHARS = 4 << 20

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
    if isinstance(rows, TextRows):
        return rows.fast_cells(width, numeric, labels, sets, physical_limit)
    cells = [c for _, c in rows]
    if set(map(len, cells)) != {width}:
        return None
    got = fast_columns(list(zip(*cells)), len(rows), numeric, labels, json_cells, sets,
                       physical_limit)
    return None if got is None else (*got, [line for line, _ in rows])


def fast_columns(columns, count: int, numeric, labels, json_cells: bool, sets: tuple,
                 physical_limit: float, converted=None):
    """``(table, {label key: list})`` of the cell ``columns`` (indexed by cell index,
    ``count`` rows each), or ``None``; ``numeric`` and ``labels`` as :func:`fast_cells`
    takes them. ``converted``: ``{cell index: values}`` of numeric columns already read as
    floats from text the rules accept (no empty cell), only their values still to check."""
    converted = converted or {}
    table = np.empty((count, len(numeric)))
    for c, (i, factor, check) in enumerate(numeric):
        if i in converted:
            values, empty = converted[i], np.zeros(count, bool)
            if not np.all(np.isfinite(values)):
                return None
        elif (got := _numbers(columns[i], check.endswith("?"), json_cells)) is None:
            return None
        else:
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
    return table, out


class TextRows:
    """The rows of plain CSV text: the lines of ``text[start:end]`` (the first on line
    ``first_line``), which hold no quote, comment, blank line, whitespace other than the
    newlines, or character beyond ASCII, so that a row's cells are its line split at commas,
    as the general reader splits them. The ``(line, cells)`` list is built only when
    something asks for it (the cell-by-cell rules, an error message); :meth:`fast_cells`
    reads the text a piece at a time without it."""

    def __init__(self, text: str, start: int, end: int, first_line: int):
        self.text, self.start, self.end, self.first_line = text, start, end, first_line
        self.count = text.count("\n", start, end) + 1
        self._rows = None

    def rows(self) -> list:
        if self._rows is None:
            self._rows = [(self.first_line + i, line.split(",")) for i, line in
                          enumerate(self.text[self.start:self.end].split("\n"))]
        return self._rows

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, i):
        return self.rows()[i]

    def __iter__(self):
        return iter(self.rows())

    def fast_cells(self, width, numeric, labels, sets, physical_limit):
        """:func:`fast_cells` of these rows."""
        text, starts = self.text, [self.start]
        while 0 <= (end := text.find("\n", starts[-1] + PIECE_CHARS, self.end)):
            starts.append(end + 1)
        pieces = list(zip(starts, [b - 1 for b in starts[1:]] + [self.end]))

        def judged(part):
            out = []
            for a, b in part:
                got = _piece(text[a:b], width, numeric, labels, sets, physical_limit)
                if got is None:
                    return None
                out.append(got)
            return out

        half = len(pieces) // 2
        done = in_two_processes(judged, pieces[:half], pieces[half:],
                                self.count >= PARALLEL_ROWS)
        if None in done:
            return None
        parts = done[0] + done[1]
        table = np.concatenate([t for t, _ in parts])
        out = {key: [v for _, got in parts for v in got[key]] for key, _ in labels}
        return table, out, list(range(self.first_line, self.first_line + self.count))


def _piece(text: str, width: int, numeric, labels, sets, physical_limit):
    """:func:`fast_columns` of the lines of ``text``. Where no numeric cell is empty, numpy's
    ``loadtxt`` (C) reads them in half the time of ``float`` per cell (4.7 against 10 us
    a row of 12 cells); it reads numbers as ``float`` does, without its underscores, and
    the text holds no whitespace to strip."""
    data = np.frombuffer(text.encode("ascii"), np.uint8)
    sep = np.flatnonzero((data == 44) | (data == 10))  # commas and newlines
    if (len(sep) + 1) % width:
        return None
    kinds = np.append(data[sep], 10).reshape(-1, width)
    if not (np.all(kinds[:, :-1] == 44) and np.all(kinds[:, -1] == 10)):
        return None  # a row of another width than the header's
    ends = np.append(sep, len(data)).reshape(-1, width)
    begins = np.concatenate(([0], sep + 1)).reshape(-1, width)
    sizes, count = ends - begins, len(ends)
    number_cols = sorted({i for i, _, _ in numeric})
    if number_cols and sizes[:, number_cols].max() > MAX_NUMBER_TEXT:
        return None
    converted = {}
    if number_cols and sizes[:, number_cols].min() > 0:
        try:
            values = np.loadtxt(io.StringIO(text), delimiter=",", usecols=number_cols,
                                comments=None, ndmin=2)
        except ValueError:
            return None
        converted = dict(zip(number_cols, values.T))
    wanted = {i for _, i in labels} | (set() if converted else set(number_cols))
    columns = {i: [text[a:b] for a, b in zip(begins[:, i].tolist(), ends[:, i].tolist())]
               for i in wanted}
    return fast_columns(columns, count, numeric, labels, False, sets, physical_limit,
                        converted)


def in_two_processes(func, first, second, parallel: bool = True) -> tuple:
    """``(func(first), func(second))``, the second computed in a forked child while this
    process computes the first, on Linux and when ``parallel``: two cores judge a million
    rows in about half the time. Anything going wrong in the child (an exception, a signal,
    a result that does not pickle, no answer within :data:`CHILD_WAIT` of this process's
    own time: a lock some other thread held at the fork) makes this process end it and
    compute the second itself."""
    if not parallel or not sys.platform.startswith("linux"):
        return func(first), func(second)
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: the result through the pipe, then exit without cleanup
        code = 1
        try:
            os.close(read_end)
            data = pickle.dumps(func(second), protocol=pickle.HIGHEST_PROTOCOL)
            with os.fdopen(write_end, "wb") as pipe:
                pipe.write(data)
            code = 0
        finally:
            os._exit(code)
    os.close(write_end)
    chunks, ended = [], False
    try:
        started = time.monotonic()
        result = func(first)
        factor, slack = CHILD_WAIT
        deadline = time.monotonic() + factor * (time.monotonic() - started) + slack
        while (left := deadline - time.monotonic()) > 0 and select.select(
                [read_end], [], [], left)[0]:
            chunk = os.read(read_end, 16 << 20)
            if not chunk:
                ended = True
                break
            chunks.append(chunk)
    finally:
        os.close(read_end)
        if not ended:
            os.kill(pid, signal.SIGKILL)
        _, status = os.waitpid(pid, 0)
    if not ended or status != 0 or not chunks:
        return result, func(second)
    return result, pickle.loads(b"".join(chunks))
