"""Calibration: identify a model's parameters from measured tool points or poses.

Unknowns (:mod:`.problem`): the model's parameters, the measurement frame's pose and the
marker offsets. The identifiable ones are chosen on the column-scaled exact Jacobian
(:mod:`.identifiability`), fitted by trust-region least squares (robust loss optional), and reported
with standard deviations, correlations, held-out errors and diagnoses
(:class:`.result.CalibrationResult`). See docs/calibration.md for a worked example.
"""

from kinmodels.calibration.fit import LOSSES, MAX_EVALUATIONS, STRONG_CORRELATION, calibrate
from kinmodels.calibration.levels import LEVELS, JointOffsets
from kinmodels.calibration.result import CalibrationResult, ErrorStats, Estimate, LevelFit, Outlier
from kinmodels.model.kinds import MarkerReadings, PlaneContacts, ReadingKind

__all__ = ["calibrate", "MAX_EVALUATIONS", "CalibrationResult", "ErrorStats", "Estimate",
           "LevelFit", "Outlier", "LOSSES", "LEVELS", "STRONG_CORRELATION", "JointOffsets",
           "ReadingKind", "MarkerReadings", "PlaneContacts"]
