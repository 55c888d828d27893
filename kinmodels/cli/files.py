"""The commands' files: configurations read from a CSV, the check that no output would
overwrite an input or another output, and the outputs written.

Every reader raises a :class:`~kinmodels.errors.KinmodelsError` naming the file (exit 2).
"""

from __future__ import annotations

import os

import click
import numpy as np

from kinmodels.cli.common import STDIO, KinmodelsCLIError
from kinmodels.io.measurement_table import PHYSICAL_LIMIT
from kinmodels.numbers import ascii_float

__all__ = ["read_configurations", "checked_outputs", "refuse_to_replace_a_non_chain",
           "write_all"]


def read_configurations(path, n: int) -> np.ndarray:
    """Joint readings ``(k, n)`` from a CSV whose header names ``q1 ... qn`` (what ``kinmodels
    plan`` writes; radians or metres; other columns ignored, so a measurement file serves too;
    ``-`` is standard input).
    Raises :class:`~kinmodels.errors.MeasurementFileError` naming the file, line and column."""
    import csv
    import io

    from kinmodels.errors import MeasurementFileError
    from kinmodels.io.input_files import SMALL_INPUT_BYTES, read_input_as

    source = "<stdin>" if str(path) == STDIO else str(path)

    def error(reason, line, column):
        return MeasurementFileError(reason, file=source, line=line, column=column)

    text = read_input_as(path, "configuration file", SMALL_INPUT_BYTES, error)
    path = source
    rows = [(ln, cells) for ln, cells in enumerate(csv.reader(io.StringIO(text)), start=1)
            if any(c.strip() for c in cells) and not cells[0].lstrip().startswith("#")]
    if not rows:
        raise MeasurementFileError("empty file: expected a header q1 ... qn", file=str(path))
    (header_line, header), rows = rows[0], rows[1:]
    names = [c.strip() for c in header]
    wanted = [f"q{i}" for i in range(1, n + 1)]
    missing = [w for w in wanted if w not in names]
    if missing:
        raise MeasurementFileError(f"the robot has {n} joints: no column {', '.join(missing)} "
                                   f"(header {names})", file=str(path), line=header_line)
    if not rows:
        raise MeasurementFileError("no configurations after the header", file=str(path),
                                   line=header_line)
    cols = [names.index(w) for w in wanted]
    out = np.empty((len(rows), n))
    for r, (line, cells) in enumerate(rows):
        if len(cells) != len(names):
            raise MeasurementFileError(f"{len(cells)} cells, the header has {len(names)}",
                                       file=str(path), line=line)
        for j, c in enumerate(cols):
            try:
                out[r, j] = ascii_float(cells[c])
            except ValueError:
                out[r, j] = np.nan
            if not np.isfinite(out[r, j]):
                raise MeasurementFileError(f"expected a finite number, got {cells[c]!r}",
                                           file=str(path), line=line, column=c + 1,
                                           column_name=names[c])
            if abs(out[r, j]) > PHYSICAL_LIMIT:  # the bound of measurement files' readings
                raise MeasurementFileError(f"{cells[c]!r} is beyond any joint reading (limit "
                                           f"{PHYSICAL_LIMIT:g} rad or m)", file=str(path),
                                           line=line, column=c + 1, column_name=names[c])
    return out


def _same_file(a: str, b: str) -> bool:
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)  # never raises (a loop stays a path)


def checked_outputs(inputs: dict, outputs: dict) -> None:
    """Refuse, before anything runs, an output path (``{option: path}``; None skipped) that
    cannot be written, is one of the ``inputs`` (``{option: path}``) or another output
    (writing it would lose the input, or one result would replace another), and a
    ``--validate`` file that is the ``--measurements`` file."""
    ins = [(k, str(v)) for k, v in inputs.items() if v is not None and str(v) != STDIO]
    outs = [(k, str(v)) for k, v in outputs.items() if v is not None and str(v) != STDIO]
    for kind, table in (("inputs", inputs), ("outputs", outputs)):
        dashes = [k for k, v in table.items() if v is not None and str(v) == STDIO]
        if len(dashes) > 1:
            stream = "input" if kind == "inputs" else "output"
            raise KinmodelsCLIError(f"{' and '.join(dashes)} are all '-': standard {stream} "
                                    f"carries one of them; give the others files")
    if outs:  # the writers' imports (tempfile's) for a command that writes
        from kinmodels.io.chain_io import unwritable_reason
    for name, path in outs:  # before the run: nothing written, nothing lost after it
        reason = unwritable_reason(path)
        if reason:
            raise KinmodelsCLIError(f"{name} {path!r}: {reason}")
    if "--validate" in inputs and inputs["--validate"] is not None and \
            inputs.get("--measurements") is not None and \
            STDIO not in (str(inputs["--validate"]), str(inputs["--measurements"])) and \
            _same_file(str(inputs["--validate"]), str(inputs["--measurements"])):
        raise KinmodelsCLIError("--validate is the --measurements file: its readings would be "
                                "held out and fitted at once; give readings not used in the fit")
    for i, (name, path) in enumerate(outs):
        for other, ipath in ins:
            if _same_file(path, ipath):
                raise KinmodelsCLIError(f"{name} {path!r} is also the input {other}: it would "
                                        "be overwritten; choose another output path")
        for other, opath in outs[:i]:
            if _same_file(path, opath):
                raise KinmodelsCLIError(f"{name} and {other} are the same file {path!r}; "
                                        "give each output its own path")


#: An existing ``-o`` larger than this is no chain file (a 100-joint chain is ~30 kB).
_CHAIN_FILE_BYTES = 16 << 20


def refuse_to_replace_a_non_chain(output: str, option: str) -> None:
    """Raise unless ``output`` (a chain output's path, for ``option``) is absent or a chain
    file, one whose top-level ``"schema"`` is ``kinmodels.chain``: a mistyped ``-o`` (a plugin,
    a script, a measurement file, a conformance report whose counterexamples embed chains)
    must not be replaced by a chain."""
    import json
    from pathlib import Path

    from kinmodels.io.chain_io import SCHEMA

    path = Path(output)
    if output == STDIO or not path.exists():
        return
    if not path.is_file():  # a device or a FIFO: a rename would replace it by a chain file
        raise KinmodelsCLIError(f"{option} {output}: exists and is not a regular file; not "
                                "replacing it")
    refuse = KinmodelsCLIError(f"{option} {output}: exists and is not a kinmodels chain file; "
                               "not replacing it (remove it first, or name another file)")
    if path.stat().st_size > _CHAIN_FILE_BYTES:
        raise refuse
    try:
        data = json.loads(path.read_bytes().decode("utf-8-sig"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise refuse from None
    if not (isinstance(data, dict) and data.get("schema") == SCHEMA):
        raise refuse


def write_all(outputs: list[tuple[str, str]]) -> None:
    """Write each ``(path, text)`` atomically; the path ``-`` is standard output."""
    from kinmodels.io.chain_io import write_atomic

    for path, text in outputs:
        if str(path) == STDIO:
            click.echo(text, nl=False)
        else:
            write_atomic(path, text)
