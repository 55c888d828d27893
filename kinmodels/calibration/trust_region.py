"""Nonlinear least squares by a trust region with an exact subproblem, in numpy alone.

The method is the unbounded case of the trust-region reflective algorithm (Branch, Coleman
and Li, SIAM J. Sci. Comput. 21, 1999), which is what ``scipy.optimize.least_squares``
runs for ``method="trf"`` without bounds: each step minimises the Gauss-Newton model
``|f + J p|^2`` within ``|p| <= Delta``, solved exactly from the SVD of the Jacobian by
Moré's iteration on the Levenberg-Marquardt parameter (Moré, *The Levenberg-Marquardt
algorithm: implementation and theory*, 1978; Moré and Sorensen 1983). The radius shrinks to a
quarter of the step when the cost falls by less than a quarter of the model's prediction and
doubles when it falls by more than three quarters at the boundary. A robust loss ``rho`` of
``z = (f / f_scale)^2`` enters as Triggs et al.'s scaling (*Bundle adjustment: a modern
synthesis*, 2000, sec. 4.3): rows weighted by ``sqrt(rho' + 2 rho'' f^2)``.

Written here so that a calibration needs no scipy: importing ``scipy.optimize`` costs a
command about a third of a second, several times the fit of a 20-reading job.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from kinmodels.calibration.tall import ReducedRows, RowBlocks, stacked_r
from kinmodels.errors import CalibrationError

EPS = np.finfo(float).eps

#: Why a solve stopped, by status: 0 the evaluation budget ran out, 1 the gradient, 2 the
#: cost, 3 the step, 4 both the cost and the step fell below their tolerances.
MESSAGES = {
    0: "the budget of residual evaluations ran out",
    1: "the gradient is below its tolerance",
    2: "the relative change of the cost is below its tolerance",
    3: "the relative step is below its tolerance",
    4: "the relative changes of the cost and of the step are below their tolerances",
}
#: Moré's iteration stops when the step's length is within this fraction of the radius, or
#: after :data:`SUBPROBLEM_ITERATIONS`: an approximate radius changes the next step only.
SUBPROBLEM_RTOL = 0.01
SUBPROBLEM_ITERATIONS = 10


@dataclass
class Solution:
    """The end of a solve: unknowns ``x`` ``(n,)``, ``cost`` (half the sum of the loss),
    residuals ``fun`` ``(m,)`` (unweighted by the loss), ``nfev`` residual evaluations,
    ``njev`` Jacobian evaluations, ``status`` (:data:`MESSAGES`) and its ``message``."""

    x: np.ndarray
    cost: float
    fun: np.ndarray
    nfev: int
    njev: int
    status: int
    message: str

    @property
    def success(self) -> bool:
        return self.status > 0


def _first_bad(values: np.ndarray) -> str:
    index = np.unravel_index(int(np.argmax(~np.isfinite(values))), values.shape)
    return f"entry {tuple(int(i) for i in index)} is {values[index]}"


def _finite_jacobian(jac, where: str) -> np.ndarray:
    """``jac`` as floats, or a CalibrationError naming its first entry that is not finite
    (an SVD of it would fail without saying why)."""
    jac = np.asarray(jac, dtype=float)
    if not np.all(np.isfinite(jac)):
        raise CalibrationError(f"the Jacobian is not finite at {where} ({_first_bad(jac)}): "
                               "a derivative of the model overflowed or divided by zero there")
    return jac


def loss_terms(f: np.ndarray, loss: str, f_scale: float):
    """``(rho, rho', rho'')`` ``(m,)`` each, of the squared residuals ``f^2`` ``(m,)`` under
    ``loss`` (linear, soft_l1, huber, cauchy or arctan of ``z = (f / f_scale)^2``, scaled by
    ``f_scale^2`` so that every loss is ``f^2`` for small residuals)."""
    z = (f / f_scale) ** 2
    if loss == "linear":
        return z, np.ones_like(z), np.zeros_like(z)
    if loss == "soft_l1":
        t = 1 + z
        r = (2 * (np.sqrt(t) - 1), t ** -0.5, -0.5 * t ** -1.5)
    elif loss == "huber":
        big = z > 1
        root = np.sqrt(np.where(big, z, 1.0))
        r = (np.where(big, 2 * root - 1, z), np.where(big, 1 / root, 1.0),
             np.where(big, -0.5 / root ** 3, 0.0))
    elif loss == "cauchy":
        t = 1 + z
        r = (np.log1p(z), 1 / t, -1 / t ** 2)
    elif loss == "arctan":
        t = 1 + z ** 2
        r = (np.arctan(z), 1 / t, -2 * z / t ** 2)
    else:
        raise CalibrationError(f"unknown loss {loss!r}: one of linear, soft_l1, huber, cauchy, "
                               "arctan")
    return r[0] * f_scale ** 2, r[1], r[2] / f_scale ** 2


def _cost(f, loss, f_scale) -> float:
    return 0.5 * float(np.dot(f, f)) if loss == "linear" else \
        0.5 * float(np.sum(loss_terms(f, loss, f_scale)[0]))


def _row_weights(f, loss, f_scale):
    """The row weights ``(m,)`` of the Jacobian and the residuals ``(m,)`` the Gauss-Newton
    model of a robust loss uses (``None`` and ``f`` for the plain loss)."""
    if loss == "linear":
        return None, f
    _, d1, d2 = loss_terms(f, loss, f_scale)
    w = np.sqrt(np.maximum(d1 + 2 * d2 * f ** 2, EPS))
    return w, f * (d1 / w)


#: A Jacobian of more rows than TALL_RATIO times its columns, and than TALL_MIN_ROWS, is
#: factored as QR first, with the residuals as one more column, and its SVD taken of the
#: square R: the same singular values and V, and ``U^T f`` from ``Q^T f``, without the (m, n)
#: U of a thin SVD. Householder QR is columnwise backward stable (Higham, *Accuracy and
#: stability of numerical algorithms*, thm. 19.4): a column 1e-11 of the largest keeps its
#: relative accuracy. Below the limits (every test job, every job of a few thousand readings)
#: the Jacobian is used as it is. A Jacobian given in blocks of rows
#: (:class:`~.tall.RowBlocks`) is always reduced so, block by block.
TALL_RATIO = 8
TALL_MIN_ROWS = 20_000


def is_tall(rows: int, columns: int) -> bool:
    """Whether a Jacobian of ``rows`` by ``columns`` is reduced to its R factor first."""
    return rows > max(TALL_RATIO * columns, TALL_MIN_ROWS)


@dataclass
class _Model:
    """The Gauss-Newton model at a point: gradient ``g`` ``(n,)``, the thin SVD of the
    weighted Jacobian (``s`` ``(k,)``, ``v`` ``(n, k)``, ``uf = U^T f`` ``(k,)``), whether it
    was reduced to its R factor (``tall``: then ``|J p| = |diag(s) V^T p|``), its rows, and the
    weighted Jacobian itself where it was not."""

    g: np.ndarray
    s: np.ndarray
    v: np.ndarray
    uf: np.ndarray
    tall: bool
    rows: int
    jac: np.ndarray | None

    def image_norm2(self, step) -> float:
        js = self.s * (self.v.T @ step) if self.tall else self.jac @ step
        return float(js @ js)


def _model(jac, f, loss, f_scale, where: str) -> _Model:
    """The Gauss-Newton model of ``jac`` (``(m, n)``, :class:`~.tall.RowBlocks`, or for the
    plain loss :class:`~.tall.ReducedRows` of ``jac`` and ``f``) and the residuals ``f``
    ``(m,)`` under ``loss``."""
    if isinstance(jac, ReducedRows):
        if loss != "linear":
            raise CalibrationError("a Jacobian reduced with its residuals weighs every row "
                                   f"alike: it is no start for the {loss} loss")
        r, n = jac.r, jac.r.shape[1] - 1
        u, s, vt = np.linalg.svd(r[:n, :n])
        return _Model(r[:n, :n].T @ r[:n, n], s, vt.T, u.T @ r[:n, n], True, jac.rows, None)
    w, fw = _row_weights(f, loss, f_scale)
    if not isinstance(jac, RowBlocks):
        jac = np.asarray(jac, dtype=float)
        if jac.ndim == 2 and is_tall(*jac.shape):  # reduced as one block
            jac = RowBlocks(jac.shape[1], (jac.shape[0],), lambda i, whole=jac: whole)
    if isinstance(jac, RowBlocks):
        return _model(ReducedRows(stacked_r(jac, fw, w, where), jac.rows), f, "linear",
                      f_scale, where)
    jw = _finite_jacobian(jac, where)
    if w is not None:
        jw = jw * w[:, None]
    u, s, vt = np.linalg.svd(jw, full_matrices=False)
    return _Model(jw.T @ fw, s, vt.T, u.T @ fw, False, jw.shape[0], jw)


def _subproblem(uf, s, v, radius, alpha, rows):
    """The step ``(n,)`` minimising ``|f + J p|`` within ``|p| <= radius`` from the thin SVD
    ``J = U diag(s) V^T`` of the ``(rows, n)`` Jacobian (``uf = U^T f``), and the
    Levenberg-Marquardt parameter found, which starts the next search."""
    full_rank = rows >= v.shape[0] and s.size > 0 and s[-1] > EPS * rows * s[0]
    if full_rank:
        p = -v @ (uf / s)
        if np.linalg.norm(p) <= radius:
            return p, 0.0
    suf = s * uf

    def phi(a):
        denom = s ** 2 + a
        norm = np.linalg.norm(suf / denom)
        return norm - radius, -np.sum(suf ** 2 / denom ** 3) / norm

    upper = np.linalg.norm(suf) / radius
    if full_rank:
        value, slope = phi(0.0)
        lower = -value / slope
    else:
        lower = 0.0
    if not full_rank and alpha == 0:
        alpha = max(1e-3 * upper, np.sqrt(lower * upper))
    for _ in range(SUBPROBLEM_ITERATIONS):
        if alpha < lower or alpha > upper:
            alpha = max(1e-3 * upper, np.sqrt(lower * upper))
        value, slope = phi(alpha)
        if value < 0:
            upper = alpha
        ratio = value / slope
        lower = max(lower, alpha - ratio)
        alpha -= (value + radius) * ratio / radius
        if abs(value) < SUBPROBLEM_RTOL * radius:
            break
    p = -v @ (suf / (s ** 2 + alpha))
    return p * (radius / np.linalg.norm(p)), alpha


def least_squares(fun: Callable, x0: np.ndarray, jac: Callable, *, max_nfev: int,
                  xtol: float, ftol: float, gtol: float, loss: str = "linear",
                  f_scale: float = 1.0, f0: np.ndarray | None = None,
                  j0: np.ndarray | None = None) -> Solution:
    """Minimise ``sum(rho(fun(x)^2)) / 2`` from ``x0`` ``(n,)``; ``fun(x)`` ``(m,)``,
    ``jac(x)`` ``(m, n)``; ``f0``, ``j0``: their values at ``x0`` when the caller has them
    (counted as evaluations all the same). Stops when the largest gradient component is
    below ``gtol``, when a successful step lowers the cost by less than ``ftol`` of it, when
    the step is shorter than ``xtol * (xtol + |x|)``, or after ``max_nfev`` residual
    evaluations. A step whose residuals are not finite shrinks the radius and is tried
    again; residuals at the start, or a Jacobian anywhere, that are not finite are a
    :class:`~kinmodels.errors.CalibrationError`. The Jacobian is not evaluated at the end
    point (no caller needs it there)."""
    x = np.array(x0, dtype=float)
    f = np.asarray(fun(x) if f0 is None else f0, dtype=float)
    if not np.all(np.isfinite(f)):
        raise CalibrationError(f"the residuals are not finite at the start ({_first_bad(f)}): "
                               "no step can be judged from there")
    nfev, njev = 1, 1
    cost = _cost(f, loss, f_scale)
    f_true = f
    gn = _model(jac(x) if j0 is None else j0, f, loss, f_scale, "the start")
    radius = float(np.linalg.norm(x)) or 1.0
    alpha, status = 0.0, None
    while True:
        if np.linalg.norm(gn.g, np.inf) < gtol:
            status = 1
        if status is not None or nfev >= max_nfev:
            break
        reduction = -1.0
        while reduction <= 0 and nfev < max_nfev:
            step, alpha = _subproblem(gn.uf, gn.s, gn.v, radius, alpha, gn.rows)
            predicted = -(0.5 * gn.image_norm2(step) + float(gn.g @ step))
            x_new = x + step
            f_new = np.asarray(fun(x_new), dtype=float)
            nfev += 1
            length = float(np.linalg.norm(step))
            if not np.all(np.isfinite(f_new)):
                radius = 0.25 * length
                continue
            cost_new = _cost(f_new, loss, f_scale)
            reduction = cost - cost_new
            ratio = (reduction / predicted if predicted > 0 else
                     1.0 if predicted == reduction == 0 else 0.0)
            new_radius = radius
            if ratio < 0.25:
                new_radius = 0.25 * length
            elif ratio > 0.75 and length > 0.95 * radius:
                new_radius = 2.0 * radius
            small_cost = reduction < ftol * cost and ratio > 0.25
            small_step = length < xtol * (xtol + float(np.linalg.norm(x)))
            if small_cost or small_step:
                status = 4 if small_cost and small_step else 2 if small_cost else 3
                break
            alpha *= radius / new_radius if new_radius > 0 else 1.0
            radius = new_radius
        if reduction > 0:
            x, f_true, cost = x_new, f_new, cost_new
            if status is not None:
                break
            gn = _model(jac(x), f_new, loss, f_scale, f"step {nfev}")
            njev += 1
    status = 0 if status is None else status
    return Solution(x, cost, f_true, nfev, njev, status, MESSAGES[status])
