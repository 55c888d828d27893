"""Base and tool transforms shared by the built-in conventions.

Where a convention's source gives no base or tool transform, the convention carries a
six-parameter one at each end (the seed: the reference frame must not depend on the robot's
geometry, and the tool frame is wherever the user put it). Both are a translation followed by a
rotation vector (axis times angle, ``|angle| <= pi``)::

    B = [rotation_from_vector(rx, ry, rz), (x, y, z); 0 0 0 1]

The rotation vector is continuous everywhere except at a half turn, where the axis sign flips.
"""

from __future__ import annotations

import numpy as np

from kinmodels.kinematics.screw import pose_from_vector, vector_from_pose
from kinmodels.model import Parameter

POSE_FIELDS = (("x", "m"), ("y", "m"), ("z", "m"), ("rx", "rad"), ("ry", "rad"), ("rz", "rad"))


def pose_parameters(prefix: str, joint: int | None = None, role: str | None = None,
                    fields=POSE_FIELDS) -> tuple[Parameter, ...]:
    """Six parameters ``{prefix}_x ... {prefix}_rz`` (role ``prefix`` unless given, field names
    ``fields``); the three rotation-vector entries share the rotation group
    ``{prefix}_rotation``, so the harness compares them as one rotation."""
    return tuple(Parameter(f"{prefix}_{f}", unit, joint, role or prefix,
                           f"{prefix}_rotation" if unit == "rad" else None)
                 for f, unit in fields)


def pose_from_params(p6: np.ndarray) -> np.ndarray:
    """``(6,) -> (4, 4)``; complex-step safe."""
    return pose_from_vector(p6)


def params_from_pose(t: np.ndarray) -> np.ndarray:
    """``(4, 4) -> (6,)``, the inverse of :func:`pose_from_params`."""
    return vector_from_pose(t)
