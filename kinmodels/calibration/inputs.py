"""A measurement file's per-reading inputs completed for a model: directions from the order
the readings were taken, joint torques from the robot's URDF (gravity and the payload)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from kinmodels.errors import MeasurementFileError, ReadingInputError
from kinmodels.model.inputs import directions_from_sequence


def complete_inputs(meas, model, structure, torques=None, payload=None,
                    torques_missing=None):
    """``meas`` (:class:`~kinmodels.io.measurements.Measurements`) with the inputs ``model``
    requires for ``structure`` added where the file did not carry them: directions from the
    ``sequence``; torques from ``torques(q, payload_mass, payload_com)`` (such as
    :meth:`kinmodels.robots.Robot.torque_function`) with the file's payload, else ``payload``
    ``(mass kg, centre of mass (3,) m in the tool frame)`` for every reading, else none. A missing
    input is a :class:`~kinmodels.errors.MeasurementFileError` naming the file and the columns
    (directions, temperature) or a :class:`~kinmodels.errors.ReadingInputError` (torques
    with no way to compute them; ``torques_missing`` says why the robot gives none, as
    :attr:`kinmodels.robots.NominalRobot.torques_missing`)."""
    inputs = dict(meas.inputs)
    n = meas.joint_count
    where = dict(file=meas.source, line=meas.header_line or None)
    if payload is not None and "payload_mass" not in inputs:
        mass, com = payload
        if not (np.isfinite(mass) and mass >= 0) or np.shape(com) != (3,):
            raise ReadingInputError(f"a payload is (mass >= 0 kg, centre of mass (3,) m), got "
                                    f"{payload!r}", model=model.name, input="torque")
        inputs["payload_mass"] = np.full(meas.count, float(mass))
        inputs["payload_com"] = np.tile(np.asarray(com, dtype=float), (meas.count, 1))
    for name in model.required_inputs(structure):
        if name in inputs:
            continue
        if name == "direction":
            if "sequence" not in inputs:
                raise MeasurementFileError(
                    f"model {model.name!r} needs the direction from which each joint reached "
                    f"its reading: missing columns dir1..dir{n} (or a 'sequence' column, or "
                    "'# sequence: true' when the rows are in the order they were taken)",
                    column_name="dir1", **where)
            inputs[name] = directions_from_sequence(meas.q, np.argsort(inputs["sequence"]))
        elif name == "temperature":
            raise MeasurementFileError(f"model {model.name!r} needs the temperature of each "
                                       "reading: missing column temperature[degC]",
                                       column_name="temperature", **where)
        elif name == "torque":
            if torques is None:
                why = f" ({torques_missing})" if torques_missing else ""
                raise ReadingInputError(
                    f"needs joint torques for the readings of {meas.source}: give columns "
                    f"tau1..tau{n}, or a robot with a URDF (its inertias give the torques of "
                    f"gravity and the payload){why}", model=model.name, input="torque")
            inputs[name] = np.asarray(torques(meas.q, inputs.get("payload_mass"),
                                              inputs.get("payload_com")), dtype=float)
    return replace(meas, inputs=inputs)
