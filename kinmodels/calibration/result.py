"""What a calibration returns: estimates, identifiability, uncertainty, errors, diagnoses."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kinmodels.errors import CalibrationError
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.structure import StructureLike
from kinmodels.model.convert import structure_text


@dataclass(frozen=True)
class Estimate:
    """One unknown: ``status`` is ``"identified"``, ``"held"`` (not identifiable from these
    data; ``note`` names the combination identified instead) or ``"fixed"`` (by the user).
    ``kind`` is ``"model"``, ``"frame"``, ``"marker"`` or ``"kind"`` (an unknown of the reading
    kind, such as a touched plane's pose). ``std`` is ``nan`` unless identified. Values in
    metres and radians (or the model's own scaled unit, ``label``).
    ``nominal`` is the value stated before the fit (a model parameter's nominal, the stated
    instrument frame and markers); the fit started from the frames-only fit's values of the
    frame, markers and the kind's unknowns."""

    name: str
    unit: str
    kind: str
    nominal: float
    value: float
    std: float
    status: str
    note: str = ""
    #: The unit shown for a parameter in scaled units (``"urad/(N*m)"`` for a compliance
    #: whose ``unit`` is ``"1"``); empty when ``unit`` says it.
    label: str = ""


def reading_norms(errors: np.ndarray, mask: np.ndarray, row_units, unit: str = "m"
                  ) -> np.ndarray:
    """Per reading the norm of its error rows in ``unit`` (``"m"`` or ``"rad"``) over the
    rows it measured, from errors ``(N, r)``, ``mask`` ``(N, r)`` and ``row_units`` ``(r,)``:
    ``(N,)``, ``nan`` for a reading that measured none of them."""
    rows = np.asarray(row_units) == unit
    out = np.sqrt(np.sum(np.where(mask[:, rows], errors[:, rows], 0) ** 2, axis=1))
    out[~mask[:, rows].any(axis=1)] = np.nan
    return out


#: A nominal value within this of zero (times the robot's characteristic length L for a
#: length, in rad for an angle, as is for a dimensionless entry) is a zero blurred by the
#: round-off of converting a chain into the model's convention, and prints as 0. That residue
#: is tens of ulps (PUMA 560, L = 1.2 m: 8.2e-17 m in CPC's l4_y, 1.9e-16 rad in DH's tool_rx);
#: 1e-12 L is a picometre on a metre-sized arm, below any machined dimension.
NOMINAL_ROUNDOFF = 1e-12


def nominal_roundoff(result, unit: str) -> float:
    """How near zero a nominal value of ``result`` in ``unit`` is round-off
    (:data:`NOMINAL_ROUNDOFF`): shown as 0 in the terminal's table and the reports."""
    if unit != "m":
        return NOMINAL_ROUNDOFF
    if result.chain is not None:
        return NOMINAL_ROUNDOFF * result.chain.characteristic_length()
    lengths = [abs(e.nominal) for e in result.estimates if e.unit == "m"
               and np.isfinite(e.nominal)]
    return NOMINAL_ROUNDOFF * max(lengths + [1.0])  # no chain (a joint-error model): 1 m


def position_mm(stats) -> str:
    """A table cell: the position RMS of ``stats`` in millimetres, ``"-"`` for no stats or no
    positions."""
    return "-" if stats is None or not np.isfinite(stats.position_rms) else \
        f"{stats.position_rms * 1e3:.4g}"


@dataclass(frozen=True)
class ErrorStats:
    """Errors of predicted against measured readings: position in metres (of the error vector's
    norm over the coordinates each reading measured; a plane contact's distance), orientation in
    radians (the angle of the rotation error; ``None`` without orientations). ``count``
    readings; ``scale``, when given, the RMS of the errors in units of the stated noise (1 when
    the readings are predicted to their noise)."""

    count: int
    position_rms: float
    position_max: float
    orientation_rms: float | None = None
    orientation_max: float | None = None
    scale: float | None = None
    #: Number of residual rows (measured components) behind ``scale``.
    rows: int | None = None

    def rms_text(self) -> str:
        """The RMS error in words: ``"3.598 mm"``; ``"2.1 mrad"`` for readings of
        orientation alone; ``"-"`` for neither."""
        if np.isfinite(self.position_rms):
            return f"{self.position_rms * 1e3:.4g} mm"
        if self.orientation_rms is not None and np.isfinite(self.orientation_rms):
            return f"{self.orientation_rms * 1e3:.4g} mrad"
        return "-"

    @classmethod
    def of(cls, dpos: np.ndarray, drot: np.ndarray | None) -> "ErrorStats":
        e = np.linalg.norm(dpos, axis=1)
        stats = dict(count=len(e), position_rms=float(np.sqrt(np.mean(e ** 2))),
                     position_max=float(np.max(e)))
        if drot is not None:
            a = np.linalg.norm(drot, axis=1)
            stats.update(orientation_rms=float(np.sqrt(np.mean(a ** 2))),
                         orientation_max=float(np.max(a)))
        return cls(**stats)

    @classmethod
    def of_rows(cls, errors: np.ndarray, mask: np.ndarray, row_units,
                normalized: np.ndarray | None = None) -> "ErrorStats":
        """From a reading kind's errors ``(N, r)`` (rows ``mask`` ``(N, r)`` measured; units
        ``row_units`` ``(r,)``, ``"m"`` or ``"rad"``) and, optionally, the same errors
        normalised by the noise."""
        stats = {"count": len(errors)}
        for name, unit in (("position", "m"), ("orientation", "rad")):
            norms = reading_norms(errors, mask, row_units, unit)
            have = np.isfinite(norms)
            if not have.any():
                if name == "position":
                    stats.update(position_rms=float("nan"), position_max=float("nan"))
                continue
            stats[f"{name}_rms"] = float(np.sqrt(np.mean(norms[have] ** 2)))
            stats[f"{name}_max"] = float(np.max(norms[have]))
        if normalized is not None and mask.any():
            stats["scale"] = float(np.sqrt(np.mean(normalized[mask] ** 2)))
            stats["rows"] = int(mask.sum())
        return cls(**stats)


@dataclass(frozen=True)
class LevelFit:
    """One level fitted to the same readings (:mod:`.levels`): ``level`` (``"frames"``,
    ``"offsets"`` or ``"geometric"``), ``label`` (``"frames only"``, ``"joint offsets"``, the
    model's name), the ``unknowns`` it identified, its ``train`` errors and ``chi2`` (sum of
    squared normalised residuals) with ``dof`` degrees of freedom, and its errors on readings it
    did not fit (``held_out``; ``None`` without any), from ``source`` (``"set column"``, a
    file, ``"5-fold"``)."""

    level: str
    label: str
    unknowns: int
    train: ErrorStats
    chi2: float
    dof: int
    held_out: ErrorStats | None = None
    source: str | None = None
    #: Per reading not fitted, its sum of squared normalised residuals (for the standard error
    #: of a cross-validated score, :mod:`.select`).
    held_out_sq: np.ndarray | None = field(default=None, repr=False, compare=False)
    #: The folds of a cross-validation behind ``held_out`` (``None``: readings of their own).
    folds: int | None = None

    def to_dict(self) -> dict:
        return {"level": self.level, "label": self.label, "unknowns": self.unknowns,
                "train": _stats_dict(self.train), "chi2": _finite(self.chi2), "dof": self.dof,
                "held_out": _stats_dict(self.held_out), "source": self.source}


@dataclass(frozen=True)
class Outlier:
    """A reading whose residual is beyond the chi-square bound (see ``calibrate``): its
    ``line`` in the file (0 if not from a file), ``index`` among the training readings,
    ``marker`` and ``sigmas``, how far out it is as the normal deviate of the same tail
    probability (its chi-square of as many degrees of freedom as it has rows, in units of the
    robust residual variance: a reading "at 4 sigma" is as rare as a normal value beyond 4).
    ``excluded``: left out of the fit (``exclude_outliers``); its ``index`` is then among the
    training readings of the first fit, the one that found it (the others' among those of
    the fit that reports them)."""

    line: int
    index: int
    marker: str
    sigmas: float
    excluded: bool = False


@dataclass(eq=False)
class CalibrationResult:
    """The outcome of :func:`kinmodels.calibration.calibrate`.

    ``params`` ``(k,)`` are the calibrated parameters of ``model_name`` (structure
    ``structure``), ``nominal_params`` the start; ``chain`` the calibrated canonical chain;
    ``frame`` ``(4, 4)`` the pose of the robot's base in the instrument's frame; ``markers``
    ``{id: (3,) or (6,)}`` each marker's offset in the tool frame, then, for pose readings,
    its rotation vector. ``estimates`` lists every unknown;
    ``identified`` the names of those fitted, with ``covariance``/``correlation``
    ``(p, p)`` in that order (SI units). ``residual_scale`` is the RMS normalised residual
    (1 when the stated noise is right); ``condition_number`` that of the unit-column
    Jacobian of the identified unknowns; ``nfev`` the residual evaluations of the fit kept
    (scipy's ``nfev``, bounded by ``FitOptions.max_nfev``). ``identification_time`` (s)
    covers selection, fit and uncertainty, not reading files or validation.
    """

    model_name: str
    structure: StructureLike
    parameter_names: tuple[str, ...]
    nominal_params: np.ndarray
    params: np.ndarray
    chain: Chain | None
    frame: np.ndarray
    markers: dict
    kind: str
    estimates: list[Estimate]
    identified: tuple[str, ...]
    covariance: np.ndarray
    correlation: np.ndarray
    strong_correlations: list[tuple[str, str, float]]
    rank: int
    condition_number: float
    residual_scale: float
    sigma_position: float
    sigma_orientation: float
    loss: str
    converged: bool
    nfev: int
    message: str
    jacobian_method: str
    train_before: ErrorStats
    train_after: ErrorStats
    validation_before: ErrorStats | None
    validation_after: ErrorStats | None
    validation_source: str | None
    outliers: list[Outlier]
    diagnoses: list[str]
    identification_time: float
    #: The levels fitted to the same readings, lowest first, this fit last (:class:`LevelFit`);
    #: the first, ``frames only``, is the baseline every improvement is stated against.
    levels: list = field(default_factory=list)
    #: Position error per reading (m) before (the frames-only baseline) and after, by set:
    #: ``{"identification": ((N,), (N,)), "held out": ...}`` (NaN where a reading has none).
    reading_errors: dict = field(default_factory=dict)
    #: Seconds spent on the lower levels' fits and their validation, besides identification.
    baseline_time: float = 0.0
    #: Per training reading, how many sigmas out it is (as :attr:`Outlier.sigmas`) ``(N,)``.
    reading_sigmas: np.ndarray | None = None
    #: The RMS of the training residuals in units of the stated noise, by the unit of their
    #: rows (``{"m": ..., "rad": ...}``; only the units the readings have): a unit far from
    #: 1 while the other is near it says which stated noise is wrong.
    unit_scales: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    @property
    def held_out_scale(self) -> float | None:
        """The held-out RMS of normalised residuals (1 at the stated noise; ``None`` without
        held-out readings): what ``--fail-above`` judges."""
        return None if self.validation_after is None else self.validation_after.scale

    @property
    def baseline(self) -> LevelFit | None:
        """The frames-only level (the robot nominal), if it was fitted."""
        return next((lv for lv in self.levels if lv.level == "frames"), None)

    def estimate(self, name: str) -> Estimate:
        """The estimate of the unknown ``name``; :class:`~kinmodels.errors.CalibrationError`
        for a name that is none of them."""
        for e in self.estimates:
            if e.name == name:
                return e
        raise CalibrationError(f"no unknown {name!r} (unknowns: "
                               f"{', '.join(e.name for e in self.estimates)})")

    @property
    def held(self) -> dict[str, str]:
        """Held unknowns and the combination identified instead, in words."""
        return {e.name: e.note for e in self.estimates if e.status == "held"}

    def predict_positions(self, q, marker: str) -> np.ndarray:
        """The calibrated robot's positions of ``marker`` in the instrument's frame at joint
        readings ``q`` ``(N, n)``: ``(N, 3)``, ``frame T(q) m`` of :attr:`chain`
        (:class:`~kinmodels.errors.CalibrationError` where no chain is the calibrated robot,
        as for a higher-pair model)."""
        from kinmodels.kinematics.chain import forward_kinematics

        if self.chain is None:
            raise CalibrationError(f"{self.model_name}: no chain is the calibrated robot")
        pose = self.frame @ forward_kinematics(self.chain, np.atleast_2d(q))
        return pose[:, :3, 3] + pose[:, :3, :3] @ np.asarray(self.markers[marker])[:3]

    def std_of(self) -> dict[str, float]:
        return {e.name: e.std for e in self.estimates if e.status == "identified"}

    def to_dict(self) -> dict:
        """A JSON-ready summary (SI units: metres, radians, seconds)."""

        stats = _stats_dict
        return {
            "schema": "kinmodels.calibration", "schema_version": 2,
            "model": self.model_name, "structure": structure_text(self.structure),
            "measurement": self.kind,
            "identification_time_s": self.identification_time,
            "converged": self.converged, "nfev": self.nfev, "message": self.message,
            "jacobian_method": self.jacobian_method, "loss": self.loss,
            "rank": self.rank, "condition_number": _finite(self.condition_number),
            "residual_scale": self.residual_scale,
            "sigma_position_m": self.sigma_position,
            "sigma_orientation_rad": self.sigma_orientation,
            "parameters": {n: float(v) for n, v in zip(self.parameter_names, self.params)},
            "estimates": [{k: v for k, v in e.__dict__.items() if k != "label"}
                          | {"std": _finite(e.std), "unit": e.label or e.unit}
                          for e in self.estimates],
            "identified": list(self.identified),
            "correlation": self.correlation.tolist(),
            "strong_correlations": [list(c) for c in self.strong_correlations],
            "frame": self.frame.tolist(),
            "markers": {k: np.asarray(v).tolist() for k, v in self.markers.items()},
            "train": {"before": stats(self.train_before), "after": stats(self.train_after)},
            "validation": {"source": self.validation_source,
                           "before": stats(self.validation_before),
                           "after": stats(self.validation_after)},
            "outliers": [o.__dict__ for o in self.outliers],
            "diagnoses": list(self.diagnoses),
            "levels": [lv.to_dict() for lv in self.levels],
            "held_out_scale": self.held_out_scale,
            "baseline_time_s": self.baseline_time,
        } | self.extra


def _finite(x):
    return float(x) if x is not None and np.isfinite(x) else None


def _stats_dict(s: ErrorStats | None):
    return None if s is None else {k: _finite(v) if isinstance(v, float) else v
                                   for k, v in s.__dict__.items()}
