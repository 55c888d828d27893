"""The stages of :func:`~.fit.calibrate`, each a function of the problem
(:class:`~.setup.CalibrationProblem`) and of what the stages before it returned.

1. :func:`check`: the readings against the robot (units, limits, duplicates, constant
   columns, spread: :mod:`.sanity`) and their number against the unknowns (:mod:`.capacity`).
2. :func:`frames_fit`: the nominal robot with the instrument frame and markers fitted, the
   baseline of every figure and the start of the model's fit; readings it misses by far more
   than manufacturing errors are refused (the last check, which needs this fit).
3. :func:`choose_unknowns`: the level's unknowns, their start and the order they are chosen
   in (which of them the data identify is chosen at the start and again at the solution, by
   :func:`~.solve.fit_from`).
4. :func:`fit`: the least-squares fit of the level (:mod:`.levels`, :mod:`.solve`).
5. :func:`restart`: a fit that stopped short, restarted from the pilot's (:mod:`.restart`).
6. :func:`uncertainty`: the solution, what each held unknown is identified as instead, and
   the covariance (:mod:`.uncertainty`).
7. :func:`validate`: the lower levels on the same readings, each with its errors on readings
   it did not fit (held out, or cross-validated: :mod:`.validate`).

The result (:func:`~.fit.result`) gathers them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinmodels.calibration.capacity import capacity_check
from kinmodels.calibration.constraints import ExtraRows, project_lower_pair
from kinmodels.calibration.frames import frames_start
from kinmodels.calibration.identifiability import held_notes
from kinmodels.calibration.levels import JointOffsets, level_label
from kinmodels.calibration.problem import Problem
from kinmodels.calibration.restart import restart_if_stuck
from kinmodels.calibration.result import LevelFit, reading_norms
from kinmodels.calibration.sanity import (
    check_duplicates_and_constants,
    check_joint_columns,
    check_misfit,
    check_position_spread,
    misfit_candidates,
    misfit_score,
    stray_readings,
)
from kinmodels.calibration.setup import CalibrationProblem
from kinmodels.calibration.solve import Fit, chi_square, fit_from
from kinmodels.calibration.uncertainty import Spread, spread
from kinmodels.calibration.validate import (
    DEFAULT_FOLDS,
    cross_validate,
    fold_of,
    needs_cross_validation,
    prediction,
)
from kinmodels.errors import MeasurementFileError

#: The robust loss's scale (in stated noise sigmas) of the frames-only fit that tells a few
#: gross errors from readings of another robot: readings within it count fully.
STRAY_SCALE = 10.0
#: How a held frame or marker unknown whose stated value the frames-only fit moved far is
#: described.
FRAMES_HELD = "the frames-only fit's value (the stated one is far from it)"
#: A stated frame or marker the frames-only fit moves by more than these (fraction of L; rad)
#: starts the model's fit where that fit put it. The frames-only fit moves them by the
#: nominal robot's own base and tool errors too (millimetres and milliradians), which a
#: complete model, whose base and tool cannot be told from the frame and the markers, then
#: keeps in the robot; a difference ten times that (1 cm on a metre-long arm) is the stated
#: value's own error, which the robot's base or tool would otherwise take (a camera frame
#: guessed 100 mm off moved the UR10's first joint by 100 mm in the calibrated URDF).
STATED_FRAME_LENGTH, STATED_FRAME_ANGLE = 0.01, 0.01
#: How a held unknown of the reading kind (a plane), which starts where the frames-only fit
#: put it, is described.
FRAMES_FITTED = "the frames-only fit's value"
#: How the unknowns a kept pilot restart holds are described.
PILOT_HELD = "the value of the pilot fit"


@dataclass(frozen=True, eq=False)
class Unknowns:
    """A level's unknowns (:func:`choose_unknowns`): the ``level``, its ``problem`` (the
    model's, or the joint offsets' in its place), the fit's ``start`` ``(size,)``, the
    ``stages`` the unknowns are chosen in, their ``scales`` ``(size,)``, the prior and
    constraint rows ``extra``, and the frame and marker unknowns (indices of the model's
    problem) that start at the frames-only fit's values because it ``moved`` them far."""

    level: str
    problem: Problem
    start: np.ndarray
    stages: list
    scales: np.ndarray
    extra: ExtraRows
    moved: tuple = ()


@dataclass(frozen=True, eq=False)
class Uncertainty:
    """What a fit says of its unknowns (:func:`uncertainty`): the solution ``x`` ``(size,)``
    (on the lower pairs where they are constraints), each held unknown's ``notes`` (the
    combination identified instead, by index) and the ``spread`` of the identified ones."""

    x: np.ndarray
    notes: dict
    spread: Spread


def _fit_of(problem: CalibrationProblem, unknowns: Unknowns, loss=None, f_scale=None) -> Fit:
    o = problem.options
    return fit_from(unknowns.problem, unknowns.start, unknowns.stages, unknowns.scales,
                    unknowns.extra, o.loss if loss is None else loss,
                    o.f_scale if f_scale is None else f_scale, o.max_nfev)


def _frames_unknowns(problem: CalibrationProblem, start: np.ndarray) -> Unknowns:
    tp = problem.train_problem
    return Unknowns("frames", tp, start, list(problem.frame_stages), problem.scales,
                    problem.frame_extra)


def _offsets_unknowns(problem: CalibrationProblem, start: np.ndarray, moved=()) -> Unknowns:
    """The joint-offset level: no offsets, the frames and markers of ``start`` ``(size,)``."""
    tp = problem.train_problem
    offsets = tp.with_model(JointOffsets(problem.chain0), problem.chain0.structure)
    x = np.concatenate([np.zeros(offsets.k), start[tp.k:]])
    return Unknowns("offsets", offsets, x, problem.shifted_stages(offsets.k),
                    problem.scales_for(offsets), problem.extra_for(offsets), tuple(moved))


def check(problem: CalibrationProblem) -> None:
    """Refuse readings implausible for the nominal robot (:mod:`.sanity`: each refusal names
    the check ``options.accept`` skips) and too few readings for the unknowns of the level
    (:func:`~.capacity.capacity_check`)."""
    accept, length = problem.options.accept, problem.length
    validation = problem.validation
    for meas in [problem.measurements] + ([validation] if validation is not None else []):
        check_joint_columns(meas, problem.kinds, problem.joint_limits, length, accept)
    check_duplicates_and_constants(problem.train, accept)
    if validation is not None:  # a joint held still in a check file is no fault of it
        check_duplicates_and_constants(validation, tuple(accept) + ("constant",))
    tp, x0 = problem.train_problem, problem.x0
    check_position_spread(problem.train, tp.predict(x0)[0], length, accept)
    if validation is not None and validation.count > 1:  # a file of its own: its own units
        check_position_spread(validation, tp.with_readings(validation).predict(x0)[0],
                              length, accept)
    if problem.level == "frames":
        capacity_check(problem, tp, problem.frame_stages, x0)
    elif problem.level == "offsets":
        u = _offsets_unknowns(problem, x0)
        capacity_check(problem, u.problem, u.stages, u.start)
    else:
        capacity_check(problem)


def frames_fit(problem: CalibrationProblem) -> Fit:
    """The frames-only fit (the nominal robot; the frame, the markers and the kind's unknowns
    fitted) from the better of the stated frames and the closed-form ones
    (:func:`~.frames.frames_start`), after the check that the nominal robot is near the
    readings (:func:`~.sanity.check_misfit`: a joint column in another unit is named)."""
    tp, x0, length = problem.train_problem, problem.x0, problem.length
    free = {i for stage in problem.frame_stages for i in stage}
    fit = _fit_of(problem, _frames_unknowns(problem, frames_start(tp, x0, free)))
    stats = prediction(tp, fit.x)[0]
    score = misfit_score(stats.position_rms, stats.orientation_rms, length)
    train, accept = problem.train, problem.options.accept
    if "misfit" not in accept and score > 1 and train.kind in ("point", "pose"):
        best, why = score, None
        for words, meas in misfit_candidates(train, problem.kinds):
            p2 = tp.with_readings(meas)
            f2 = fit_from(p2, frames_start(p2, x0, free), problem.frame_stages, problem.scales,
                          problem.frame_extra, problem.options.loss, problem.options.f_scale,
                          problem.options.max_nfev)
            st2 = prediction(p2, f2.x)[0]
            score2 = misfit_score(st2.position_rms, st2.orientation_rms, length)
            if score2 < best / 10:
                best, why = score2, words
        # a few gross errors pull a least-squares frame off every reading: judge the readings
        # one by one from a robust fit (errors beyond STRAY_SCALE sigmas weigh as their root)
        robust = _fit_of(problem, _frames_unknowns(problem, fit.x), "soft_l1", STRAY_SCALE)
        err, mask, units = tp.errors(robust.x), tp.mask(), tp.kind.row_units
        stray = stray_readings(reading_norms(err, mask, units),
                               reading_norms(err, mask, units, "rad")
                               if stats.orientation_rms is not None else None,
                               train.lines, length)
        check_misfit(stats.position_rms, stats.orientation_rms, length, train.source, why,
                     accept, stray)
    return fit


def frame_groups(p: Problem) -> list[tuple[str, list[int]]]:
    """The unknowns of ``p``'s instrument frame and of each marker, as ``(what, indices)``:
    ``("--frame", [k .. k+5])``, then ``("--marker ID", ...)`` per marker."""
    return [("--frame", list(range(p.k, p.k + 6)))] + [
        (f"--marker {mid}", list(range(c, c + p.marker_width)))
        for mid, c in zip(p.marker_ids, range(p.k + 6, p.shared, p.marker_width))]


def moved_frame_notes(problem: CalibrationProblem, unknowns: Unknowns,
                      x: np.ndarray) -> list[str]:
    """A sentence per stated frame or marker that the model's fit started where the
    frames-only fit put it (``unknowns.moved``), with how far that is from the stated value
    and where the fit (``x`` ``(size,)``, the level's unknowns) ends."""
    p, o = unknowns.problem, problem.options
    stated, units, moved = problem.nominal_for(p), p.units(), set(unknowns.moved)
    given = {"--frame": o.frame is not None} | {
        f"--marker {mid}": mid in (o.markers or {}) for mid in p.marker_ids}
    out = []
    for what, group in frame_groups(p):
        if not moved & set(group) or not given.get(what):
            continue  # a frame or marker never stated is found by the frames-only fit
        d = x[group] - stated[group]
        lengths = [i for i, g in enumerate(group) if units[g] == "m"]
        angles = [i for i, g in enumerate(group) if units[g] == "rad"]
        far = f"{np.linalg.norm(d[lengths]) * 1e3:.3g} mm" + (
            f" and {np.linalg.norm(d[angles]):.3g} rad" if angles else "")
        out.append(f"{what}: the readings put it {far} from the stated value, farther than "
                   "a robot's own base and tool errors; the fit starts it there (a complete "
                   "model's base and tool cannot be told from the frame and the markers, and "
                   "would take the difference into the calibrated robot): its value is in "
                   "--json and the report")
    return out


def _start_after_frames(problem: CalibrationProblem, x_frames: np.ndarray):
    """The start ``(size,)`` of the model's fit: the nominal parameters; the stated frame and
    markers, except a frame or marker the frames-only fit (``x_frames``) moved beyond a robot's
    own base and tool errors (:data:`STATED_FRAME_LENGTH`: an instrument frame never stated
    or guessed, a camera turned on the flange: the model's own base and tool would take the
    difference otherwise); the kind's unknowns (planes) as fitted. Also the indices so
    moved."""
    p, x0 = problem.train_problem, problem.x0
    start = x0.copy()
    own = [i for i, r in enumerate(p.roles()) if r == "kind"]
    start[own] = x_frames[own]
    units = p.units()
    moved = []
    for _, group in frame_groups(p):
        d = x_frames[group] - x0[group]
        far = [abs(di) > (STATED_FRAME_LENGTH * problem.length if units[i] == "m"
                          else STATED_FRAME_ANGLE) for di, i in zip(d, group)]
        if any(far):
            start[group] = x_frames[group]
            moved += group
    return start, moved


def choose_unknowns(problem: CalibrationProblem, frames: Fit) -> Unknowns:
    """The unknowns of ``problem``'s level after the frames-only fit ``frames``: for the
    geometric level the model's parameters from the nominal, the frames from
    :func:`_start_after_frames`; for the joint offsets the same frames with zero offsets; for
    the frames level the frames-only fit's own."""
    start, moved = _start_after_frames(problem, frames.x)
    if problem.level == "frames":
        return Unknowns("frames", problem.train_problem, frames.start, list(problem.frame_stages),
                        problem.scales, problem.frame_extra, tuple(moved))
    if problem.level == "offsets":
        return _offsets_unknowns(problem, start, moved)
    return Unknowns("geometric", problem.train_problem, start, list(problem.stages),
                    problem.scales, problem.extra, tuple(moved))


def fit(problem: CalibrationProblem, unknowns: Unknowns) -> Fit:
    """The least-squares fit of ``unknowns`` with the options' ``loss``, ``f_scale`` and
    ``max_nfev`` (:func:`~.solve.fit_from`)."""
    return _fit_of(problem, unknowns)


def restart(problem: CalibrationProblem, unknowns: Unknowns, fitted: Fit
            ) -> tuple[Fit, str | None]:
    """``(fit, note)``: a geometric fit of the plain loss that stopped short of what a
    complete convention reaches, restarted from the proportional pilot's fit where that is
    significantly better (:func:`~.restart.restart_if_stuck`), with the sentence saying so;
    ``(fitted, None)`` otherwise. Readings that leave the scale free (plane contacts) and
    robust fits are not restarted."""
    o = problem.options
    if unknowns.level != "geometric" or o.loss != "linear" or \
            problem.train_problem.kind.scale_free:
        return fitted, None
    return restart_if_stuck(problem.model, problem.structure, problem.chain0, unknowns.problem,
                            fitted, unknowns.stages, unknowns.scales, unknowns.extra,
                            o.f_scale, o.max_nfev, problem.certify)


def uncertainty(problem: CalibrationProblem, unknowns: Unknowns, fitted: Fit,
                restart_note: str | None) -> Uncertainty:
    """The solution of ``fitted`` (projected onto the lower pairs where ``options.lower_pair``
    holds twists), each held unknown's note (held at nominal, at the frames-only fit's value,
    or at the pilot's after a restart, ``restart_note``) and the covariance of the identified
    ones (:func:`~.uncertainty.spread`). Raises
    :class:`~kinmodels.errors.MeasurementFileError` where no degree of freedom is left."""
    level_problem, tp = unknowns.problem, problem.train_problem
    x, chosen = fitted.x, fitted.chosen
    if len(chosen) >= level_problem.equations:
        raise MeasurementFileError(
            f"{problem.train.count} training readings give {level_problem.equations} "
            f"equations for the {len(chosen)} unknowns {problem.model.name!r} identifies "
            f"here: no degree of freedom is left to estimate the noise; need more readings",
            file=problem.measurements.source)
    if problem.twists and level_problem is tp:
        x = project_lower_pair(x, problem.twists)
    shift = level_problem.k - tp.k
    own = [i for i, r in enumerate(level_problem.roles()) if r == "kind"]  # from the frames
    held_at = (PILOT_HELD if restart_note else
               {i + shift: FRAMES_HELD for i in unknowns.moved} | {i: FRAMES_FITTED for i in own})
    notes = held_notes(fitted.jac_end, unknowns.stages, chosen, level_problem.names(),
                       level_problem.units(), held_at)
    return Uncertainty(x, notes, spread(level_problem, x, fitted.sol, fitted.jac_end, chosen,
                                        problem.options.loss))


def _folds(problem: CalibrationProblem, unknowns: Unknowns, fitted: Fit) -> np.ndarray | None:
    """Each training reading's fold ``(N,)`` where nothing is held out and the options or the
    few equations per unknown ask for cross-validation; ``None`` otherwise."""
    if problem.held is not None:
        return None
    o = problem.options
    folds = o.kfold or (DEFAULT_FOLDS if o.cross_validation or (
        o.cross_validation is None and needs_cross_validation(unknowns.problem.equations,
                                                              len(fitted.chosen)))
        else None)
    if not folds:
        return None
    folds = min(folds, problem.train.count)
    return fold_of(problem.train.count, folds)


def _held_out(problem: CalibrationProblem, level: str, level_problem: Problem, x, chosen,
              fold):
    """Errors of a ``level`` on readings it did not fit, the held-out readings or the folds
    (each fold fitted with the level's own prior and constraint rows), and per such reading
    its sum of squared normalised residuals; ``(None, None)`` without."""
    if problem.held is not None:
        return prediction(level_problem.with_readings(problem.held), x)
    if fold is None:
        return None, None
    o = problem.options
    extra = problem.frame_extra if level == "frames" else problem.extra_for(level_problem)
    return cross_validate(level_problem, x, chosen, problem.scales_for(level_problem), extra,
                          int(fold.max()) + 1, o.loss, o.f_scale, o.max_nfev, fold)


def validate(problem: CalibrationProblem, frames: Fit, unknowns: Unknowns, fitted: Fit,
             x: np.ndarray) -> list[LevelFit]:
    """The levels on the same training readings, lowest first, the fit of ``unknowns`` last
    (at the solution ``x`` ``(size,)``): the frames-only baseline ``frames``, the joint offsets
    (for a geometric fit of a lower-pair nominal), each with its errors on the readings it
    did not fit (:func:`_held_out`); ``options.baselines=False`` keeps this fit alone."""
    fold = _folds(problem, unknowns, fitted)
    folds = int(fold.max()) + 1 if fold is not None else None
    source = problem.held_source if problem.held is not None else (
        f"{folds}-fold" if folds is not None else None)

    def record(level, level_problem, f, xx):
        train, _ = prediction(level_problem, xx)
        chi2 = chi_square(f.sol, level_problem.equations)
        dof = max(level_problem.equations - len(f.chosen), 1)
        held, per = _held_out(problem, level, level_problem, xx, f.chosen, fold)
        label = level_label(level, problem.model.name)
        return LevelFit(level, label, len(f.chosen), train, chi2, dof, held, source, per, folds)

    level = problem.level
    if not problem.options.baselines and level != "frames":
        return [record(level, unknowns.problem, fitted, x)]
    out = [record("frames", problem.train_problem, frames, frames.x)]
    if level == "frames":
        return out
    if level == "geometric" and problem.chain0 is not None:
        offsets = _offsets_unknowns(problem, frames.x)
        f_o = fit(problem, offsets)
        out.append(record("offsets", offsets.problem, f_o, f_o.x))
    out.append(record(level, unknowns.problem, fitted, x))
    return out
