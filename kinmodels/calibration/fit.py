"""``calibrate``: identify a model's parameters from measured readings, as the stages of
:mod:`.stages` over a :class:`~.setup.CalibrationProblem`::

    from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
    from kinmodels.robots import resolve_nominal

    problem = CalibrationProblem.from_measurements(
        model, resolve_nominal(registry.robot("puma560")), measurements,
        FitOptions(sigma_position=5e-5, markers={"t": [0.05, 0.0, 0.1]}))
    result = calibrate(problem)
"""

from __future__ import annotations

import time

import numpy as np

from kinmodels.calibration import stages
from kinmodels.calibration.diagnosis import diagnose, verdicts
from kinmodels.calibration.blas import single_threaded
from kinmodels.calibration.layout import calibrated_chain
from kinmodels.calibration.options import LOSSES, MAX_NFEV, FitOptions
from kinmodels.calibration.result import (
    CalibrationResult,
    Estimate,
    LevelFit,
    Outlier,
    reading_norms,
)
from kinmodels.calibration.setup import CalibrationProblem
from kinmodels.calibration.solve import Fit
from kinmodels.calibration.validate import prediction
from kinmodels.kinematics.screw import pose_from_vector

#: Pairs of identified unknowns whose correlation exceeds this in magnitude are flagged: above
#: 0.95 one explains more than 90% of the other's variance, so the data barely separate them.
STRONG_CORRELATION = 0.95

__all__ = ["calibrate", "result", "CalibrationProblem", "FitOptions", "LOSSES", "MAX_NFEV",
           "STRONG_CORRELATION"]


def calibrate(problem: CalibrationProblem) -> CalibrationResult:
    """Calibrate ``problem`` (:meth:`CalibrationProblem.from_measurements`): the stages of
    :mod:`.stages` and their :func:`result`. With ``options.exclude_outliers``, the readings
    beyond that many sigmas (:class:`~.result.Outlier`) are left out and the calibration
    repeated without them."""
    first = _calibrated(problem)
    bound = problem.options.exclude_outliers
    if bound is None:
        return first
    given = problem.given.measurements
    train = given.subset(given.sets == "train")
    out = [Outlier(int(train.lines[i]), int(i), str(train.markers[i]),
                   float(first.reading_sigmas[i]), True)
           for i in np.flatnonzero(first.reading_sigmas > bound)]
    if not out:
        first.diagnoses.append(f"no reading lies beyond {bound:g} sigma: none was left out")
        return first
    keep = np.ones(given.count, bool)
    keep[np.flatnonzero(given.sets == "train")[[o.index for o in out]]] = False
    second = _calibrated(problem.with_changes(measurements=given.subset(keep)))
    second.outliers[:0] = out
    lines = ", ".join(str(o.line) for o in out[:10])
    second.diagnoses.insert(0, f"{len(out)} reading(s) beyond {bound:g} sigma were left out "
                               f"and the fit repeated without them (lines {lines})")
    return second


def _calibrated(problem: CalibrationProblem) -> CalibrationResult:
    """One calibration of ``problem``, stage by stage (timed: identification, then the lower
    levels and their validation)."""
    t_start = time.perf_counter()
    with single_threaded():
        stages.check(problem)
        frames = stages.frames_fit(problem)
        # the size a scale-free kind holds: the nominal robot's, with the markers found for it
        problem = problem.with_size_at(frames.x)
        unknowns = stages.choose_unknowns(problem, frames)
        fitted, note = (frames, None) if problem.level == "frames" else \
            stages.restart(problem, unknowns, stages.fit(problem, unknowns))
        known = stages.uncertainty(problem, unknowns, fitted, note)
    identification_time = time.perf_counter() - t_start
    t_levels = time.perf_counter()
    with single_threaded():
        levels = stages.validate(problem, frames, unknowns, fitted, known.x)
    return result(problem, frames, unknowns, fitted, known, levels, note,
                  (identification_time, time.perf_counter() - t_levels))


def _estimates(problem: CalibrationProblem, unknowns: stages.Unknowns, fitted: Fit,
               known: stages.Uncertainty) -> list[Estimate]:
    """Every unknown of the level with its stated and fitted values, deviation and status."""
    level_problem = unknowns.problem
    names, units, roles = level_problem.names(), level_problem.units(), level_problem.roles()
    labels = problem.labels_for(level_problem)
    chosen = fitted.chosen
    std = np.full(level_problem.size, np.nan)
    std[chosen] = known.spread.std
    nominal = problem.nominal_for(level_problem)
    fixed = problem.fixed_for(level_problem)
    out = []
    for i, name in enumerate(names):
        status = "identified" if i in chosen else "fixed" if i in fixed else "held"
        note = known.notes.get(i, "")
        if problem.level == "frames" and roles[i] == "model":  # not fixed by the user: the level's
            status, note = "held", f"{name} held at nominal (level frames fits the frames)"
        out.append(Estimate(name, units[i], roles[i], float(nominal[i]), float(known.x[i]),
                            float(std[i]), status, note, labels[i]))
    return out


def unit_scales(problem, x) -> dict[str, float]:
    """The RMS of ``problem``'s normalised residuals at ``x``, by the unit of their rows
    (:attr:`~kinmodels.model.kinds.ReadingKind.row_units`): ``{"m": 0.98, "rad": 1.02}``."""
    normalized, mask = problem.normalized_errors(x), problem.mask()
    units = np.asarray(problem.kind.row_units)
    out = {}
    for unit in dict.fromkeys(problem.kind.row_units):
        rows = mask & (units == unit)[None, :]
        if rows.any():
            out[unit] = float(np.sqrt(np.mean(normalized[rows] ** 2)))
    return out


def _reading_errors(problem: CalibrationProblem, level_problem, x_before, x_after) -> dict:
    """Per reading the position error norm (m) before (frames only) and after, by set."""
    def norms(prob, xx):
        return reading_norms(prob.errors(xx), prob.mask(), prob.kind.row_units)

    tp = problem.train_problem
    out = {"identification": (norms(tp, x_before), norms(level_problem, x_after))}
    if problem.held is not None:
        out["held out"] = (norms(tp.with_readings(problem.held), x_before),
                           norms(level_problem.with_readings(problem.held), x_after))
    return out


def result(problem: CalibrationProblem, frames: Fit, unknowns: stages.Unknowns, fitted: Fit,
           known: stages.Uncertainty, levels: list[LevelFit], restart_note: str | None,
           times: tuple[float, float]) -> CalibrationResult:
    """The :class:`~.result.CalibrationResult` of the stages' outputs: the frames-only fit
    ``frames``, the level's ``unknowns`` and ``fitted`` fit, what it says of them (``known``),
    the ``levels`` validated, the restart's note and the ``(identification, levels)`` times
    (s); its diagnoses in words (:mod:`.diagnosis`)."""
    level_problem, x, sp = unknowns.problem, known.x, known.spread
    chosen, sol = fitted.chosen, fitted.sol
    names = level_problem.names()
    corr = sp.covariance / np.outer(sp.std, sp.std) if len(chosen) else np.zeros((0, 0))
    ia, ib = np.nonzero(np.triu(np.abs(corr) > STRONG_CORRELATION, k=1))
    strong = [(names[chosen[a]], names[chosen[b]], float(corr[a, b])) for a, b in zip(ia, ib)]
    train = problem.train
    outliers = [Outlier(int(train.lines[i]), int(i), str(train.markers[i]),
                        float(sp.sigmas[i])) for i in np.flatnonzero(~sp.inlier)]
    parts = level_problem.split(x)
    nominal = problem.nominal_for(level_problem)
    base = next((lv for lv in levels if lv.level == "frames"), None)
    tp = problem.train_problem
    train_before = base.train if base is not None else prediction(tp, frames.x)[0]
    before = base.held_out if base is not None else (
        prediction(tp.with_readings(problem.held), frames.x)[0]
        if problem.held is not None else None)
    method = fitted.obj.method
    out = CalibrationResult(
        model_name=level_problem.model.name, structure=level_problem.structure,
        parameter_names=tuple(level_problem.model.parameter_names(level_problem.structure)),
        nominal_params=nominal[:level_problem.k].copy(), params=parts.params.copy(),
        chain=calibrated_chain(level_problem.model, parts.params, level_problem.structure,
                               train.q, problem.length),
        frame=pose_from_vector(np.concatenate([parts.translation, parts.rotation])),
        markers=problem.marker_poses(parts), kind=train.kind,
        estimates=_estimates(problem, unknowns, fitted, known),
        identified=tuple(names[i] for i in chosen), covariance=sp.covariance,
        correlation=corr, strong_correlations=strong, rank=fitted.rank,
        condition_number=sp.condition, residual_scale=float(np.sqrt(sp.variance)),
        sigma_position=level_problem.sigma_position,
        sigma_orientation=level_problem.sigma_orientation, loss=problem.options.loss,
        converged=bool(sol.status > 0), nfev=int(sol.nfev), message=str(sol.message),
        jacobian_method=method if level_problem.k and method != "?" else "none",
        train_before=train_before, train_after=levels[-1].train,
        validation_before=before, validation_after=levels[-1].held_out,
        validation_source=levels[-1].source, outliers=outliers, diagnoses=[],
        identification_time=times[0], levels=levels,
        reading_errors=_reading_errors(problem, level_problem, frames.x, x),
        baseline_time=times[1], reading_sigmas=sp.sigmas,
        unit_scales=unit_scales(level_problem, x))
    out.extra["level"] = problem.level
    first = ([restart_note] if restart_note else []) + stages.moved_frame_notes(
        problem, unknowns, x)
    if problem.extra.spread is not None and problem.level == "geometric":
        first.append(f"{train.kind} readings do not fix the robot's scale (a robot shrunk "
                     "with its planes touches them all the closer): its size, the spread of "
                     "the predicted marker positions, is held at the nominal robot's with "
                     "the markers the frames-only fit found; no pilot restart runs")
    if problem.held is not None and problem.options.kfold:
        first.append(f"{problem.options.kfold}-fold cross-validation was not run: the "
                     f"held-out readings ({levels[-1].source}) validate this fit")
    out.diagnoses.extend(first + diagnose(out, train, problem.kinds, problem.length)
                         + verdicts(out, sp.variance, level_problem.equations))
    return out
