"""The robot catalogue: named robots whose canonical chains are loaded lazily.

Most come from the URDFs of example-robot-data (read by
:func:`kinmodels.io.pinocchio_bridge.chain_from_urdf`); the PUMA 560 comes from its standard DH
table (:func:`kinmodels.kinematics.dh_table.screw_from_dh`). This module is also the plugin
registering them (entry point ``robots = "kinmodels.robots"`` of the ``kinmodels`` group).

Each URDF robot is the serial path from the URDF root to a tip frame chosen to end the *arm*:
the flange (or the URDF's rigid end-effector frame), never a moving gripper jaw. The summary
of each robot states its joint count and tip frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from kinmodels.boundary import call_plugin
from kinmodels.errors import CalibrationError, RobotContractError
from kinmodels.hookspecs import hookimpl
from kinmodels.io.robot_data import robots_directory
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.dh_table import dh_link_transform, screw_from_dh

@dataclass(frozen=True)
class Robot:
    """A catalogue robot: ``name``, a one-line ``summary``, its ``source`` (file or reference)
    and a ``loader`` returning its :class:`Chain`, called once, on first use of
    :meth:`chain`."""

    name: str
    summary: str
    source: str
    loader: Callable[[], Chain] = field(repr=False, compare=False)
    #: Forward kinematics computed from the robot's own source (its URDF, its DH table),
    #: independently of the canonical chain: readings ``(n,)``/``(N, n)`` to poses. Optional.
    reference: Callable | None = field(default=None, repr=False, compare=False)
    #: What ``reference`` computes, in words (``"Pinocchio on the URDF"``).
    reference_label: str = "its source"
    #: The joint limits its source states: a function returning ``(n, 2)`` (lower, upper; rad
    #: or m), a row of NaN for a joint without limits (a continuous joint). Optional.
    limits_loader: Callable[[], np.ndarray] | None = field(default=None, repr=False,
                                                            compare=False)
    #: Where the limits come from, in words (``"the URDF ur10_robot.urdf"``).
    limits_source: str = "none stated"
    #: The URDF the robot is read from (a relative path is in example-robot-data's robots
    #: folder: :meth:`urdf_path`) and the frame that ends its chain, for a robot read from
    #: one (its inertias give joint torques: :meth:`torque_function`); else ``None``.
    urdf: str | Path | None = None
    tip: str | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        """Refuse, when a plugin builds it, a field of the wrong type (found otherwise only
        when a command first uses the robot, as a traceback)."""
        text, call, opt_call = (lambda v: isinstance(v, str)), callable, (
            lambda v: v is None or callable(v))
        rules = [("name", lambda v: isinstance(v, str) and v != "", "a non-empty string"),
                 *((f, text, "a string") for f in ("summary", "source", "reference_label",
                                                   "limits_source")),
                 ("loader", call, "callable"), ("reference", opt_call, "callable or None"),
                 ("limits_loader", opt_call, "callable or None"),
                 ("urdf", lambda v: v is None or isinstance(v, (str, Path)), "a path or None"),
                 ("tip", lambda v: v is None or isinstance(v, str), "a frame name or None")]
        for label, ok, words in rules:
            if not ok(getattr(self, label)):
                raise RobotContractError(f"{label} must be {words}, got "
                                         f"{getattr(self, label)!r:.60}", robot=str(self.name),
                                         method="Robot")
        if (self.urdf is None) != (self.tip is None):
            raise RobotContractError("urdf and tip go together: a URDF needs the frame that "
                                     "ends the chain", robot=self.name, method="Robot")

    def joint_limits(self) -> np.ndarray:
        """Limits ``(n, 2)`` (lower, upper; rad or m) of the chain's joints, in the chain's
        joint order, as the robot's source states them; a row of NaN for a joint without
        limits (a continuous joint, or a robot whose source states none). A copy: callers
        may fill the NaN rows. Raises :class:`ModelContractError` for a loader returning
        the wrong shape or ``lower > upper``."""
        if "limits" not in self._cache:
            n = self.chain().n
            if self.limits_loader is None:
                limits = np.full((n, 2), np.nan)
            else:
                limits = call_plugin(self.name, "joint_limits",
                                     lambda: np.array(self.limits_loader(), dtype=float),
                                     robot=True)
                stated = ~np.isnan(limits).any(axis=1) if limits.shape == (n, 2) else None
                if stated is None or np.any(np.isinf(limits)) or np.any(
                        limits[stated, 0] > limits[stated, 1]):
                    raise RobotContractError(f"joint limits must be ({n}, 2), finite (NaN where "
                                             f"none), lower <= upper, got {limits.tolist()}",
                                             robot=self.name, method="joint_limits")
            self._cache["limits"] = limits
        return self._cache["limits"].copy()

    def reference_poses(self, q) -> np.ndarray:
        """:attr:`reference` at readings ``q`` ``(n,)`` or ``(N, n)``: poses ``(4, 4)`` or
        ``(N, 4, 4)``, checked (finite, that shape); :class:`RobotContractError` otherwise,
        and for a robot without a reference."""
        if self.reference is None:
            raise RobotContractError("states no reference forward kinematics", robot=self.name,
                                     method="reference")
        q = np.asarray(q, dtype=float)
        out = call_plugin(self.name, "reference",
                          lambda: np.asarray(self.reference(q), dtype=float), robot=True)
        expected = (4, 4) if q.ndim == 1 else (len(q), 4, 4)
        if out.shape != expected:
            raise RobotContractError(f"expected poses of shape {expected}, got shape "
                                     f"{out.shape}", robot=self.name, method="reference")
        if not np.all(np.isfinite(out)):
            raise RobotContractError("returned non-finite poses", robot=self.name,
                                     method="reference")
        return out

    def urdf_path(self) -> Path | None:
        """The absolute path of :attr:`urdf`, ``None`` for a robot not read from a URDF."""
        if self.urdf is None:
            return None
        path = Path(self.urdf)
        return path if path.is_absolute() else robots_directory() / path

    def torque_function(self):
        """For a robot read from a URDF, the function ``torques(q (N, n), payload_mass (N,),
        payload_com (N, 3)) -> (N, n)`` of
        :func:`kinmodels.io.pinocchio_bridge.urdf_joint_torques` on its URDF and tip frame;
        ``None`` for a robot without a URDF (no inertias to compute gravity from)."""
        if self.urdf is None:
            return None
        from kinmodels.io.pinocchio_bridge import urdf_joint_torques  # Pinocchio when needed

        urdf, tip, names = self.urdf_path(), self.tip, self.chain().names

        def torques(q, payload_mass=None, payload_com=None):
            return urdf_joint_torques(urdf, tip, names, q, payload_mass, payload_com)

        return torques

    def chain(self) -> Chain:
        """The robot's canonical chain (loaded on the first call, then cached; chains are
        immutable, so every caller may share it)."""
        if "chain" not in self._cache:
            chain = call_plugin(self.name, "chain", self.loader, robot=True)
            if not isinstance(chain, Chain):
                raise RobotContractError(f"loader returned {type(chain).__name__}, not a Chain",
                                         robot=self.name, method="chain")
            self._cache["chain"] = chain
        return self._cache["chain"]


def _urdf_robot(name: str, relpath: str, tip: str, summary: str) -> Robot:
    def load() -> Chain:
        from kinmodels.io.pinocchio_bridge import chain_from_urdf  # Pinocchio only when needed

        return chain_from_urdf(robots_directory() / relpath, tip)

    def reference(q):
        from kinmodels.io.pinocchio_bridge import urdf_forward

        return urdf_forward(robots_directory() / relpath, tip, BY_NAME[name].chain().names, q)

    def limits():
        from kinmodels.io.urdf_out import urdf_joint_limits

        return urdf_joint_limits(robots_directory() / relpath, BY_NAME[name].chain().names)

    return Robot(name, summary, f"example-robot-data: {relpath} (tip frame {tip})", load,
                 reference, "Pinocchio on the URDF", limits, f"the URDF {relpath}",
                 urdf=relpath, tip=tip)


# Standard DH table of the Unimation PUMA 560: rows (theta_offset, d, a, alpha, kind), metres
# and radians. Values of Corke's Robotics Toolbox model (mdl_puma560): P. I. Corke, "A robotics
# toolbox for MATLAB", IEEE Robotics & Automation Magazine 3(1), 1996; from the consensus of
# P. Corke and B. Armstrong-Helouvry, "A search for consensus among model parameters reported
# for the PUMA 560 robot", ICRA 1994, after B. Armstrong, O. Khatib and J. Burdick, "The
# explicit dynamic model and inertial parameters of the PUMA 560 arm", ICRA 1986.
# (d3 = 0.15005 m is the toolbox's value since 8/95; d1 = 0.67183 m, the shoulder height above
# the floor mount, as robotics-toolbox-python's DH.Puma560.) No base or tool transform.
PUMA560_DH = (
    (0.0, 0.67183, 0.0, np.pi / 2, "R"),
    (0.0, 0.0, 0.4318, 0.0, "R"),
    (0.0, 0.15005, 0.0203, -np.pi / 2, "R"),
    (0.0, 0.4318, 0.0, np.pi / 2, "R"),
    (0.0, 0.0, 0.0, -np.pi / 2, "R"),
    (0.0, 0.0, 0.0, 0.0, "R"),
)


# Joint limits of the PUMA 560 (deg), the qlim of Corke's toolbox model (mdl_puma560, same
# reference as the table above).
PUMA560_LIMITS_DEG = ((-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100),
                      (-266, 266))


def _puma560() -> Chain:
    return screw_from_dh(PUMA560_DH)


def _puma560_reference(q):
    """The PUMA's pose as the explicit product of its DH link transforms."""
    qq = np.atleast_2d(q)
    out = np.empty((qq.shape[0], 4, 4))
    for k, row in enumerate(qq):
        t = np.eye(4)
        for (theta, d, a, alpha, _), qi in zip(PUMA560_DH, row):
            t = t @ dh_link_transform(theta + qi, d, a, alpha)
        out[k] = t
    return out[0] if np.ndim(q) == 1 else out


#: The built-in catalogue: (name, joint count, tip frame) in each summary.
BUILTIN_ROBOTS: tuple[Robot, ...] = (
    _urdf_robot(
        "ur5", "ur_description/urdf/ur5_robot.urdf", "tool0",
        "Universal Robots UR5: 6 revolute joints, base_link to tool0 (the tool flange)"),
    _urdf_robot(
        "ur10", "ur_description/urdf/ur10_robot.urdf", "tool0",
        "Universal Robots UR10: 6 revolute joints, base_link to tool0 (the tool flange)"),
    _urdf_robot(
        "panda", "panda_description/urdf/panda.urdf", "panda_link8",
        "Franka Emika Panda arm: 7 revolute joints, panda_link0 to panda_link8 (the flange; "
        "the hand and its two prismatic fingers are left out)"),
    _urdf_robot(
        "z1", "z1_description/urdf/z1.urdf", "link06",
        "Unitree Z1 arm: 6 revolute joints, link00 to link06 (the flange; the gripper and its "
        "jaw joint jointGripper are left out)"),
    _urdf_robot(
        "so100", "so_arm_description/urdf/so100.urdf", "gripper",
        "SO-100 arm: 5 revolute joints, base to the link 'gripper' moved by wrist_roll (the "
        "jaw joint, also named 'gripper', is left out)"),
    _urdf_robot(
        "kinova", "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector",
        "Kinova Jaco2 j2s6s200: 6 revolute joints (1, 4 and 6 continuous), base to "
        "j2s6s200_end_effector (the URDF's end-effector frame; the fingers are fixed)"),
    Robot(
        "puma560",
        "Unimation PUMA 560: 6 revolute joints, standard DH table (Corke's toolbox values), "
        "no tool offset",
        "standard DH: Corke, 'A robotics toolbox for MATLAB', IEEE RAM 1996; Armstrong, "
        "Khatib & Burdick, ICRA 1986",
        _puma560, _puma560_reference, "the DH table's product of link transforms",
        lambda: np.radians(PUMA560_LIMITS_DEG), "Corke's toolbox (qlim of mdl_puma560)"),
)

BY_NAME = {robot.name: robot for robot in BUILTIN_ROBOTS}


@hookimpl
def register_robots(register):
    """Register the built-in catalogue."""
    for robot in BUILTIN_ROBOTS:
        register(robot)


# ------------------------------------------------------------------ the nominal robot
@dataclass(frozen=True, eq=False)
class NominalRobot:
    """The nominal robot of a calibration, a simulation or a plan, as :func:`resolve_nominal`
    finds it.

    ``chain``: its canonical :class:`Chain`. ``joint_limits`` ``(n, 2)`` (lower, upper; rad or
    m) as its source states them, a row of NaN for a joint without (a continuous joint, a
    source that states none); ``limits_source`` names that source in words. ``torques``: the
    holding torques of gravity and a payload, ``torques(q (N, n), payload_mass (N,) or None,
    payload_com (N, 3) or None) -> (N, n)``, or ``None`` where the source has no inertias, with
    the reason in ``torques_missing``. ``label``: the robot in messages (its name, the file).
    """

    chain: Chain
    joint_limits: np.ndarray
    limits_source: str
    torques: Callable | None = field(default=None, repr=False)
    torques_missing: str | None = None
    label: str = ""


def _joint_attribute_limits(chain: Chain) -> np.ndarray:
    """The limits ``(n, 2)`` a chain's joints carry as ``lower``/``upper``, NaN without."""
    own = [(getattr(j, "lower", None), getattr(j, "upper", None)) for j in chain.joints]
    return np.array([(np.nan, np.nan) if None in pair else pair for pair in own], float)


def resolve_nominal(robot: Robot | None = None, *, chain: Chain | str | Path | None = None,
                    urdf: str | Path | None = None, tip: str | None = None,
                    base: str | None = None) -> NominalRobot:
    """The nominal robot of exactly one of: a catalogue ``robot`` (a :class:`Robot`, such as
    ``registry.robot("ur10")``); a ``chain`` (a :class:`Chain` or a chain file's path); a
    ``urdf`` with the ``tip`` frame ending the chain and optionally the ``base`` frame starting
    it (default the URDF's root; a frame off the tip's path, such as a head camera's, walks
    the joints between them backwards).

    Its joint limits are those the source states (:meth:`Robot.joint_limits`, the URDF's, the
    chain's joints' own); its torques come from a URDF's inertias (:meth:`Robot.torque_function`,
    :func:`kinmodels.io.pinocchio_bridge.urdf_joint_torques`) along the chain from the root,
    so a chain from another ``base`` has none. Raises
    :class:`~kinmodels.errors.CalibrationError` for another combination of arguments, and the
    loaders' errors (:class:`~kinmodels.errors.ChainFileError`,
    :class:`~kinmodels.errors.URDFError`) for a file that is not a robot."""
    if sum(x is not None for x in (robot, chain, urdf)) != 1:
        raise CalibrationError("the nominal robot is exactly one of a catalogue robot, a chain "
                               "(or chain file) or a URDF with its tip frame")
    if (tip is not None or base is not None) and urdf is None:
        raise CalibrationError("tip and base name frames of a URDF: give the URDF too")
    if robot is not None:
        torques = robot.torque_function()
        return NominalRobot(robot.chain(), robot.joint_limits(), robot.limits_source, torques,
                            None if torques is not None else
                            f"robot {robot.name!r} is not read from a URDF (no inertias)",
                            robot.name)
    if chain is not None:
        from kinmodels.io.chain_io import load_chain

        loaded = chain if isinstance(chain, Chain) else load_chain(chain)
        return NominalRobot(loaded, _joint_attribute_limits(loaded), "the chain's joints",
                            None, "a chain has no inertias",
                            "" if isinstance(chain, Chain) else str(chain))
    if tip is None:
        raise CalibrationError(f"the URDF {str(urdf)!r} needs the tip frame ending the chain")
    from kinmodels.io.pinocchio_bridge import chain_from_urdf
    from kinmodels.io.urdf_out import urdf_joint_limits

    loaded = chain_from_urdf(urdf, tip, base_frame=base)
    limits = urdf_joint_limits(urdf, loaded.names)
    if base is not None:
        return NominalRobot(loaded, limits, f"the URDF {urdf}", None,
                            "joint torques come from the chain from the URDF's root, and this "
                            f"one starts at {base!r}", str(urdf))
    from kinmodels.io.pinocchio_bridge import urdf_joint_torques

    names = loaded.names

    def torques(q, payload_mass=None, payload_com=None):
        return urdf_joint_torques(urdf, tip, names, q, payload_mass, payload_com)

    return NominalRobot(loaded, limits, f"the URDF {urdf}", torques, None, str(urdf))


def stated_limits(chain: Chain, robot: Robot | None = None, urdf: str | Path | None = None
                  ) -> tuple[np.ndarray, str]:
    """Limits ``(n, 2)`` of ``chain``'s joints as its source states them (the ``urdf``, a
    catalogue ``robot``'s :meth:`Robot.joint_limits`, else the chain's joints' own), a row of
    NaN where it states none; and that source in words."""
    if urdf is not None:
        from kinmodels.io.urdf_out import urdf_joint_limits

        return urdf_joint_limits(urdf, chain.names), f"the URDF {urdf}"
    if robot is not None:
        limits = robot.joint_limits()
        if limits.shape == (chain.n, 2):
            return limits, robot.limits_source
    return _joint_attribute_limits(chain), "the chain's joints"
