"""Calibration: identify a model's parameters from measured tool points or poses.

A :class:`CalibrationProblem` (:meth:`CalibrationProblem.from_measurements`: a model, the
nominal robot of :func:`kinmodels.robots.resolve_nominal`, the readings and
:class:`FitOptions`) holds the unknowns (:mod:`.problem`): the model's parameters, the
measurement frame's pose and the marker offsets. :func:`calibrate` runs its stages
(:mod:`.stages`): the identifiable unknowns are chosen on the column-scaled exact Jacobian
(:mod:`.identifiability`), fitted by trust-region least squares (robust loss optional), and
reported with standard deviations, correlations, held-out errors and diagnoses
(:class:`.result.CalibrationResult`). See docs/calibration.md for a worked example.
"""

from kinmodels import _lazy_exports

#: The names below, imported on first use: a plugin that uses the identification core
#: (:mod:`.dependence`) loads neither the solver nor the report.
_EXPORTS = {
    "calibrate": "fit", "STRONG_CORRELATION": "fit", "LEVELS": "levels",
    "JointOffsets": "levels", "LOSSES": "options", "MAX_NFEV": "options",
    "FitOptions": "options", "CalibrationResult": "result", "ErrorStats": "result",
    "Estimate": "result", "LevelFit": "result", "Outlier": "result",
    "CalibrationProblem": "setup",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = _lazy_exports(__name__, _EXPORTS, globals())
