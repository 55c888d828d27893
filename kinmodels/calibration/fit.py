"""``calibrate``: identify a model's parameters from measured readings, in stages.

1. *Setup* (:mod:`.setup`): the options checked, the readings split into training and
   held-out ones, the unknowns and the order they are chosen in.
2. *Sanity* (:mod:`.sanity`): units, limits, duplicates, constant columns against the robot.
3. *Frames* (:mod:`.frames`): the nominal robot with the instrument frame and markers fitted,
   the baseline of every figure and the start of the model's fit; readings it misses by far
   more than manufacturing errors are refused.
4. *Fit* (:mod:`.solve`): the level asked for (:mod:`.levels`), then a restart where it
   stopped short (:mod:`.restart`).
5. *Uncertainty* (:mod:`.uncertainty`), *validation* (:mod:`.validate`: held-out readings, or
   cross-validation when the readings are few for the unknowns), the lower levels on the same
   readings, and the diagnoses (:mod:`.diagnosis`).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from kinmodels.calibration.capacity import capacity_check
from kinmodels.calibration.constraints import project_lower_pair
from kinmodels.calibration.diagnosis import FAR_ANGLE, FAR_LENGTH, diagnose, verdicts
from kinmodels.calibration.frames import frames_start
from kinmodels.calibration.identifiability import held_notes
from kinmodels.calibration.identification import single_threaded
from kinmodels.calibration.levels import JointOffsets, level_label
from kinmodels.calibration.restart import restart_if_stuck
from kinmodels.calibration.result import (
    CalibrationResult,
    Estimate,
    LevelFit,
    Outlier,
    reading_norms,
)
from kinmodels.calibration.sanity import (
    check_misfit,
    misfit_candidates,
    misfit_score,
    stray_readings,
)
from kinmodels.calibration.setup import LOSSES, MAX_EVALUATIONS, Setup, calibrated_chain, prepare
from kinmodels.calibration.solve import chi_square, fit_from
from kinmodels.calibration.uncertainty import spread
from kinmodels.calibration.validate import (
    DEFAULT_FOLDS,
    cross_validate,
    needs_cross_validation,
    prediction,
)
from kinmodels.errors import CalibrationError, MeasurementFileError
from kinmodels.kinematics.screw import pose_from_vector

#: Pairs of identified unknowns whose correlation exceeds this in magnitude are flagged: above
#: 0.95 one explains more than 90% of the other's variance, so the data barely separate them.
STRONG_CORRELATION = 0.95

__all__ = ["calibrate", "LOSSES", "MAX_EVALUATIONS", "STRONG_CORRELATION"]


def calibrate(model, nominal_params, structure, measurements, *, validation=None,
              kfold: int | None = None, sigma_position: float = 1e-4,
              sigma_orientation: float | None = None, fix=(), free=(), priors=None,
              loss: str = "linear", f_scale: float = 3.0, markers: dict | None = None,
              frame=None, lower_pair: bool = False, max_iterations: int | None = MAX_EVALUATIONS,
              torques=None, payload=None, joint_limits=None, accept=(), kind=None,
              level: str = "geometric", exclude_outliers: float | None = None,
              cross_validation: bool | None = None, baselines: bool = True
              ) -> CalibrationResult:
    """Identify ``model``'s parameters (structure ``structure``, start ``nominal_params``)
    from ``measurements``, in the stages of the module docstring.

    ``validation`` readings and the ``test`` rows of ``measurements`` are held out; without
    either, ``kfold`` (>= 2) cross-validates, and so does ``cross_validation=True``, or by
    default (``None``) a fit of fewer than 10 equations per unknown (:mod:`.validate`).
    ``sigma_position`` (m) and ``sigma_orientation`` (rad; default ``sigma_position / L``,
    ``L`` the model's characteristic length) weight the residuals. ``fix``/``free``: names of
    unknowns to hold at nominal / to choose before any other (``"frame"`` and
    ``"marker{id}"`` name a frame's or marker's unknowns at once). ``priors``: ``{name: (mean,
    std)}``. ``loss``: one of :data:`LOSSES` (``f_scale`` in units of the stated noise).
    ``markers``: nominal marker poses ``{id: (3,) offset in the tool frame, or (6,) offset
    and rotation vector}`` (default zero); ``frame``: nominal ``(4, 4)`` pose of the base in
    the instrument's frame (default identity). ``lower_pair`` holds unconstrained joint
    twists (``poe``) to unit rotation and no pitch (:mod:`.constraints`).
    ``max_iterations`` bounds the solver's residual evaluations per fit.

    ``joint_limits`` ``(n, 2)`` (NaN where none is stated) and ``accept`` (names of
    :data:`~.sanity.CHECKS` to skip) serve the checks before the fit; ``kind``: a third-party
    :class:`~.kinds.ReadingKind` for ``measurements.kind``. ``level``: ``"frames"``,
    ``"offsets"`` or ``"geometric"`` (:mod:`.levels`). ``exclude_outliers``: readings beyond
    this many sigmas (:class:`~.result.Outlier`) are left out and the fit repeated.
    ``baselines=False`` leaves out the lower levels' fits (the frames-only fit still starts
    the model's): ``CalibrationResult.levels`` then holds this fit alone.

    A model of per-reading inputs (:meth:`~kinmodels.model.Model.required_inputs`) takes them
    from the readings' ``inputs``, completed by
    :func:`kinmodels.calibration.inputs.complete_inputs`: ``torques(q, payload_mass,
    payload_com)`` computes joint torques, ``payload`` ``(mass, com)`` is the payload of
    readings whose file states none.
    """
    options = dict(validation=validation, kfold=kfold, sigma_position=sigma_position,
                   sigma_orientation=sigma_orientation, fix=fix, free=free, priors=priors,
                   loss=loss, f_scale=f_scale, markers=markers, frame=frame,
                   lower_pair=lower_pair, max_iterations=max_iterations, torques=torques,
                   payload=payload, joint_limits=joint_limits, accept=accept, kind=kind,
                   level=level, cross_validation=cross_validation, baselines=baselines)
    if exclude_outliers is None:
        return _calibrate(prepare(model, nominal_params, structure, measurements, **options))
    if not (np.isfinite(exclude_outliers) and exclude_outliers > 0):
        raise CalibrationError(f"exclude_outliers is a number of sigmas > 0, got "
                               f"{exclude_outliers!r}")
    first = _calibrate(prepare(model, nominal_params, structure, measurements, **options))
    train = measurements.subset(measurements.sets == "train")
    out = [Outlier(int(train.lines[i]), int(i), str(train.markers[i]),
                   float(first.reading_sigmas[i]), True)
           for i in np.flatnonzero(first.reading_sigmas > exclude_outliers)]
    if not out:
        first.diagnoses.append(f"no reading lies beyond {exclude_outliers:g} sigma: none "
                               "was left out")
        return first
    train_rows = np.flatnonzero(measurements.sets == "train")
    keep = np.ones(measurements.count, bool)
    keep[train_rows[[o.index for o in out]]] = False
    second = _calibrate(prepare(model, nominal_params, structure, measurements.subset(keep),
                                **options))
    second.outliers[:0] = out
    lines = ", ".join(str(o.line) for o in out[:10])
    second.diagnoses.insert(0, f"{len(out)} reading(s) beyond {exclude_outliers:g} sigma were "
                               f"left out and the fit repeated without them (lines {lines})")
    return second


def _fit_level(s: Setup, level: str, start):
    """The fit of one level from ``start``: ``(problem, fit, stages)``."""
    if level == "frames":
        return s.problem, fit_from(s.problem, start, s.frame_stages, s.scales, s.frame_extra,
                                   s.loss, s.f_scale, s.max_iterations), s.frame_stages
    if level == "offsets":
        problem, x, stages = _offsets_level(s, start)
        return problem, fit_from(problem, x, stages, s.scales_for(problem), s.extra_for(problem),
                                 s.loss, s.f_scale, s.max_iterations), stages
    fit = fit_from(s.problem, start, s.stages, s.scales, s.extra, s.loss, s.f_scale,
                   s.max_iterations)
    if s.loss == "linear" and not s.problem.kind.scale_free:
        fit, s.restart = restart_if_stuck(s.model, s.structure, s.chain0, s.problem, fit,
                                          s.stages, s.scales, s.extra, s.f_scale,
                                          s.max_iterations, s.certify)
    return s.problem, fit, s.stages


#: The robust loss's scale (in stated noise sigmas) of the frames-only fit that tells a few
#: gross errors from readings of another robot: readings within it count fully.
STRAY_SCALE = 10.0


def _offsets_level(s: Setup, start):
    """The joint-offset level's problem, start (no offsets, the frames of ``start``) and
    stages."""
    problem = s.problem.with_model(JointOffsets(s.chain0), s.chain0.structure)
    x = np.concatenate([np.zeros(problem.k), start[s.problem.k:]])
    return problem, x, s.shifted_stages(problem.k)


def _capacity(s: Setup) -> None:
    """Enough readings for the unknowns of the level asked for."""
    if s.level == "frames":
        capacity_check(s, s.problem, s.frame_stages, s.x0)
    elif s.level == "offsets":
        problem, x, stages = _offsets_level(s, s.x0)
        capacity_check(s, problem, stages, x)
    else:
        capacity_check(s)


def _frames(s: Setup):
    """The frames-only fit, after the check that the nominal robot is near the readings."""
    free = {i for stage in s.frame_stages for i in stage}
    fit = fit_from(s.problem, frames_start(s.problem, s.x0, free), s.frame_stages, s.scales,
                   s.frame_extra, s.loss, s.f_scale, s.max_iterations)
    stats = prediction(s.problem, fit.x)[0]
    score = misfit_score(stats.position_rms, stats.orientation_rms, s.length)
    if "misfit" not in s.accept and score > 1 and s.train.kind in ("point", "pose"):
        best, why = score, None
        for words, meas in misfit_candidates(s.train, s.kinds):
            p2 = s.problem.with_readings(meas)
            f2 = fit_from(p2, frames_start(p2, s.x0, free), s.frame_stages, s.scales,
                          s.frame_extra, s.loss, s.f_scale, s.max_iterations)
            st2 = prediction(p2, f2.x)[0]
            score2 = misfit_score(st2.position_rms, st2.orientation_rms, s.length)
            if score2 < best / 10:
                best, why = score2, words
        # a few gross errors pull a least-squares frame off every reading: judge the readings
        # one by one from a robust fit (errors beyond STRAY_SCALE sigmas weigh as their root)
        robust = fit_from(s.problem, fit.x, s.frame_stages, s.scales, s.frame_extra,
                          "soft_l1", STRAY_SCALE, s.max_iterations)
        err, mask, units = (s.problem.errors(robust.x), s.problem.mask(),
                            s.problem.kind.row_units)
        stray = stray_readings(reading_norms(err, mask, units),
                               reading_norms(err, mask, units, "rad")
                               if stats.orientation_rms is not None else None,
                               s.train.lines, s.length)
        check_misfit(stats.position_rms, stats.orientation_rms, s.length, s.train.source,
                     why, s.accept, stray)
    return fit


#: How a held frame or marker unknown whose stated value the frames-only fit moved far is
#: described.
FRAMES_HELD = "the frames-only fit's value (the stated one is far from it)"
#: How a held unknown of the reading kind (a plane), which starts where the frames-only fit
#: put it, is described.
FRAMES_FITTED = "the frames-only fit's value"


def _start_after_frames(s: Setup, x_frames) -> tuple[np.ndarray, list[int]]:
    """The start of the model's fit: the nominal parameters; the stated frame and markers,
    except a frame or marker the frames-only fit moved beyond any plausible error (an
    instrument frame never stated, a camera turned on the flange: the model's own base and
    tool would absorb them otherwise, far from their nominal); the kind's unknowns (planes)
    as fitted. Also the indices so moved."""
    p = s.problem
    start = s.x0.copy()
    own = [i for i, r in enumerate(p.roles()) if r == "kind"]
    start[own] = x_frames[own]
    groups = [list(range(p.k, p.k + 6))] + [
        list(range(c, c + p.marker_width)) for c in range(p.k + 6, p.shared, p.marker_width)]
    units = p.units()
    moved = []
    for group in groups:
        d = x_frames[group] - s.x0[group]
        far = [abs(di) > (FAR_LENGTH * s.length if units[i] == "m" else FAR_ANGLE)
               for di, i in zip(d, group)]
        if any(far):
            start[group] = x_frames[group]
            moved += group
    return start, moved


def _held_out(s: Setup, level: str, problem, x, chosen, fold):
    """Errors of a ``level`` on readings it did not fit, the held-out readings or the folds
    (each fold fitted with the level's own prior and constraint rows), and per such reading
    its sum of squared normalised residuals; ``(None, None)`` without."""
    if s.held is not None:
        return prediction(problem.with_readings(s.held), x)
    if fold is None:
        return None, None
    folds = int(fold.max()) + 1
    extra = s.frame_extra if level == "frames" else s.extra_for(problem)
    return cross_validate(problem, x, chosen, s.scales_for(problem), extra, folds, s.loss,
                          s.f_scale, s.max_iterations, fold)


def _calibrate(s: Setup) -> CalibrationResult:
    t_start = time.perf_counter()
    with single_threaded():
        _capacity(s)
        frames = _frames(s)
        start, moved = _start_after_frames(s, frames.x)
        # the size a scale-free kind holds: the nominal robot's, with the markers found for it
        s = dataclasses.replace(s, extra=s.extra.with_size_at(frames.x))
        if s.level == "frames":
            problem, fit, stages = s.problem, frames, s.frame_stages
        else:
            problem, fit, stages = _fit_level(s, s.level, start)
        x, sol, chosen = fit.x, fit.sol, fit.chosen
        equations = problem.equations
        if len(chosen) >= equations:
            raise MeasurementFileError(
                f"{s.train.count} training readings give {equations} equations for the "
                f"{len(chosen)} unknowns {s.model.name!r} identifies here: no degree of "
                f"freedom is left to estimate the noise; need more readings",
                file=s.measurements.source)
        if s.twists and problem is s.problem:
            x = project_lower_pair(x, s.twists)
        shift = problem.k - s.problem.k
        own = [i for i, r in enumerate(problem.roles()) if r == "kind"]  # from the frames fit
        held_at = ("the value of the pilot fit" if s.restart else
                   {i + shift: FRAMES_HELD for i in moved} | {i: FRAMES_FITTED for i in own})
        notes = held_notes(fit.jac_end, stages, chosen, s.names_for(problem),
                           s.units_for(problem), held_at)
        sp = spread(problem, x, sol, fit.jac_end, chosen, s.loss)
    elapsed = time.perf_counter() - t_start

    t_levels = time.perf_counter()
    with single_threaded():
        fold = None
        if s.held is None:
            folds = s.kfold or (DEFAULT_FOLDS if s.cross_validation or (
                s.cross_validation is None and needs_cross_validation(equations, len(chosen)))
                else None)
            if folds:
                folds = min(folds, s.train.count)
                from kinmodels.calibration.validate import fold_of

                fold = fold_of(s.train.count, folds)
        levels = _levels(s, frames, problem, fit, x, chosen, fold)
    baseline_time = time.perf_counter() - t_levels

    names, units = s.names_for(problem), s.units_for(problem)
    labels = s.labels_for(problem)
    roles = problem.roles()
    corr = sp.covariance / np.outer(sp.std, sp.std) if len(chosen) else np.zeros((0, 0))
    ia, ib = np.nonzero(np.triu(np.abs(corr) > STRONG_CORRELATION, k=1))
    strong = [(names[chosen[a]], names[chosen[b]], float(corr[a, b])) for a, b in zip(ia, ib)]
    outliers = [Outlier(int(s.train.lines[i]), int(i), str(s.train.markers[i]),
                        float(sp.sigmas[i])) for i in np.flatnonzero(~sp.inlier)]
    std_full = np.full(problem.size, np.nan)
    std_full[chosen] = sp.std
    nominal = s.nominal_for(problem)
    fixed = s.fixed_for(problem)
    estimates = []
    for i, name in enumerate(names):
        status = "identified" if i in chosen else "fixed" if i in fixed else "held"
        note = notes.get(i, "")
        if s.level == "frames" and roles[i] == "model":  # not fixed by the user: the level's
            status, note = "held", f"{name} held at nominal (level frames fits the frames)"
        estimates.append(Estimate(name, units[i], roles[i], float(nominal[i]), float(x[i]),
                                  float(std_full[i]), status, note, labels[i]))
    parts = problem.split(x)
    chain = calibrated_chain(problem.model, parts.params, problem.structure, s.train.q,
                             s.length)
    held_stats = levels[-1].held_out
    base = next((lv for lv in levels if lv.level == "frames"), None)
    train_before = base.train if base is not None else prediction(s.problem, frames.x)[0]
    before = base.held_out if base is not None else (
        prediction(s.problem.with_readings(s.held), frames.x)[0] if s.held is not None else None)
    result = CalibrationResult(
        model_name=problem.model.name, structure=problem.structure,
        parameter_names=tuple(problem.model.parameter_names(problem.structure)),
        nominal_params=nominal[:problem.k].copy(), params=parts.params.copy(), chain=chain,
        frame=pose_from_vector(np.concatenate([parts.translation, parts.rotation])),
        markers=s.marker_poses(parts), kind=s.train.kind, estimates=estimates,
        identified=tuple(names[i] for i in chosen), covariance=sp.covariance,
        correlation=corr, strong_correlations=strong, rank=fit.rank,
        condition_number=sp.condition, residual_scale=float(np.sqrt(sp.variance)),
        sigma_position=problem.sigma_position, sigma_orientation=problem.sigma_orientation,
        loss=s.loss, converged=bool(sol.status > 0), iterations=int(sol.nfev),
        message=str(sol.message),
        jacobian_method=fit.obj.method if problem.k and fit.obj.method != "?" else "none",
        train_before=train_before, train_after=levels[-1].train,
        validation_before=before, validation_after=held_stats,
        validation_source=levels[-1].source, outliers=outliers, diagnoses=[],
        identification_time=elapsed, levels=levels,
        reading_errors=_reading_errors(s, problem, frames.x, x), baseline_time=baseline_time,
        reading_sigmas=sp.sigmas)
    result.extra["level"] = s.level
    first = [s.restart] if s.restart else []
    if s.extra.spread is not None and s.level == "geometric":
        first.append(f"{s.train.kind} readings do not fix the robot's scale (a robot shrunk "
                     "with its planes touches them all the closer): its size, the spread of "
                     "the predicted marker positions, is held at the nominal robot's with "
                     "the markers the frames-only fit found; no pilot restart runs")
    if s.held is not None and s.kfold:
        first.append(f"{s.kfold}-fold cross-validation was not run: the held-out readings "
                     f"({levels[-1].source}) validate this fit")
    result.diagnoses.extend(first + diagnose(result, s.train, s.kinds, s.length)
                            + verdicts(result, sp.variance, equations))
    return result


def _levels(s: Setup, frames, problem, fit, x, chosen, fold) -> list[LevelFit]:
    """The frames-only baseline, the joint offsets (for a geometric fit) and this fit, each
    with its errors on the readings it did not fit."""
    def record(level, label, prob, f, xx, ch):
        train, _ = prediction(prob, xx)
        chi2 = chi_square(f.sol, prob.equations)
        dof = max(prob.equations - len(ch), 1)
        held, per = _held_out(s, level, prob, xx, ch, fold)
        return LevelFit(level, label, len(ch), train, chi2, dof, held, source, per, folds)

    folds = int(fold.max()) + 1 if s.held is None and fold is not None else None
    source = s.held_source if s.held is not None else (
        f"{folds}-fold" if folds is not None else None)
    if not s.baselines and s.level != "frames":
        return [record(s.level, level_label(s.level, s.model.name), problem, fit, x, chosen)]
    out = [record("frames", level_label("frames", ""), s.problem, frames, frames.x,
                  frames.chosen)]
    if s.level == "frames":
        return out
    if s.level == "geometric" and s.chain0 is not None:
        p_o, f_o, _ = _fit_level(s, "offsets", frames.x)
        out.append(record("offsets", level_label("offsets", ""), p_o, f_o, f_o.x, f_o.chosen))
    out.append(record(s.level, level_label(s.level, s.model.name), problem, fit, x, chosen))
    return out


def _reading_errors(s: Setup, problem, x_before, x_after) -> dict:
    """Per reading the position error norm (m) before (frames only) and after, by set."""
    def norms(prob, xx):
        return reading_norms(prob.errors(xx), prob.mask(), prob.kind.row_units)

    frames_problem = s.problem
    out = {"identification": (norms(frames_problem, x_before), norms(problem, x_after))}
    if s.held is not None:
        out["held out"] = (norms(frames_problem.with_readings(s.held), x_before),
                           norms(problem.with_readings(s.held), x_after))
    return out
