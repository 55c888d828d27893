"""Entry points of the installed distributions, read from their ``*.dist-info`` folders.

Three PyPA specifications fix what is read here: a wheel's metadata folder is named
``{name}-{version}.dist-info`` (*Binary distribution format*; its ``METADATA`` starts with
``Name`` and ``Version`` headers, *Core metadata specifications*), and its ``entry_points.txt`` is
an INI file whose sections are groups and whose ``name = value`` lines are entry points,
``value`` being ``module`` or ``module:attribute`` with optional ``[extras]`` (*Entry points
specification*). Reading them costs a command a few milliseconds, where importing
:mod:`importlib.metadata` costs it ~50 ms (its email, zipfile and csv imports). Anything else
on the way (a path entry that is a zip or an egg, an ``.egg-info`` folder, a line this reading
does not take, a metadata file's headers beyond plain ``Key: value`` lines, another finder of
distributions on ``sys.meta_path``) hands the question to :mod:`importlib.metadata`, which
searches the same way: path entries in order, the first distribution of a (normalized) name
winning.
"""

from __future__ import annotations

import functools
import importlib
import os
import re
import sys
from dataclasses import dataclass


class _Unusual(Exception):
    """Something this reading does not take: :mod:`importlib.metadata` answers."""


@dataclass(frozen=True)
class Distribution:
    """An installed distribution: its ``Name`` and ``Version`` as its ``METADATA`` file's
    headers spell them (the folder's name escapes them)."""

    name: str
    version: str


#: A header line of ``METADATA`` as read here: a name of printable characters other than the
#: colon, the colon, the value; anything else in the headers (a continuation, a blank first
#: line, a byte-order mark) is left to importlib.metadata's email parser.
_HEADER = re.compile(r"([\x21-\x39\x3b-\x7e]+):[ \t]*(.*)")


def _distribution(folder: str) -> Distribution:
    """The first ``Name`` and ``Version`` headers of ``folder``'s ``METADATA``."""
    headers: dict[str, str] = {}
    try:
        with open(os.path.join(folder, "METADATA"), encoding="utf-8", newline="") as fh:
            for line in fh:
                line = line.rstrip("\r\n")
                if not line:
                    break
                match = _HEADER.fullmatch(line)
                if match is None:
                    raise _Unusual(folder)
                headers.setdefault(match.group(1).lower(), match.group(2))
    except (OSError, UnicodeDecodeError):  # none (importlib.metadata reads PKG-INFO then)
        raise _Unusual(folder) from None
    if "name" not in headers or "version" not in headers:
        raise _Unusual(folder)
    return Distribution(headers["name"], headers["version"])


@dataclass(frozen=True)
class EntryPoint:
    """One entry point of ``group``: ``name = value`` of the distribution ``dist``."""

    name: str
    value: str
    group: str
    dist: Distribution

    def load(self):
        """The module ``value`` names, or the attribute after its colon."""
        module, _, attribute = self.value.partition("[")[0].strip().partition(":")
        found = importlib.import_module(module.strip())
        return functools.reduce(getattr, filter(None, attribute.strip().split(".")), found)


def _normalized(name: str) -> str:
    return re.sub(r"[-_.]+", "_", name).lower()  # PEP 503, as importlib.metadata compares


def _metadata_folders():
    """``(name, folder)`` of every ``*.dist-info`` along ``sys.path``, in order (the name as
    the folder's name escapes it)."""
    from importlib.machinery import PathFinder

    if any(f is not PathFinder and hasattr(f, "find_distributions") for f in sys.meta_path):
        raise _Unusual("another finder of distributions")
    for root in sys.path:
        if not isinstance(root, str):
            raise _Unusual(root)
        if os.path.basename(root).lower().endswith(".egg"):  # an egg's own folder
            raise _Unusual(root)
        try:
            children = os.listdir(root or ".")  # in this order, as importlib.metadata
        except NotADirectoryError:  # a zip file
            raise _Unusual(root) from None
        except OSError:
            continue
        for child in children:
            low = child.lower()
            if low.endswith((".egg-info", ".egg")) or (low.endswith(".dist-info")
                                                      and not child.endswith(".dist-info")):
                raise _Unusual(child)
            if child.endswith(".dist-info"):
                name, dash, version = child[:-len(".dist-info")].partition("-")
                if not dash or not name or not version:
                    raise _Unusual(child)
                yield name, os.path.join(root, child)


def _pairs_in(text: str, group: str) -> list[tuple[str, str]]:
    """The ``(name, value)`` lines of section ``group`` of an ``entry_points.txt``."""
    out, section = [], None
    for line in map(str.strip, text.splitlines()):
        if not line or line.startswith("#"):
            continue
        if line.startswith("[") and line.endswith("]"):
            section = line.strip("[]")  # as importlib.metadata: "[ g ]" names " g "
        elif "=" in line and section is not None and not line.startswith(";"):
            name, value = (part.strip() for part in line.split("=", 1))
            if section == group:
                out.append((name, value))
        else:
            raise _Unusual(line)
    return out


def entry_points(group: str) -> list:
    """The entry points of ``group``, as ``importlib.metadata.entry_points(group=group)``
    lists them (each with ``name``, ``value``, ``dist.name``, ``dist.version``, ``load()``)."""
    try:
        seen, out = set(), []
        for name, folder in _metadata_folders():
            if _normalized(name) in seen:
                continue
            seen.add(_normalized(name))
            try:
                with open(os.path.join(folder, "entry_points.txt"), encoding="utf-8") as fh:
                    text = fh.read()
            except FileNotFoundError:
                continue
            except (OSError, UnicodeDecodeError):
                raise _Unusual(folder) from None
            pairs = _pairs_in(text, group)
            if pairs:
                dist = _distribution(folder)
                out += [EntryPoint(n, value, group, dist) for n, value in pairs]
        return out
    except _Unusual:
        import importlib.metadata

        return list(importlib.metadata.entry_points(group=group))


def version(name: str) -> str | None:
    """The version of the installed distribution ``name``; ``None`` if none is installed."""
    try:
        for found, folder in _metadata_folders():
            if _normalized(found) == _normalized(name):
                return _distribution(folder).version
        return None
    except _Unusual:
        import importlib.metadata

        try:
            return importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            return None
