"""The problem every stage of :func:`~.fit.calibrate` works on: :class:`CalibrationProblem`,
built by :meth:`CalibrationProblem.from_measurements` from a model, the nominal robot, the
readings and :class:`~.options.FitOptions`: the options checked against the robot, the
readings split into training and held-out ones, and the unknowns laid out with the order
they are chosen in."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from kinmodels.calibration.constraints import ExtraRows, twist_groups
from kinmodels.calibration.inputs import complete_inputs
from kinmodels.calibration.layout import (
    held_out_readings,
    marker_vector,
    reach,
    resolved_unknowns,
    stated_markers,
    stated_priors,
)
from kinmodels.calibration.options import FitOptions
from kinmodels.calibration.problem import Problem, unknown_scales
from kinmodels.calibration.restart import certifiable
from kinmodels.errors import (
    CalibrationError,
    KinmodelsError,
    MeasurementFileError,
    ModelContractError,
)
from kinmodels.io.measurements import Measurements
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.screw import vector_from_pose
from kinmodels.model.checked import checked
from kinmodels.model.checked_kind import checked_kind
from kinmodels.model.inputs import check_inputs
from kinmodels.model.kinds import ReadingKind, kind_for
from kinmodels.robots import NominalRobot, Robot, resolve_nominal

#: Stated noise outside these bounds is no instrument's (m; rad): below a nanometre or a
#: nano-radian, or above the robot's own size or a quarter turn, it is a unit mistake.
SIGMA_POSITION_MIN, SIGMA_ORIENTATION_MIN, SIGMA_ORIENTATION_MAX = 1e-9, 1e-9, np.pi / 2
#: How far :meth:`CalibrationProblem.generic_point` moves every parameter off its extracted
#: value.
GENERIC_MOVE = 1e-3


@dataclass(frozen=True, eq=False)
class Given:
    """What a :class:`CalibrationProblem` was built from, as given (the readings before their
    inputs were completed), so that it can be built again on other readings or options."""

    model: object
    nominal: NominalRobot | None
    measurements: Measurements
    start: tuple
    validation: Measurements | None
    kind: ReadingKind | None


@dataclass(frozen=True, eq=False)
class CalibrationProblem:
    """One calibration, ready for its stages (:mod:`.stages`).

    ``model`` in ``structure`` (joint ``kinds``), its nominal parameters ``x_model`` ``(k,)``
    and their chain ``chain0`` (``None`` where no lower-pair chain holds them, as unconstrained
    POE twists), of characteristic ``length``. ``measurements`` (their inputs completed),
    split into ``train`` and the ``held`` out readings (the test rows and the validation file,
    from ``held_source``); ``train_problem``: the residuals and Jacobian of all unknowns on the
    training readings (:class:`~.problem.Problem`). The unknowns: their stated values ``x0``
    ``(size,)``, those the user ``fixed``, the ``stages`` they are chosen in (freed ones, the
    kind's, the model's, the frame and markers) and the frames-only fit's ``frame_stages``,
    their ``scales`` ``(size,)``, the prior and constraint rows ``extra`` (``frame_extra``: the
    frames-only fit's, priors alone), the ``twists`` of lower-pair constraints, the ``priors``
    by index, the parameters' unit ``labels``; ``certify``: whether the stationarity test of
    :mod:`.restart` applies."""

    given: Given
    options: FitOptions
    model: object
    structure: object
    kinds: str
    x_model: np.ndarray
    chain0: Chain | None
    length: float
    measurements: Measurements
    validation: Measurements | None
    train: Measurements
    held: Measurements | None
    held_source: str | None
    train_problem: Problem
    x0: np.ndarray
    fixed: frozenset
    stages: tuple
    frame_stages: tuple
    scales: np.ndarray
    extra: ExtraRows
    frame_extra: ExtraRows
    twists: list
    priors: dict
    certify: bool
    labels: tuple = field(default_factory=tuple)

    @classmethod
    def from_measurements(cls, model, nominal, measurements: Measurements,
                          options: FitOptions | None = None, *, start=None, validation=None,
                          kind: ReadingKind | None = None) -> "CalibrationProblem":
        """The problem of calibrating ``model`` on ``measurements``.

        ``nominal``: the nominal robot (:func:`kinmodels.robots.resolve_nominal`'s, or the
        :class:`~kinmodels.robots.Robot` or :class:`~kinmodels.kinematics.chain.Chain` it
        resolves): its joint limits serve the checks of the readings, its torques the models
        of joint torques. ``start``: the model's nominal
        ``(params (k,), structure)`` (default ``model.from_screw`` of the nominal chain, in
        ``model.structure_for`` it); with a ``start``, ``nominal`` may be ``None``.
        ``validation``: held-out readings besides the ``test`` rows; ``kind``: a third-party
        :class:`~kinmodels.model.kinds.ReadingKind` for ``measurements.kind``.

        A model of per-reading inputs (:meth:`~kinmodels.model.Model.required_inputs`) takes
        them from the readings, completed by :func:`~.inputs.complete_inputs` with the
        nominal's torques and ``options.payload``. Raises
        :class:`~kinmodels.errors.CalibrationError` for options that do not fit the model
        or the readings, :class:`~kinmodels.errors.MeasurementFileError` for readings that
        do not fit the model; the checks of the readings against the robot are the first
        stage's (:func:`~.stages.check`)."""
        options = FitOptions() if options is None else options
        model = checked(model)  # a plugin's code runs in the boundary, wherever it came from
        if isinstance(nominal, Chain):
            nominal = resolve_nominal(chain=nominal)
        elif isinstance(nominal, Robot):
            nominal = resolve_nominal(nominal)
        if start is None:
            if nominal is None:
                raise CalibrationError("give the nominal robot or the model's start "
                                       "(params, structure)")
            start = (model.from_screw(nominal.chain), model.structure_for(nominal.chain))
        given = Given(model, nominal, measurements, tuple(start), validation, kind)
        return _build(given, options)

    def with_changes(self, *, measurements: Measurements | None = None, keep_validation=True,
                     **option_changes) -> "CalibrationProblem":
        """This problem built again on other ``measurements`` (as given: their inputs are
        completed again), without the validation readings unless ``keep_validation``, and
        with the options changed by ``option_changes``."""
        g = self.given
        given = dataclasses.replace(
            g, measurements=g.measurements if measurements is None else measurements,
            validation=g.validation if keep_validation else None)
        return _build(given, self.options.replace(**option_changes) if option_changes
                      else self.options)

    @property
    def joint_limits(self) -> np.ndarray:
        """The nominal robot's joint limits ``(n, 2)``, NaN where none is stated."""
        if self.given.nominal is None:
            return np.full((len(self.kinds), 2), np.nan)
        return np.asarray(self.given.nominal.joint_limits, dtype=float)

    @property
    def level(self) -> str:
        return self.options.level

    def with_size_at(self, x: np.ndarray) -> "CalibrationProblem":
        """This problem with the size row of a scale-free kind held at the robot of ``x``
        (:meth:`~.constraints.ExtraRows.with_size_at`)."""
        return dataclasses.replace(self, extra=self.extra.with_size_at(x))

    # ------------------------------------------------ another model on the same unknowns
    def shifted_stages(self, k_new: int) -> list:
        """The stages for a model of ``k_new`` parameters in place of this one's: all of its
        parameters in the model stage, the other unknowns as here."""
        k = self.train_problem.k
        d = k_new - k
        return [[i + d for i in stage if i >= k] if j != 2 else list(range(k_new))
                for j, stage in enumerate(self.stages)]

    def scales_for(self, problem: Problem) -> np.ndarray:
        return unknown_scales(problem.units(), self.length)

    def extra_for(self, problem: Problem) -> ExtraRows:
        if problem is self.train_problem or problem.model is self.model:
            return self.extra if self.level != "frames" else self.frame_extra
        k = self.train_problem.k
        d = problem.k - k
        priors = {i + d: v for i, v in self.priors.items() if i >= k}
        return ExtraRows(problem.size, priors, [], self.length)

    def labels_for(self, problem: Problem) -> tuple:
        return self.labels if problem.model is self.model else ("",) * problem.size

    def nominal_for(self, problem: Problem) -> np.ndarray:
        """The stated values of ``problem``'s unknowns ``(size,)``: the model's nominal
        parameters (zero joint offsets), the stated frame, markers and the kind's start."""
        head = self.x_model if problem.model is self.model else np.zeros(problem.k)
        return np.concatenate([head, self.x0[self.train_problem.k:]])

    def fixed_for(self, problem: Problem) -> set:
        k = self.train_problem.k
        out = {i + problem.k - k for i in self.fixed if i >= k}
        if problem.model is self.model:
            out |= {i for i in self.fixed if i < k}
            if self.level == "frames":
                out |= set(range(k))
        return out

    def generic_point(self, x: np.ndarray) -> np.ndarray:
        """``x`` ``(size,)`` with the model's parameters those of a robot near the nominal
        (every axis moved by 1e-2 rad and L/100, converted by the model's ``from_screw``):
        the unknowns every real robot identifies are those of such a robot. A nominal's
        exactly parallel axes hide directions that grow with the square of the misalignment
        (MDH's d: 1e-2 leaves them at 1e-6 relative, far above the rank threshold's 1e-9;
        1e-4 would leave them at it). ``x`` itself where the model cannot express that
        robot."""
        if self.chain0 is None:
            return x
        from kinmodels.calibration.simulate import perturbed_chain

        rng = np.random.default_rng(2)
        near, _ = perturbed_chain(self.chain0, rng, length_error=1e-2 * self.length,
                                  angle_error=1e-2)
        # a start is optional: where the model refuses that robot or its code fails (the
        # model is behind the plugin boundary, from_measurements), keep x
        try:
            if self.model.check_model_structure(self.model.structure_for(near)) != \
                    self.structure:
                return x
            params = self.model.from_screw(near)
        except KinmodelsError:
            return x
        # and every parameter a little off the values the extraction picks (the corrections
        # of a higher-pair model are zero there, and directions its fit reaches once they
        # are not stay hidden): 1e-3, of L for lengths, still a robot near the nominal
        k = self.train_problem.k
        scale = np.where(np.asarray(self.train_problem.units()[:k]) == "m", self.length, 1.0)
        out = x.copy()
        out[:k] = params + GENERIC_MOVE * scale * rng.standard_normal(params.size)
        return out

    def marker_poses(self, parts) -> dict:
        """Each marker's offset ``(3,)`` in the tool frame, followed by its rotation vector
        ``(6,)`` where pose readings measure one."""
        return {m: (parts.offsets[j].copy() if parts.rotations is None else
                    np.concatenate([parts.offsets[j], parts.rotations[j]]))
                for j, m in enumerate(self.train_problem.marker_ids)}


def _build(given: Given, options: FitOptions) -> CalibrationProblem:
    """:meth:`CalibrationProblem.from_measurements` of what was ``given``."""
    model, measurements, validation = given.model, given.measurements, given.validation
    nominal_params, structure = given.start
    structure = model.check_model_structure(structure)
    x_model = np.asarray(model.check_params(nominal_params, structure), dtype=float)
    kinds = model.joint_kinds(structure)
    n_joints = len(kinds)
    if measurements.joint_count != n_joints:
        have = measurements.joint_count
        which = (f"no column {', '.join(f'q{i + 1}' for i in range(have, n_joints))}"
                 if have < n_joints else
                 f"column {', '.join(f'q{i + 1}' for i in range(n_joints, have))} beyond them")
        raise MeasurementFileError(f"readings have {have} joints, the robot {n_joints} "
                                   f"({which}; a URDF's chain is the joints up to --tip)",
                                   file=measurements.source, line=1)
    nominal = given.nominal
    torques = None if nominal is None else nominal.torques
    why = None if nominal is None else nominal.torques_missing
    measurements = complete_inputs(measurements, model, structure, torques, options.payload,
                                   why)
    if validation is not None and validation.joint_count == n_joints:
        validation = complete_inputs(validation, model, structure, torques, options.payload,
                                     why)
    check_inputs(model, structure, measurements.inputs, measurements.count)
    train = measurements.subset(measurements.sets == "train")
    if validation is not None and (validation.joint_count != n_joints
                                   or validation.kind != measurements.kind):
        raise MeasurementFileError(f"validation readings must be {measurements.kind} "
                                   f"readings of {n_joints} joints", file=validation.source)
    if train.count == 0:
        raise MeasurementFileError("no training readings (every row is in the test set)",
                                   file=measurements.source)
    reading_kind = checked_kind(kind_for(train, (given.kind,) if given.kind is not None else ()))
    try:
        chain0 = model.to_screw(x_model, structure)
        length = chain0.characteristic_length()
    except ModelContractError:  # a broken model is no geometry to step around
        raise
    except KinmodelsError:  # a start no lower-pair chain holds (unconstrained POE twists)
        chain0, length = None, reach(model, x_model, structure, n_joints)
        if options.level == "offsets":
            raise CalibrationError(
                f"level 'offsets' moves the zeros of a nominal lower-pair chain, and "
                f"{model.name!r}'s nominal parameters are none (its to_screw refuses them): "
                "calibrate at level 'geometric', or start from a lower-pair chain") from None
    sigma_p = float(options.sigma_position)
    sigma_r = sigma_p / length if options.sigma_orientation is None else \
        float(options.sigma_orientation)
    if not (SIGMA_POSITION_MIN <= sigma_p <= length):
        raise CalibrationError(f"the stated position noise {sigma_p:g} m is outside "
                               f"[{SIGMA_POSITION_MIN:g} m, the robot's size {length:.3g} m]: "
                               "a unit mistake? (a bare number is in metres)")
    if not (SIGMA_ORIENTATION_MIN <= sigma_r <= SIGMA_ORIENTATION_MAX):
        raise CalibrationError(f"the stated orientation noise {sigma_r:g} rad is outside "
                               f"[{SIGMA_ORIENTATION_MIN:g}, {SIGMA_ORIENTATION_MAX:.3g}] rad: "
                               "a unit mistake? (a bare number is in radians)")

    ids = train.marker_ids
    known = stated_markers(options.markers, ids, length)
    width = 6 if reading_kind.orientation else 3
    frame = options.frame
    frame_vec = vector_from_pose(np.eye(4) if frame is None else np.asarray(frame, float))
    x0 = np.concatenate([x_model, frame_vec] + [marker_vector(known.get(m, np.zeros(3)),
                                                              width, m) for m in ids])
    bare = Problem(model, structure, train, ids, sigma_p, sigma_r, reading_kind)
    p_nominal, r_nominal = bare.predict(x0)
    reading_kind = reading_kind.prepare(train, p_nominal, r_nominal)
    problem = Problem(model, structure, train, ids, sigma_p, sigma_r, reading_kind)
    _refuse_beyond_memory(measurements.count, len(reading_kind.rows), problem.size)
    x0 = np.concatenate([x0, reading_kind.start()])
    names, units = problem.names(), problem.units()
    fixed = set(resolved_unknowns(names, options.fix, "fix"))
    asked_free = list(dict.fromkeys(resolved_unknowns(names, options.free, "free")))
    both = [names[i] for i in asked_free if i in fixed]
    if both:  # one of the two would be dropped without a word
        raise CalibrationError(f"{', '.join(both)}: both held (fix) and chosen first (free); "
                               "give each unknown one of them")
    freed = asked_free
    prior_ix = stated_priors(names, options.priors)
    k = problem.k
    twists = twist_groups(names[:k], kinds) if options.lower_pair else []
    # readings that leave the scale free: the model's fit holds the robot's size, not the
    # frames-only fit (whose robot is nominal: a size row would only bend its markers)
    spread = (problem, problem.spread(x0)) if reading_kind.scale_free else None
    roles = problem.roles()

    def stage(role):
        return [i for i, r in enumerate(roles) if r == role and i not in fixed and i not in freed]

    rest = stage("frame") + stage("marker")
    labels = tuple(p.label or "" for p in model.parameter_info(structure)) + ("",) * (
        problem.size - k)
    held, held_source = held_out_readings(measurements, validation, ids)
    certify = certifiable(model, structure, any(i < k for i in fixed),
                          any(i < k for i in prior_ix), bool(twists))
    return CalibrationProblem(
        given=given, options=options, model=model, structure=structure, kinds=kinds,
        x_model=x_model, chain0=chain0, length=length, measurements=measurements,
        validation=validation, train=train, held=held, held_source=held_source,
        train_problem=problem, x0=x0, fixed=frozenset(fixed),
        stages=([*freed], stage("kind"), stage("model"), rest),
        frame_stages=([i for i in freed if i >= k], stage("kind"), [], rest),
        scales=unknown_scales(units, length),
        extra=ExtraRows(problem.size, prior_ix, twists, length, spread),
        frame_extra=ExtraRows(problem.size, prior_ix, [], length), twists=twists,
        priors=prior_ix, certify=certify, labels=labels)


#: Peak memory of a calibration: bytes per residual row (the readings, their predictions,
#: residuals and the blocks' copies of them) plus bytes per entry of the Jacobian held at once
#: (all of it below the tall limit, :func:`~.trust_region.is_tall`; one block of
#: :data:`~.tall.BLOCK_READINGS` readings above it: its copies and factorisations). Measured
#: with /usr/bin/time, `calibrate mdh --robot puma560`: 10^5 point readings held whole (3e5
#: rows, 45 unknowns) peaked at 1.51 GB, 112 bytes an entry; 10^6 in blocks (3e6 rows, 48
#: unknowns) at 1.47 GB, ~360 bytes a row past one block's 300 MB. 128 and 512 leave margins.
CALIBRATION_BYTES_PER_ENTRY = 128
CALIBRATION_BYTES_PER_ROW = 512


def calibration_bytes(readings: int, rows_per_reading: int, unknowns: int) -> int:
    """The peak memory a calibration of ``readings`` of ``rows_per_reading`` rows and
    ``unknowns`` is expected to take (bytes)."""
    from kinmodels.calibration import tall
    from kinmodels.calibration.trust_region import is_tall

    rows = readings * rows_per_reading
    held = min(rows, tall.BLOCK_READINGS * rows_per_reading) if is_tall(rows, unknowns) \
        else rows
    return CALIBRATION_BYTES_PER_ROW * rows + CALIBRATION_BYTES_PER_ENTRY * held * unknowns


def _refuse_beyond_memory(readings: int, rows_per_reading: int, unknowns: int) -> None:
    """Refuse, before anything is allocated, a calibration that would need more memory than
    the machine has available (:func:`calibration_bytes`)."""
    from kinmodels.calibration.planning import memory_shortfall

    rows = readings * rows_per_reading
    short = memory_shortfall(calibration_bytes(readings, rows_per_reading, unknowns))
    if short:
        raise CalibrationError(f"{rows} residual rows and {unknowns} unknowns {short}: "
                               "calibrate on a subset of the readings (every k-th, say)")
