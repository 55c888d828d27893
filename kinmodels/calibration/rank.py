"""Rank decisions that round-off cannot move. Pure numpy.

A numerical rank counts the singular values of the unit-column Jacobian
(:func:`kinmodels.calibration.identification.unit_columns`) above
:data:`~kinmodels.calibration.identification.RANK_RTOL` of the largest. Two things can move that
count without any change of geometry:

* **A weak column.** Scaling a column to unit norm scales its round-off with it. A column that
  is a structural zero computed with cancellation (Mooring's along the Kinova's axes, whose
  1e-12-level components leave columns of 1e-11) carries round-off of 1e-5 of itself after
  scaling: a spurious direction. Which columns are weak is decided from the columns' own
  round-off, seen by moving each parameter by :data:`PERTURBATION` of ``max(|p_j|, scale_j)``
  (the scale L for lengths, 1 otherwise): the *noise* of column ``j`` is ``|J_j(p') -
  J_j(p)| / |J_j(p)|``. Genuine columns of exact Jacobians move by ~1e-14 of themselves, of
  fourth-order central differences by ~1e-12 (measured over the catalogue); structural zeros
  left at 1e-11 by 1e-4 and more; the SO-100's near-zeros of 5e-6 by 2e-10 (exact) to 2e-8
  (central), kept, and adding no rank. A
  column whose noise exceeds :data:`COLUMN_NOISE_RTOL` is zero for the decision. Rescaling a
  column (a parameter's unit) for the same physical move scales its noise's numerator and
  denominator alike, so the decision does not depend on units. Columns below
  :data:`~kinmodels.calibration.identification.ZERO_COLUMN_RTOL` of the largest norm are zero too
  (round-off of the data moves with no parameter); that bound is eleven decades below the
  catalogue's genuine columns, so no unit change within eight decades reaches it. Without a
  moved Jacobian only the norms decide (which a structural zero left at 1e-11 escapes).
* **No gap.** A singular value near the tolerance decides the count by its round-off. The
  decision counts again with the tolerance, and the weak-column bound, moved by
  :data:`RANK_MARGIN` either way: ``low`` and ``high``. When they differ, no two-decade gap
  separates the count from round-off and the decision is *ambiguous*; both counts and the
  singular values near the tolerance are reported, not one silently chosen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinmodels.calibration.identification import (
    RANK_RTOL,
    ZERO_COLUMN_RTOL,
    singular_values,
    zero_columns,
)
from kinmodels.errors import ShapeError

#: The factor either way of the tolerances within which a decision must not change: a
#: two-decade gap. Genuine singular values of the catalogue are >= 0.05 relative and
#: round-off ones <= 3e-16 (measured over every built-in model and catalogue robot), far
#: outside [1e-11, 1e-7].
RANK_MARGIN = 100.0
#: A column whose noise (relative change under a PERTURBATION move of the parameters)
#: exceeds this is weak. Round-off of e in a unit column can surface as a singular value of
#: ~e; at this bound such a value is at the top of the ambiguity window (RANK_RTOL *
#: RANK_MARGIN), so it is either reported ambiguous or exceeds the window's reach as a column
#: set to zero. Genuine columns' noise (<= 1e-12) is five decades below, the structural zeros
#: left at 1e-11 (>= 7e-5) three above; near-zeros in between (the SO-100's, 2e-10 to 2e-8)
#: are kept and decided by the singular values.
COLUMN_NOISE_RTOL = RANK_RTOL * RANK_MARGIN
#: The relative parameter move that shows a column's round-off: a few units in the last
#: place, far below any geometry (1e-15 L).
PERTURBATION = 1e-15


#: Columns at least this fraction of the largest carry round-off of at most ~eps / 1e-3 =
#: 2e-13 of themselves (an exact Jacobian's round-off is ~eps of the largest column; fourth-
#: order central differences' ~eps / h = 2e-13 of it, so 2e-10 of such a column), below the
#: noise window's low edge (COLUMN_NOISE_RTOL / RANK_MARGIN = 1e-9): only smaller columns
#: need the moved Jacobian to show their round-off (:func:`needs_moved_jacobian`).
SUSPECT_COLUMN_RTOL = 1e-3


def needs_moved_jacobian(jac: np.ndarray) -> bool:
    """Whether some non-zero column of ``jac`` ``(m, k)`` is small enough
    (:data:`SUSPECT_COLUMN_RTOL` of the largest) for its round-off to matter; where none is,
    ``jac`` itself may stand for the moved Jacobian (no column then counts as noisy)."""
    norms = np.linalg.norm(np.asarray(jac, dtype=float), axis=0)
    top = float(np.max(norms, initial=0.0))
    return bool(np.any((norms > 0) & (norms < SUSPECT_COLUMN_RTOL * top)))


def perturbed_parameters(params: np.ndarray, scales: np.ndarray,
                         rng: np.random.Generator, size: float = PERTURBATION) -> np.ndarray:
    """``params`` ``(k,)`` moved by ``size`` of ``max(|p_j|, scales_j)`` with random signs
    (``scales`` ``(k,)``: L for lengths, 1 otherwise, so that zero parameters move too)."""
    params = np.asarray(params, dtype=float)
    sign = rng.choice([-1.0, 1.0], size=params.size)
    return params + size * np.maximum(np.abs(params), np.asarray(scales, dtype=float)) * sign


def column_noise(jac: np.ndarray, moved: np.ndarray) -> np.ndarray:
    """Relative change of each column between ``jac`` and ``moved`` (both ``(m, k)``, the
    Jacobian at the parameters and at :func:`perturbed_parameters`): ``(k,)``, ``inf`` for a
    zero column."""
    jac, moved = np.asarray(jac, dtype=float), np.asarray(moved, dtype=float)
    if jac.shape != moved.shape:
        raise ShapeError(f"Jacobians of shapes {jac.shape} and {moved.shape} do not compare")
    if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(moved))):
        raise ShapeError("a Jacobian with non-finite entries has no rank to decide")
    norms = np.linalg.norm(jac, axis=0)
    change = np.linalg.norm(moved - jac, axis=0)
    out = np.full(norms.shape, np.inf)
    np.divide(change, norms, out=out, where=norms > 0)
    return out


def round_off_columns(jac: np.ndarray, moved: np.ndarray,
                      rtol: float = COLUMN_NOISE_RTOL) -> np.ndarray:
    """Which columns are round-off: noise (:func:`column_noise`) above ``rtol``, or a norm
    within :data:`~kinmodels.calibration.identification.ZERO_COLUMN_RTOL` of the largest (round-off
    in the data, such as a torque of 1e-16 N m about a vertical axis, moves with no
    parameter). ``(k,)`` bool, the ``weak`` mask of
    :func:`kinmodels.calibration.identification.unit_columns`."""
    return (column_noise(jac, moved) > rtol) | zero_columns(np.linalg.norm(jac, axis=0))


@dataclass(frozen=True)
class RankDecision:
    """A numerical rank and how sure it is: ``rank`` counted at the tolerances, ``low`` and
    ``high`` with them moved by :data:`RANK_MARGIN` (``low <= rank <= high``);
    ``singular_values`` ``(k,)`` relative to the largest, descending; ``weak`` the indices of
    the columns set to zero; ``noise`` the largest noise of a kept column (``nan`` without a
    moved Jacobian). ``ambiguous`` when ``low != high``."""

    rank: int
    low: int
    high: int
    singular_values: np.ndarray
    weak: tuple[int, ...]
    noise: float = float("nan")
    #: the columns whose noise (or norm) lies within RANK_MARGIN of its bound: set to zero
    #: or kept depending on the margin, they too can make a decision ambiguous
    near_bound: tuple[int, ...] = ()

    @property
    def ambiguous(self) -> bool:
        return self.low != self.high

    def near_tolerance(self, rtol: float = RANK_RTOL) -> list[float]:
        """The relative singular values within :data:`RANK_MARGIN` of ``rtol``."""
        return [float(v) for v in self.singular_values
                if rtol / RANK_MARGIN < v <= rtol * RANK_MARGIN]

    def to_dict(self) -> dict:
        return {"rank": self.rank, "low": self.low, "high": self.high,
                "ambiguous": self.ambiguous, "near_tolerance": self.near_tolerance(),
                "weak_columns": list(self.weak), "columns_near_bound": list(self.near_bound),
                "column_noise": None if np.isnan(self.noise) else self.noise}


def rank_decision(jac: np.ndarray, moved: np.ndarray | None = None, rtol: float = RANK_RTOL,
                  margin: float = RANK_MARGIN) -> RankDecision:
    """The rank of ``jac`` ``(m, k)`` with its low and high counts (:class:`RankDecision`).
    ``moved`` ``(m, k)``, the same Jacobian at :func:`perturbed_parameters`, decides the weak
    columns by their noise; without it, by their norms."""
    jac = np.asarray(jac, dtype=float)
    k = jac.shape[1] if jac.ndim == 2 else 0
    if jac.size == 0:
        return RankDecision(0, 0, 0, np.zeros(0), tuple(range(k)))
    norms = np.linalg.norm(jac, axis=0)
    if moved is None:
        def weak_at(factor):
            return zero_columns(norms, ZERO_COLUMN_RTOL * factor)
        noise = float("nan")
    else:
        col_noise = column_noise(jac, moved)
        zero = zero_columns(norms)  # as round_off_columns, computed once

        def weak_at(factor):
            return (col_noise > COLUMN_NOISE_RTOL / factor) | zero
        kept = col_noise[~weak_at(1.0)]
        noise = float(kept.max()) if kept.size else float("nan")

    spectra: dict[bytes, np.ndarray] = {}  # one SVD per distinct set of weak columns

    def count(factor):  # factor > 1: more columns weak and a higher tolerance
        weak = weak_at(factor)
        s = spectra.get(weak.tobytes())
        if s is None:
            s = spectra[weak.tobytes()] = singular_values(jac, weak=weak)
        return (0, s) if s[0] == 0 else (int(np.sum(s > rtol * factor * s[0])), s)

    rank, s = count(1.0)
    low, _ = count(margin)
    high, _ = count(1.0 / margin)
    rel = s / s[0] if s[0] > 0 else s
    weak = tuple(int(i) for i in np.flatnonzero(weak_at(1.0)))
    near = tuple(int(i) for i in np.flatnonzero(weak_at(margin) & ~weak_at(1.0 / margin)))
    return RankDecision(rank, min(low, rank), max(high, rank), rel, weak, noise, near)
