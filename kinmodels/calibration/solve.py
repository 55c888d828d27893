"""The least-squares fits behind :func:`kinmodels.calibration.calibrate`: the objective of
the chosen unknowns, one fit with its second choice at the solution, and the tests that
decide a pilot restart (:mod:`.restart`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from kinmodels.calibration.constraints import ExtraRows
from kinmodels.calibration.identifiability import choose_unknowns
from kinmodels.calibration.quantiles import chi2_upper_quantile
from kinmodels.calibration.rank import (
    needs_moved_jacobian,
    perturbed_parameters,
    round_off_columns,
)
from kinmodels.calibration.tall import (
    ReducedRows,
    RowBlocks,
    TallJacobian,
    stacked_r,
    stacked_values,
)
from kinmodels.calibration.trust_region import is_tall, least_squares

#: Termination tolerance of the least-squares solver on the relative change of the cost and
#: of the step: unknowns are scaled by L (lengths) so a relative step of 1e-7 is ~1e-10 L
#: for millimetre errors, four orders below the standard deviations of a 0.05 mm job.
SOLVER_TOL = 1e-7
#: Upper-tail probability of the chi-square tests of a fit (likelihood ratios, as for
#: outliers): a fit whose chi-square passes its quantile is tried again from a proportional
#: pilot fit's start (:mod:`.restart`), and the restarted fit is kept only if it lowers the
#: chi-square beyond the quantile of one degree of freedom.
SIGNIFICANCE = 1e-3
#: A fit of more than COARSE_FROM readings starts where a fifth of them, evenly spread, are
#: fitted (at least half and at most all of COARSE_READINGS), with the unknowns chosen on
#: them (:func:`fit_from`). Far from the solution each step
#: costs a Jacobian of every reading, and DH or MDH walking its valley across nearly parallel
#: axes takes ~60 steps; a few thousand readings already bring the start within a few steps
#: of the minimum of all of them, which the fit then reaches from there (the same minimum:
#: only the path to it differs). Measured with benchmarks/bench_scale.py (PUMA, mdh): 10^4
#: readings 5.0 s from the nominal, 3.4 s from 2000 of them; 10^5 97 s, 26 s from 5000. A
#: larger start does not shorten the fit of all readings: from a tenth of 10^5 readings it
#: took the same two to four Jacobians of all of them as from 5000 (the steps after the first
#: are those of the valley's curvature, at any start).
COARSE_READINGS = 5000
COARSE_FROM = 4000


class Objective:
    """Residuals and Jacobian of the chosen unknowns, plus prior and constraint rows.
    ``columns``: the unknowns whose columns :meth:`full_jacobian` computes (default all; the
    others are left zero, so a fit of the frames alone never differentiates the model)."""

    def __init__(self, problem, x0, chosen, scales, extra: ExtraRows, columns=None):
        self.problem, self.x0, self.chosen, self.scales = problem, x0, chosen, scales
        self.extra = extra
        self.columns = columns
        self.method = "?"

    def full(self, z):
        x = self.x0.copy()
        x[self.chosen] = self.x0[self.chosen] + z * self.scales
        return x

    def fun(self, z):
        x = self.full(z)
        if is_tall(self.rows, self.problem.size):  # block by block, as the Jacobian
            blocks = self.problem.reading_blocks()
            res = stacked_values(self.problem.block_equations(),
                                 lambda i: blocks[i].residuals(x))
        else:
            res = self.problem.residuals(x)
        return np.concatenate([res, self.extra.values(x)]) if self.extra.count else res

    @property
    def rows(self) -> int:
        """Residual rows: the readings' equations, then the prior and constraint rows."""
        return self.problem.equations + self.extra.count

    def _blocks(self, x, columns, select=None) -> RowBlocks:
        """The Jacobian at ``x`` of the ``columns`` asked for (:meth:`full_jacobian`) block by
        block of readings, the prior and constraint rows last; only the columns ``select``,
        times the scales, where given."""
        width = self.problem.size if select is None else len(select)
        sizes = self.problem.block_equations() + ((self.extra.count,) if self.extra.count
                                                   else ())
        readings = len(self.problem.reading_blocks())

        def block(i):
            if i < readings:
                jac, method = self.problem.jacobian_block(i, x, columns)
                if method != "none":
                    self.method = method
            else:
                jac = self.extra.jacobian(x)
            return jac if select is None else np.multiply(jac[:, select], self.scales)
        return RowBlocks(width, sizes, block)

    def full_jacobian(self, x, columns=None, whole: bool = False):
        """The Jacobian at ``x`` ``(rows, size)`` (:meth:`rows`; columns not asked for are
        zero); a tall one (:func:`~.trust_region.is_tall`) as its R factor and its blocks
        (:class:`~.tall.TallJacobian`), unless ``whole``."""
        columns = self.columns if columns is None else columns
        if not whole and is_tall(self.rows, self.problem.size):
            blocks = self._blocks(x, columns)
            return _tall_of(blocks, *_columns_r(blocks, self._nonzero(x, columns)))
        jac, method = self.problem.jacobian(x, columns)
        if method != "none":
            self.method = method
        return np.vstack([jac, self.extra.jacobian(x)]) if self.extra.count else jac

    def _nonzero(self, x, columns):
        """The columns :meth:`full_jacobian` may fill at ``x`` when ``columns`` are asked for
        (``None``: all): those, the kind's own (computed whether asked for or not) and those
        of the prior and constraint rows."""
        if columns is None:
            return None
        out = set(columns) | set(range(self.problem.shared, self.problem.size))
        if self.extra.count:
            out |= set(np.flatnonzero(np.any(self.extra.jacobian(x) != 0, axis=0)).tolist())
        return sorted(out)

    def jacobian_and_start(self, x, loss: str):
        """:meth:`full_jacobian` at ``x`` (the objective's start) and, for the plain loss of
        a tall one, the solver's start there from the same pass over the readings: the
        residuals and the :class:`~.tall.ReducedRows` of the chosen unknowns' scaled columns
        with them (``None`` otherwise: the solver evaluates them itself)."""
        if loss != "linear" or not is_tall(self.rows, self.problem.size):
            return self.full_jacobian(x), None
        f = self.fun(np.zeros(len(self.chosen)))
        blocks = self._blocks(x, self.columns)
        cols, r_f = _columns_r(blocks, self._nonzero(x, self.columns), f)
        # R of [J | f]: its first columns are R of J; those of the chosen unknowns, scaled,
        # with the last, are a square root of [J_chosen | f]'s inner products
        at = np.searchsorted(cols, self.chosen)
        own = np.linalg.qr(np.column_stack([r_f[:, at] * self.scales, r_f[:, -1]]), mode="r")
        return _tall_of(blocks, cols, r_f), (f, ReducedRows(own, self.rows))

    def jac(self, z):
        """The Jacobian of :meth:`fun` ``(rows, chosen)``: the chosen unknowns' columns,
        scaled; a tall one as :class:`~.tall.RowBlocks` (reduced by the solver block by
        block)."""
        x = self.full(z)
        if is_tall(self.rows, len(self.chosen)):
            return self._blocks(x, self.chosen, self.chosen)
        full = self.full_jacobian(x, self.chosen)
        return np.multiply(full[:, self.chosen], self.scales)

    def on_readings(self, meas) -> "Objective":
        """The same objective on other readings."""
        return Objective(self.problem.with_readings(meas), self.x0, self.chosen, self.scales,
                         self.extra, self.columns)


def _columns_r(blocks: RowBlocks, columns, f=None) -> tuple[np.ndarray, np.ndarray]:
    """The columns ``cols`` ``(c,)`` asked for (``columns``; all if ``None``) and the R factor
    of those columns of the stacked ``blocks`` alone, ``(c, c)``, or with the residuals ``f``
    ``(rows,)`` as one more column, ``(c + 1, c + 1)``. The blocks may fill other columns (a
    group of unknowns is computed whole): the fit reads only those asked for."""
    n = blocks.columns
    cols = np.arange(n) if columns is None else np.asarray(sorted(columns), dtype=int)
    asked = blocks if cols.size == n else RowBlocks(cols.size, blocks.sizes,
                                                    lambda i: blocks.block(i)[:, cols])
    return cols, stacked_r(asked, f)


def _tall_of(blocks: RowBlocks, cols: np.ndarray, r: np.ndarray) -> TallJacobian:
    """The :class:`~.tall.TallJacobian` of ``blocks`` from the R factor ``r`` of their columns
    ``cols`` (:func:`_columns_r`), in their places of an ``(n, n)`` one, the others zero
    (``R^T R = J^T J`` on those columns; nothing needs R triangular), so a fit of the frames
    alone factors their few columns, not the model's as well."""
    n, c = blocks.columns, cols.size
    if c == n:
        return TallJacobian(r[:n, :n], blocks)
    placed = np.zeros((n, n))
    placed[:c, cols] = r[:c, :c]
    return TallJacobian(placed, blocks)


def solve(obj: Objective, loss: str, f_scale: float, max_nfev: int, start=None):
    """The least squares of ``obj`` from its start (at most ``max_nfev`` residual
    evaluations, ``loss`` and ``f_scale`` as scipy names them): the trust-region method with
    an exact subproblem (an SVD of the small Jacobian per step, :mod:`.trust_region`), the
    plain or a robust loss, on unknowns already scaled (:func:`~.problem.unknown_scales`).

    Not MINPACK's Levenberg-Marquardt: its first step sets the trust region to the first
    accepted step's length and then at most doubles it per step, so a fit that must walk a
    long curved valley (DH's ``d`` across nearly parallel axes: metres from the start)
    creeps. Measured on the PUMA 560 point job of ``benchmarks/calibration_figures.py``
    (``dh``, 27 unknowns): 19 evaluations for MINPACK with its Jacobian scaling, 15 with
    none, 7 here, to the same chi-square. It starts at the objective's ``x0``; ``start``:
    the residuals and Jacobian there (or :class:`~.tall.ReducedRows` of both), when the
    caller has them."""
    f0, j0 = (None, None) if start is None else start
    return least_squares(obj.fun, np.zeros(len(obj.chosen)), obj.jac, max_nfev=max_nfev,
                         xtol=SOLVER_TOL, ftol=SOLVER_TOL, gtol=1e-3 * SOLVER_TOL, loss=loss,
                         f_scale=f_scale, f0=f0, j0=j0)


def spread_readings(count: int) -> np.ndarray:
    """The readings ``(c,)`` of a coarse start (:data:`COARSE_READINGS`), evenly spread among
    ``count``."""
    size = min(max(count // 5, COARSE_READINGS // 2), COARSE_READINGS, count // 2)
    return np.linspace(0, count - 1, size).round().astype(int)  # distinct


@dataclass
class Fit:
    """One fit: the unknowns ``x`` at the solution and the ``start`` it began from, the
    solver's ``sol`` (:class:`~.trust_region.Solution`), its objective, the ``chosen``
    unknowns, the candidates' ``rank`` and :attr:`jac_end`."""

    x: np.ndarray
    sol: object
    obj: Objective
    chosen: list
    rank: int
    _jac_end: np.ndarray | TallJacobian | None = None
    start: np.ndarray | None = None

    @property
    def jac_end(self) -> np.ndarray | TallJacobian:
        """The Jacobian of all unknowns at the solution (:class:`~.tall.TallJacobian` for a
        tall one), computed when first asked: the uncertainty of the fit asks, the baselines
        and the pilot's fits do not (a pass over every reading, 2-3 s at 10^6)."""
        if self._jac_end is None:
            self._jac_end = self.obj.full_jacobian(self.x)
        return self._jac_end


def residual_variance(sol, unknowns: int) -> float:
    """The sum of squared residuals of a least-squares solution ``sol`` per degree of
    freedom (at least one), floored at 1e-300: 1 for a fit at the stated noise."""
    return max(2 * sol.cost / max(len(sol.fun) - unknowns, 1), 1e-300)


def _choose(obj, x, jac, stages, scales):
    """:func:`choose_unknowns` at ``x`` with the columns whose round-off a few-ulp move of
    the unknowns shows (:func:`kinmodels.calibration.rank.round_off_columns`) held as zero: a
    structural zero left at 1e-11 by cancellation is no direction to fit. For a tall
    Jacobian the move is judged on evenly spread readings (:func:`spread_readings`): a
    column's round-off is the model's arithmetic at ``x``, which a few thousand readings show
    as well as all of them."""
    probe, jac_probe = obj, jac
    if isinstance(jac, TallJacobian):
        probe = obj.on_readings(obj.problem.meas.subset(spread_readings(obj.problem.meas.count)))
        jac_probe = probe.full_jacobian(x, whole=True)
    moved = (probe.full_jacobian(perturbed_parameters(x, scales, np.random.default_rng(0)),
                                 whole=True)
             if needs_moved_jacobian(jac_probe) else jac_probe)
    return choose_unknowns(jac, stages, weak=round_off_columns(jac_probe, moved))


def _grown(obj, x, jac, stages, chosen, rank, scales):
    """The unknowns chosen again at ``x`` from ``jac`` (the unknowns ``chosen`` first, so a
    new rank only adds unknowns), and their rank, where the rank grew past ``rank``; ``None``
    otherwise."""
    first = [[i for i in stage if i in chosen] for stage in stages]
    rest = [[i for i in stage if i not in chosen] for stage in stages]
    again, rank_again = _choose(obj, x, jac, first + rest, scales)
    if rank_again <= rank or not [i for i in again if i not in chosen]:
        return None
    return again, rank_again


def fit_from(problem, start, stages, scales, extra, loss, f_scale, max_nfev) -> Fit:
    """Choose the unknowns at ``start`` (the others held at their values there), solve, and
    choose again at the solution: if the rank grew there (a nominal robot with exactly
    parallel axes, a true one without), solve again with the added unknowns. Always, not
    only where they lower the chi-square significantly: complete conventions describe the
    same robots, and they reach the same chi-square only if each fits every direction of the
    robot its parameters reach there (which of them the data support is the levels' and the
    cross-validation's question, :mod:`.validate`).

    With more than :data:`COARSE_FROM` readings, the first choice and the solves are of
    evenly spread readings (:func:`spread_readings`), the second choice at their solution on
    all readings; the one solve of all readings starts at the end (the few readings walk a
    valley of DH across nearly parallel axes, dozens of steps, at a small part of the cost).
    Its ``nfev`` counts every solve's evaluations, which ``max_nfev`` bounds together."""
    count = problem.meas.count
    few = problem.with_readings(problem.meas.subset(spread_readings(count))) \
        if count > COARSE_FROM else problem
    columns = sorted(i for stage in stages for i in stage)
    x, spent, at_x = start.copy(), 0, None
    obj = Objective(few, x, [], scales[[]], extra, columns)
    chosen, rank = _choose(obj, x, obj.full_jacobian(x), stages, scales)
    for attempt in range(2 if few is not problem and chosen else 0):
        obj = Objective(few, x, chosen, scales[chosen], extra, columns)
        sol = solve(obj, loss, f_scale, max(max_nfev - spent, 1))
        x, spent, at_x = obj.full(sol.x), spent + sol.nfev, None
        if attempt:
            break
        obj = Objective(problem, x, chosen, scales[chosen], extra, columns)
        # the same pass starts the solve of all readings where the unknowns stay
        jac, at_x = obj.jacobian_and_start(x, loss)
        grown = _grown(obj, x, jac, stages, chosen, rank, scales)
        if not grown:
            break
        chosen, rank = grown  # solved again on the few: their steps are the cheap ones
    for attempt in range(2):
        obj = Objective(problem, x, chosen, scales[chosen], extra, columns)
        sol = solve(obj, loss, f_scale, max(max_nfev - spent, 1), start=at_x)
        at_x = None
        x = obj.full(sol.x)
        # asked again at the solution only where no solve of the few did (their solution's
        # choice on all readings asked it already)
        jac_end = None if attempt or spent else obj.full_jacobian(x)
        grown = None if jac_end is None else _grown(obj, x, jac_end, stages, chosen, rank,
                                                    scales)
        if not grown:
            break
        chosen, rank = grown
        x = np.where(np.isin(np.arange(x.size), chosen), x, start)  # newly held: at start
    sol = dataclasses.replace(sol, nfev=sol.nfev + spent)
    return Fit(x, sol, obj, chosen, rank, jac_end, start)


def chi_square(sol, rows: int) -> float:
    """The sum of squared normalised residuals of the readings' ``rows`` (no prior or
    constraint rows)."""
    return float(np.sum(sol.fun[:rows] ** 2))


def stalled(sol, rows: int, unknowns: int) -> bool:
    """Whether a linear fit ended with a chi-square beyond its quantile of upper-tail
    probability :data:`SIGNIFICANCE` for the stated noise (a local minimum, or a model or a
    noise that does not fit): one fit at the noise in a thousand gets a pilot for nothing."""
    dof = max(rows - unknowns, 1)
    return chi_square(sol, rows) > chi2_upper_quantile(SIGNIFICANCE, dof)


def significantly_better(new: Fit, old: Fit) -> bool:
    """Whether ``new`` lowers the chi-square of ``old`` beyond the :data:`SIGNIFICANCE`
    quantile of one degree of freedom, in units of ``new``'s residual variance: two fits
    equal to round-off (say, on two branches of DH's angles) keep the first one."""
    variance = residual_variance(new.sol, len(new.chosen))
    gain = 2 * (old.sol.cost - new.sol.cost)
    return gain > chi2_upper_quantile(SIGNIFICANCE, 1) * variance
