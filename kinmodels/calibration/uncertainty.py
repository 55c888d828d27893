"""What the fit's residuals say: the residual variance, the covariance of the identified
unknowns, and the readings too far out to be noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.stats

from kinmodels.calibration.identification import condition_number

#: A reading is an outlier when its squared normalised residual exceeds the chi-square
#: quantile of this upper-tail probability (as many degrees of freedom as it has rows) times
#: the robust residual variance: Gaussian noise flags one reading in a thousand.
OUTLIER_TAIL = 1e-3


@dataclass
class Spread:
    """``covariance`` and ``std`` of the identified unknowns (SI), the ``condition`` number of
    their unit-column Jacobian, the residual ``variance`` (1 at the stated noise), and per
    training reading its squared normalised residual ``e2`` ``(N,)``, its ``rows`` ``(N,)``,
    whether it is an ``inlier`` and how many ``sigmas`` out it is (the normal deviate of the
    same tail probability)."""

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
    have = rows > 0
    robust_var = float(np.median(e2[have] / scipy.stats.chi2.median(rows[have])))
    robust_var = max(robust_var, 1e-300)
    inlier = e2 <= scipy.stats.chi2.ppf(1 - OUTLIER_TAIL, np.maximum(rows, 1)) * robust_var
    tail = scipy.stats.chi2.sf(e2 / robust_var, np.maximum(rows, 1))
    sigmas = scipy.stats.norm.isf(np.clip(tail, 1e-300, 1.0) / 2)
    res = sol.fun
    equations = problem.equations
    keep = np.ones(len(res), bool)
    if loss != "linear":  # a robust fit's uncertainty is that of its inlying readings
        keep[:equations] = np.repeat(inlier, rows)
    if loss == "linear":
        variance = float(np.sum(res ** 2) / max(len(res) - len(chosen), 1))
    else:
        variance = float(np.sum(e2[inlier]) / max(int(rows[inlier].sum()) - len(chosen), 1))
    jac = jac_end[keep][:, chosen]  # physical units, at the solution
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    good = s > s[0] * 1e-14 if s.size else s > 0
    cov = (vt[good].T / s[good] ** 2) @ vt[good] * variance
    return Spread(cov, np.sqrt(np.diag(cov)), condition_number(jac), variance, e2, rows,
                  inlier, sigmas)
