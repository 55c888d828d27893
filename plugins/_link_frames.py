"""Helpers shared by the stone, mooring, poe, cpc and sheth_uicker conventions.

* :func:`place_frames` puts one frame on each joint axis of a canonical chain by one continuous
  rule (used by the S-model and the Sheth-Uicker extraction):

  - the origin of frame ``F_1`` is the point of axis 1 closest to the base origin; of ``F_i``
    the foot of the perpendicular from the origin of ``F_{i-1}`` onto axis ``i``. A prismatic
    axis has no line in the canonical chain: its frame keeps the previous origin (the base
    origin for joint 1), i.e. the prismatic line is taken through that point;
  - ``z_i`` is the joint axis ``u_i`` (its sign as in the chain);
  - ``x_i`` is the previous ``x`` (the base x for ``F_1``) projected onto the plane normal to
    ``z_i``; when that projection is shorter than :data:`PROJECTION_FLOOR` the previous ``y``
    is projected instead (the two cannot both vanish).

  The rule is defined for every chain (parallel, intersecting and coincident axes included)
  and is continuous except where a projection switches from ``x`` to ``y``.
* :func:`chain_from_frames` builds the canonical chain of joint frames and a tool pose.
* :func:`check_finite` and :func:`unit_or_error` for plugin-specific parameter checks.
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ParameterError
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.kinematics.geometry import dot3, norm3
from kinmodels.kinematics.geometry import frame as make_frame
from kinmodels.kinematics.screw import inverse_transform

#: Below this length (dimensionless, of a projected unit vector) a projection is degenerate.
PROJECTION_FLOOR = 1e-6


def _project(v, z):
    w = v - dot3(v, z) * z
    return w, norm3(w)


def foot_on_line(point, line_point, line_dir) -> np.ndarray:
    """Foot of the perpendicular from ``point`` onto the line (``line_dir`` unit)."""
    point, line_point, line_dir = (np.asarray(x, dtype=float) for x in
                                   (point, line_point, line_dir))
    return line_point + dot3(point - line_point, line_dir) * line_dir


def next_x(z, prev_frame) -> np.ndarray:
    """The x axis the placement rule gives a frame of axis ``z`` after ``prev_frame``."""
    for col in (0, 1):
        w, n = _project(prev_frame[:3, col], z)
        if n > PROJECTION_FLOOR:
            return w / n
    raise AssertionError("unreachable: x and y of a frame cannot both be parallel to z")


def place_frames(chain: Chain) -> np.ndarray:
    """Frames ``(n, 4, 4)`` on the joint axes by the rule of the module docstring."""
    frames = []
    prev = np.eye(4)
    for j in chain.joints:
        z = j.axis
        origin = prev[:3, 3] if j.kind == "P" else foot_on_line(prev[:3, 3], j.point, z)
        f = make_frame(origin, z, next_x(z, prev))
        frames.append(f)
        prev = f
    return np.array(frames)


def relative_constants(frames: np.ndarray, tool: np.ndarray) -> list[np.ndarray]:
    """``[F_1, F_1^-1 F_2, ..., F_{n-1}^-1 F_n, F_n^-1 T0]``: the constant transforms of a
    serial-link product whose joint frames at zero are ``frames``."""
    consts = [frames[0]]
    for a, b in zip(frames[:-1], frames[1:]):
        consts.append(inverse_transform(a) @ b)
    consts.append(inverse_transform(frames[-1]) @ tool)
    return consts


def chain_from_frames(kinds: str, frames, tool, signs=None) -> Chain:
    """Canonical chain whose joint ``i`` moves about/along ``signs[i] * z`` of ``frames[i]``."""
    signs = [1.0] * len(kinds) if signs is None else signs
    joints = tuple(Joint(k, s * np.real(f[:3, 2]), np.real(f[:3, 3]), f"j{i + 1}")
                   for i, (k, f, s) in enumerate(zip(kinds, frames, signs)))
    return Chain(joints, np.real(tool))


def unit_or_error(v, model: str, parameter: str, floor: float = 1e-9):
    """``v / |v|`` (complex-step safe); ParameterError naming ``parameter`` if ``|v| < floor``."""
    n2 = np.sum(v * v)
    if abs(np.real(n2)) < floor**2:
        raise ParameterError(f"direction vector has length {abs(np.sqrt(n2)):.3g} "
                             f"(below {floor:g}); it must be non-zero", model=model,
                             parameter=parameter)
    return v / np.sqrt(n2)
