"""Reading an input file as what it claims to be: a regular file of bounded size, as UTF-8
text.

A FIFO named as an input blocks ``open`` until a writer comes, forever; ``/dev/zero`` is endless
and fills the memory; both pass ``Path.exists``. :func:`read_input_bytes` opens without blocking,
checks the opened descriptor (so a file swapped for a FIFO after a check cannot slip through),
and reads at most the limit of the input's kind plus one byte. ``-`` reads standard input, under
the same limit.
"""

from __future__ import annotations

import os
import stat
import sys

from kinmodels.errors import InputFileError

__all__ = ["MIB", "SMALL_INPUT_BYTES", "LARGE_INPUT_BYTES", "read_input_bytes",
           "read_input_text", "read_input_as", "check_input_file", "stdin_digest", "STDIN"]

# Each InputFileError raised here also carries ``reason`` (its message without the file and
# line) and ``column`` (1-based, or None), so that a reader of one kind of file can raise its
# own error type (ChainFileError, MeasurementFileError, ...) with the same words.

MIB = 1 << 20
#: Chain files, parameter tables, configuration lists, plugin files: a 100-joint chain file is
#: ~30 kB; 64 MiB is three decades of room and still reads in a second.
SMALL_INPUT_BYTES = 64 * MIB
#: Measurement files: a million readings of a 7-joint pose are ~150 MB as CSV and about twice
#: that as JSON; 1 GiB leaves room for twice that, and stays within the 2 GB a calibration of
#: that size may use.
LARGE_INPUT_BYTES = 1024 * MIB
#: The name that reads standard input.
STDIN = "-"

#: What this process read from standard input (it can be read once): its SHA-256 and size,
#: for the provenance of a report (:func:`stdin_digest`), and the stream read (a weak
#: reference: a stream put in place of standard input, as a test runner does, is another).
_STDIN_READ: dict = {}

_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISDIR, "a folder"))


def _error(message: str, name: str, line: int | None = None,
           column: int | None = None) -> InputFileError:
    err = InputFileError(message if column is None else f"column {column}: {message}",
                         file=name, line=line)
    err.reason, err.column = message, column
    return err


def what_it_is(mode: int) -> str:
    """What a file of ``os.stat`` mode ``mode`` is, in words, when it is no regular file."""
    return next((words for test, words in _KINDS if test(mode)), "not a regular file")


def read_input_bytes(path, what: str, limit: int = SMALL_INPUT_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (or of standard input for ``"-"``), at most
    ``limit``. ``what`` names the input in messages ("measurement file").

    Raises :class:`~kinmodels.errors.InputFileError`: missing or unreadable; a FIFO, device,
    socket or folder; more than ``limit`` bytes (with the size, and the limit).
    """
    name = str(path)
    if name == STDIN:
        stream = getattr(sys.stdin, "buffer", None)  # a text stream put in place of stdin
        try:
            data = (stream.read(limit + 1) if stream is not None
                    else sys.stdin.read(limit + 1).encode("utf-8", "surrogatepass"))
        except OSError as exc:
            raise _error(f"cannot read the {what}: {exc.strerror or exc}", name) from None
        data = _within(data, name, what, limit)
        import hashlib  # standard input only: a file is hashed from its path
        import weakref

        _STDIN_READ.update(stream=weakref.ref(sys.stdin), size=len(data),
                           sha256=hashlib.sha256(data).hexdigest())
        return data
    fd = _opened(lambda: os.open(name, os.O_RDONLY | os.O_NONBLOCK |
                                 getattr(os, "O_CLOEXEC", 0)), name, what)
    try:
        _check_regular(os.fstat(fd), name, what, limit)
        os.set_blocking(fd, True)
        chunks, left = [], limit + 1
        while left > 0:
            chunk = os.read(fd, min(left, 16 * MIB))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except InputFileError:
        raise
    except OSError as exc:
        raise _error(f"cannot read the {what}: {exc.strerror or exc}", name) from None
    finally:
        os.close(fd)
    return _within(b"".join(chunks), name, what, limit)


def stdin_digest() -> tuple[str, int] | None:
    """The SHA-256 (hex) and size of what :func:`read_input_bytes` read from standard input
    (the stream that is standard input now); ``None`` if it read none."""
    if not _STDIN_READ or _STDIN_READ["stream"]() is not sys.stdin:
        return None
    return _STDIN_READ["sha256"], _STDIN_READ["size"]


def check_input_file(path, what: str, limit: int = SMALL_INPUT_BYTES) -> None:
    """For an input that another reader opens (Python's import, Pinocchio's URDF parser):
    raise :class:`~kinmodels.errors.InputFileError` unless ``path`` is a regular file of at
    most ``limit`` bytes, in the words of :func:`read_input_bytes`."""
    name = str(path)
    _check_regular(_opened(lambda: os.stat(name), name, what), name, what, limit)


def _opened(call, name: str, what: str):
    """``call()`` (an open or a stat of ``name``), its ``OSError`` the input's error."""
    try:
        return call()
    except FileNotFoundError:
        raise _error(f"no such {what}", name) from None
    except OSError as exc:
        raise _error(f"cannot read the {what}: {exc.strerror or exc}", name) from None


def _check_regular(info: os.stat_result, name: str, what: str, limit: int) -> None:
    """The input's error unless ``info`` is a regular file's of at most ``limit`` bytes."""
    if not stat.S_ISREG(info.st_mode):
        raise _error(f"the {what} is {what_it_is(info.st_mode)}, not a regular file", name)
    if info.st_size > limit:
        raise _error(_too_large(what, info.st_size, limit), name)


def _too_large(what: str, size: int, limit: int) -> str:
    return (f"the {what} holds {size / MIB:.1f} MiB, more than the {limit / MIB:.0f} MiB a "
            f"{what} may hold")


def _within(data: bytes, name: str, what: str, limit: int) -> bytes:
    if len(data) > limit:  # a file grown since fstat, or standard input
        raise _error(f"the {what} holds more than the {limit / MIB:.0f} MiB a {what} may "
                     "hold", name)
    return data


def read_input_text(path, what: str, limit: int = SMALL_INPUT_BYTES) -> str:
    """:func:`read_input_bytes` decoded as UTF-8 (a byte-order mark dropped). A byte that is
    not UTF-8 is reported by line and column, not by byte offset."""
    data = read_input_bytes(path, what, limit)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        start = exc.start
        line = data.count(b"\n", 0, start) + 1
        column = start - (data.rfind(b"\n", 0, start) + 1) + 1
        raise _error(f"byte 0x{data[start]:02x} is not UTF-8 text (save the {what} as UTF-8)",
                     str(path), line, column) from None


def read_input_as(path, what: str, limit: int, error) -> str:
    """:func:`read_input_text`, its :class:`~kinmodels.errors.InputFileError` raised instead as
    ``error(reason, line, column)`` (a callable returning the reader's own error type: a
    chain file's :class:`~kinmodels.errors.ChainFileError`, a measurement file's
    :class:`~kinmodels.errors.MeasurementFileError`), whose message begins "cannot read"."""
    try:
        return read_input_text(path, what, limit)
    except InputFileError as exc:
        reason = exc.reason if exc.reason.startswith("cannot read") else \
            f"cannot read: {exc.reason}"
        raise error(reason, exc.line, exc.column) from None
