"""A URDF's kinematic tree as numbers: joint origins and axes, the path from the root link to
a tip, the frames at zero readings, the ``<limit>`` ratings; and the rpy angles that write a
rotation back to round-off (:func:`exact_rpy`). Pure numpy and ElementTree."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from kinmodels.errors import URDFError
from kinmodels.io.urdf_out import rotation_from_rpy, rpy_from_rotation

#: Gauss-Newton steps refining the rpy angles of a rotation (each squares the error; two
#: reach round-off from the closed form even at a pitch of pi/2 - 1e-8).
RPY_STEPS = 4
#: A rotation error (rad) that is round-off: a few units in the last place of unit entries.
RPY_ROUNDOFF = 1e-15


def number_text(x: float) -> str:
    x = float(x)
    return "0" if x == 0 else repr(x)


def number_triple(v) -> str:
    return " ".join(number_text(x) for x in v)


def parse_triple(text: str | None, default, what: str) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        out = np.array([float(t) for t in text.split()])
    except ValueError:
        raise URDFError(f"{what}: {text!r} is not three numbers") from None
    if out.shape != (3,) or not np.all(np.isfinite(out)):
        raise URDFError(f"{what}: {text!r} is not three finite numbers")
    return out


def rigid_transform(rot: np.ndarray, xyz) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = xyz
    return out


def origin_of(joint: ET.Element) -> np.ndarray:
    """The joint's ``<origin>`` as a transform ``(4, 4)`` (identity where absent)."""
    el = joint.find("origin")
    name = joint.get("name")
    if el is None:
        return np.eye(4)
    xyz = parse_triple(el.get("xyz"), (0, 0, 0), f"joint {name!r} origin xyz")
    rpy = parse_triple(el.get("rpy"), (0, 0, 0), f"joint {name!r} origin rpy")
    return rigid_transform(rotation_from_rpy(*rpy), xyz)


def axis_of(joint: ET.Element) -> np.ndarray:
    el = joint.find("axis")
    name = joint.get("name")
    axis = parse_triple(None if el is None else el.get("xyz"), (1, 0, 0), f"joint {name!r} axis")
    norm = float(np.linalg.norm(axis))
    if norm == 0:
        raise URDFError(f"joint {name!r}: axis is zero")
    return axis / norm


def _rotvec_small(rot: np.ndarray) -> np.ndarray:
    """The rotation vector of a rotation near the identity (its skew part)."""
    return 0.5 * np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])


def _refined(rot: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, float]:
    """Gauss-Newton from ``angles`` on the world-frame error of ``R(rpy)`` against ``rot``;
    the best angles met and their error (rad)."""
    best, best_err = angles.copy(), math.inf
    for _ in range(RPY_STEPS + 1):
        err = _rotvec_small(rot @ rotation_from_rpy(*angles).T)
        size = float(np.linalg.norm(err))
        if size < best_err:
            best, best_err = angles.copy(), size
        if size == 0:
            break
        _, pitch, yaw = angles
        cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
        jac = np.column_stack([[cy * cp, sy * cp, -sp], [-sy, cy, 0.0], [0.0, 0.0, 1.0]])
        angles = angles + np.linalg.lstsq(jac, err, rcond=None)[0]
    return best, best_err


def exact_rpy(rot: np.ndarray, near=None) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation ``(3, 3)`` that reproduce it to round-off, also
    near pitch = +-pi/2 where the closed form (:func:`rpy_from_rotation`) loses
    ``eps / cos(pitch)``: a few Gauss-Newton steps on the world-frame rotation error, the
    angles' rates as columns (least squares, so the near-singular direction takes the smallest
    step). ``near`` ``(3,)``: angles to start from instead (the nominal ones), so that a
    rotation near the nominal one near the singularity keeps angles near the nominal ones
    rather than the closed form's (which there are two large, nearly cancelling angles); used
    when it reaches round-off (:data:`RPY_ROUNDOFF`)."""
    rot = np.asarray(rot, dtype=float)
    if near is not None:
        angles, err = _refined(rot, np.array(near, dtype=float))
        if err <= RPY_ROUNDOFF:
            return tuple(float(a) for a in angles)
    angles, _ = _refined(rot, np.array(rpy_from_rotation(rot)))
    return tuple(float(a) for a in angles)


def kinematic_joints(root: ET.Element) -> list[ET.Element]:
    # <transmission><joint name=...> and the like have no type: not kinematic joints
    return [el for el in root.findall("joint") if el.get("type") is not None]


def path_to_tip(root: ET.Element, tip: str, source: str = "<urdf>"
                ) -> tuple[list[ET.Element], str]:
    """The joints ``<joint>`` from the root link to the link ``tip`` (or to the child of the
    joint named ``tip``), root first, fixed ones included; and the tip link's name."""
    joints = kinematic_joints(root)
    links = {el.get("name") for el in root.findall("link")}
    by_child = {}
    for el in joints:
        child, parent = el.find("child"), el.find("parent")
        if child is None or parent is None:
            raise URDFError(f"{source}: joint {el.get('name')!r} lacks <parent> or <child>")
        by_child[child.get("link")] = el
    if tip not in links:
        named = [el for el in joints if el.get("name") == tip]
        if not named:
            raise URDFError(f"{source}: no link or joint {tip!r}")
        tip = named[0].find("child").get("link")
    path, link = [], tip
    while link in by_child:
        if len(path) > len(joints):
            raise URDFError(f"{source}: the joints above {tip!r} form a loop")
        path.append(by_child[link])
        link = by_child[link].find("parent").get("link")
    return path[::-1], tip


def link_and_joint_names(path) -> set[str]:
    """The names of the links and joints of the URDF at ``path``
    (:class:`~kinmodels.errors.URDFError` for a file that is not XML)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise URDFError(f"{path}: cannot read: {exc}") from None
    return {el.get("name") for el in root.findall("link")} | {
        el.get("name") for el in kinematic_joints(root)}


def urdf_ratings(text: str, names) -> list[dict]:
    """Per joint of ``names`` the ``effort`` and ``velocity`` its ``<limit>`` states in the
    URDF ``text``, and ``continuous: True`` for a continuous joint (an empty mapping for a
    joint without any, or not in the file)."""
    found = {el.get("name"): el for el in kinematic_joints(ET.fromstring(text))}
    out = []
    for name in names:
        el = found.get(name)
        lim = None if el is None else el.find("limit")
        attrs = {} if lim is None else lim.attrib
        rating = {k: float(attrs[k]) for k in ("effort", "velocity") if k in attrs}
        if el is not None and el.get("type") == "continuous":
            rating["continuous"] = True
        out.append(rating)
    return out


def urdf_zero_frames(text: str, tip: str) -> tuple[list[tuple[str, np.ndarray, np.ndarray]],
                                                   np.ndarray]:
    """Of a URDF at zero readings, in its root frame: each moving joint on the path to ``tip``
    as ``(type, axis (3,), origin (3,))`` of its line, and the tip's pose ``(4, 4)``."""
    root = ET.fromstring(text)
    path, _ = path_to_tip(root, tip)
    frame, lines = np.eye(4), []
    for el in path:
        frame = frame @ origin_of(el)
        if el.get("type") != "fixed":
            lines.append((el.get("type"), frame[:3, :3] @ axis_of(el), frame[:3, 3].copy()))
    return lines, frame
