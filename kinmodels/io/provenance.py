"""Where a report came from: the command line, every input file with its SHA-256, the robot,
the model, the kinmodels version and the date (UTC, ISO 8601).

A :class:`Provenance` is a record that travels into every report as structured data (a JSON
object, a JUnit ``<properties>`` block, a table in Markdown and HTML), never as text parsed back.
The command line is an argument (the CLI passes the arguments click parsed; the pytest door,
pytest's invocation arguments): library code never reads ``sys.argv``.
"""

from __future__ import annotations

import hashlib
import shlex
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterable, Mapping

from kinmodels.errors import ReportError

PROVENANCE_SCHEMA = "kinmodels.provenance"
PROVENANCE_VERSION = 1

#: Bytes read at a time while hashing an input (a measurement file may be large).
_CHUNK = 1 << 20


@dataclass(frozen=True)
class InputFile:
    """One file a run read: the option that named it, its path as given, its SHA-256 (hex) and
    size in bytes."""

    option: str
    path: str
    sha256: str
    size: int

    def to_dict(self) -> dict:
        return {"option": self.option, "path": self.path, "sha256": self.sha256,
                "size": self.size}


@dataclass(frozen=True)
class Provenance:
    """What made a report: ``argv`` (the program first), the ``inputs`` read, the ``robot``(s)
    and ``model``(s) (names, empty when there are none), the kinmodels ``version`` and the
    ``date`` (UTC, ISO 8601, seconds)."""

    argv: tuple[str, ...]
    inputs: tuple[InputFile, ...] = ()
    robot: tuple[str, ...] = ()
    model: tuple[str, ...] = ()
    version: str = ""
    date: str = ""
    extra: dict = field(default_factory=dict)  # what else a report states of its run

    @property
    def command(self) -> str:
        """The command line, quoted so that a shell runs it as given."""
        return shlex.join(self.argv)

    def to_dict(self) -> dict:
        return {"schema": PROVENANCE_SCHEMA, "schema_version": PROVENANCE_VERSION,
                "command": self.command, "argv": list(self.argv),
                "inputs": [i.to_dict() for i in self.inputs], "robot": list(self.robot),
                "model": list(self.model), "kinmodels_version": self.version,
                "date": self.date, **({"extra": dict(self.extra)} if self.extra else {})}

    @classmethod
    def from_dict(cls, d: Mapping) -> "Provenance":
        try:
            return cls(tuple(d["argv"]), tuple(InputFile(**i) for i in d["inputs"]),
                       tuple(d["robot"]), tuple(d["model"]), d["kinmodels_version"], d["date"],
                       dict(d.get("extra", {})))
        except (KeyError, TypeError) as exc:
            raise ReportError(f"a provenance record lacks or misstates {exc}") from None

    def rows(self) -> list[tuple[str, str]]:
        """``(field, value)`` pairs for a report's table: one row per input file."""
        rows = [("command", self.command)]
        rows += [(f"input {i.option}", f"{i.path} (sha256 {i.sha256}, {i.size} bytes)")
                 for i in self.inputs]
        rows += [("robot", ", ".join(self.robot) or "-"), ("model", ", ".join(self.model) or "-"),
                 ("kinmodels", self.version), ("date (UTC)", self.date)]
        return rows

    def properties(self) -> list[tuple[str, str]]:
        """``(name, value)`` pairs for JUnit ``<property>`` elements, each input its own."""
        props = [("provenance.command", self.command)]
        for k, i in enumerate(self.inputs):
            props += [(f"provenance.input.{k}.option", i.option),
                      (f"provenance.input.{k}.path", i.path),
                      (f"provenance.input.{k}.sha256", i.sha256)]
        props += [("provenance.robot", ",".join(self.robot)),
                  ("provenance.model", ",".join(self.model)),
                  ("provenance.kinmodels_version", self.version),
                  ("provenance.date", self.date)]
        return props


def sha256_of(path: str | Path, option: str = "input") -> InputFile:
    """The :class:`InputFile` of ``path`` as named by ``option``; :class:`ReportError` naming
    both if it cannot be read."""
    digest, size = hashlib.sha256(), 0
    try:
        with open(path, "rb") as fh:
            while chunk := fh.read(_CHUNK):
                digest.update(chunk)
                size += len(chunk)
    except OSError as exc:
        raise ReportError(f"{option} {path}: cannot read it to record its SHA-256 "
                          f"({exc.strerror or exc})") from None
    return InputFile(option, str(path), digest.hexdigest(), size)


def kinmodels_version() -> str:
    """The installed distribution's version (the package's own if it is not installed)."""
    from kinmodels.io.entry_points import version

    found = version("kinmodels")
    if found is None:  # a source tree on sys.path
        from kinmodels import __version__

        return __version__
    return found


def utc_now() -> str:
    """Now, UTC, ISO 8601 to the second (``2026-12-21T03:30:00Z``)."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _names(value) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, str):
        return (value,)
    return tuple(str(v) for v in value)


def provenance_record(argv: Iterable[str], inputs: Mapping[str, object] | None = None, *,
                      robot=None, model=None, date: str | None = None,
                      extra: Mapping | None = None) -> Provenance:
    """The provenance of a run.

    ``argv``: the command line, program first (``["kinmodels", "calibrate", "dh", ...]``).
    ``inputs``: ``{option: path, or a list of paths, or None}``; every path given is hashed
    (``None`` entries are options not given, left out; ``"-"``, standard input, is recorded
    with the hash of what this process read of it,
    :func:`~kinmodels.io.input_files.stdin_digest`). ``robot``, ``model``: a name or names.
    ``date``: ISO 8601, default now (UTC)."""
    files = []
    for option, paths in (inputs or {}).items():
        for path in ([] if paths is None else [paths] if isinstance(paths, (str, Path))
                     else list(paths)):
            if str(path) == "-":  # what was read of it, if anything was
                from kinmodels.io.input_files import stdin_digest

                digest, size = stdin_digest() or ("", 0)
                files.append(InputFile(option, "-", digest, size))
                continue
            files.append(sha256_of(path, option))
    return Provenance(tuple(str(a) for a in argv), tuple(files), _names(robot), _names(model),
                      kinmodels_version(), date or utc_now(), dict(extra or {}))
