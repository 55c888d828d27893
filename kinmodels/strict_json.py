"""Strict JSON: documents without ``Infinity`` or ``NaN`` tokens, which JSON does not have.

A non-finite number is written as ``null`` with a sibling ``"<key>_text"`` holding ``"inf"``,
``"-inf"`` or ``"nan"``; inside a list, as that string. numpy arrays and scalars become lists
and numbers; any other object its ``str``.
"""

from __future__ import annotations

import json
import math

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
