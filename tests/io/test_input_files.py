"""kinmodels/io/input_files.py: an input is a regular file of bounded size, read as UTF-8; a
FIFO (which blocked forever), /dev/zero (which filled the memory), a folder or a non-UTF-8 byte
get an InputFileError naming the file."""

import io
import os
import re
import sys

import pytest

from kinmodels.errors import InputFileError
from kinmodels.io.input_files import read_input_bytes, read_input_text


def test_a_regular_file_is_read_and_its_bom_dropped(tmp_path):
    path = tmp_path / "a.csv"
    path.write_bytes(b"\xef\xbb\xbfq1,x\n0.1,2\n")
    assert read_input_text(path, "measurement file") == "q1,x\n0.1,2\n"


@pytest.mark.parametrize("special,words", [
    ("fifo", "is a FIFO (named pipe), not a regular file"),
    ("/dev/zero", "is a character device, not a regular file"),
    ("folder", "is a folder, not a regular file"),
    ("missing", "no such chain file"),
])
def test_what_is_not_a_regular_file_is_named(tmp_path, special, words):
    if special == "fifo":
        path = tmp_path / "pipe"
        os.mkfifo(path)  # nothing ever writes to it: reading it blocked forever
    elif special == "folder":
        path = tmp_path
    elif special == "missing":
        path = tmp_path / "none.json"
    else:
        path = special
    with pytest.raises(InputFileError, match=re.escape(words)) as err:
        read_input_text(path, "chain file")
    assert err.value.file == str(path)


def test_a_file_over_the_limit_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "big.csv"
    path.write_bytes(b"x" * 2048)
    with pytest.raises(InputFileError, match=r"holds 0\.0 MiB, more than"):
        read_input_bytes(path, "measurement file", limit=1024)
    assert len(read_input_bytes(path, "measurement file", limit=2048)) == 2048


def test_a_byte_that_is_not_utf8_is_named_by_line_and_column(tmp_path):
    path = tmp_path / "latin1.csv"
    path.write_bytes("q1,x\n0.1,2\n0.2,3 µ\n".encode("latin-1"))
    with pytest.raises(InputFileError) as err:
        read_input_text(path, "measurement file")
    assert err.value.line == 3 and "column 7: byte 0xb5 is not UTF-8" in str(err.value)


def test_dash_reads_standard_input_under_the_same_limit(monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"q1\n1\n")))
    assert read_input_text("-", "measurement file") == "q1\n1\n"
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"y" * 100)))
    with pytest.raises(InputFileError, match="more than"):
        read_input_bytes("-", "measurement file", limit=10)
