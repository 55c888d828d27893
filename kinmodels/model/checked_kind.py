"""The checked facade of a third-party reading kind: each method runs the kind's code in the
plugin boundary (:func:`kinmodels.boundary.call_plugin`) and its output is checked (shapes
``(N, r)``, ``(N, r, s)``, ``(N, r, o)``, finite values), so a broken kind is a
:class:`~kinmodels.errors.ModelContractError` naming it and the method, never a traceback or a
silent fit. Built-in kinds are kinmodels' own code and are used as they are."""

from __future__ import annotations

import numpy as np

from kinmodels.boundary import call_plugin
from kinmodels.errors import ModelContractError
from kinmodels.model.kinds import BUILTIN_KINDS, ReadingKind


class CheckedKind:
    """A reading kind behind the plugin boundary; ``kind`` is the plugin's own object."""

    def __init__(self, kind: ReadingKind):
        self.kind = kind
        for attribute in ("name", "rows", "row_units", "orientation", "columns", "scale_free"):
            setattr(self, attribute, getattr(kind, attribute))
        # a kind that does not say whether its jacobian reads the rotation rates is given them
        self.rotation_rates = bool(getattr(kind, "rotation_rates", True))

    def _call(self, method: str, *args, convert=None):
        def run():
            out = getattr(self.kind, method)(*args)
            return out if convert is None else convert(out)
        return call_plugin(self.name, method, run, kind=True)

    def _fail(self, method: str, message: str) -> ModelContractError:
        return ModelContractError(f"reading kind {self.name!r}: {method}: {message}",
                                  method=method)

    def _array(self, method: str, out, shape: tuple, dtype=float) -> np.ndarray:
        if out.shape != shape:
            raise self._fail(method, f"returned shape {out.shape}, expected {shape}")
        if dtype is float and not np.all(np.isfinite(out)):
            raise self._fail(method, "returned non-finite values")
        return out

    def prepare(self, meas, p, rot) -> "CheckedKind":
        bound = self._call("prepare", meas, p, rot)
        if not isinstance(bound, ReadingKind):
            raise self._fail("prepare", f"returned {type(bound).__name__}, not a ReadingKind")
        return CheckedKind(bound)

    def unknowns(self) -> tuple:
        out = self._call("unknowns", convert=tuple)
        if not all(isinstance(u, tuple) and len(u) == 2 and all(isinstance(v, str) for v in u)
                   for u in out):
            raise self._fail("unknowns", "expected ((name, unit), ...)")
        return out

    def start(self) -> np.ndarray:
        out = self._call("start", convert=lambda v: np.asarray(v, dtype=float))
        return self._array("start", out, (len(self.unknowns()),))

    def mask(self, meas) -> np.ndarray:
        out = self._call("mask", meas, convert=lambda v: np.asarray(v, dtype=bool))
        return self._array("mask", out, (meas.count, len(self.rows)), dtype=bool)

    def errors(self, meas, p, rot, own) -> np.ndarray:
        out = self._call("errors", meas, p, rot, own,
                         convert=lambda v: np.asarray(v, dtype=float))
        return self._array("errors", out, (meas.count, len(self.rows)))

    def jacobian(self, meas, p, rot, dp, w, own, errors):
        def pair(v):
            shared, mine = v
            return np.asarray(shared, dtype=float), np.asarray(mine, dtype=float)
        shared, mine = self._call("jacobian", meas, p, rot, dp, w, own, errors, convert=pair)
        rows = (meas.count, len(self.rows))
        return (self._array("jacobian", shared, rows + (dp.shape[-1],)),
                self._array("jacobian", mine, rows + (len(self.unknowns()),)))


def checked_kind(kind):
    """A built-in kind as it is, a third party's behind :class:`CheckedKind`."""
    if isinstance(kind, CheckedKind) or any(kind is k for k in BUILTIN_KINDS):
        return kind
    return CheckedKind(kind)
