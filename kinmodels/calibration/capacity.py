"""Enough readings for the unknowns, counted before anything is fitted: the rank of the
unknowns at exact synthetic readings of a robot near the nominal (what the real robot's
readings identify), against the equations the readings give."""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.identifiability import choose_unknowns
from kinmodels.calibration.identification import random_configurations
from kinmodels.calibration.levels import level_label
from kinmodels.calibration.problem import Problem
from kinmodels.errors import MeasurementFileError
from kinmodels.io.measurements import Measurements, quaternion_from_rotation


def capacity_check(s, problem: Problem | None = None, stages=None,
                   x=None) -> None:
    """Refuse too few readings for the unknowns of the
    :class:`~.setup.CalibrationProblem` ``s``, saying how many are needed: those of
    ``problem`` and ``stages`` at ``x`` ``(size,)`` (a level's own; default the model's fit
    at a robot near the nominal)."""
    geometric = problem is None
    problem = s.train_problem if geometric else problem
    stages = s.stages if stages is None else stages
    size = sum(len(stage) for stage in stages)  # the unknowns this fit may choose
    rows = max(int(problem.mask().sum(axis=1).max()), 1)
    if problem.equations > size:
        return
    if s.train.kind in ("point", "pose"):
        # what a real robot's readings identify: its generic rank
        x = s.generic_point(s.x0) if geometric else x
        probe = _synthetic(problem, x, 2 * (problem.size // (rows * len(problem.marker_ids)))
                           + 4, s.length)
        _, capacity = choose_unknowns(probe.jacobian(x)[0], stages)
    else:
        capacity = size
    needed = capacity // rows + 1
    what = repr(s.model.name) if geometric else f"the {level_label(s.level, '')} level"
    if s.train.count < needed or problem.equations <= capacity:
        raise MeasurementFileError(
            f"{s.train.count} training readings; {what} with these unknowns has "
            f"{capacity} identifiable from {s.train.kind} measurements, which need at least "
            f"{needed} readings ({rows} equations each, more equations than unknowns)",
            file=s.measurements.source)


def _synthetic(problem: Problem, x0: np.ndarray, count: int, length: float) -> Problem:
    """The same unknowns on ``count`` random configurations per marker, measured exactly as
    predicted at ``x0`` (every coordinate of each): a yardstick of what the model can
    identify from such data."""
    kinds = problem.model.joint_kinds(problem.structure)
    q = random_configurations(kinds, count, length, np.random.default_rng(0))
    ids = problem.marker_ids
    q = np.repeat(q, len(ids), axis=0)
    markers = np.array(list(ids) * count, dtype=object)
    n = len(q)
    # per-reading inputs (torques, directions, ...) drawn from those of the real readings
    rows = np.random.default_rng(1).integers(0, problem.meas.count, size=count)
    inputs = {k: np.repeat(np.asarray(v)[rows], len(ids), axis=0)
              for k, v in problem.meas.inputs.items()}
    pose = problem.meas.kind == "pose"
    stub = Measurements(q=q, kind=problem.meas.kind, positions=np.zeros((n, 3)),
                        quaternions=np.tile([1.0, 0, 0, 0], (n, 1)) if pose else None,
                        markers=markers, weights=np.ones(n),
                        sets=np.array(["train"] * n, object), lines=np.zeros(n, int),
                        inputs=inputs)
    pos, rot = problem.with_readings(stub).predict(x0)
    meas = Measurements(q=q, kind=problem.meas.kind, positions=pos,
                        quaternions=quaternion_from_rotation(rot) if pose else None,
                        markers=markers, weights=np.ones(n), sets=stub.sets, lines=stub.lines,
                        inputs=inputs)
    return problem.with_readings(meas)
