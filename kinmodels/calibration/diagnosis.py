"""Why a calibration did not converge, or converged badly, in words."""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.validate import (
    PRACTICAL_RATIO,
    beyond_noise,
    held_out_score,
    one_standard_error_choice,
)

#: The residuals are "at the noise" when their RMS, in units of the stated noise, is below
#: this: with 100 readings the RMS of unit normal residuals stays within 1 +- 0.1, so 1.5 is a
#: misfit, not chance.
RESIDUAL_SCALE_LIMIT = 1.5
#: Condition number of the unit-column Jacobian above which standard deviations are large
#: multiples of the noise (each 10x of condition costs a digit of the parameters).
CONDITION_LIMIT = 1e4
#: A joint whose readings spread less than this (rad, or m for a prismatic joint, as a
#: fraction of L) barely moves: its axis is hard to locate.
MIN_SPREAD = 0.2
#: Parameters moved from nominal by more than these (rad; fraction of L), a hundred times
#: manufacturing errors, signal a start far from the truth.
FAR_ANGLE, FAR_LENGTH = 0.3, 0.1
#: Residuals below this many times the stated noise (RMS) say the stated noise is too large:
#: with 100 readings the RMS of unit normal residuals stays within 1 +- 0.1.
RESIDUAL_SCALE_LOW = 0.5
#: Positions and orientations fitted to residual scales this many times apart were not both
#: stated right: the RMS of k unit-normal rows is within 1 +- 1/sqrt(2k) (20 pose readings,
#: 60 rows of each: +- 9%) and a fit's residuals shrink by at most sqrt(dof / rows) (~0.7 at
#: as many unknowns as half the rows), so a factor of 3 is not chance.
UNIT_RATIO_LIMIT = 3.0


def change(estimate) -> float:
    """How far an estimate moved from its nominal; angles wrapped to [-pi, pi)."""
    d = estimate.value - estimate.nominal
    return (d + np.pi) % (2 * np.pi) - np.pi if estimate.unit == "rad" else d


def _far(estimate, length: float) -> bool:
    """Whether a model parameter moved beyond any plausible error: lengths by 0.1 L, angles
    and direction components by 0.3; never a parameter in a scaled unit of its own (a
    compliance in urad/(N m) is of order one for any real joint)."""
    if getattr(estimate, "label", ""):
        return False
    return abs(change(estimate)) > (FAR_LENGTH * length if estimate.unit == "m" else FAR_ANGLE)


def diagnose(result, train, kinds: str, length: float) -> list[str]:
    """Sentences on what limits ``result`` (a :class:`CalibrationResult`) fitted to ``train``
    (joint kinds ``kinds``, characteristic length ``length``)."""
    out = []
    if not result.converged:
        out.append(f"the solver stopped after {result.nfev} evaluations without meeting "
                   f"its tolerances ({result.message}); the start may be too far from the robot "
                   "or the problem too poorly conditioned: check the nominal robot, raise the "
                   "evaluation limit (--max-nfev, max_nfev) or fix the strongly correlated "
                   "parameters; the parameters, errors and deviations reported are those of an "
                   "unfinished fit")
    held = [e for e in result.estimates if e.status == "held" and e.kind == "model"]
    if held:
        out.append(f"{len(held)} model parameter(s) cannot be identified from these data and "
                   "are held (see each one's note for the value it is held at and what is "
                   "identified instead)")
    if result.residual_scale > RESIDUAL_SCALE_LIMIT:
        why = []
        if result.outliers:
            why.append(f"{len(result.outliers)} outlying reading(s) ({_where(result.outliers)})")
        # the model's parameters only: an instrument frame never stated moves as far as it is
        far = [e.name for e in result.estimates if e.status == "identified"
               and e.kind == "model" and _far(e, length)]
        if far:
            why.append("a start too far away or a local minimum (moved far from nominal: "
                       + ", ".join(far[:6]) + ")")
        why.append("a model that cannot describe the robot (a higher-pair joint, a flexible "
                   "link), or stated noise smaller than the real one")
        out.append(f"the residuals are {result.residual_scale:.3g} times the stated noise: "
                   + "; or ".join(why))
    elif result.outliers:
        out.append(f"{len(result.outliers)} outlying reading(s) beyond the chi-square bound: "
                   + _where(result.outliers)
                   + ("" if result.loss != "linear" else "; consider a robust loss (--loss "
                      "soft_l1) or leaving them out (--exclude-outliers SIGMAS)"))
    if result.residual_scale <= RESIDUAL_SCALE_LIMIT:
        # a dimensionless parameter (a direction component, unit "1") shows no unit
        far = [f"{e.name} {change(e):+.3g}" + (f" {e.unit}" if e.unit != "1" else "")
               for e in result.estimates
               if e.status == "identified" and e.kind == "model" and _far(e, length)]
        if far:  # a fit to the readings whose parameters left the stated errors far behind
            # the scale itself, not "at the noise": from RESIDUAL_SCALE_LOW down the note on
            # a stated noise too large follows, and up to the limit it is above 1
            out.append(f"the fit matches the readings (residuals {result.residual_scale:.3g} "
                       "times the stated noise), but parameters moved far "
                       "beyond any plausible error (" + ", ".join(far[:6]) + "): either the "
                       "nominal robot is not this robot, a tool or marker frame is turned or "
                       "offset more than stated (--marker ID=x,y,z,rx,ry,rz), "
                       "or the convention is near a singularity of its parameters (DH/MDH "
                       "at nearly parallel axes), so they mean nothing one by one and a "
                       "convention proportional there (`kinmodels conform`) describes the "
                       "robot with small changes")
    out.extend(_stated_noise(result))
    if not np.isfinite(result.condition_number) or result.condition_number > CONDITION_LIMIT:
        pairs = ", ".join(f"{a}/{b} ({r:+.3f})" for a, b, r in result.strong_correlations[:5])
        out.append(f"the identification Jacobian is poorly conditioned (condition number "
                   f"{result.condition_number:.3g}): too few or too similar poses, or nearly "
                   f"dependent parameters" + (f" (strongly correlated: {pairs})" if pairs else ""))
    spread = np.ptp(train.q, axis=0)
    narrow = [f"q{i + 1} ({s:.3g})" for i, (s, kd) in enumerate(zip(spread, kinds))
              if s < MIN_SPREAD * (1 if kd == "R" else length)]
    if narrow:
        out.append("joints barely moving across the readings (range): " + ", ".join(narrow)
                   + ": their axes are poorly located; spread the poses")
    return out


def _stated_noise(result) -> list[str]:
    """What the residuals say of the stated noise: positions and orientations fitted to
    scales :data:`UNIT_RATIO_LIMIT` apart (one of the two stated wrong, which reweighs
    them), or a residual scale below :data:`RESIDUAL_SCALE_LOW` (both too large). The
    covariance is scaled by the residual variance and outliers are judged against the
    residuals' own spread, so a common factor on the stated noise leaves the standard
    deviations and the outliers as they are; what it changes is everything measured in units
    of the stated noise."""
    scales = getattr(result, "unit_scales", None) or {}
    if len(scales) == 2 and min(scales.values()) > 0:
        sm, sr = scales["m"], scales["rad"]
        if max(sm, sr) / min(sm, sr) > UNIT_RATIO_LIMIT:
            return [f"positions are fitted to {sm:.3g} times their stated noise and "
                    f"orientations to {sr:.3g} times theirs: the two stated noises are not in "
                    "the readings' proportion (a bare number is in metres or radians: check "
                    "the unit of each); the fit weighs positions against orientations by them, "
                    "so the estimates and their standard deviations follow that weighting"]
    scale = result.residual_scale
    if not scale < RESIDUAL_SCALE_LOW:
        return []
    return [f"the residuals are {scale:.3g} times the stated noise: the stated noise is "
            f"{1 / scale:.3g} times what the readings show (a bare number is in metres or "
            "radians: check its unit); the standard deviations and outliers come from the "
            "residuals and stand, but whatever is measured in units of the stated noise is "
            "off by that factor: the held-out errors against it (the gate of --fail-above), "
            "a robust loss's scale (3 stated sigmas: every reading then weighs as in a linear "
            "fit), the test that restarts a fit stalled above the noise, and the weight of "
            "priors (by its square)"]


def _where(outliers) -> str:
    """Where outlying readings are: their lines in the file, or, for readings not from a file,
    their indices among the training readings."""
    shown = outliers[:10]
    if all(o.line for o in shown):
        return "lines " + ", ".join(str(o.line) for o in shown)
    return "training readings " + ", ".join(str(o.index) for o in shown)


def _mm(stats) -> str:
    return stats.rms_text()


def verdicts(result, residual_variance: float, equations: int) -> list[str]:
    """What the lower levels and the readings not fitted say of ``result``: the improvement
    over the frames-only baseline, overfitting (:func:`~.validate.beyond_noise`) with the
    simpler level that predicts better, and whether held-out readings confirm the noise."""
    levels = result.levels
    if not levels:
        return []
    mine, base = levels[-1], levels[0]
    out = []
    held = mine.held_out
    if held is None:
        if len(levels) > 1:
            out.append(f"training readings: {mine.label} fits them to {_mm(mine.train)} RMS, "
                       f"the nominal robot with its frames fitted (frames only) to "
                       f"{_mm(base.train)}")
        out.append(f"no readings were held out: the residuals ({result.residual_scale:.3g} "
                   "times the stated noise) say how the fit matches its own readings, not how "
                   "it predicts others (give test rows, --validate FILE or --kfold K)")
        return out
    if len(levels) > 1:
        others = ", ".join(f"{lv.label} {_mm(lv.held_out)}" for lv in levels[:-1]
                           if lv.held_out is not None)
        out.append(f"held out ({mine.source}): {mine.label} predicts {_mm(held)} RMS, against "
                   f"{others} (frames only: the nominal robot with the instrument frame and "
                   "markers fitted)")
    ratio = beyond_noise(held, held.rows or 0, residual_variance, mine.unknowns, equations,
                         mine.folds)
    best, bound = _supported(levels)
    # the fit matches its own readings far better than others, where a simpler level
    # predicts as well: the plain ratio of its held-out to its own residuals
    gap = (held.scale / mine.train.scale if held.scale and mine.train.scale else None)
    gapped = ratio is None and best is not None and gap is not None and gap > PRACTICAL_RATIO
    if ratio is not None or gapped:
        what = (f"overfitting: {best.label} ({best.unknowns} unknowns) predicts them at least "
                f"as well ({_compared(best, mine, bound)}): calibrate at that level (--level "
                f"{best.level}) or let the data choose (kinmodels compare)" if best is not None
                else "too few readings for its unknowns, readings that do not span the "
                "workspace, or a model that cannot describe the robot")
        excess = (f"{ratio:.3g} times what the fit's residuals ({_mm(mine.train)}) and the "
                  f"noise explain at new configurations for {mine.unknowns} unknowns"
                  if ratio is not None else
                  f"{gap:.3g} times the fit's own residuals ({_mm(mine.train)}, "
                  f"{mine.train.scale:.3g} times the noise as an RMS over the readings; the "
                  f"residual scale, {result.residual_scale:.3g}, is over the degrees of "
                  "freedom the unknowns leave)")
        out.append(f"the held-out errors ({_mm(held)}, {held.scale:.3g} times the stated "
                   f"noise) are {excess}: {what}")
    elif best is not None:
        out.append(f"{best.label} ({best.unknowns} unknowns) predicts the held-out readings "
                   f"at least as well as {mine.label} ({mine.unknowns} unknowns), within one "
                   f"standard error of the best ({_compared(best, mine, bound)}); these "
                   f"readings support no more than {best.label} (kinmodels compare chooses by "
                   "cross-validation)")
    elif held.scale is not None and held.scale < RESIDUAL_SCALE_LOW:
        out.append(f"the held-out errors are {held.scale:.3g} times the stated noise, as the "
                   "fit's own residuals are: they agree with the fit, and say the stated noise "
                   "is too large")
    elif held.scale is not None and held.scale <= RESIDUAL_SCALE_LIMIT:
        out.append(f"the held-out readings confirm the fit: their errors are {held.scale:.3g} "
                   "times the stated noise")
    return out


def _level_score(level) -> tuple[float, float]:
    """A level's held-out score and its standard error (:func:`~.validate.held_out_score`);
    the plain mean square where the per-reading residuals are not kept."""
    stats = level.held_out
    if level.held_out_sq is not None and stats.rows:
        return held_out_score(level.held_out_sq, stats.rows)
    return (stats.scale if stats.scale is not None else stats.position_rms) ** 2, 0.0


def _supported(levels):
    """The simpler level the held-out readings support by the one-standard-error rule (as
    ``kinmodels compare``) and the bound it met (the best score plus its standard error);
    ``(None, None)`` when that is the fit itself, or when the best score's standard error is
    unknown (one held-out reading: the rule could then tell no level from another)."""
    judged = [lv for lv in levels if lv.held_out is not None]
    if len(judged) < 2 or judged[-1] is not levels[-1]:
        return None, None
    scores = [_level_score(lv) for lv in judged]
    best = min(scores, key=lambda t: t[0])
    if not np.isfinite(best[1]):
        return None, None
    j = one_standard_error_choice(scores, [lv.unknowns for lv in judged])
    if judged[j].unknowns >= levels[-1].unknowns:
        return None, None
    return judged[j], best[0] + best[1]


def _compared(simpler, mine, bound) -> str:
    """Two levels' held-out errors in the units they were judged in, then by kind."""
    a, b = _level_score(simpler)[0], _level_score(mine)[0]
    text = (f"mean square of normalised errors {a:.3g} against {b:.3g}, the bound {bound:.3g}; "
            f"positions {_mm(simpler.held_out)} against {_mm(mine.held_out)}")
    ra, rb = simpler.held_out.orientation_rms, mine.held_out.orientation_rms
    if ra is not None and rb is not None:
        text += f", orientations {ra * 1e3:.3g} mrad against {rb * 1e3:.3g} mrad"
    return text
