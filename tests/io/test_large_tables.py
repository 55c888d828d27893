"""Large measurement tables: the plain CSV text read a piece at a time (and half of it in a
second process), and the file written a column at a time (half of it in a second process),
give what the row-at-a-time rules give: the same readings, the same errors by line and
column, the same file text, every float read back bit for bit."""

from __future__ import annotations

import csv
import io
import os
import time

import numpy as np
import pytest

import kinmodels.io.measurement_table as table_module
import kinmodels.io.measurements as measurements_module
from kinmodels.errors import MeasurementFileError
from kinmodels.io import table_columns
from kinmodels.io.measurements import (
    measurement_table,
    measurements_from_csv,
    measurements_from_json,
    measurements_to_csv,
    measurements_to_json,
)
from kinmodels.io.table_columns import TextRows, in_two_processes

HEADER = "q1,q2[deg],q3,x,y,z[mm],marker,weight,set"


@pytest.fixture
def small_pieces(monkeypatch):
    """A second process and many pieces for a table of a few hundred rows."""
    monkeypatch.setattr(table_columns, "PARALLEL_ROWS", 1)
    monkeypatch.setattr(measurements_module, "PARALLEL_ROWS", 1)
    monkeypatch.setattr(table_columns, "PIECE_CHARS", 500)


def awkward_floats(rng, count: int) -> np.ndarray:
    """Finite doubles within the physical limit from random bit patterns (every exponent,
    17-digit reprs, subnormals), with the values whose text is special."""
    bits = rng.integers(0, 2 ** 63, size=8 * count, dtype=np.uint64) | (
        rng.integers(0, 2, size=8 * count, dtype=np.uint64) << np.uint64(63))
    values = bits.view(np.float64)
    values = values[np.isfinite(values) & (np.abs(values) <= 1e4)][:count - 8]
    special = [0.0, -0.0, 5e-324, -1e-300, 1e4, 0.1, 1 / 3, 9999.999999999998]
    return np.concatenate([special, values])


def plain_text(rng, count: int) -> str:
    q = awkward_floats(rng, 3 * count).reshape(count, 3)
    xyz = rng.uniform(-2, 2, (count, 3))
    lines = [HEADER] + [
        f"{a!r},{b!r},{c!r},{x!r},{y!r},{z!r},m{i % 3},{1 + i % 2}.5,{('train', 'TEST')[i % 2]}"
        for i, ((a, b, c), (x, y, z)) in enumerate(zip(q.tolist(), xyz.tolist()))]
    return "\n".join(lines) + "\n"


def general(text: str):
    """The readings of ``text`` by the general reader and the cell-by-cell rules."""
    mp = pytest.MonkeyPatch()
    try:
        mp.setattr(measurements_module, "_plain", lambda text: None)
        mp.setattr(table_module, "fast_cells", lambda *a, **k: None)
        return measurements_from_csv(text, "t.csv")
    finally:
        mp.undo()


def assert_same(got, want):
    for field in ("q", "positions", "weights", "lines"):
        np.testing.assert_array_equal(getattr(got, field), getattr(want, field), field)
    assert got.markers.tolist() == want.markers.tolist()
    assert got.sets.tolist() == want.sets.tolist()
    assert (got.position_mask is None) == (want.position_mask is None)


def test_a_plain_file_read_in_pieces_and_two_processes_is_the_rules_reading(small_pieces):
    text = plain_text(np.random.default_rng(1), 300)
    calls = []
    real = table_module.fast_cells
    mp = pytest.MonkeyPatch()
    mp.setattr(table_module, "fast_cells",
               lambda rows, *a: calls.append((type(rows), out := real(rows, *a))) or out)
    try:
        fast = measurements_from_csv(text, "t.csv")
    finally:
        mp.undo()
    assert calls[0][0] is TextRows and calls[0][1] is not None
    assert_same(fast, general(text))
    assert fast.lines.tolist() == list(range(2, 302))


@pytest.mark.parametrize("change", [
    lambda t: t.replace("\n", "\r\n"),                      # Windows line ends
    lambda t: "# a comment\n\n" + t,                        # lines before the header
    lambda t: t + "\n\n",                                   # blank lines at the end
    lambda t: t.replace("\n0", "\n\n0", 1),                 # a blank line among the rows
    lambda t: t.replace(",m1,", ", m1 ,"),                  # spaces around a cell
    lambda t: t.replace("\n", "\n# note\n", 3)[:-1],        # comments, no final newline
    lambda t: t.replace("q1,", "q1 ,", 1),                  # a space in the header only
    lambda t: t.replace(",m1,", ",\u00b5,"),                # a label beyond ASCII
    lambda t: t.replace(",m2,", ',"m2",'),                # a quoted cell
    lambda t: t.replace(",m0,", ",m0\x0c,"),                # a cell the rules do not strip
])
def test_a_file_read_as_the_general_reader_reads_it(change, small_pieces):
    text = change(plain_text(np.random.default_rng(2), 60))
    try:
        want = general(text)
    except MeasurementFileError as err:
        with pytest.raises(MeasurementFileError) as got:
            measurements_from_csv(text, "t.csv")
        assert str(got.value) == str(err)
        return
    assert_same(measurements_from_csv(text, "t.csv"), want)


@pytest.mark.parametrize("cell,words", [
    ("1_0", "expected a number"), ("", "expected a number"), ("2e4", "beyond any physical"),
    ("inf", "not finite"), ("0" * 101, "expected a number"), ("0x10", "expected a number"),
    ("1e", "expected a number"), ("\x00", "expected a number"),
])
def test_a_bad_cell_in_the_second_process_is_named_by_line_and_column(cell, words,
                                                                      small_pieces):
    lines = plain_text(np.random.default_rng(3), 200).split("\n")
    cells = lines[180].split(",")
    cells[2] = cell
    lines[180] = ",".join(cells)
    with pytest.raises(MeasurementFileError, match=words) as err:
        measurements_from_csv("\n".join(lines), "t.csv")
    assert (err.value.line, err.value.column) == (181, 3)


def test_a_row_of_another_width_is_named_by_its_line(small_pieces):
    lines = plain_text(np.random.default_rng(4), 200).split("\n")
    lines[150] += ",1"
    with pytest.raises(MeasurementFileError, match="row has 10 values, the header 9") as err:
        measurements_from_csv("\n".join(lines), "t.csv")
    assert err.value.line == 151


def reference_csv(meas) -> str:
    """The file as the csv module writes it, a row at a time."""
    names, rows = measurement_table(meas)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(names)
    writer.writerows(rows)
    return out.getvalue()


@pytest.mark.parametrize("parallel", [False, True])
def test_the_written_file_is_the_csv_modules_and_reads_back_bit_for_bit(parallel,
                                                                        monkeypatch):
    if parallel:
        monkeypatch.setattr(measurements_module, "PARALLEL_ROWS", 1)
    text = plain_text(np.random.default_rng(5), 400).replace("mm]", "]")  # SI: exact
    lines = text.split("\n")
    for i in range(1, 400, 7):  # coordinates not measured
        cells = lines[i].split(",")
        cells[3 + i % 3] = ""
        lines[i] = ",".join(cells)
    meas = measurements_from_csv("\n".join(lines).replace("q2[deg]", "q2"), "t.csv")
    written = measurements_to_csv(meas)
    assert written == reference_csv(meas)
    back = measurements_from_csv(written, "back.csv")
    for field in ("q", "positions", "weights"):
        assert np.array_equal(getattr(back, field).view(np.uint64),
                              getattr(meas, field).view(np.uint64)), field
    np.testing.assert_array_equal(back.position_mask, meas.position_mask)
    assert back.markers.tolist() == meas.markers.tolist()


def test_constant_columns_keep_the_sign_of_zero_and_their_type(monkeypatch):
    meas = measurements_from_csv("q1,q2,x,y,z,weight\n-0.0,0.0,1,1,2,3\n0.0,-0.0,1,1,2,3\n"
                                 "0.0,0.0,1,1,2,3\n", "t.csv")
    written = measurements_to_csv(meas)
    assert written == reference_csv(meas)
    assert written.splitlines()[1].startswith("-0.0,0.0,1.0,1.0,2.0,") and ",3.0," in written


def test_a_label_the_csv_module_quotes_is_written_by_it():
    meas = measurements_from_csv('q1,x,y,z,marker\n0.5,1,2,3,"a,b"\n0.25,1,2,3,"say ""hi"""\n',
                                 "t.csv")
    written = measurements_to_csv(meas)
    assert written == reference_csv(meas) and '"a,b"' in written
    assert measurements_from_csv(written, "back").markers.tolist() == ["a,b", 'say "hi"']


def test_json_reads_the_json_it_writes():
    meas = measurements_from_csv(plain_text(np.random.default_rng(6), 50), "t.csv")
    back = measurements_from_json(measurements_to_json(meas), "t.json")
    assert np.array_equal(back.q.view(np.uint64), meas.q.view(np.uint64))


def test_the_second_half_is_computed_here_when_the_child_fails():
    parent = os.getpid()

    def square_here(x):
        if os.getpid() != parent:
            raise RuntimeError("only in the child")
        return x * x

    assert in_two_processes(square_here, 3, 4) == (9, 16)
    assert in_two_processes(lambda x: (lambda: x), 1, 2)[1]() == 2  # a result no pickle takes
    assert in_two_processes(lambda x: x + 1, 1, 2, parallel=False) == (2, 3)


def test_a_child_that_never_answers_is_ended_and_its_half_computed_here(monkeypatch):
    monkeypatch.setattr(table_columns, "CHILD_WAIT", (1.0, 0.2))
    parent = os.getpid()

    def stuck_in_the_child(x):
        if os.getpid() != parent:
            time.sleep(60)
        return -x

    started = time.monotonic()
    assert in_two_processes(stuck_in_the_child, 1, 2) == (-1, -2)
    assert time.monotonic() - started < 10
