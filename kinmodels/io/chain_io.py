"""Chain files: JSON with a schema name and version, written atomically.

Format (schema ``kinmodels.chain``, version 1)::

    {"schema": "kinmodels.chain", "schema_version": 1, "length_unit": "m",
     "joints": [{"name": "j1", "kind": "R", "axis": [0, 0, 1], "point": [0, 0, 0]}, ...],
     "tool": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}

``point`` may be omitted for a prismatic joint. A joint may also state its limits, as a URDF
``<limit>`` does: ``lower`` and ``upper`` (rad or m, both or neither), ``effort`` (N m or N) and
``velocity`` (rad/s or m/s), or ``"continuous": true`` for a revolute joint that turns without
end (a URDF's ``continuous`` joint); a file that states any is written as version 2, which reads
as version 1 does otherwise (so a file without limits is the same version-1 file as before).
The joints of a chain read from such a file are
:class:`~kinmodels.io.joint_limits.LimitedJoint`. Errors name the file, and
the line and column for syntax errors or the field (``joints[2].axis``) for content errors.
"""

from __future__ import annotations

import errno
import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from kinmodels.errors import ChainError, ChainFileError, OutputFileError
from kinmodels.io.input_files import SMALL_INPUT_BYTES, read_input_as
from kinmodels.io.joint_limits import (
    LIMIT_FIELDS,
    STATED_FIELDS,
    LimitedJoint,
    joint_limits_of,
)
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.strict_json import DuplicateKey, object_without_duplicates

SCHEMA = "kinmodels.chain"
#: The version written when a joint states limits; version 1 files are read as before.
SCHEMA_VERSION = 2
READ_VERSIONS = (1, 2)
def chain_to_dict(chain: Chain) -> dict:
    """A JSON-ready dict of the chain."""
    joints = []
    for j in chain.joints:
        d = {"name": j.name, "kind": j.kind, "axis": j.axis.tolist()}
        if j.kind == "R":
            d["point"] = j.point.tolist()
        joints.append(d | joint_limits_of(j))
    limited = any(set(d) & set(STATED_FIELDS) for d in joints)
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION if limited else 1,
        "length_unit": "m",
        "joints": joints,
        "tool": chain.tool.tolist(),
    }


def chain_to_json(chain: Chain) -> str:
    """Serialise a chain. Floats are written with ``repr`` precision, so a round trip is exact."""
    return json.dumps(chain_to_dict(chain), indent=2)


#: A chain document nests 3 deep (document, joints, a joint's axis; or the tool's rows). A
#: document too deep for Python's parser is refused naming the line where it passes this.
MAX_NESTING = 32
#: Longest integer literal accepted (digits): a length or a unit-vector component needs at
#: most the 17 significant digits of a float; longer ones would make Python's integer
#: conversion refuse (its limit is 4300 digits) or take quadratic time.
MAX_INTEGER_DIGITS = 400


#: Largest magnitude of a coordinate in a chain file (metres, or a unit-vector or rotation
#: entry): 10^9 m is no robot, and under it squared distances (the characteristic length,
#: pose errors) stay far from float overflow, which 1e300 m reaches.
MAX_COORDINATE = 1e9


class _Rejected:
    """A JSON literal that is no usable number (``NaN``, ``Infinity``, an over-long integer),
    kept as a marker so that the field check can name where it is."""

    def __init__(self, text: str):
        self.text = text if len(text) <= 20 else f"an integer of {len(text.lstrip('-'))} digits"

    def __repr__(self) -> str:
        return self.text


def _parse_int(text: str):
    return _Rejected(text) if len(text) > MAX_INTEGER_DIGITS else int(text)


def _number(value, where: str, fail) -> float:
    # bool is a subclass of int in Python, but true/false are not numbers in a chain file
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(where, f"expected a number, got {_describe(value)}")
    if isinstance(value, int) and abs(value) > MAX_COORDINATE:  # float() of it may overflow
        fail(where, f"an integer of {len(str(abs(value)))} digits is beyond the largest "
                    f"coordinate a chain file takes ({MAX_COORDINATE:g} m)")
    number = float(value)
    if not np.isfinite(number):
        fail(where, f"expected a finite number, got {value!r}")
    if abs(number) > MAX_COORDINATE:
        fail(where, f"{number:g} is beyond the largest coordinate a chain file takes "
                    f"({MAX_COORDINATE:g} m)")
    return number


def _numbers(value, where: str, shape: tuple[int, ...], fail) -> np.ndarray:
    """``value`` as a float array of ``shape`` (nested lists), each entry checked."""
    if not isinstance(value, list) or len(value) != shape[0]:
        what = "x".join(map(str, shape))
        fail(where, f"expected a {what} list of numbers, got {_describe(value)}")
    if len(shape) == 1:
        return np.array([_number(v, f"{where}[{k}]", fail) for k, v in enumerate(value)])
    return np.array([_numbers(v, f"{where}[{k}]", shape[1:], fail) for k, v in enumerate(value)])


def _describe(value) -> str:
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        shown = value if len(value) <= 20 else value[:20] + "..."
        return f"the string {shown!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    if value is None:
        return "null"
    return repr(value)


def chain_from_dict(data, source: str = "<chain>") -> Chain:
    """Build a chain from a parsed chain document; errors name ``source`` and the field.

    Numbers must be JSON numbers: strings, booleans, ``null``, ``NaN`` and ``Infinity`` are
    refused. Joint names must be strings, unique. Time and memory are linear in the joints."""

    def fail(field: str, msg: str):
        raise ChainFileError(f"{source}: {field}: {msg}")

    if not isinstance(data, dict):
        fail("document", f"expected a JSON object, got {_describe(data)}")
    if data.get("schema") != SCHEMA:
        fail("schema", f"expected {SCHEMA!r}, got {data.get('schema')!r}")
    version = data.get("schema_version")
    if type(version) is not int or version not in READ_VERSIONS:
        fail("schema_version", f"this kinmodels reads versions {list(READ_VERSIONS)}, got "
                               f"{version!r}")
    unknown = set(data) - {"schema", "schema_version", "length_unit", "joints", "tool"}
    if unknown:
        fail("document", f"unknown field(s) {sorted(unknown)}")
    if data.get("length_unit", "m") != "m":
        fail("length_unit", f"this kinmodels reads metres ('m'), got {data['length_unit']!r}")
    if "tool" not in data:
        fail("tool", "missing: the tool pose at zero joint readings (a 4x4 list)")
    joints_data = data.get("joints")
    if not isinstance(joints_data, list) or not joints_data:
        fail("joints", "expected a non-empty list of joints")
    joints = []
    first_index: dict[str, int] = {}
    for i, jd in enumerate(joints_data):
        where = f"joints[{i}]"
        if not isinstance(jd, dict):
            fail(where, "expected an object with name, kind, axis (and point)")
        allowed = {"name", "kind", "axis", "point"} | (set(STATED_FIELDS) if version == 2
                                                        else set())
        unknown = set(jd) - allowed
        if unknown:
            fail(where, f"unknown field(s) {sorted(unknown)}")
        for key in ("kind", "axis"):
            if key not in jd:
                fail(where, f"missing field {key!r}")
        kind = jd["kind"]
        if kind not in ("R", "P"):
            fail(f"{where}.kind", f"expected 'R' or 'P', got {_describe(kind)}")
        if jd.get("point") is None and kind == "R":
            fail(where, "a revolute joint needs a 'point' on its axis")
        name = jd.get("name", f"j{i + 1}")
        if not isinstance(name, str):
            fail(f"{where}.name", f"expected a string, got {_describe(name)}")
        if name in first_index:
            fail(f"{where}.name", f"{name!r} is already the name of joints[{first_index[name]}]")
        first_index[name] = i
        axis = _numbers(jd["axis"], f"{where}.axis", (3,), fail)
        point = (np.zeros(3) if jd.get("point") is None
                 else _numbers(jd["point"], f"{where}.point", (3,), fail))
        limits = {key: _number(jd[key], f"{where}.{key}", fail)
                  for key in LIMIT_FIELDS if key in jd}
        if "continuous" in jd:
            if not isinstance(jd["continuous"], bool):
                fail(f"{where}.continuous", f"expected true or false, got "
                     f"{_describe(jd['continuous'])}")
            limits["continuous"] = jd["continuous"]
        try:
            joints.append(LimitedJoint(kind, axis, point, name, **limits) if limits
                          else Joint(kind, axis, point, name))
        except ChainError as exc:
            fail(where, str(exc))
    tool = _numbers(data["tool"], "tool", (4, 4), fail)
    try:
        return Chain(tuple(joints), tool)
    except ChainError as exc:
        fail("tool" if "tool" in str(exc) else "joints", str(exc))


def _nesting_error(text: str, source: str) -> ChainFileError:
    """The error for a document nested deeper than :data:`MAX_NESTING`, naming the line and
    column where it gets too deep (one linear scan, strings skipped)."""
    depth = 0
    for token in re.finditer(r'"(?:[^"\\]|\\.)*"|[\[{]|[\]}]', text):
        c = token.group()
        if c in "[{":
            depth += 1
            if depth > MAX_NESTING:
                pos = token.start()
                line = text.count("\n", 0, pos) + 1
                column = pos - (text.rfind("\n", 0, pos) + 1) + 1
                return ChainFileError(f"{source}: line {line}, column {column}: nested more "
                                      f"than {MAX_NESTING} deep (a chain document nests 3)")
        elif c in "]}":
            depth -= 1
    return ChainFileError(f"{source}: document: nested too deep to parse")


def chain_from_json(text: str, source: str = "<string>") -> Chain:
    """Parse a chain document; a syntax error names the line and column of ``source``. A
    leading byte-order mark is skipped (editors on Windows write one); a key repeated within
    an object is an error."""
    text = text.removeprefix("\ufeff")
    try:
        data = json.loads(text, parse_int=_parse_int, parse_constant=_Rejected,
                          object_pairs_hook=object_without_duplicates)
    except json.JSONDecodeError as exc:
        raise ChainFileError(
            f"{source}: line {exc.lineno}, column {exc.colno}: invalid JSON: {exc.msg}"
        ) from None
    except RecursionError:
        raise _nesting_error(text, source) from None
    except DuplicateKey as exc:
        raise ChainFileError(f"{source}: key {exc.args[0]!r} appears twice in one object") from None
    return chain_from_dict(data, source)


def load_chain(path: str | os.PathLike) -> Chain:
    """Read a chain file (UTF-8 JSON, a regular file of at most
    :data:`~kinmodels.io.input_files.SMALL_INPUT_BYTES`). Every problem is a
    :class:`ChainFileError` naming the file and the line or field."""
    def error(reason, line, column):
        where = f"line {line}, column {column}: " if line is not None else ""
        return ChainFileError(f"{path}: {where}{reason}")

    text = read_input_as(path, "chain file", SMALL_INPUT_BYTES, error)
    return chain_from_json(text, str(path))


def _umask() -> int:
    """The process's umask (read by setting and restoring it: there is no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def unwritable_reason(path: str | os.PathLike) -> str | None:
    """Why :func:`write_atomic` could not write ``path`` (it exists and is no regular file,
    its folder is missing or not writable, the file is read-only), or ``None``: checked
    before a long run, so that nothing is lost after it."""
    try:
        os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:  # realpath and Path.exists hide it; resolve raises
            return "is a symbolic link that loops (it, or a folder on its way, leads back to " \
                   "itself)"
    target = Path(os.path.realpath(path))
    if target.exists() and not target.is_file():
        return "exists and is not a regular file"
    folder = target.parent
    if not folder.is_dir():
        return f"the folder {folder} does not exist"
    if not os.access(folder, os.W_OK | os.X_OK):
        # written atomically: a temporary file in the folder, then a rename
        return f"the folder {folder} is not writable"
    if target.exists() and not os.access(target, os.W_OK):
        return "the file is read-only"
    return None


def write_atomic(path: str | os.PathLike, text: str | bytes) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder, fsync and a rename,
    so a reader never sees a half-written file and an interrupted write loses nothing.

    A symlink is written through (its target is replaced, the link stays); an existing file
    keeps its permission bits, a new one gets those of the umask (``0o666 & ~umask``), as
    ``open(path, "w")`` would give it. ``bytes`` are written as they are, ``str`` as UTF-8."""
    tmp, path = staged_write(path, text)
    try:
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise _output_error(path, exc) from None
        raise


def staged_write(path: str | os.PathLike, text: str | bytes) -> tuple[Path, Path]:
    """``(temporary, target)``: ``text`` written and fsynced to a temporary file beside the
    target of ``path`` (symlinks resolved), with the mode :func:`write_atomic` gives, not yet
    renamed; :class:`~kinmodels.errors.OutputFileError` (the temporary removed) if it fails."""
    path = Path(os.path.realpath(path))
    try:
        mode = path.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise _output_error(path, exc) from None
    try:
        os.fchmod(fd, mode)
        with (os.fdopen(fd, "wb") if isinstance(text, bytes)
              else os.fdopen(fd, "w", encoding="utf-8")) as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise _output_error(path, exc) from None
        raise
    return Path(tmp), path


def _output_error(path: Path, exc: OSError) -> OutputFileError:
    if not path.parent.is_dir():
        reason = f"its folder {str(path.parent)!r} does not exist"
    else:
        reason = exc.strerror or str(exc)
    return OutputFileError(f"cannot write {str(path)!r}: {reason}")


def save_chain(chain: Chain, path: str | os.PathLike) -> None:
    """Write a chain file atomically."""
    write_atomic(path, chain_to_json(chain) + "\n")

