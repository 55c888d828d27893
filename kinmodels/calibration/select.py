"""Choosing the model from the data: levels and conventions fitted to the same readings and
cross-validated on the same folds.

Each candidate (the frames-only level, the joint offsets, and each model named) is fitted to
all training readings and to the folds of a k-fold split (:mod:`.validate`); its score is the
mean square of its normalised held-out residuals per row, and its standard error that of the
mean over the readings. The choice is the candidate of fewest unknowns whose score is within
one standard error of the best one's (the "one standard error rule" of cross-validated model
selection: L. Breiman, J. Friedman, R. Olshen, C. Stone, *Classification and Regression
Trees*, 1984, sec. 3.4.3; T. Hastie, R. Tibshirani, J. Friedman, *The Elements of Statistical
Learning*, 2009, sec. 7.10): a simpler model that predicts as well as the data can tell.

Complete lower-pair conventions describe the same robots: on the same readings they reach the
same chi-square. Where two of them do not, to the :data:`~.solve.SIGNIFICANCE` quantile of one
degree of freedom, the selection says so (a local minimum one of them did not leave).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kinmodels.calibration.fit import calibrate
from kinmodels.calibration.quantiles import chi2_upper_quantile
from kinmodels.calibration.restart import complete_convention
from kinmodels.calibration.solve import SIGNIFICANCE
from kinmodels.calibration.validate import DEFAULT_FOLDS, held_out_score, one_standard_error_choice


@dataclass(frozen=True)
class Candidate:
    """One candidate of a selection: its ``level``, ``label`` (the model's name for a
    geometric fit), the ``unknowns`` it identified, its fit and cross-validated errors
    (:class:`~.result.ErrorStats`), its ``chi2`` and ``dof``, its cross-validation ``score``
    (mean square of normalised held-out residuals per row) and that score's standard error
    ``se``; ``complete``: a complete lower-pair convention (which must reach the same
    chi-square as any other)."""

    level: str
    label: str
    unknowns: int
    train: object
    held_out: object
    chi2: float
    dof: int
    score: float
    se: float
    complete: bool = False

    def to_dict(self) -> dict:
        from kinmodels.calibration.result import _stats_dict

        return {"level": self.level, "label": self.label, "unknowns": self.unknowns,
                "train": _stats_dict(self.train), "held_out": _stats_dict(self.held_out),
                "chi2": self.chi2, "dof": self.dof, "score": self.score, "se": self.se}


@dataclass
class Selection:
    """The candidates, lowest level first, the ``chosen`` one's index, the ``folds`` and
    notes in words; ``results`` the calibration of each model named (``{label: result}``)."""

    candidates: list[Candidate]
    chosen: int
    folds: int
    notes: list[str] = field(default_factory=list)
    results: dict = field(default_factory=dict)

    @property
    def choice(self) -> Candidate:
        return self.candidates[self.chosen]

    def to_dict(self) -> dict:
        return {"schema": "kinmodels.selection", "schema_version": 1, "folds": self.folds,
                "rule": "fewest unknowns within one standard error of the best "
                        "cross-validated score",
                "candidates": [c.to_dict() for c in self.candidates],
                "chosen": self.choice.label, "notes": list(self.notes)}


def _candidate(level, label, fit, complete=False) -> Candidate:
    score, se = held_out_score(fit.held_out_sq, fit.held_out.rows or 0)
    return Candidate(level, label, fit.unknowns, fit.train, fit.held_out, fit.chi2, fit.dof,
                     score, se, complete)


def select(problems, *, folds: int = DEFAULT_FOLDS) -> Selection:
    """Fit the frames-only and joint-offset levels and the model of each of ``problems``
    (:class:`~.setup.CalibrationProblem`, one per model, on the same readings) to their
    training readings and cross-validate all on the same ``folds`` (the test rows and
    validation readings are not used for the choice: they stay for the final check; each
    problem's level and validation options give way to the selection's)."""
    candidates, results = [], {}
    for i, problem in enumerate(problems):
        given = problem.given.measurements
        train = given.subset(given.sets == "train")
        result = calibrate(problem.with_changes(
            measurements=train, keep_validation=False, level="geometric", kfold=folds,
            cross_validation=None, baselines=i == 0))
        results[problem.model.name] = result
        if i == 0:
            candidates += [_candidate(lv.level, lv.label, lv) for lv in result.levels[:-1]]
        # a complete lower-pair convention whose fit is a lower-pair chain (unconstrained POE
        # twists fit pitches and scales no such robot has: not comparable)
        complete = result.chain is not None and complete_convention(problem.model,
                                                                    problem.structure)
        candidates.append(_candidate("geometric", problem.model.name, result.levels[-1],
                                     complete))
    best = min(range(len(candidates)), key=lambda j: candidates[j].score)
    chosen = one_standard_error_choice([(c.score, c.se) for c in candidates],
                                       [c.unknowns for c in candidates])
    top = candidates[best]
    notes = [f"chosen: {candidates[chosen].label} ({candidates[chosen].unknowns} unknowns), "
             f"the fewest unknowns within one standard error of the best cross-validated "
             f"score ({top.label}: mean square of normalised held-out errors {top.score:.3g} "
             f"+- {top.se:.3g}, their RMS {np.sqrt(top.score):.3g} times the stated noise)"]
    complete = [c for c in candidates if c.complete]
    if len(complete) > 1:
        low = min(complete, key=lambda c: c.chi2)
        variance = low.chi2 / max(low.dof, 1)
        bound = chi2_upper_quantile(SIGNIFICANCE, 1) * max(variance, 1e-300)
        for c in complete:
            if c.chi2 - low.chi2 > bound:
                notes.append(f"{c.label} and {low.label} are complete conventions of the same "
                             f"robots, yet {c.label} ends at chi-square {c.chi2:.6g} and "
                             f"{low.label} at {low.chi2:.6g}: {c.label} stopped in a local "
                             "minimum or at a singularity of its parameters")
    used = next(iter(results.values())).levels[-1].folds or folds  # at most one per reading
    return Selection(candidates, chosen, used, notes, results)
