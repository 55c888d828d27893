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

from kinmodels.calibration.fit import STRONG_CORRELATION, calibrate
from kinmodels.calibration.levels import LEVELS, JointOffsets
from kinmodels.calibration.options import LOSSES, MAX_NFEV, FitOptions
from kinmodels.calibration.result import CalibrationResult, ErrorStats, Estimate, LevelFit, Outlier
from kinmodels.calibration.setup import CalibrationProblem
from kinmodels.model.kinds import MarkerReadings, PlaneContacts, ReadingKind

__all__ = ["calibrate", "CalibrationProblem", "FitOptions", "MAX_NFEV", "CalibrationResult",
           "ErrorStats", "Estimate", "LevelFit", "Outlier", "LOSSES", "LEVELS",
           "STRONG_CORRELATION", "JointOffsets", "ReadingKind", "MarkerReadings",
           "PlaneContacts"]
