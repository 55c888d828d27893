"""The canonical chain: the one form every convention maps to (the seed's eqs. 3-6).

A chain holds, for each joint, its kind (``"R"`` or ``"P"``), a unit axis ``u`` and, for a
revolute joint, the point ``r`` of its line closest to the base origin; plus the tool pose
``T0`` at zero joint readings. Everything is in the base frame, at the zero position.

Forward kinematics is the product of exponentials of the joint twists, applied to ``T0``::

    T(q) = exp(xi_1 q_1) exp(xi_2 q_2) ... exp(xi_n q_n) T0

Each factor is the seed's screw matrix (eq. 4) of one joint with its axis as it lies at the
zero position; the seed's eq. 6 lists the same displacements in the order they act on the
tool (the distal joint first), so its ``S_1`` is our last factor.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from kinmodels.errors import ChainError, ShapeError
from kinmodels.kinematics.geometry import cross_last
from kinmodels.kinematics.screw import adjoint, pose_error, twist_of_line
from kinmodels.kinematics.structure import check_structure

#: Allowed deviation of an axis from unit length (dimensionless) at construction.
UNIT_TOLERANCE = 1e-9
#: Allowed deviation of the tool rotation from orthonormality (dimensionless).
ORTHONORMAL_TOLERANCE = 1e-9
#: Default tolerance of :func:`same_robot`, relative to the characteristic length (and in rad).
SAME_ROBOT_TOLERANCE = 1e-9
#: What counts as round-off in the normalisations above (a few units in the last place).
_ROUNDOFF = 8 * np.finfo(float).eps


#: Longest joint name accepted: far above any robot description's (ROS names run to a few
#: dozen characters), low enough that a name is never a file's worth of text in a message.
MAX_NAME_LENGTH = 256


def check_joint_name(name) -> str:
    """``name`` if it can name a joint in every file and library kinmodels hands it to (chain
    files, URDF, Pinocchio's C++ strings, terminal messages); else :class:`ChainError`.

    A name is a non-empty ``str`` of at most :data:`MAX_NAME_LENGTH` characters, encodable as
    UTF-8 (no lone surrogate, which ``json`` reads from ``"\\ud800"``), without control
    characters (which XML 1.0 cannot hold and a terminal would act on).
    """
    if not isinstance(name, str) or not name:
        raise ChainError(f"joint name must be a non-empty string, got {name!r}")
    if len(name) > MAX_NAME_LENGTH:
        raise ChainError(f"joint name {name[:40]!r}... is {len(name)} characters long "
                         f"(at most {MAX_NAME_LENGTH})")
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise ChainError(f"joint name {name!r} is not valid Unicode text (a lone surrogate)"
                         ) from None
    bad = next((c for c in name if ord(c) < 32 or 127 <= ord(c) < 160), None)
    if bad is not None:
        raise ChainError(f"joint name {name!r} holds the control character "
                         f"U+{ord(bad):04X}")
    return name


def check_unit_vector(v, what: str) -> np.ndarray:
    """Return ``v`` as a float ``(3,)`` array if finite and of unit length; raise otherwise."""
    arr = np.asarray(v, dtype=float)
    if arr.shape != (3,):
        raise ChainError(f"{what}: expected 3 components, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ChainError(f"{what}: non-finite component in {arr.tolist()}")
    norm = float(np.linalg.norm(arr))
    if abs(norm - 1) > UNIT_TOLERANCE:
        raise ChainError(f"{what}: length {norm!r} is not 1 (tolerance {UNIT_TOLERANCE:g})")
    # re-normalise only what is off by more than round-off, so that normalising is idempotent
    # and a chain written to a file and read back is bit-for-bit the same
    return arr if abs(norm - 1) <= _ROUNDOFF else arr / norm


def check_transform(t, what: str) -> np.ndarray:
    """Return ``t`` as a ``(4, 4)`` rigid transform, re-orthonormalised within tolerance."""
    arr = np.asarray(t, dtype=float)
    if arr.shape != (4, 4):
        raise ChainError(f"{what}: expected a 4x4 transform, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ChainError(f"{what}: non-finite entry")
    if not np.allclose(arr[3], [0, 0, 0, 1], atol=ORTHONORMAL_TOLERANCE, rtol=0):
        raise ChainError(f"{what}: last row is {arr[3].tolist()}, not [0, 0, 0, 1]")
    rot = arr[:3, :3]
    dev = float(np.max(np.abs(rot.T @ rot - np.eye(3))))
    if dev > ORTHONORMAL_TOLERANCE:
        raise ChainError(f"{what}: rotation block is not orthonormal (largest entry of "
                         f"R^T R - I is {dev:.3g}, tolerance {ORTHONORMAL_TOLERANCE:g})")
    if np.linalg.det(rot) < 0:
        raise ChainError(f"{what}: rotation block has determinant -1: a reflection (a "
                         "left-handed frame, or one axis negated), not a rotation")
    out = np.eye(4)
    out[:3, 3] = arr[:3, 3]
    if dev <= _ROUNDOFF:
        out[:3, :3] = rot
    else:
        u, _, vt = np.linalg.svd(rot)
        out[:3, :3] = u @ vt
    return out


@dataclass(frozen=True, eq=False)
class Joint:
    """One joint of a canonical chain, at the zero position, in the base frame.

    ``axis``: unit direction ``(3,)``. ``point``: for ``"R"`` the point of the axis line closest
    to the base origin; for ``"P"`` always zero (a prismatic joint has a direction, no line).
    """

    kind: str
    axis: np.ndarray
    point: np.ndarray
    name: str

    def __post_init__(self):
        check_joint_name(self.name)
        if self.kind not in ("R", "P"):
            raise ChainError(f"joint {self.name!r}: kind must be 'R' or 'P', not {self.kind!r}")
        u = check_unit_vector(self.axis, f"joint {self.name!r} axis")
        p = np.asarray(self.point, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ChainError(f"joint {self.name!r} point: expected 3 finite numbers, got {p!r}")
        if self.kind == "P":
            p = np.zeros(3)
        else:
            with np.errstate(over="ignore"):  # |p| past ~1e154: an infinite bound, p kept
                off_line = abs(np.dot(p, u)) > _ROUNDOFF * max(1.0, float(np.linalg.norm(p)))
            if off_line:
                p = p - np.dot(p, u) * u
        u.setflags(write=False)
        p.setflags(write=False)
        object.__setattr__(self, "axis", u)
        object.__setattr__(self, "point", p)

    @property
    def twist(self) -> np.ndarray:
        """Unit twist ``(v, w)`` of the joint, shape ``(6,)``."""
        return twist_of_line(self.kind, self.axis, self.point)


@dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain in canonical screw form. Immutable; validated on construction."""

    joints: tuple[Joint, ...]
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self):
        joints = tuple(self.joints)
        if not joints:
            raise ChainError("a chain needs at least one joint")
        for j in joints:
            if not isinstance(j, Joint):
                raise ChainError(f"chain joints must be Joint objects, got {type(j).__name__}")
        seen: set[str] = set()  # a set, so that the check is linear in the joints
        dup = sorted({j.name for j in joints if j.name in seen or seen.add(j.name)})
        if dup:
            raise ChainError(f"joint names must be unique; repeated: {dup}")
        tool = check_transform(self.tool, "tool pose T0")
        tool.setflags(write=False)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "tool", tool)

    @classmethod
    def from_arrays(cls, structure, axes, points=None, tool=None, names=None) -> "Chain":
        """Build a chain from a structure string, ``(n, 3)`` axes and ``(n, 3)`` points."""
        check_structure(structure)
        axes = np.asarray(axes, dtype=float)
        n = len(structure)
        points = np.zeros((n, 3)) if points is None else np.asarray(points, dtype=float)
        if axes.shape != (n, 3) or points.shape != (n, 3):
            raise ShapeError(
                f"structure {structure!r} has {n} joints: axes and points must be ({n}, 3), "
                f"got {axes.shape} and {points.shape}"
            )
        names = names or [f"j{i + 1}" for i in range(n)]
        joints = tuple(Joint(k, a, p, nm) for k, a, p, nm in zip(structure, axes, points, names))
        return cls(joints, np.eye(4) if tool is None else tool)

    @property
    def structure(self) -> str:
        """The joint kinds as a string, such as ``"RRPRRR"``."""
        return "".join(j.kind for j in self.joints)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def axes(self) -> np.ndarray:
        """Unit axes, ``(n, 3)``."""
        return np.array([j.axis for j in self.joints])

    @property
    def points(self) -> np.ndarray:
        """Normalised axis points, ``(n, 3)`` (zero rows for prismatic joints)."""
        return np.array([j.point for j in self.joints])

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def twists(self) -> np.ndarray:
        """Joint twists ``(v, w)`` at the zero position, shape ``(n, 6)``."""
        return self._twists.copy()

    @functools.cached_property
    def _twists(self) -> np.ndarray:
        """:meth:`twists`, computed once: the chain is immutable, and Jacobians ask for them
        at every evaluation."""
        out = np.array([j.twist for j in self.joints])
        out.setflags(write=False)
        return out

    @functools.cached_property
    def _revolute_constants(self) -> tuple:
        """Per joint, what :func:`_accumulate` multiplies the running product by: ``None`` for
        a prismatic joint; for a revolute one ``(K r, K^2 r, [K, K^2]^T)`` with ``K = hat(u)``,
        constants of the chain computed once instead of at every evaluation."""
        out = []
        for j in self.joints:
            if j.kind == "P":
                out.append(None)
                continue
            u, r = j.axis, j.point
            k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
            out.append((k @ r, k @ (k @ r), np.concatenate([k, k @ k], axis=1).T))
        return tuple(out)

    def characteristic_length(self) -> float:
        """A length scale L of the chain: the largest distance among the axis points and the
        tool origin (and the base origin), or 1 if the chain is smaller than 1e-12."""
        pts = np.vstack([np.zeros(3), self.points, self.tool[:3, 3]])
        with np.errstate(over="ignore"):
            span = float(np.max(np.linalg.norm(pts[:, None] - pts[None], axis=-1)))
        if not np.isfinite(span):  # squares overflowed (coordinates past ~1e154): rescale
            scale = float(np.max(np.abs(pts)))
            unit = pts / scale
            span = scale * float(np.max(np.linalg.norm(unit[:, None] - unit[None], axis=-1)))
        return span if span > 1e-12 else 1.0

    @functools.cached_property
    def _line_constants(self):
        """``(consts (n + 1, 4, 4), signs (n,))`` of
        :func:`kinmodels.kinematics.serial.line_constants`."""
        from kinmodels.kinematics.serial import line_constants

        return line_constants(self.axes, self.points, self.tool)

    def with_tool(self, tool) -> "Chain":
        return Chain(self.joints, tool)

    def __eq__(self, other):  # exact equality; use same_robot for tolerances
        if not isinstance(other, Chain):
            return NotImplemented
        return (
            self.structure == other.structure
            and self.names == other.names
            and np.array_equal(self.axes, other.axes)
            and np.array_equal(self.points, other.points)
            and np.array_equal(self.tool, other.tool)
        )

    __hash__ = None


def check_joint_readings(q, n: int, what: str = "joint readings") -> tuple[np.ndarray, bool]:
    """Validate joint readings ``(n,)`` or ``(N, n)``; return them as ``(N, n)`` and whether a
    single configuration was given."""
    arr = np.asarray(q)
    if arr.dtype.kind not in "fiuc":
        raise ShapeError(f"{what}: expected numbers, got dtype {arr.dtype}")
    single = arr.ndim == 1
    if arr.ndim not in (1, 2) or arr.shape[-1] != n:
        raise ShapeError(f"{what}: expected shape ({n},) or (N, {n}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"{what}: non-finite value")
    return (arr[None] if single else arr), single


def _accumulate(chain: Chain, qq: np.ndarray, frames: list | None = None):
    """Running product ``exp(xi_1 q_1) ... exp(xi_n q_n)`` over a batch, as a rotation
    ``(3, 3, N)`` and a translation ``(3, N)``. Configurations come last, so that each step is
    a few elementwise operations on contiguous length-N arrays: no Python loop over N and no
    stack of small-matrix products. Appends, if asked, the product *before* each joint (as
    copies) to ``frames``.

    A revolute factor is ``[Rot, (I - Rot) r]`` with ``Rot = I + sin q K + (1 - cos q) K^2``
    (the seed's eq. 5, ``K = hat(u)``), so ``Rot_acc Rot = Rot_acc + sin q (Rot_acc K) +
    (1 - cos q) (Rot_acc K^2)`` and ``(I - Rot) r = -(sin q K r + (1 - cos q) K^2 r)``; a
    prismatic factor is ``[I, u q]``.
    """
    nconf = qq.shape[0]
    rot = np.zeros((3, 3, nconf), dtype=np.result_type(qq, float))
    rot[0, 0] = rot[1, 1] = rot[2, 2] = 1
    pos = np.zeros((3, nconf), dtype=rot.dtype)
    for i, (j, consts) in enumerate(zip(chain.joints, chain._revolute_constants)):
        if frames is not None:
            frames.append((rot.copy(), pos.copy()))
        qi = qq[:, i]
        if j.kind == "P":
            pos += (rot[:, 0] * j.axis[0] + rot[:, 1] * j.axis[1] + rot[:, 2] * j.axis[2]) * qi
            continue
        kr, kkr, kk_t = consts  # K r, K^2 r, [K, K^2]^T
        s, v = np.sin(qi), 1 - np.cos(qi)
        t = -(np.multiply.outer(kr, s) + np.multiply.outer(kkr, v))  # (3, N)
        pos += rot[:, 0] * t[0] + rot[:, 1] * t[1] + rot[:, 2] * t[2]
        m = kk_t @ rot  # (3, 6, N): [Rot_acc K, Rot_acc K^2]
        m[:, :3] *= s
        m[:, 3:] *= v
        rot += m[:, :3]
        rot += m[:, 3:]
    return rot, pos


def forward_kinematics(chain: Chain, q) -> np.ndarray:
    """Tool pose ``T(q)``: ``(n,) -> (4, 4)`` or ``(N, n) -> (N, 4, 4)``. No loop over N.

    Each factor is a motion about (along) the z axis of a frame on the joint's line,
    ``exp(xi_i q) = F_i J(s_i q) F_i^-1``, so the product is a serial link product
    (:func:`kinmodels.kinematics.serial.link_product`) of constants computed once per chain."""
    from kinmodels.kinematics.serial import link_product

    qq, single = check_joint_readings(q, chain.n)
    consts, signs = chain._line_constants
    out = link_product(consts, chain.structure, np.asarray(qq, dtype=np.result_type(qq, float)),
                       signs=signs)
    return out[0] if single else out


def spatial_jacobian(chain: Chain, q) -> np.ndarray:
    """Spatial Jacobian ``(6, n)`` or ``(N, 6, n)``: column i is the twist ``(v, w)`` of joint i
    in the base frame at configuration q, ``Ad(exp(xi_1 q_1)...exp(xi_{i-1} q_{i-1})) xi_i``.

    ``v`` is the velocity of the body point passing through the base origin, so
    ``dT/dt T^-1 = hat(J_s qdot)``.
    """
    qq, single = check_joint_readings(q, chain.n)
    frames: list = []
    _accumulate(chain, qq, frames)
    cols = []
    for (rot, pos), xi in zip(frames, chain._twists):
        rot_n = rot.transpose(2, 0, 1)  # configurations first
        w = rot_n @ xi[3:]
        v = rot_n @ xi[:3] + cross_last(pos.T, w)
        cols.append(np.concatenate([v, w], axis=-1))
    jac = np.stack(cols, axis=-1)
    return jac[0] if single else jac


def body_jacobian(chain: Chain, q) -> np.ndarray:
    """Body Jacobian ``(6, n)`` or ``(N, 6, n)``: joint twists in the tool frame,
    ``Ad(T(q)^-1) J_s`` (so ``T^-1 dT/dt = hat(J_b qdot)``)."""
    from kinmodels.kinematics.screw import inverse_transform

    t = forward_kinematics(chain, q)
    return adjoint(inverse_transform(t)) @ spatial_jacobian(chain, q)


def robot_difference(a: Chain, b: Chain) -> dict[str, float]:
    """Largest differences between two chains: axis angle (rad), line distance (length) and
    tool position/rotation errors. Chains of different structure give ``inf``."""
    if a.structure != b.structure:
        return {"axis_angle": np.inf, "line_distance": np.inf, "tool_position": np.inf,
                "tool_rotation": np.inf}
    cosang = np.clip(np.sum(a.axes * b.axes, axis=1), -1, 1)
    sinang = np.linalg.norm(np.cross(a.axes, b.axes), axis=1)
    ang = np.arctan2(sinang, cosang)
    revolute = np.array([k == "R" for k in a.structure])
    dist = np.linalg.norm(a.points - b.points, axis=1)[revolute]
    dp, dr = pose_error(a.tool, b.tool)
    return {
        "axis_angle": float(np.max(ang)),
        "line_distance": float(np.max(dist, initial=0.0)),
        "tool_position": float(dp),
        "tool_rotation": float(dr),
    }


def same_robot(a: Chain, b: Chain, tol: float = SAME_ROBOT_TOLERANCE) -> bool:
    """Whether two chains are the same robot: same joint kinds, same axis directions, same
    lines (the normalised points agree), same tool pose. Lengths are compared relative to the
    characteristic length of ``a``, angles in radians, both within ``tol``. Names are ignored.
    """
    d = robot_difference(a, b)
    length = a.characteristic_length()
    return (
        d["axis_angle"] <= tol
        and d["tool_rotation"] <= tol
        and d["line_distance"] <= tol * length
        and d["tool_position"] <= tol * length
    )
