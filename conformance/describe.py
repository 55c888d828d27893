"""A chain's geometry in words, for counterexamples: which consecutive axes are parallel,
intersecting or perpendicular (measured, not as drawn), and, for short chains, the axes; the
tool's orientation and a model's parameters as JSON-ready values for failing measurements."""

from __future__ import annotations

import numpy as np

from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.screw import vector_from_rotation

#: Relations closer than this (rad, or fraction of L) are called exact.
EXACT = 1e-9
#: Up to this angle (rad) or distance (fraction of L) a relation is called "nearly".
NEAR = 1e-2


def line_distance(p1, u1, p2, u2) -> float:
    """Distance between the lines ``(p1, u1)`` and ``(p2, u2)`` (unit directions): along the
    common normal, or from ``p2`` to the first line when they are parallel."""
    n = np.cross(u1, u2)
    nn = np.linalg.norm(n)
    if nn < 1e-12:
        w = p2 - p1
        return float(np.linalg.norm(w - np.dot(w, u1) * u1))
    return float(abs(np.dot(p2 - p1, n)) / nn)


def pair_relations(chain: Chain) -> list[str]:
    """Phrases such as ``"joints 2 and 3 nearly parallel (3.2e-07 rad)"``."""
    return [phrase for _, phrase in relations(chain)]


def relations(chain: Chain) -> list[tuple[int, str]]:
    """``(i, phrase)`` for each special relation of joints ``i`` and ``i + 1`` (0-based ``i``)."""
    out, length = [], chain.characteristic_length()
    for i in range(chain.n - 1):
        a, b = chain.joints[i], chain.joints[i + 1]
        cos = abs(float(np.dot(a.axis, b.axis)))
        angle = float(np.arctan2(np.linalg.norm(np.cross(a.axis, b.axis)), cos))
        pair = f"joints {i + 1} and {i + 2}"
        lines = a.kind == b.kind == "R"
        dist = line_distance(a.point, a.axis, b.point, b.axis) / length if lines else None
        if angle < EXACT:
            rel = "coincident" if dist is not None and dist < EXACT else "parallel"
            out.append((i, f"{pair} {rel}"))
        elif angle < NEAR:
            out.append((i, f"{pair} nearly parallel ({angle:.2g} rad)"))
        elif abs(np.pi / 2 - angle) < EXACT:
            out.append((i, f"{pair} perpendicular"))
        if dist is not None and angle >= EXACT:
            if dist < EXACT:
                out.append((i, f"{pair} intersecting"))
            elif dist < NEAR:
                out.append((i, f"{pair} nearly intersecting ({dist:.2g} L apart)"))
    return out


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"


def describe_chain(chain: Chain, max_listed: int = 3) -> str:
    """Measured relations, plus the axes and points of chains of at most ``max_listed`` joints."""
    parts = pair_relations(chain)
    if chain.n <= max_listed:
        for i, j in enumerate(chain.joints, 1):
            parts.append(f"axis {i} {_vec(j.axis)}" + (f" through {_vec(j.point)}"
                                                       if j.kind == "R" else ""))
        parts.append(f"tool at {_vec(chain.tool[:3, 3])}")
    return "; ".join(parts) if parts else "no special relation between consecutive axes"


def tool_orientation(chain: Chain) -> dict:
    """The tool's orientation at zero readings, JSON-ready: its rotation matrix, rotation
    vector (rad) and URDF roll-pitch-yaw (rad, ``R = Rz(yaw) Ry(pitch) Rx(roll)``)."""
    rot = np.asarray(chain.tool, dtype=float)[:3, :3]
    cos_pitch = float(np.hypot(rot[0, 0], rot[1, 0]))
    pitch = float(np.arctan2(-rot[2, 0], cos_pitch))
    if cos_pitch > 1e-12:
        roll, yaw = float(np.arctan2(rot[2, 1], rot[2, 2])), float(np.arctan2(rot[1, 0], rot[0, 0]))
    else:  # pitch +-pi/2: only roll -+ yaw is defined; roll set to zero
        roll, yaw = 0.0, float(np.arctan2(-rot[0, 1], rot[1, 1]))
    return {"rotation": rot.tolist(), "rotation_vector_rad": vector_from_rotation(rot).tolist(),
            "rpy_rad": [roll, pitch, yaw]}


def named_values(names, values) -> dict:
    """``{name: value}`` of a parameter vector, JSON-ready (floats)."""
    return {str(n): float(np.real(v)) for n, v in zip(names, values)}


def tool_gimbal_clearance(chain: Chain) -> float:
    """The smallest angle (rad) between the tool's x axis and the line of the last joint axis
    or of the base z axis. Roll-pitch-yaw angles of the tool, relative to any frame whose z
    axis is one of these (the last joint's frame of a link model, or the base frame), are
    singular (pitch +-pi/2) exactly when that angle is 0."""
    x = np.asarray(chain.tool, dtype=float)[:3, 0]
    out = np.pi / 2
    for z in (chain.joints[-1].axis, np.array([0.0, 0.0, 1.0])):
        cos = min(1.0, abs(float(x @ z)))
        out = min(out, float(np.arctan2(np.sqrt(max(0.0, 1.0 - cos * cos)), cos)))
    return out
