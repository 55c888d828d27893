"""Rows appended to the residuals: Gaussian priors, the lower-pair constraints of
unconstrained twists, and the size of a robot whose readings do not fix its scale.

A prior ``(mean, std)`` on an unknown adds the row ``(x - mean) / std``. Holding POE-style
twists ``xi = (v, w)`` to lower pairs adds, per revolute joint, ``(|w| - 1) / TOL`` and
``(w . v) / (TOL L)`` (unit rotation, no pitch) and, per prismatic joint, ``w / TOL`` (three
rows) and ``(|v| - 1) / TOL``: penalty rows so heavy that at the solution the constraints hold
to ``~TOL`` times the residual's pull on them.

Readings that do not fix the robot's scale (plane contacts: a robot shrunk about any point,
its planes with it, touches them all the closer, down to nothing) add the row
``(S - S0) / (TOL S0)``, ``S`` the predicted marker positions' spread and ``S0`` that of the
nominal robot with the markers and planes of the frames-only fit (a marker offset nobody
stated is found there, at the nominal robot's scale): the one length such a calibration must be
given (M. Ikits and J. M. Hollerbach, "Kinematic calibration using a plane constraint", ICRA 1997),
the robot's overall size.
"""

from __future__ import annotations

import copy
import re

import numpy as np

from kinmodels.errors import CalibrationError

#: Constraint rows are divided by this: against residuals normalised by the noise (O(1) per
#: row) the constraints then hold to ~1e-6 relative or better, while the Jacobian of the
#: augmented system stays within the solver's double precision (condition ~1e6 times the
#: unconstrained one's).
LOWER_PAIR_TOL = 1e-6
_TWIST = re.compile(r"^xi(\d+)_([vw][xyz])$")


def twist_groups(names, kinds: str) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Per joint ``(kind, v indices (3,), w indices (3,))`` of parameters named
    ``xi{i}_{vx,vy,vz,wx,wy,wz}`` (the ``poe`` model's twists). Raises
    :class:`CalibrationError` if the model has no such parameters."""
    found: dict[int, dict[str, int]] = {}
    for j, name in enumerate(names):
        m = _TWIST.match(name)
        if m:
            found.setdefault(int(m.group(1)), {})[m.group(2)] = j
    if not found or any(len(f) != 6 for f in found.values()):
        raise CalibrationError("lower-pair constraints apply to models of unconstrained joint "
                               "twists xi{i}_vx ... xi{i}_wz (poe); this model has none")
    out = []
    for i in sorted(found):
        f = found[i]
        out.append((kinds[i - 1], np.array([f["vx"], f["vy"], f["vz"]]),
                    np.array([f["wx"], f["wy"], f["wz"]])))
    return out


class ExtraRows:
    """Prior and constraint rows: :meth:`values` ``(r,)`` and :meth:`jacobian` ``(r, size)``."""

    def __init__(self, size: int, priors: dict | None = None, twists=None, length: float = 1.0,
                 spread=None):
        self.size = size
        self.prior_idx = np.array(sorted(priors or {}), dtype=int)
        self.prior_mean = np.array([priors[i][0] for i in self.prior_idx])
        self.prior_std = np.array([priors[i][1] for i in self.prior_idx])
        self.twists = list(twists or [])
        self.length = length
        #: ``(problem, S0)`` of the size row (module docstring), or None
        self.spread = spread

    def with_size_at(self, x: np.ndarray) -> "ExtraRows":
        """These rows with the size row's ``S0`` taken at ``x`` (the frames-only fit: the
        nominal robot with the markers and planes found for it); ``self`` without one."""
        if self.spread is None:
            return self
        out = copy.copy(self)
        problem = self.spread[0]
        out.spread = (problem, problem.spread(x))
        return out

    @property
    def count(self) -> int:
        return (len(self.prior_idx) + sum(2 if k == "R" else 4 for k, _, _ in self.twists)
                + (1 if self.spread is not None else 0))

    def values(self, x: np.ndarray) -> np.ndarray:
        rows = [(x[self.prior_idx] - self.prior_mean) / self.prior_std]
        if self.spread is not None:
            problem, s0 = self.spread
            rows.append(np.array([(problem.spread(x) - s0) / (LOWER_PAIR_TOL * s0)]))
        for kind, vi, wi in self.twists:
            v, w = x[vi], x[wi]
            if kind == "R":
                rows.append(np.array([np.linalg.norm(w) - 1, w @ v / self.length]))
            else:
                rows.append(np.concatenate([w, [np.linalg.norm(v) - 1]]))
            rows[-1] = rows[-1] / LOWER_PAIR_TOL
        return np.concatenate(rows)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros((self.count, self.size))
        n = len(self.prior_idx)
        out[np.arange(n), self.prior_idx] = 1 / self.prior_std
        if self.spread is not None:
            problem, s0 = self.spread
            out[n] = problem.spread_jacobian(x) / (LOWER_PAIR_TOL * s0)
            n += 1
        r = n
        for kind, vi, wi in self.twists:
            v, w = x[vi], x[wi]
            if kind == "R":
                out[r, wi] = w / max(np.linalg.norm(w), 1e-300)
                out[r + 1, wi] = v / self.length
                out[r + 1, vi] = w / self.length
                r += 2
            else:
                out[r + np.arange(3), wi] = 1.0
                out[r + 3, vi] = v / max(np.linalg.norm(v), 1e-300)
                r += 4
        out[n:] /= LOWER_PAIR_TOL
        return out


def project_lower_pair(x: np.ndarray, twists) -> np.ndarray:
    """``x`` with each twist moved onto the lower pairs exactly: for a revolute joint ``w``
    normalised and its pitch removed (``v -= (w . v) w``), for a prismatic one ``w = 0`` and
    ``v`` normalised. After the penalised fit this moves each twist by ~LOWER_PAIR_TOL relative,
    a change of the cost of second order."""
    out = np.array(x, dtype=float)
    for kind, vi, wi in twists:
        v, w = out[vi], out[wi]
        if kind == "R":
            w = w / np.linalg.norm(w)
            out[wi], out[vi] = w, v - (w @ v) * w
        else:
            out[wi], out[vi] = 0.0, v / np.linalg.norm(v)
    return out
