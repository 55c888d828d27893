"""What the fit's residuals say: the residual variance, the covariance of the identified
unknowns, and the readings too far out to be noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinmodels.calibration.identification import condition_number
from kinmodels.calibration.quantiles import (
    chi2_median,
    chi2_tail,
    chi2_upper_quantile,
    normal_upper_quantile,
    sample_median,
)
from kinmodels.calibration.tall import TallJacobian, leverages, stacked_r

#: A reading is an outlier when its squared studentized residual exceeds the chi-square
#: quantile of this upper-tail probability (as many degrees of freedom as it has rows) times
#: the robust residual variance: 3.29 sigma as a two-sided normal deviate, so Gaussian noise
#: flags one good reading in a thousand (one job of 100 readings in ten lists one), while a
#: blunder of a few millimetres on 0.05 mm noise lies tens of sigmas out.
OUTLIER_TAIL = 1e-3
#: A residual row whose leverage leaves less than this fraction of its noise in its residual
#: (the fit reproduces the reading: the sole reading of an unknown's direction) says nothing
#: of the noise: its studentized residual, round-off over round-off, is taken as zero.
EXACT_LEVERAGE = 1e-6


@dataclass
class Spread:
    """``covariance`` and ``std`` of the identified unknowns (SI), the ``condition`` number of
    their unit-column Jacobian, the residual ``variance`` (1 at the stated noise), and per
    training reading its squared normalised residual ``e2`` ``(N,)``, its ``rows`` ``(N,)``,
    whether it is an ``inlier`` and how many ``sigmas`` out it is (the normal deviate of the
    same tail probability, of its studentized residual: :func:`studentized`)."""

    covariance: np.ndarray
    std: np.ndarray
    condition: float
    variance: float
    e2: np.ndarray
    rows: np.ndarray
    inlier: np.ndarray
    sigmas: np.ndarray


def spread(problem, x, sol, jac_end, chosen, loss: str) -> Spread:
    """The :class:`Spread` of a fit of ``chosen`` at ``x`` (``sol`` scipy's solution,
    ``jac_end`` the Jacobian of all unknowns there, extra rows last)."""
    normalized = problem.normalized_errors(x)
    mask = problem.mask()
    rows = mask.sum(axis=1)
    e2 = np.sum(normalized ** 2, axis=1)
    equations = problem.equations
    student = np.zeros(normalized.shape)
    tall = isinstance(jac_end, TallJacobian)
    if tall:
        student[mask] = _studentized_by(normalized[mask], _tall_leverages(jac_end, chosen,
                                                                          equations))
    else:
        student[mask] = studentized(normalized[mask], jac_end[:, chosen], equations)
    t2 = np.sum(student ** 2, axis=1)
    robust_var = robust_variance(t2, rows)
    inlier = t2 <= chi2_upper_quantile(OUTLIER_TAIL, np.maximum(rows, 1)) * robust_var
    tail = chi2_tail(t2 / robust_var, np.maximum(rows, 1))
    sigmas = normal_upper_quantile(np.clip(tail, 1e-300, 1.0) / 2)
    res = sol.fun
    keep = np.ones(len(res), bool)
    if loss != "linear":  # a robust fit's uncertainty is that of its inlying readings
        keep[:equations] = np.repeat(inlier, rows)
    if loss == "linear":
        variance = float(np.sum(res ** 2) / max(len(res) - len(chosen), 1))
    else:
        variance = float(np.sum(e2[inlier]) / max(int(rows[inlier].sum()) - len(chosen), 1))
    if not tall:
        jac = jac_end[keep][:, chosen]  # physical units, at the solution
    elif keep.all():
        jac = jac_end.r[:, chosen]  # the same inner products, so the same s and V
    else:
        jac = stacked_r(jac_end.blocks, weights=keep.astype(float))[:, chosen]
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    good = s > s[0] * 1e-14 if s.size else s > 0
    cov = (vt[good].T / s[good] ** 2) @ vt[good] * variance
    return Spread(cov, np.sqrt(np.diag(cov)), condition_number(jac), variance, e2, rows,
                  inlier, sigmas)


def robust_variance(t2: np.ndarray, rows: np.ndarray) -> float:
    """The residual variance of readings whose squared studentized residuals are ``t2``
    ``(N,)`` over ``rows`` ``(N,)`` rows each, blunders aside: the median of ``t2 / m(rows)``
    (``m`` the chi-square median), then, one reweighting step, the mean square of the readings
    within the :data:`OUTLIER_TAIL` bound of that. The median alone wanders (with 60 one-row
    readings its standard error is a third of the variance), and listed readings move with it;
    the mean of the readings within the bound is as steady as the plain residual variance,
    and no reading beyond the bound inflates it (the cut removes 1.3% of a one-row reading's
    chi-square mean, less for more rows: the bound is a percent too tight at worst)."""
    have = rows > 0
    if not have.any():
        return 1.0
    first = max(sample_median(t2[have] / chi2_median(rows[have])), 1e-300)
    within = have & (t2 <= chi2_upper_quantile(OUTLIER_TAIL, np.maximum(rows, 1)) * first)
    return max(float(np.sum(t2[within]) / np.sum(rows[within])), 1e-300) if within.any() \
        else first


def studentized(residuals: np.ndarray, jac: np.ndarray, equations: int) -> np.ndarray:
    """The readings' ``residuals`` ``(equations,)`` (normalised, the measured rows in order)
    divided by ``sqrt(1 - h)``, ``h`` each row's leverage: the diagonal of the hat matrix of
    ``jac`` ``(equations + extra, p)``, the Jacobian of all rows (prior and constraint rows
    last) of the identified unknowns at the solution. A least-squares residual has variance
    ``(1 - h) sigma^2``, so with many unknowns per reading the raw residuals shrink unevenly
    and their median under-states the noise (60 one-row plane contacts and 30 unknowns: to
    a quarter of the variance, listing readings at 1.4 stated sigmas as beyond 3.29); the
    studentized ones each have variance ``sigma^2``. Rows within :data:`EXACT_LEVERAGE` of
    one give zero."""
    if jac.size == 0:
        return residuals.copy()
    u, s, _ = np.linalg.svd(jac, full_matrices=False)
    good = s > s[0] * 1e-14 if s.size else s > 0
    return _studentized_by(residuals, np.sum(u[:equations, good] ** 2, axis=1))


def _tall_leverages(jac: TallJacobian, chosen, equations: int) -> np.ndarray:
    """The leverages ``(equations,)`` of :func:`studentized` from a tall Jacobian: the SVD of
    its R factor's chosen columns, the rows streamed (``h_i = |J_i V / s|^2``)."""
    if not chosen:
        return np.zeros(equations)
    _, s, vt = np.linalg.svd(jac.r[:, chosen], full_matrices=False)
    good = s > s[0] * 1e-14 if s.size else s > 0
    return leverages(jac.blocks, chosen, vt[good].T, s[good], equations)


def _studentized_by(residuals: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``residuals`` over ``sqrt(1 - h)``, zero within :data:`EXACT_LEVERAGE` of one."""
    free = 1.0 - h
    exact = free < EXACT_LEVERAGE
    return np.where(exact, 0.0, residuals / np.sqrt(np.where(exact, 1.0, free)))
