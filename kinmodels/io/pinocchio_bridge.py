"""Bridge between canonical chains and Pinocchio: a reference forward kinematics and URDF import.

* :func:`model_from_chain` builds a :class:`pinocchio.Model` whose forward kinematics equals
  the canonical chain's (:func:`kinmodels.kinematics.chain.forward_kinematics`);
  :func:`pinocchio_forward` evaluates it (or any Pinocchio model and frame) with Pinocchio's own
  algorithms. This is the independent reference the harness checks conventions against; it loops
  over configurations and is not meant to be fast.
* :func:`chain_from_urdf` reads a URDF through :func:`pinocchio.buildModelFromUrdf` and
  extracts the serial path from the root (or a chosen base frame) to a tip frame as a
  canonical chain.

Conventions as in :mod:`kinmodels.kinematics.screw`: twists ``(v, w)``, linear part first (as
Pinocchio's ``Motion``), transforms ``(4, 4)``, lengths in the unit of the chain or URDF
(metres), angles in radians.
"""

from __future__ import annotations

import contextlib
import difflib
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from kinmodels.errors import ArgumentTypeError, ParameterError, URDFError
from kinmodels.io.urdf_xml import check_urdf_file, scan_urdf_xml
from kinmodels.kinematics.chain import Chain, Joint, check_joint_readings

#: Name of the operational frame that :func:`model_from_chain` puts at the tool pose ``T0``.
TOOL_FRAME = "tool"

#: Allowed deviation (dimensionless) of a joint's axis from unit length, and of its twist from
#: a pure rotation (pitch times |w|, relative to the URDF's length scale) when reading a URDF.
#: Pinocchio normalises URDF axes, so real deviations are at rounding level (~1e-16).
URDF_TWIST_TOLERANCE = 1e-9

#: Pinocchio joint models accepted on the serial path, by ``shortname()``: kind and nq.
#: Continuous (unbounded) revolute joints have nq = 2, the configuration (cos q, sin q).
SUPPORTED_JOINTS = {
    "JointModelRX": ("R", 1),
    "JointModelRY": ("R", 1),
    "JointModelRZ": ("R", 1),
    "JointModelRevoluteUnaligned": ("R", 1),
    "JointModelRUBX": ("R", 2),
    "JointModelRUBY": ("R", 2),
    "JointModelRUBZ": ("R", 2),
    "JointModelRevoluteUnboundedUnaligned": ("R", 2),
    "JointModelPX": ("P", 1),
    "JointModelPY": ("P", 1),
    "JointModelPZ": ("P", 1),
    "JointModelPrismaticUnaligned": ("P", 1),
}

#: URDF joint types urdfdom (the parser under Pinocchio) knows; others make the file unreadable.
URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")

#: Preference among frames sharing a name (a URDF link and joint may share one, as the
#: SO-100's ``gripper``): a link (BODY) first, then operational, fixed-joint and joint frames.
_FRAME_PREFERENCE = (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.FIXED_JOINT,
                     pin.FrameType.JOINT, pin.FrameType.SENSOR)


# --------------------------------------------------------------------------- chain -> model
def model_from_chain(chain: Chain) -> tuple[pin.Model, int]:
    """A Pinocchio model of ``chain`` and the id of its tool frame.

    Joint i is a ``JointModelRevoluteUnaligned`` (``"R"``) or ``JointModelPrismaticUnaligned``
    (``"P"``) named as in the chain, with the chain's axis ``u_i``. Its joint frame is placed,
    at zero readings, at the axis point ``r_i`` (the base origin for a prismatic joint) with
    the base orientation, so the joint placement relative to its parent is the translation
    ``r_i - r_{i-1}``. Then, by induction, ``oM_i(q) = exp(xi_1 q_1) ... exp(xi_i q_i) M_i``,
    and the tool frame ``tool`` (an ``OP_FRAME`` on the last joint at ``M_n^-1 T0``) sits at
    ``T(q)``. The configuration vector equals the chain's joint readings (nq = nv = n).
    """
    if not isinstance(chain, Chain):
        raise ArgumentTypeError(f"model_from_chain expects a Chain, got "
                                f"{type(chain).__name__}")
    model = pin.Model()
    model.name = "kinmodels_chain"
    parent, prev = 0, np.zeros(3)
    for j in chain.joints:
        axis = np.array(j.axis, dtype=float)
        jmodel = (pin.JointModelRevoluteUnaligned(axis) if j.kind == "R"
                  else pin.JointModelPrismaticUnaligned(axis))
        placement = pin.SE3(np.eye(3), np.array(j.point - prev, dtype=float))
        parent = model.addJoint(parent, jmodel, placement, j.name)
        prev = np.array(j.point, dtype=float)
    to_tool = np.array(chain.tool, dtype=float)
    to_tool[:3, 3] -= prev
    frame_id = model.addFrame(
        pin.Frame(TOOL_FRAME, parent, pin.SE3(to_tool), pin.FrameType.OP_FRAME))
    return model, frame_id


def pinocchio_forward(target, q) -> np.ndarray:
    """Reference forward kinematics by Pinocchio: ``pin.forwardKinematics`` and
    ``pin.updateFramePlacements``, one configuration at a time.

    ``target``: a :class:`Chain` (converted by :func:`model_from_chain`; ``q`` are its joint
    readings) or a pair ``(model, frame_id)`` (``q`` is then Pinocchio's configuration, of
    size ``model.nq``). ``q``: ``(nq,)`` or ``(N, nq)``. Returns the frame placement in the
    world frame, ``(4, 4)`` or ``(N, 4, 4)``.
    """
    if isinstance(target, Chain):
        model, frame_id = model_from_chain(target)
    else:
        try:
            model, frame_id = target
        except (TypeError, ValueError):
            raise ArgumentTypeError("pinocchio_forward expects a Chain or a (model, frame_id) "
                                    f"pair, got {type(target).__name__}") from None
        frame_id = int(frame_id)
        if not 0 <= frame_id < model.nframes:
            raise ParameterError(f"{frame_id} is out of range (the model has {model.nframes} "
                                 "frames)", parameter="frame_id")
    qq, single = check_joint_readings(q, model.nq, "configuration")
    data = model.createData()
    out = np.empty((qq.shape[0], 4, 4))
    for k, qk in enumerate(np.asarray(qq, dtype=float)):
        pin.forwardKinematics(model, data, qk)
        pin.updateFramePlacements(model, data)
        out[k] = data.oMf[frame_id].homogeneous
    return out[0] if single else out


# --------------------------------------------------------------------------- URDF -> chain
@contextlib.contextmanager
def _captured_stderr():
    """Capture what C++ code writes to file descriptor 2; yields a list filled on exit."""
    out: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.append(tmp.read().decode("utf-8", "replace"))


def _build_urdf_model(path: Path, xml_joints: dict[str, dict]) -> pin.Model:
    try:
        return pin.buildModelFromUrdf(str(path))
    except Exception as first:  # noqa: BLE001 -- Pinocchio raises ValueError/RuntimeError
        reason = str(first)
    unknown = {n: j["type"] for n, j in xml_joints.items() if j["type"] not in URDF_JOINT_TYPES}
    if unknown:
        listing = ", ".join(f"joint {n!r} of type {t!r}" for n, t in sorted(unknown.items()))
        raise URDFError(
            f"{path}: {listing}: unsupported joint type (a serial chain takes revolute, "
            f"continuous and prismatic joints; the URDF parser rejects the file)")
    # Parse again with the C++ error stream captured, only to say why in the message.
    captured: list[str] = []
    try:
        with _captured_stderr() as captured:
            pin.buildModelFromUrdf(str(path))
    except Exception:  # noqa: BLE001 -- expected: the same failure, now with its diagnostics
        pass
    details = " ".join(
        line.strip() for line in "".join(captured).splitlines()
        if line.strip() and not line.strip().startswith("at line"))
    raise URDFError(f"{path}: cannot parse URDF: {details or reason}")


def _find_frame(model: pin.Model, name: str, path: Path, what: str) -> int:
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        names = sorted({f.name for f in model.frames})
        close = difflib.get_close_matches(name, names, n=5, cutoff=0.4)
        hint = f"; close matches: {', '.join(map(repr, close))}" if close else ""
        raise URDFError(f"{path}: unknown {what} {name!r}{hint} "
                        f"(the file has {len(names)} frames: {', '.join(names)})")
    order = {t: k for k, t in enumerate(_FRAME_PREFERENCE)}
    return min(matches, key=lambda i: (order.get(model.frames[i].type, len(order)), i))


def serial_path(model: pin.Model, tip_frame_id: int, base_frame_id: int = 0
                ) -> list[tuple[int, int]]:
    """The joints moving the tip frame relative to the base frame, from the base to the tip:
    ``(joint id, sense)`` with sense ``+1`` for a joint walked in its own direction (from its
    parent to its child link) and ``-1`` for one walked against it.

    The path climbs from the base frame to the last link it shares with the tip's path to the
    root (their common ancestor), against each joint's direction, then descends to the tip: a
    head camera seeing the hand walks the neck's joints backwards, then down the arm. A base
    frame on the tip's own path from the root (the usual case) gives every joint sense +1.
    ``model.frames[0]`` is the universe.
    """
    def to_root(j):
        out = []
        while j > 0:
            out.append(j)
            j = model.parents[j]
        return out

    tip_up = to_root(model.frames[tip_frame_id].parentJoint)
    base_up = to_root(model.frames[base_frame_id].parentJoint)
    common = set(tip_up) & set(base_up)
    climb = [(j, -1) for j in base_up if j not in common]
    return climb + [(j, 1) for j in reversed(tip_up) if j not in common]


def readings_to_configuration(model: pin.Model, joint_names, readings) -> np.ndarray:
    """Pinocchio configuration(s) for chain joint readings: joints ``joint_names`` (1-dof or
    continuous) take ``readings``, every other joint its neutral value.

    ``readings``: ``(n,)`` or ``(N, n)`` with ``n = len(joint_names)``. A continuous joint's
    reading ``t`` becomes ``(cos t, sin t)``. Returns ``(nq,)`` or ``(N, nq)``.
    """
    names = list(joint_names)
    qq, single = check_joint_readings(readings, len(names))
    out = np.tile(pin.neutral(model), (qq.shape[0], 1))
    for k, name in enumerate(names):
        if not model.existJointName(name):
            raise URDFError(f"model has no joint {name!r}")
        jm = model.joints[model.getJointId(name)]
        if jm.nq == 1:
            out[:, jm.idx_q] = qq[:, k]
        elif jm.nq == 2 and jm.nv == 1:
            out[:, jm.idx_q] = np.cos(qq[:, k])
            out[:, jm.idx_q + 1] = np.sin(qq[:, k])
        else:
            raise URDFError(f"joint {name!r} ({jm.shortname()}) is not a one-dof joint")
    return out[0] if single else out


def chain_from_urdf(path, tip_frame: str, *, base_frame: str | None = None) -> Chain:
    """The serial chain from the URDF's root (or ``base_frame``) to ``tip_frame``.

    The model is built by :func:`pinocchio.buildModelFromUrdf` (fixed root: the root link is
    the universe; fixed joints are folded into frames). The chain holds the joints on the path
    from the base to the tip frame, root first, named as in the URDF; its axes, points and
    tool pose are those of the Pinocchio model at zero readings (the neutral configuration;
    a continuous joint's zero is ``(cos, sin) = (1, 0)``), expressed in the base frame. Its
    joint reading of a continuous joint is the angle ``atan2(q[1], q[0])``. Joints off the
    path (grippers, other branches) are ignored, as are joints above both the base and the
    tip. A ``base_frame`` off the tip's path from the root (a head camera seeing the arm's
    hand, :func:`serial_path`) walks the joints between it and the common ancestor against
    their direction: each is in the chain with its axis reversed (the same reading moves the
    tip the other way), in the order met from the base.

    ``tip_frame``/``base_frame`` name Pinocchio frames: URDF links, joints and fixed joints.
    When a link and a joint share the name, the link is taken.

    Raises :class:`~kinmodels.errors.URDFError` naming the file: unreadable or malformed file;
    unknown frame (with close names); a joint on the path that is not revolute, continuous or
    prismatic (floating, planar, mimic, helical, spherical, ...), named; no moving joint
    between base and tip.
    """
    path = Path(path)
    check_urdf_file(path)
    xml_joints = scan_urdf_xml(path)
    model = _build_urdf_model(path, xml_joints)
    tip_id = _find_frame(model, tip_frame, path, "tip frame")
    base_id = 0 if base_frame is None else _find_frame(model, base_frame, path, "base frame")
    walk = serial_path(model, tip_id, base_id)
    joint_ids = [j for j, _ in walk]
    kinds = []
    for jid in joint_ids:
        name = model.names[jid]
        jm = model.joints[jid]
        info = xml_joints.get(name, {})
        if info.get("mimic"):
            raise URDFError(f"{path}: joint {name!r} on the path to {tip_frame!r} is a mimic "
                            "joint; a serial chain takes independent joints only")
        kind = SUPPORTED_JOINTS.get(jm.shortname())
        if kind is None or (jm.nq, jm.nv) != (kind[1], 1):
            urdf_type = info.get("type", "?")
            raise URDFError(
                f"{path}: joint {name!r} on the path to {tip_frame!r} is of type {urdf_type!r} "
                f"(Pinocchio {jm.shortname()}); a serial chain takes revolute, continuous and "
                "prismatic joints only")
        kinds.append(kind[0])
    if not joint_ids:
        start = "the root" if base_frame is None else f"frame {base_frame!r}"
        raise URDFError(f"{path}: no moving joint between {start} and frame {tip_frame!r}")

    data = model.createData()
    q0 = pin.neutral(model)
    # WORLD: columns are spatial twists. Pinocchio hands a 6 x 1 Jacobian back as a 1-D
    # vector, so a model with one degree of freedom needs the column axis restored.
    jac = np.asarray(pin.computeJointJacobians(model, data, q0)).reshape(6, model.nv)
    pin.updateFramePlacements(model, data)
    base = data.oMf[base_id] if base_frame is not None else pin.SE3.Identity()
    scale = max(1.0, float(np.max(np.abs([data.oMi[j].translation for j in joint_ids]))))
    joints = []
    for (jid, sense), kind in zip(walk, kinds):
        name = model.names[jid]
        col = jac[:, model.joints[jid].idx_v]
        xi = sense * base.actInv(pin.Motion(col[:3], col[3:])).vector
        v, w = xi[:3], xi[3:]
        if kind == "R":
            nw = float(np.linalg.norm(w))
            pitch = abs(float(np.dot(v, w)))
            if abs(nw - 1) > URDF_TWIST_TOLERANCE or pitch > URDF_TWIST_TOLERANCE * scale:
                raise URDFError(f"{path}: joint {name!r}: twist {xi.tolist()} is not a unit "
                                "rotation")
            joints.append(Joint("R", w / nw, np.cross(w, v) / nw**2, name))
        else:
            nv = float(np.linalg.norm(v))
            if abs(nv - 1) > URDF_TWIST_TOLERANCE or np.linalg.norm(w) > URDF_TWIST_TOLERANCE:
                raise URDFError(f"{path}: joint {name!r}: twist {xi.tolist()} is not a unit "
                                "translation")
            joints.append(Joint("P", v / nv, np.zeros(3), name))
    tool = (base.inverse() * data.oMf[tip_id]).homogeneous
    return Chain(tuple(joints), tool)


def urdf_forward(path, tip_frame: str, joint_names, q) -> np.ndarray:
    """Pose of ``tip_frame`` of the URDF's own Pinocchio model (``buildModelFromUrdf``), the
    joints ``joint_names`` at readings ``q`` ``(n,)`` or ``(N, n)`` and every other joint at
    neutral: a reference independent of any canonical chain. Returns ``(4, 4)`` or
    ``(N, 4, 4)``."""
    path = Path(path)
    model = _build_urdf_model(path, scan_urdf_xml(path))
    frame_id = _find_frame(model, tip_frame, path, "tip frame")
    configs = readings_to_configuration(model, joint_names, q)
    poses = pinocchio_forward((model, frame_id), np.atleast_2d(configs))
    return poses[0] if np.ndim(q) == 1 else poses


#: Standard gravity (m/s^2), along -z of the robot's base frame (the URDF's world, the arm
#: mounted upright).
GRAVITY = 9.81


def urdf_joint_torques(urdf_path, tip_frame: str, joint_names, q, payload_mass=None,
                       payload_com=None) -> np.ndarray:
    """Holding torques ``(N, n)`` (N m; N for a prismatic joint) of the joints
    ``joint_names`` of a URDF at readings ``q`` ``(N, n)``: the generalised gravity of the
    URDF's inertias plus a payload of mass ``payload_mass`` (kg; scalar or ``(N,)``; default
    none) whose centre of mass is ``payload_com`` (m; ``(3,)`` or ``(N, 3)``) in
    ``tip_frame``. Joints of the URDF off the chain stay at their neutral value."""
    path = Path(urdf_path)
    check_urdf_file(path)
    model = _build_urdf_model(path, scan_urdf_xml(path))
    frame = _find_frame(model, tip_frame, path, "tip frame")
    names = list(joint_names)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    count = len(q)
    mass = np.broadcast_to(np.zeros(count) if payload_mass is None
                           else np.asarray(payload_mass, dtype=float), (count,))
    com = np.broadcast_to(np.zeros(3) if payload_com is None
                          else np.asarray(payload_com, dtype=float), (count, 3))
    configs = readings_to_configuration(model, names, q)
    columns = [model.joints[model.getJointId(name)].idx_v for name in names]
    data = model.createData()
    out = np.empty((count, len(names)))
    for r in range(count):
        tau = pin.computeGeneralizedGravity(model, data, configs[r]).copy()
        if mass[r] != 0:
            pin.computeJointJacobians(model, data, configs[r])
            pin.updateFramePlacements(model, data)
            jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            arm = data.oMf[frame].rotation @ com[r]
            # velocity of the centre of mass: v_frame + w x arm = J_v - [arm]x J_w
            point = jac[:3] - np.cross(arm[:, None], jac[3:], axis=0)
            tau += point.T @ np.array([0.0, 0.0, mass[r] * GRAVITY])
        out[r] = tau[columns]
    return out
