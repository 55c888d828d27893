"""How a calibration is set up and fitted: :class:`FitOptions`, one record from the command
line (or a Python caller) to the result.

The solver's fields are named as :func:`scipy.optimize.least_squares` names them (``loss``,
``f_scale``, ``max_nfev``), and the result reports the evaluations a fit took as ``nfev``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from kinmodels.calibration.levels import LEVELS
from kinmodels.calibration.sanity import CHECKS
from kinmodels.errors import CalibrationError

#: Default limit on the solver's residual evaluations per fit (``max_nfev``). On the
#: ill-conditioned models of nearly parallel axes (DH/MDH on a UR arm's shoulder) a fit walks
#: a long curved valley: from nominal, the UR10 point job of benchmarks/calibration_figures.py
#: takes 98 to 313 evaluations (seeds 1 and 4). 2000 lets every such job converge and costs
#: seconds only on a job that would otherwise fail.
MAX_NFEV = 2000
#: The losses of :func:`scipy.optimize.least_squares`.
LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
F_SCALE_RANGE = (1e-6, 1e6)


@dataclass(frozen=True, eq=False)
class FitOptions:
    """The options of one calibration (:meth:`~.setup.CalibrationProblem.from_measurements`).

    The noise: ``sigma_position`` (m per coordinate) and ``sigma_orientation`` (rad per
    component; ``None``: ``sigma_position / L``, ``L`` the robot's characteristic length)
    divide the residuals. The nominal frames: ``markers`` ``{id: (3,) offset in the tool frame,
    or (6,) offset and rotation vector}`` (default zero) and ``frame``, the ``(4, 4)`` pose of
    the robot's base in the instrument's frame (default identity).

    The unknowns: ``fix`` / ``free`` name unknowns to hold at their stated values / to choose
    before any other (``"frame"``, ``"marker_{id}"`` name a group at once); ``priors`` ``{name:
    (mean, std)}``; ``lower_pair`` holds unconstrained joint twists (``poe``) to lower pairs
    (:mod:`.constraints`); ``level``: one of :data:`~.levels.LEVELS`.

    The solver (:func:`scipy.optimize.least_squares`'s names): ``loss`` (one of
    :data:`LOSSES`), ``f_scale`` (in units of the stated noise), ``max_nfev`` (residual
    evaluations per fit; ``None``: :data:`MAX_NFEV`).

    The readings: ``payload`` ``(mass kg, centre of mass (3,) m in the tool frame)`` of
    readings whose file states none (for models of joint torques); ``accept``: names of
    :data:`~.sanity.CHECKS` to skip; ``exclude_outliers``: readings beyond this many sigmas
    are left out and the fit repeated.

    Validation: ``kfold`` (>= 2) cross-validates when nothing is held out, and so does
    ``cross_validation=True``, or by default (``None``) a fit of fewer than 10 equations per
    unknown (:mod:`.validate`); ``baselines=False`` leaves out the lower levels' fits.

    Raises :class:`~kinmodels.errors.CalibrationError` for a value no calibration takes.
    """

    sigma_position: float = 1e-4
    sigma_orientation: float | None = None
    markers: dict = field(default_factory=dict)
    frame: np.ndarray | None = None
    fix: tuple[str, ...] = ()
    free: tuple[str, ...] = ()
    priors: dict = field(default_factory=dict)
    lower_pair: bool = False
    level: str = "geometric"
    loss: str = "linear"
    f_scale: float = 3.0
    max_nfev: int | None = MAX_NFEV
    payload: tuple | None = None
    accept: tuple[str, ...] = ()
    exclude_outliers: float | None = None
    kfold: int | None = None
    cross_validation: bool | None = None
    baselines: bool = True

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        for name in ("fix", "free", "accept"):
            value = getattr(self, name)
            put(name, (value,) if isinstance(value, str) else tuple(value or ()))
        put("markers", dict(self.markers or {}))
        put("priors", dict(self.priors or {}))
        nfev = MAX_NFEV if self.max_nfev is None else self.max_nfev
        if isinstance(nfev, bool) or not isinstance(nfev, (int, np.integer)) or nfev < 1:
            raise CalibrationError(f"max_nfev must be an integer >= 1, got {self.max_nfev!r}")
        put("max_nfev", int(nfev))
        if self.loss not in LOSSES:
            raise CalibrationError(f"unknown loss {self.loss!r} (known: {', '.join(LOSSES)})")
        # f_scale is where a robust loss bends, in stated noises; beyond these bounds its
        # square over- or underflows against residuals of a few noises
        if not (isinstance(self.f_scale, (int, float, np.number)) and
                F_SCALE_RANGE[0] <= self.f_scale <= F_SCALE_RANGE[1]):
            raise CalibrationError(f"f_scale is a number of stated noises in "
                                   f"[{F_SCALE_RANGE[0]:g}, {F_SCALE_RANGE[1]:g}], got "
                                   f"{self.f_scale!r}")
        if self.level not in LEVELS:
            raise CalibrationError(f"unknown level {self.level!r} (known: {', '.join(LEVELS)})")
        unknown = sorted(set(self.accept) - set(CHECKS))
        if unknown:
            raise CalibrationError(f"cannot accept {unknown}: the checks are "
                                   f"{', '.join(CHECKS)}")
        if self.exclude_outliers is not None and not (
                np.isfinite(self.exclude_outliers) and self.exclude_outliers > 0):
            raise CalibrationError(f"exclude_outliers is a number of sigmas > 0, got "
                                   f"{self.exclude_outliers!r}")
        if any(not sd > 0 for _, sd in self.priors.values()):
            raise CalibrationError("prior standard deviations must be positive")

    def replace(self, **changes) -> "FitOptions":
        """These options with ``changes`` (field names and values), checked again."""
        return dataclasses.replace(self, **changes)
