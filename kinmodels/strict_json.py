"""Strict JSON: documents without ``Infinity`` or ``NaN`` tokens, which JSON does not have.

A non-finite number is written as ``null`` with a sibling ``"<key>_text"`` holding ``"inf"``,
``"-inf"`` or ``"nan"``; inside a list, as that string. numpy arrays and scalars become lists
and numbers; any other object its ``str``. :func:`strict_loads` reads a document as
strictly: no integer too long to be a float, no nesting deeper than any kinmodels document,
no key twice in one object.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np


def _text_of(x: float) -> str:
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def strict_json_value(obj):
    """``obj`` made of JSON types only, non-finite numbers written as the module says."""
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            v = strict_json_value(v)
            if isinstance(v, float) and not math.isfinite(v):
                out[str(k)], out[f"{k}_text"] = None, _text_of(v)
            else:
                out[str(k)] = v
        return out
    if isinstance(obj, (list, tuple, np.ndarray)):
        items = [strict_json_value(v) for v in (obj.tolist() if isinstance(obj, np.ndarray)
                                                  else obj)]
        return [_text_of(v) if isinstance(v, float) and not math.isfinite(v) else v
                for v in items]
    if isinstance(obj, np.generic):
        return strict_json_value(obj.item())
    if obj is None or isinstance(obj, (str, bool, int, float)):
        return obj
    return str(obj)


def strict_dumps(obj, **kwargs) -> str:
    """JSON text of ``obj`` without ``Infinity``/``NaN`` tokens."""
    return json.dumps(strict_json_value(obj), allow_nan=False, **kwargs)


# ------------------------------------------------------------------------------ reading
#: Deepest nesting :func:`strict_loads` reads: kinmodels documents nest at most 3 deep (a
#: document, its rows, a row); Python's parser fails by recursion near 1000.
MAX_NESTING = 32
#: Longest integer literal read (digits): a float has 17 significant digits, and Python refuses
#: to convert more than 4300 (the time is quadratic in the length).
MAX_INTEGER_DIGITS = 400

# a string (skipped whole, so that brackets and digits inside it are not counted), a bracket,
# or an integer part of a number
_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[{]|[\]}]|(?<![.eE0-9])-?[0-9]+(?![.eE0-9])')


class _LongInteger(Exception):
    pass


class DuplicateKey(Exception):
    """A key given twice in one JSON object (:func:`object_without_duplicates`)."""


def _parse_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INTEGER_DIGITS:
        raise _LongInteger
    return int(text)


def object_without_duplicates(pairs: list) -> dict:
    """A JSON object's ``(key, value)`` pairs as a dict; :class:`DuplicateKey` for a key given
    twice (``json`` would keep the last silently, so a file could say two things of one
    joint). The ``object_pairs_hook`` of ``json.loads``."""
    out = {}
    for key, value in pairs:
        if key in out:
            raise DuplicateKey(key)
        out[key] = value
    return out


def _line_column(text: str, pos: int) -> tuple[int, int]:
    return text.count("\n", 0, pos) + 1, pos - (text.rfind("\n", 0, pos) + 1) + 1


def _first(text: str, found) -> int | None:
    """The offset of the first token of ``text`` (outside strings) for which ``found(token,
    depth)`` holds, the depth counted as the scan goes (one linear pass)."""
    depth = 0
    for m in _TOKENS.finditer(text):
        token = m.group()
        if token[0] == '"':
            continue
        if token in "[{":
            depth += 1
        elif token in "]}":
            depth -= 1
        if found(token, depth):
            return m.start()
    return None


def strict_loads(text: str, error, *, object_pairs_hook=None):
    """The JSON document ``text``; every problem raised as ``error(message, line, column)``
    (a callable returning the caller's typed error; ``line`` and ``column`` 1-based, or
    ``None``): invalid JSON, an integer longer than :data:`MAX_INTEGER_DIGITS` digits,
    nesting too deep for Python's parser (named where it passes :data:`MAX_NESTING`), a key
    given twice in one object (``json`` keeps the last silently). ``object_pairs_hook``
    replaces the duplicate check (it gets the pairs)."""
    hook = object_pairs_hook or object_without_duplicates
    try:
        return json.loads(text, parse_int=_parse_int, object_pairs_hook=hook)
    except json.JSONDecodeError as exc:
        raise error(f"invalid JSON: {exc.msg}", exc.lineno, exc.colno) from None
    except _LongInteger:
        pos = _first(text, lambda token, depth: token[-1].isdigit()
                     and len(token.lstrip("-")) > MAX_INTEGER_DIGITS)
        where = _line_column(text, pos) if pos is not None else (None, None)
        digits = len(_TOKENS.match(text, pos).group().lstrip("-")) if pos is not None else "many"
        raise error(f"an integer of {digits} digits (a number has at most 17 significant "
                    f"digits; at most {MAX_INTEGER_DIGITS} are read)", *where) from None
    except DuplicateKey as exc:
        raise error(f"key {exc.args[0]!r} appears twice in one object", None, None) from None
    except RecursionError:
        pos = _first(text, lambda token, depth: depth > MAX_NESTING)
        raise error(f"nested more than {MAX_NESTING} deep (a kinmodels document nests 3)",
                    *(_line_column(text, pos) if pos is not None else (None, None))) from None
