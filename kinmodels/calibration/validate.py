"""Errors on readings a fit did not use: held-out readings, k-fold cross-validation, and what
they say of the fit.

**When cross-validation runs by itself.** A least-squares fit of ``p`` unknowns to ``m``
equations leaves raw residuals smaller than the noise, ``E[RSS/m] = sigma^2 (1 - p/m)``, and
predicts the same configurations' new readings worse than it, ``sigma^2 (1 + p/m)`` (linear
least squares, fixed design). The ratio of the two RMS is ``sqrt((1 + p/m) / (1 - p/m))``:
at ``m/p`` = :data:`EQUATIONS_PER_UNKNOWN` = 10, 1.106, so below that the raw residual
understates the error of prediction by more than 10% (the reported residual scale divides
by ``m - p`` and understates it by ``sqrt(1 + p/m)``, 4.9% there). With no held-out readings
``calibrate`` then cross-validates (:data:`DEFAULT_FOLDS` folds): what a fit of few readings
says of the robot is measured, not assumed.

**Overfitting.** :func:`beyond_noise` compares the held-out mean square of normalised
residuals with the one expected at new configurations, ``s^2 (1 + p/(m - p - 1))`` (``s^2``
the fit's residual variance; ``m`` the equations of each fit, fewer in a cross-validation),
beyond the :data:`~.solve.SIGNIFICANCE` quantile of the F distribution of (held-out rows,
the fit's degrees of freedom), an approximate test (see there).
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.quantiles import f_upper_quantile
from kinmodels.calibration.result import ErrorStats
from kinmodels.calibration.solve import SIGNIFICANCE, Objective, solve
from kinmodels.calibration.tall import RowBlocks
from kinmodels.errors import CalibrationError

#: With no held-out readings, fits of fewer equations than this per identified unknown are
#: cross-validated (module docstring: the raw residual then understates the prediction error
#: by more than 10% of its RMS, sqrt((1 + 1/10) / (1 - 1/10)) = 1.106).
EQUATIONS_PER_UNKNOWN = 10
#: Folds of the automatic cross-validation: 80% of the readings in each fit.
DEFAULT_FOLDS = 5
#: A held-out error must also be this many times the expected one to be called overfitting
#: or a poor prediction: with hundreds of held-out rows a significant 10% excess is real but
#: no reason to distrust a calibration.
PRACTICAL_RATIO = 1.5


def needs_cross_validation(equations: int, unknowns: int) -> bool:
    """Whether a fit of ``unknowns`` to ``equations`` is cross-validated by default."""
    return equations < EQUATIONS_PER_UNKNOWN * max(unknowns, 1)


def fold_of(count: int, folds: int) -> np.ndarray:
    """Each reading's fold ``(count,)``: a fixed random permutation, so folds are balanced and
    the same for every level and model fitted to these readings."""
    if folds < 2 or folds > count:
        raise CalibrationError(f"k-fold needs 2 <= k <= {count} (the training readings), got "
                               f"{folds}")
    return np.random.default_rng(0).permutation(count) % folds


def prediction(problem, x) -> tuple[ErrorStats, np.ndarray]:
    """Errors of ``x`` on ``problem``'s readings, and per reading its sum of squared
    normalised residuals ``(N,)``."""
    return pooled([(problem, x)])


def pooled(parts: list) -> tuple[ErrorStats, np.ndarray]:
    """One :class:`ErrorStats` of the readings of several ``(problem, x)``."""
    errors = np.concatenate([p.errors(x) for p, x in parts])
    mask = np.concatenate([p.mask() for p, _ in parts])
    normalized = np.concatenate([p.normalized_errors(x) for p, x in parts])
    stats = ErrorStats.of_rows(errors, mask, parts[0][0].kind.row_units, normalized)
    return stats, np.sum(normalized ** 2, axis=1)


def cross_validate(problem, x, chosen, scales, extra, folds, loss, f_scale, max_nfev,
                   fold=None):
    """Errors pooled over ``folds`` fits of ``chosen`` unknowns, each leaving one fold out and
    predicting it; each fit starts from ``x`` (the fit of all readings, so a fold converges
    in a few evaluations to its own minimum) and holds the other unknowns there. Returns
    ``(ErrorStats, per-reading squared normalised residuals (N,) in the readings' order)``.
    ``fold``: each reading's fold (default :func:`fold_of`)."""
    count = problem.meas.count
    fold = fold_of(count, folds) if fold is None else fold
    parts, order = [], []
    if chosen:
        # every fold starts at x, where its residuals and Jacobian are rows of all readings'
        # (each reading's rows depend on it alone; prior and constraint rows on x alone)
        whole = Objective(problem, x, chosen, scales[chosen], extra, sorted(chosen))
        z0 = np.zeros(len(chosen))
        f_all, j_all = whole.fun(z0), whole.jac(z0)
        shared = not isinstance(j_all, RowBlocks)  # a tall one's rows are not kept
        fold_of_row = np.concatenate([fold[problem.reading_of_rows()],
                                      np.full(extra.count, -1)])
    for f in range(folds):
        train = problem.with_readings(problem.meas.subset(fold != f))
        test = problem.with_readings(problem.meas.subset(fold == f))
        if chosen:
            obj = Objective(train, x, chosen, scales[chosen], extra, sorted(chosen))
            rows = fold_of_row != f
            xf = obj.full(solve(obj, loss, f_scale, max_nfev,
                                start=(f_all[rows], j_all[rows]) if shared else None).x)
            if extra.twists:
                from kinmodels.calibration.constraints import project_lower_pair

                xf = project_lower_pair(xf, extra.twists)
        else:
            xf = x
        parts.append((test, xf))
        order.append(np.flatnonzero(fold == f))
    stats, per = pooled(parts)
    out = np.empty(count)
    out[np.concatenate(order)] = per
    return stats, out


def beyond_noise(held: ErrorStats, held_rows: int, residual_variance: float, unknowns: int,
                 equations: int, folds: int | None = None) -> float | None:
    """How many times the held-out mean square of normalised residuals exceeds the one the
    fit predicts, when it does so beyond the F quantile of :data:`SIGNIFICANCE` and by
    :data:`PRACTICAL_RATIO`; ``None`` otherwise (the held-out errors are what the noise
    explains).

    The prediction error expected at new configurations of a linearised least-squares fit of
    ``p`` unknowns to ``m`` equations, the configurations drawn like the fitted ones, is
    ``s^2 (1 + p / (m - p - 1))`` (random design; the fixed-design ``1 + p/m`` holds only at
    the fitted configurations themselves); in a ``folds``-fold cross-validation each fit sees
    ``m (1 - 1/folds)`` equations. The test is approximate: cross-validated errors and ``s^2``
    come from the same readings, so they are not independent, and the F quantile is a guide,
    not an exact null; the practical ratio keeps it from firing on small excesses."""
    if held is None or held.scale is None or held_rows == 0:
        return None
    dof = max(equations - unknowns, 1)
    fitted = equations * (1 - 1 / folds) if folds else equations
    if fitted - unknowns - 1 <= 0:
        return None  # as many unknowns as equations per fit: no prediction is expected
    expected = max(residual_variance, 1e-300) * (1 + unknowns / (fitted - unknowns - 1))
    ratio = held.scale ** 2 / expected
    if ratio > f_upper_quantile(SIGNIFICANCE, held_rows, dof) and \
            ratio > PRACTICAL_RATIO ** 2:
        return float(np.sqrt(ratio))
    return None


def held_out_score(per_reading, rows: int) -> tuple[float, float]:
    """The mean square per row of held-out normalised residuals, from each reading's sum of
    squares ``per_reading`` ``(N,)`` over ``rows`` rows in all, and its standard error (that
    of the mean over the readings; ``inf`` for one reading)."""
    per = np.asarray(per_reading, float)
    scale = per.size / max(rows, 1)  # readings per row: the score is per row
    mean = float(np.mean(per) * scale)
    se = float(np.std(per, ddof=1) * scale / np.sqrt(per.size)) if per.size > 1 else np.inf
    return mean, se


def one_standard_error_choice(scores: list[tuple[float, float]], unknowns: list[int]) -> int:
    """The index of the fewest unknowns whose score is within one standard error of the best
    one's (``scores``: ``(score, se)`` per candidate, lower better; ties to the first)."""
    best = min(range(len(scores)), key=lambda j: scores[j][0])
    bound = scores[best][0] + scores[best][1]
    return min((j for j, (score, _) in enumerate(scores) if score <= bound),
               key=lambda j: (unknowns[j], j))

