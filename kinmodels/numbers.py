"""Numbers written by people: one reading of numeric text for every file and option.

Python's ``float`` accepts more than a measurement file means: digits of other scripts
(``"٣"``, full-width ``"１"``), underscores (``"1_0"`` is ten) and surrounding whitespace of any
kind. A number here is ASCII: an optional sign, digits with an optional decimal point, an
optional exponent; ``nan`` and ``inf`` are read (so that the caller can say "not finite").
"""

from __future__ import annotations

import math
import re

from kinmodels.errors import NumberTextError

_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_SPECIAL = re.compile(r"[+-]?(?:nan|inf|infinity)", re.ASCII | re.IGNORECASE)
#: Longest numeric text read: a double has 17 significant digits, and a 400-digit integer
#: is a corrupt cell, not a measurement (parsing it costs time quadratic in its length).
MAX_NUMBER_TEXT = 100


def ascii_float(text: str) -> float:
    """The value of ``text`` (surrounding ASCII spaces and tabs ignored);
    :class:`~kinmodels.errors.NumberTextError` (a ``ValueError``) for
    anything that is not an ASCII decimal number, ``nan`` or ``inf``. Too large a magnitude
    gives ``inf``, as ``float`` does."""
    if not isinstance(text, str):
        raise NumberTextError(f"not text: {text!r}")
    s = text.strip(" \t")
    if len(s) > MAX_NUMBER_TEXT:
        raise NumberTextError(f"a number of {len(s)} characters")
    if _DECIMAL.fullmatch(s) or _SPECIAL.fullmatch(s):
        return float(s)
    raise NumberTextError(f"not an ASCII decimal number: {text!r}")


def number_or_none(cell) -> float | None:
    """A JSON or CSV cell as a float: numbers as they are (``bool`` is not a number), text by
    :func:`ascii_float`; ``None`` if it is neither."""
    if isinstance(cell, bool):
        return None
    if isinstance(cell, int):
        return float(cell) if abs(cell) < 10 ** 308 else math.inf
    if isinstance(cell, float):
        return cell
    try:
        return ascii_float(cell)
    except ValueError:
        return None
