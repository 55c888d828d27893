"""A canonical chain written as a URDF whose joint origins carry the chain's geometry.

Each joint ``i`` of the chain gets a link frame ``F_i`` (at zero readings, in the base frame)
whose z axis is the joint axis ``u_i`` and whose origin is the axis point ``r_i`` (for a
prismatic joint, which has a direction and no line, the origin of the previous frame). The
URDF joint ``i`` then has ``<axis xyz="0 0 1"/>`` and the origin ``F_{i-1}^-1 F_i``
(``F_0`` = the base frame), and a fixed joint carries the tool pose ``F_n^-1 T0``. With
``exp(xi_i q) F_i = F_i Rot_z(q)`` (a rotation about or translation along the frame's own z),
the URDF's forward kinematics is the chain's ``exp(xi_1 q_1) ... exp(xi_n q_n) T0``.

The rotation of ``F_i`` about its own z axis is free; it is chosen so that the origin's
roll-pitch-yaw has zero pitch, far from the pitch = +-pi/2 singularity of the rpy angles, so
the angles written round-trip the rotation to a few units in the last place. The tool's
rotation is not free: when its pitch is near +-pi/2 it is written as two fixed joints, a pure
pitch and the rest (of zero pitch).

Numbers are written with Python's shortest round-trip representation (``repr``), so the file
holds the chain's values exactly as doubles. Pure numpy and ElementTree; nothing here needs
Pinocchio (the tests load the file back with it).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping

import numpy as np

from kinmodels.errors import ArgumentTypeError, ChainError
from kinmodels.io.chain_io import write_atomic
from kinmodels.kinematics.chain import Chain

#: Below this cosine of the tool's pitch the tool rotation is split into two fixed joints.
#: The rpy angles of a rotation lose about ``eps / cos(pitch)`` rad; at 1e-3 that is 2e-13 rad,
#: under 1e-12 m on a 1 m tool, four orders inside the 1e-9 m round-trip requirement.
GIMBAL_COSINE = 1e-3

#: Effort (N or N m) and velocity (rad/s or m/s) written in each ``<limit>`` when the joint
#: states none (a :class:`~kinmodels.io.joint_limits.LimitedJoint` may): URDF requires the
#: attributes; kinematics ignores them.
DEFAULT_EFFORT = 0.0
DEFAULT_VELOCITY = 0.0


def _num(x: float) -> str:
    x = float(x)
    return "0" if x == 0 else repr(x)


def _triple(v) -> str:
    return " ".join(_num(x) for x in v)


def rpy_from_rotation(rot: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation ``(3, 3)``: ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
    At pitch = +-pi/2 (where only roll -+ yaw is defined) roll is set to zero."""
    r = np.asarray(rot, dtype=float)
    cos_pitch = math.hypot(r[0, 0], r[1, 0])
    pitch = math.atan2(-r[2, 0], cos_pitch)
    if cos_pitch > 1e-12:
        return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])
    return 0.0, pitch, math.atan2(-r[0, 1], r[1, 1])


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)``, the rotation of a URDF ``rpy`` triple."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _frame_about(z: np.ndarray, parent_rot: np.ndarray) -> np.ndarray:
    """A rotation ``(3, 3)`` with third column ``z`` whose rotation relative to ``parent_rot``
    has zero rpy pitch: its first column is perpendicular to the parent's z axis (the relative
    rotation's entry [2, 0] is zero)."""
    pz = parent_rot[:, 2]
    x = np.cross(pz, z)  # perpendicular to both z and the parent's z
    if np.linalg.norm(x) < 1e-6:  # z along the parent's z: keep the parent's x
        x = parent_rot[:, 0] - np.dot(parent_rot[:, 0], z) * z
    x = x / np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def link_frames(chain: Chain) -> np.ndarray:
    """The frames ``F_1 ... F_n`` ``(n, 4, 4)`` of the URDF's moving links at zero readings,
    in the base frame: z along the joint axis, origin at the axis point (see the module)."""
    frames = np.empty((chain.n, 4, 4))
    prev = np.eye(4)
    for i, joint in enumerate(chain.joints):
        f = np.eye(4)
        f[:3, :3] = _frame_about(joint.axis, prev[:3, :3])
        f[:3, 3] = joint.point if joint.kind == "R" else prev[:3, 3]
        frames[i] = prev = f
    return frames


def _relative(parent: np.ndarray, child: np.ndarray) -> np.ndarray:
    rot = parent[:3, :3].T @ child[:3, :3]
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = parent[:3, :3].T @ (child[:3, 3] - parent[:3, 3])
    return out


def _origin(el: ET.Element, xyz, rpy) -> None:
    ET.SubElement(el, "origin", xyz=_triple(xyz), rpy=_triple(rpy))


def _limits_table(names: list[str], limits) -> list[tuple[float, float] | None]:
    """Per joint ``(lower, upper)`` or None, from a mapping joint name -> pair or an ``(n, 2)``
    array (rows of NaN mean no limit)."""
    if limits is None:
        return [None] * len(names)
    if isinstance(limits, Mapping):
        unknown = sorted(set(limits) - set(names))
        if unknown:
            raise ChainError(f"joint limits for unknown joint(s) {unknown}; the joints are "
                             f"{names}")
        rows = [limits.get(name) for name in names]
    else:
        arr = np.asarray(limits, dtype=float)
        if arr.shape != (len(names), 2):
            raise ChainError(f"joint limits: expected shape ({len(names)}, 2), got {arr.shape}")
        rows = [None if np.all(np.isnan(r)) else r for r in arr]
    out = []
    for name, row in zip(names, rows):
        if row is None:
            out.append(None)
            continue
        lo, hi = (float(v) for v in row)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ChainError(f"joint {name!r}: limits ({lo}, {hi}) are not finite with "
                             "lower <= upper")
        out.append((lo, hi))
    return out


def urdf_from_chain(chain: Chain, *, name: str, joint_names=None, limits=None,
                    base_link: str = "base_link", tool_link: str = "tool") -> str:
    """The URDF text of ``chain`` (see the module for the frames).

    ``joint_names``: names of the moving joints (default: the chain's). ``limits``: joint
    limits (rad or length unit) as a mapping joint name -> ``(lower, upper)`` or an ``(n, 2)``
    array (default: the ``lower``/``upper`` attributes of joints that have them); a revolute
    joint without limits is written ``continuous`` (Pinocchio then gives it the two
    configuration entries ``(cos q, sin q)``), a prismatic one without limits gets
    ``(-L, L)``, L the chain's characteristic length. The tool frame is the link ``tool_link``
    on a fixed joint; links are ``base_link``, ``link1`` ... ``linkN``.
    Raises :class:`~kinmodels.errors.ChainError` for bad names or limits.
    """
    if not isinstance(chain, Chain):
        raise ArgumentTypeError(f"urdf_from_chain expects a Chain, got {type(chain).__name__}")
    names = list(chain.names if joint_names is None else joint_names)
    if len(names) != chain.n or len(set(names)) != chain.n:
        raise ChainError(f"joint_names: expected {chain.n} distinct names, got {names}")
    links = [base_link] + [f"link{i + 1}" for i in range(chain.n)]
    extra = {tool_link, f"{tool_link}_pitch", f"{tool_link}_joint", f"{tool_link}_pitch_joint"}
    clash = sorted((set(links) | extra) & set(names))
    if len(set(links) | {tool_link}) != chain.n + 2 or clash:
        raise ChainError(f"link names {links + [tool_link]} must be distinct and differ from "
                         f"the joint names (clash: {clash})")
    if limits is None:  # the joints' own limits, where a joint carries them
        limits = [(getattr(j, "lower", None), getattr(j, "upper", None)) for j in chain.joints]
        limits = np.array([(np.nan, np.nan) if None in pair else pair for pair in limits],
                          dtype=float)
    table = _limits_table(names, limits)
    length = chain.characteristic_length()

    robot = ET.Element("robot", name=name)
    ET.SubElement(robot, "link", name=base_link)
    frames = link_frames(chain)
    prev = np.eye(4)
    unrated = 0  # limited joints whose effort or velocity no source states
    for i, joint in enumerate(chain.joints):
        lim = table[i]
        if joint.kind == "R":
            kind = "revolute" if lim is not None else "continuous"
        else:
            kind = "prismatic"
            lim = lim if lim is not None else (-length, length)
        ET.SubElement(robot, "link", name=links[i + 1])
        el = ET.SubElement(robot, "joint", name=names[i], type=kind)
        rel = _relative(prev, frames[i])
        _origin(el, rel[:3, 3], rpy_from_rotation(rel[:3, :3]))
        ET.SubElement(el, "parent", link=links[i])
        ET.SubElement(el, "child", link=links[i + 1])
        ET.SubElement(el, "axis", xyz="0 0 1")
        if lim is not None:
            effort, velocity = getattr(joint, "effort", None), getattr(joint, "velocity", None)
            unrated += effort is None or velocity is None
            ET.SubElement(el, "limit", lower=_num(lim[0]), upper=_num(lim[1]),
                          effort=_num(DEFAULT_EFFORT if effort is None else effort),
                          velocity=_num(DEFAULT_VELOCITY if velocity is None else velocity))
        prev = frames[i]
    if unrated:  # URDF requires the attributes; a planner or controller reads them as limits
        # a count, not the names: a name may hold "--", which ends an XML comment
        robot.insert(0, ET.Comment(
            f" effort and velocity of {unrated} of the {chain.n} joints: not stated by the "
            f"source, written {_num(DEFAULT_EFFORT)}; set the robot's ratings before a "
            "planner or controller uses this file "))

    tool = _relative(prev, np.asarray(chain.tool))
    parent = links[-1]
    roll, pitch, yaw = rpy_from_rotation(tool[:3, :3])
    if math.cos(pitch) < GIMBAL_COSINE:
        # a pure pitch first (written exactly), then the rest, whose pitch is then zero
        beta = math.atan2(-tool[2, 0], tool[0, 0])
        mid = f"{tool_link}_pitch"
        ET.SubElement(robot, "link", name=mid)
        el = ET.SubElement(robot, "joint", name=f"{tool_link}_pitch_joint", type="fixed")
        _origin(el, tool[:3, 3], (0.0, beta, 0.0))
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=mid)
        rest = rotation_from_rpy(0.0, beta, 0.0).T @ tool[:3, :3]
        xyz, (roll, pitch, yaw), parent = np.zeros(3), rpy_from_rotation(rest), mid
    else:
        xyz = tool[:3, 3]
    ET.SubElement(robot, "link", name=tool_link)
    el = ET.SubElement(robot, "joint", name=f"{tool_link}_joint", type="fixed")
    _origin(el, xyz, (roll, pitch, yaw))
    ET.SubElement(el, "parent", link=parent)
    ET.SubElement(el, "child", link=tool_link)

    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def urdf_joint_limits(path: str | os.PathLike, joint_names) -> np.ndarray:
    """Joint limits ``(n, 2)`` (lower, upper) of the named joints as a URDF states them in
    ``<limit lower= upper=>``; a row of NaN for a joint without both (a continuous joint).
    Raises :class:`~kinmodels.errors.URDFError` for an unreadable file or a missing joint."""
    from kinmodels.errors import URDFError

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise URDFError(f"{path}: cannot read joint limits: {exc}") from None
    found = {el.get("name"): el for el in root.iter("joint") if el.get("type")}
    out = np.full((len(joint_names), 2), np.nan)
    for i, name in enumerate(joint_names):
        el = found.get(name)
        if el is None:
            raise URDFError(f"{path}: no joint {name!r}")
        lim = el.find("limit")
        if el.get("type") in ("revolute", "prismatic") and lim is not None \
                and lim.get("lower") is not None and lim.get("upper") is not None:
            out[i] = float(lim.get("lower")), float(lim.get("upper"))
    return out


def write_urdf(chain: Chain, path: str | os.PathLike, *, name: str | None = None,
               **options) -> None:
    """Write :func:`urdf_from_chain` to ``path`` atomically (``name`` defaults to the file's
    stem); ``options`` as for :func:`urdf_from_chain`."""
    from pathlib import Path

    robot_name = name if name is not None else Path(path).stem
    write_atomic(path, urdf_from_chain(chain, name=robot_name, **options))
