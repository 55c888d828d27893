"""The first stage of :func:`~.fit.calibrate`: options checked, readings split and checked
against the robot, and the unknowns laid out with the order they are chosen in."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field

import numpy as np

from kinmodels.calibration.constraints import ExtraRows, twist_groups
from kinmodels.calibration.levels import LEVELS
from kinmodels.calibration.problem import Problem, unknown_scales
from kinmodels.calibration.restart import certifiable
from kinmodels.calibration.sanity import (
    CHECKS,
    check_duplicates_and_constants,
    check_joint_columns,
    check_position_spread,
)
from kinmodels.errors import CalibrationError, KinmodelsError, MeasurementFileError
from kinmodels.io.measurements import Measurements
from kinmodels.kinematics.chain import SAME_ROBOT_TOLERANCE, forward_kinematics
from kinmodels.kinematics.screw import vector_from_pose
from kinmodels.model.kinds import kind_for

#: Default limit on the solver's residual evaluations. On the ill-conditioned models of
#: nearly parallel axes (DH/MDH on a UR arm's shoulder) a fit walks a long curved valley:
#: from nominal, the UR10 point job of benchmarks/calibration_figures.py takes 98 to 313
#: evaluations (seeds 1 and 4). 2000 lets every such job converge and costs seconds only on
#: a job that would otherwise fail.
MAX_EVALUATIONS = 2000
LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
#: Stated noise outside these bounds is no instrument's (m; rad): below a nanometre or a
#: nano-radian, or above the robot's own size or a quarter turn, it is a unit mistake.
SIGMA_POSITION_MIN, SIGMA_ORIENTATION_MIN, SIGMA_ORIENTATION_MAX = 1e-9, 1e-9, np.pi / 2


#: A stated marker farther from the flange than this many times the robot's size is no
#: marker of it (tools and probes are shorter than the arm): a unit mistake.
MARKER_REACH = 2.0
#: How far :meth:`Setup.generic_point` moves every parameter off its extracted value.
GENERIC_MOVE = 1e-3


@dataclass(eq=False)
class Setup:
    """Everything the later stages share (see :func:`prepare`)."""

    model: object
    structure: object
    kinds: str
    x_model: np.ndarray
    measurements: Measurements
    train: Measurements
    held: Measurements | None
    held_source: str | None
    problem: Problem
    x0: np.ndarray
    fixed: set
    stages: list
    frame_stages: list
    scales: np.ndarray
    extra: ExtraRows
    twists: list
    priors: dict
    chain0: object
    length: float
    loss: str
    f_scale: float
    max_iterations: int
    kfold: int | None
    cross_validation: bool | None
    accept: tuple
    level: str
    certify: bool
    baselines: bool = True
    restart: str | None = None
    labels: tuple = field(default_factory=tuple)
    #: The extra rows of the frames-only fit (the priors alone)
    frame_extra: ExtraRows | None = None

    # ------------------------------------------------ another model on the same unknowns
    def _shift(self, problem) -> int:
        return problem.k - self.problem.k

    def shifted_stages(self, k_new: int) -> list:
        """The stages for a model of ``k_new`` parameters in place of this one's: all of its
        parameters in the model stage, the other unknowns as here."""
        d = k_new - self.problem.k
        k = self.problem.k
        return [[i + d for i in stage if i >= k] if j != 2 else list(range(k_new))
                for j, stage in enumerate(self.stages)]

    def scales_for(self, problem) -> np.ndarray:
        return unknown_scales(problem.units(), self.length)

    def extra_for(self, problem) -> ExtraRows:
        if problem is self.problem or problem.model is self.model:
            return self.extra if self.level != "frames" else self.frame_extra
        d, k = self._shift(problem), self.problem.k
        priors = {i + d: v for i, v in self.priors.items() if i >= k}
        return ExtraRows(problem.size, priors, [], self.length)

    def names_for(self, problem):
        return problem.names()

    def units_for(self, problem):
        return problem.units()

    def labels_for(self, problem) -> tuple:
        if problem.model is self.model:
            return self.labels
        return ("",) * problem.size

    def nominal_for(self, problem) -> np.ndarray:
        """The stated values of ``problem``'s unknowns: the model's nominal parameters (zero
        joint offsets), the stated frame, markers and the kind's start."""
        head = self.x_model if problem.model is self.model else np.zeros(problem.k)
        return np.concatenate([head, self.x0[self.problem.k:]])

    def fixed_for(self, problem) -> set:
        d, k = self._shift(problem), self.problem.k
        out = {i + d for i in self.fixed if i >= k}
        if problem.model is self.model:
            out |= {i for i in self.fixed if i < k}
            if self.level == "frames":
                out |= set(range(k))
        return out

    def generic_point(self, x: np.ndarray) -> np.ndarray:
        """``x`` with the model's parameters those of a robot near the nominal (every axis
        moved by 1e-2 rad and L/100, converted by the model's ``from_screw``): the unknowns
        every real robot identifies are those of such a robot. A nominal's exactly parallel
        axes hide directions that grow with the square of the misalignment (MDH's d: 1e-2
        leaves them at 1e-6 relative, far above the rank threshold's 1e-9; 1e-4 would leave
        them at it). ``x`` itself where the model cannot express that robot."""
        if self.chain0 is None:
            return x
        from kinmodels.calibration.simulate import perturbed_chain

        rng = np.random.default_rng(2)
        near, _ = perturbed_chain(self.chain0, rng, length_error=1e-2 * self.length,
                                  angle_error=1e-2)
        try:  # a start is optional: whatever a plugin's extraction raises, keep x
            if self.model.check_model_structure(self.model.structure_for(near)) != \
                    self.structure:
                return x
            params = self.model.from_screw(near)
        except Exception:  # noqa: BLE001
            return x
        # and every parameter a little off the values the extraction picks (the corrections
        # of a higher-pair model are zero there, and directions its fit reaches once they
        # are not stay hidden): 1e-3, of L for lengths, still a robot near the nominal
        scale = np.where(np.asarray(self.problem.units()[:self.problem.k]) == "m",
                         self.length, 1.0)
        out = x.copy()
        out[:self.problem.k] = params + GENERIC_MOVE * scale * rng.standard_normal(params.size)
        return out

    def marker_poses(self, parts) -> dict:
        """Each marker's offset ``(3,)`` in the tool frame, followed by its rotation vector
        ``(6,)`` where pose readings measure one."""
        return {m: (parts.offsets[j].copy() if parts.rotations is None else
                    np.concatenate([parts.offsets[j], parts.rotations[j]]))
                for j, m in enumerate(self.problem.marker_ids)}


def _resolve(names, wanted, what: str) -> list[int]:
    """Indices of the unknowns ``wanted``; a group name (``frame``, ``marker{id}``,
    ``plane{id}``, ``markers``) names all of its unknowns."""
    out = []
    for w in wanted:
        group = [i for i, n in enumerate(names) if n.startswith(f"{w}_")
                 and w.startswith(("frame", "marker", "plane"))]
        if w == "markers":
            group = [i for i, n in enumerate(names) if n.startswith("marker")]
        if w in names:
            out.append(names.index(w))
        elif group:
            out += group
        else:
            close = difflib.get_close_matches(w, list(names), n=3)
            hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
            raise CalibrationError(f"cannot {what} {w!r}: no such unknown{hint} (unknowns: "
                                   f"{', '.join(names)}; groups: frame, markers, marker{{id}}, "
                                   f"plane{{id}})")
    return out


def _stack(parts: list[Measurements], source: str) -> Measurements:
    """Held-out readings of several sources as one set."""
    if len(parts) == 1:
        return parts[0]
    cat = np.concatenate

    def joined(name):
        values = [getattr(p, name) for p in parts]
        if all(v is None for v in values):
            return None
        return cat([v if v is not None else fill(p, name) for v, p in zip(values, parts)])

    def fill(p, name):
        return (p.position_measured() if name == "position_mask" else
                p.orientation_measured() if name == "orientation_mask" else None)

    return Measurements(
        q=cat([p.q for p in parts]), kind=parts[0].kind,
        positions=cat([p.positions for p in parts]), quaternions=joined("quaternions"),
        markers=cat([p.markers for p in parts]), weights=cat([p.weights for p in parts]),
        sets=cat([p.sets for p in parts]), lines=cat([p.lines for p in parts]), source=source,
        inputs={k: cat([p.inputs[k] for p in parts]) for k in parts[0].inputs
                if all(k in p.inputs for p in parts)},
        position_mask=joined("position_mask"), orientation_mask=joined("orientation_mask"),
        extra={k: cat([p.extra[k] for p in parts]) for k in parts[0].extra
               if all(k in p.extra for p in parts)})


def _reach(model, params, structure, n_joints: int) -> float:
    """The tool's distance from the base at zero readings (1 if below 1e-12 or if the model
    needs per-reading inputs there): the length scale where no chain gives one."""
    try:
        pose = model.forward(params, np.zeros((1, n_joints)), structure)
    except KinmodelsError:
        return 1.0
    reach = float(np.linalg.norm(pose[0, :3, 3]))
    return reach if reach > 1e-12 else 1.0


def calibrated_chain(model, params, structure, q, length):
    """The calibrated canonical chain, or None where no chain is the calibrated robot: a
    higher-pair model's corrections vary with the readings, and its ``to_screw`` keeps only
    the chain at zero correction. A model of per-reading inputs keeps its geometric chain
    (the robot unloaded, at the reference temperature, approached from the middle of the dead
    band)."""
    try:
        chain = model.to_screw(params, structure)
    except KinmodelsError:
        return None
    if model.required_inputs(structure):
        return chain
    own = model.forward(params, q, structure)
    theirs = forward_kinematics(chain, q)
    gap = max(float(np.max(np.abs(own[:, :3, 3] - theirs[:, :3, 3]))) / length,
              float(np.max(np.abs(own[:, :3, :3] - theirs[:, :3, :3]))))
    return chain if gap <= SAME_ROBOT_TOLERANCE else None


def _marker_vector(value, width: int, name: str) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape not in ((3,), (6,)) or not np.all(np.isfinite(v)):
        raise CalibrationError(f"marker {name!r}: a nominal pose is (3,) offset or (6,) offset "
                               f"and rotation vector, finite, got {value!r}")
    if v.size == 6 and width == 3:
        raise CalibrationError(f"marker {name!r}: a rotation is given, but these readings do "
                               "not measure orientation")
    return np.concatenate([v, np.zeros(width - v.size)])


def prepare(model, nominal_params, structure, measurements, *, validation, kfold,
            sigma_position, sigma_orientation, fix, free, priors, loss, f_scale, markers,
            frame, lower_pair, max_iterations, torques, payload, joint_limits, accept, kind,
            level, cross_validation, baselines=True) -> Setup:
    """Check the options and readings and lay out the unknowns (see :class:`Setup`)."""
    max_iterations = MAX_EVALUATIONS if max_iterations is None else max_iterations
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)) \
            or max_iterations < 1:
        raise CalibrationError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if loss not in LOSSES:
        raise CalibrationError(f"unknown loss {loss!r} (known: {', '.join(LOSSES)})")
    if level not in LEVELS:
        raise CalibrationError(f"unknown level {level!r} (known: {', '.join(LEVELS)})")
    accept = tuple(accept or ())
    unknown = sorted(set(accept) - set(CHECKS))
    if unknown:
        raise CalibrationError(f"cannot accept {unknown}: the checks are {', '.join(CHECKS)}")
    structure = model.check_model_structure(structure)
    x_model = np.asarray(model.check_params(nominal_params, structure), dtype=float)
    kinds = model.joint_kinds(structure)
    n_joints = len(kinds)
    if measurements.joint_count != n_joints:
        raise MeasurementFileError(f"readings have {measurements.joint_count} joints, the "
                                   f"robot {n_joints}", file=measurements.source)
    from kinmodels.calibration.inputs import complete_inputs
    from kinmodels.model.inputs import check_inputs

    measurements = complete_inputs(measurements, model, structure, torques, payload)
    if validation is not None and validation.joint_count == n_joints:
        validation = complete_inputs(validation, model, structure, torques, payload)
    check_inputs(model, structure, measurements.inputs, measurements.count)
    train = measurements.subset(measurements.sets == "train")
    held = [measurements.subset(measurements.sets == "test")] if np.any(
        measurements.sets == "test") else []
    if validation is not None:
        if validation.joint_count != n_joints or validation.kind != measurements.kind:
            raise MeasurementFileError(f"validation readings must be {measurements.kind} "
                                       f"readings of {n_joints} joints", file=validation.source)
        held.append(validation)
    if train.count == 0:
        raise MeasurementFileError("no training readings (every row is in the test set)",
                                   file=measurements.source)
    reading_kind = kind_for(train, (kind,) if kind is not None else ())
    try:
        chain0 = model.to_screw(x_model, structure)
        length = chain0.characteristic_length()
    except KinmodelsError:  # a start no lower-pair chain holds (unconstrained POE twists)
        chain0, length = None, _reach(model, x_model, structure, n_joints)
        if level == "offsets":
            raise CalibrationError(
                f"level 'offsets' moves the zeros of a nominal lower-pair chain, and "
                f"{model.name!r}'s nominal parameters are none (its to_screw refuses them): "
                "calibrate at level 'geometric', or start from a lower-pair chain") from None
    sigma_r = sigma_position / length if sigma_orientation is None else sigma_orientation
    if not (SIGMA_POSITION_MIN <= sigma_position <= length):
        raise CalibrationError(f"the stated position noise {sigma_position:g} m is outside "
                               f"[{SIGMA_POSITION_MIN:g} m, the robot's size {length:.3g} m]: "
                               "a unit mistake? (a bare number is in metres)")
    if not (SIGMA_ORIENTATION_MIN <= sigma_r <= SIGMA_ORIENTATION_MAX):
        raise CalibrationError(f"the stated orientation noise {sigma_r:g} rad is outside "
                               f"[{SIGMA_ORIENTATION_MIN:g}, {SIGMA_ORIENTATION_MAX:.3g}] rad: "
                               "a unit mistake? (a bare number is in radians)")
    for meas in [measurements] + ([validation] if validation is not None else []):
        check_joint_columns(meas, kinds, joint_limits, length, accept)
    check_duplicates_and_constants(train, accept)
    if validation is not None:  # a joint held still in a check file is no fault of it
        check_duplicates_and_constants(validation, tuple(accept) + ("constant",))

    ids = train.marker_ids
    known = {str(k): v for k, v in (markers or {}).items()}
    stray = sorted(set(known) - set(ids))
    if stray:  # a typo would otherwise leave the marker's offset at zero without a word
        raise CalibrationError(f"markers {stray} given, but the training readings measure "
                               f"marker(s) {list(ids)} only")
    for mid, value in known.items():
        offset = float(np.linalg.norm(np.asarray(value, dtype=float)[:3]))
        if offset > MARKER_REACH * length:
            raise CalibrationError(
                f"marker {mid!r} is stated {offset:.4g} m from the flange, "
                f"{offset / length:.3g} times the robot's size ({length:.3g} m): no tool "
                "reaches that far; a unit mistake? (bare numbers are metres: write 60mm)")
    width = 6 if reading_kind.orientation else 3
    frame_vec = vector_from_pose(np.eye(4) if frame is None else np.asarray(frame, float))
    x0 = np.concatenate([x_model, frame_vec] + [_marker_vector(known.get(m, np.zeros(3)),
                                                               width, m) for m in ids])
    bare = Problem(model, structure, train, ids, float(sigma_position), float(sigma_r),
                   reading_kind)
    p_nominal, r_nominal = bare.predict(x0)
    check_position_spread(train, p_nominal, length, accept)
    if validation is not None and validation.count > 1:  # a file of its own: its own units
        check_position_spread(validation, bare.with_readings(validation).predict(x0)[0],
                              length, accept)
    reading_kind = reading_kind.prepare(train, p_nominal, r_nominal)
    problem = Problem(model, structure, train, ids, float(sigma_position), float(sigma_r),
                      reading_kind)
    x0 = np.concatenate([x0, reading_kind.start()])
    names, units = problem.names(), problem.units()
    fixed = set(_resolve(names, fix, "fix"))
    freed = [i for i in dict.fromkeys(_resolve(names, free, "free")) if i not in fixed]
    prior_ix = {}
    for n, (m, sd) in (priors or {}).items():
        where = _resolve(names, [n], "set a prior on")
        if n not in names:  # a group: one mean and deviation cannot fit metres and radians
            raise CalibrationError(f"a prior is set on one unknown, not on the group {n!r} "
                                   f"(its unknowns: {', '.join(names[i] for i in where)})")
        prior_ix[names.index(n)] = (float(m), float(sd))
    if any(not sd > 0 for _, sd in prior_ix.values()):
        raise CalibrationError("prior standard deviations must be positive")
    k = problem.k
    twists = twist_groups(names[:k], kinds) if lower_pair else []
    # readings that leave the scale free: the model's fit holds the robot's size, not the
    # frames-only fit (whose robot is nominal: a size row would only bend its markers)
    spread = (problem, problem.spread(x0)) if reading_kind.scale_free else None
    extra = ExtraRows(problem.size, prior_ix, twists, length, spread)
    frame_extra = ExtraRows(problem.size, prior_ix, [], length)
    roles = problem.roles()

    def stage(role):
        return [i for i, r in enumerate(roles) if r == role and i not in fixed and i not in freed]

    rest = stage("frame") + stage("marker")
    stages = [freed, stage("kind"), stage("model"), rest]
    frame_stages = [[i for i in freed if i >= k], stage("kind"), [], rest]
    labels = tuple(p.label or "" for p in model.parameter_info(structure)) + ("",) * (
        problem.size - k)
    held_meas = _stack(held, " + ".join(h.source for h in held)) if held else None
    if held_meas is not None:
        unknown_ids = set(held_meas.marker_ids) - set(ids)
        if unknown_ids:
            raise MeasurementFileError(f"held-out readings of marker(s) {sorted(unknown_ids)} "
                                       "that no training reading measures", file=held_meas.source)
    held_source = None if not held else ("test rows and file" if validation is not None and
                                         len(held) > 1 else "validation file"
                                         if validation is not None else "set column")
    certify = certifiable(model, structure, any(i < k for i in fixed),
                          any(i < k for i in prior_ix), bool(twists))
    return Setup(model, structure, kinds, x_model, measurements, train, held_meas, held_source,
                 problem, x0, fixed, stages, frame_stages, unknown_scales(units, length), extra,
                 twists, prior_ix, chain0, length, loss, f_scale, int(max_iterations), kfold,
                 cross_validation, accept, level, certify, bool(baselines), labels=labels,
                 frame_extra=frame_extra)
