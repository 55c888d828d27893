"""Simulated calibration data: a true robot near a nominal one, and noisy measurements of it.

The true robot is the nominal chain with, on every joint, its axis tilted by ``angle_error``
(rad) about a random direction perpendicular to it, its line (revolute) moved by
``length_error`` in a random direction perpendicular to the axis, and a joint offset of
``angle_error`` (revolute) or ``length_error`` (prismatic) of random sign; the tool is moved by
``length_error`` in a random direction and turned by ``angle_error`` about a random axis. Every
error has exactly its stated size; only directions and signs are random.

Each configuration is measured once per marker, in the instrument's frame ``W`` (the pose
of the robot's base there; identity by default): the marker's position ``W T(q) m`` (``m`` in
the true tool frame), or the pose ``W T(q) M`` (the marker's pose ``M``: its offset ``m`` and
a rotation, a camera's optical frame turned on the flange), with Gaussian noise of standard
deviation ``position_noise`` (m) per coordinate and ``orientation_noise`` (rad) per component
of a rotation vector applied in the instrument's frame. ``components`` keeps only some of the
coordinates (``"x"``, ``"y"``, ``"z"``) and the orientation (``"orientation"``).

Plane contacts (``kind="plane"``): the marker touches one of ``planes`` planes (drawn through
points of the workspace, with random normals) at each reading; the configuration is a random
one moved along the joint that moves the marker most along the plane's normal until it touches
(Newton's method), the touch off the plane by Gaussian noise of ``position_noise``.

Non-geometric errors (docs/non-geometric.md): with ``compliance`` ``c`` (rad per N m) and
``backlash`` ``b`` (rad, the dead band's width) the true robot is at ``q - c tau - (b / 2) d``
for readings ``q``: ``tau`` the holding torques from ``torques(q, payload_mass,
payload_com)`` (gravity and the stated payload; :func:`kinmodels.model.inputs.
robot_torque_function`), ``d`` the direction each joint reached its reading from, drawn +-1 at
random per joint and reading. With ``temperature`` ``(low, high)`` (degC, drawn uniformly per
reading) and ``expansion`` ``alpha`` (1/K) every length grows by ``1 + alpha (T - 20)``. The
readings' inputs (payload, directions, temperature) are in the measurements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinmodels.errors import ParameterError
from kinmodels.io.measurements import Measurements, quaternion_from_rotation
from kinmodels.kinematics.chain import Chain, Joint, forward_kinematics, spatial_jacobian
from kinmodels.kinematics.sampling import displace_chain
from kinmodels.kinematics.screw import rotation_from_vector
from kinmodels.model.inputs import REFERENCE_TEMPERATURE


@dataclass(frozen=True, eq=False)
class Simulation:
    """A simulated job: the ``true_chain``, its ``joint_offsets`` ``(n,)`` (already inside
    ``true_chain``: readings are those of the nominal zero), the ``markers`` offsets
    ``{id: (3,)}`` in the true tool frame and the ``measurements``."""

    nominal_chain: Chain
    true_chain: Chain | None
    joint_offsets: np.ndarray
    markers: dict
    measurements: Measurements
    #: The true non-geometric errors drawn in: ``compliance`` ``(n,)`` rad/N m, ``backlash``
    #: ``(n,)`` rad, ``expansion`` 1/K (those simulated).
    nongeometric: dict | None = None
    #: The true instrument frame ``(4, 4)`` (the pose of the base in the instrument's frame).
    frame: np.ndarray | None = None
    #: The touched planes ``{id: (normal (3,), offset)}`` (``n . p = d`` in the instrument's
    #: frame) of plane contacts.
    planes: dict | None = None


def _random_planar(rng: np.random.Generator) -> np.ndarray:
    """A random unit direction ``(2,)`` (in a joint's ``perpendicular_basis``)."""
    phi = rng.uniform(0, 2 * np.pi)
    return np.array([np.cos(phi), np.sin(phi)])


def _random_unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def chain_with_offsets(chain: Chain, offsets) -> Chain:
    """The chain whose zero is ``chain`` at readings ``offsets`` ``(n,)``: each joint's twist
    is its spatial twist there (``Ad(exp(xi_1 d_1) ... exp(xi_{i-1} d_{i-1})) xi_i``) and the
    tool is ``T(offsets)``. So ``T_new(q) == T_old(q + offsets)``."""
    offsets = np.asarray(offsets, dtype=float)
    twists = spatial_jacobian(chain, offsets)  # (6, n)
    joints = []
    for j, joint in enumerate(chain.joints):
        v, w = twists[:3, j], twists[3:, j]
        if joint.kind == "R":
            u = w / np.linalg.norm(w)
            joints.append(Joint("R", u, np.cross(u, v), joint.name))
        else:
            joints.append(Joint("P", v / np.linalg.norm(v), np.zeros(3), joint.name))
    return Chain(tuple(joints), forward_kinematics(chain, offsets))


def perturbed_chain(chain: Chain, rng: np.random.Generator, *, length_error: float,
                    angle_error: float) -> tuple[Chain, np.ndarray]:
    """The true robot (see the module docstring) and its joint offsets ``(n,)``."""
    n = chain.n
    tilts = np.array([angle_error * _random_planar(rng) for j in chain.joints])
    shifts = np.array([length_error * _random_planar(rng) for j in chain.joints])
    moved = displace_chain(chain, tilts, shifts, length_error * _random_unit(rng),
                           angle_error * _random_unit(rng))
    signs = rng.choice([-1.0, 1.0], size=n)
    offsets = signs * np.array([angle_error if j.kind == "R" else length_error
                                for j in chain.joints])
    return chain_with_offsets(moved, offsets), offsets


def default_limits(chain: Chain) -> np.ndarray:
    """Joint limits ``(n, 2)``: the chain's own where its joints carry them (``lower`` and
    ``upper`` attributes), else [-pi, pi] rad for a revolute joint and [-L/2, L/2] for a
    prismatic one (``L`` the characteristic length)."""
    length = chain.characteristic_length()
    out = []
    for j in chain.joints:
        lower, upper = getattr(j, "lower", None), getattr(j, "upper", None)
        if lower is None or upper is None:
            lower, upper = (-np.pi, np.pi) if j.kind == "R" else (-length / 2, length / 2)
        out.append((float(lower), float(upper)))
    return np.array(out)


def check_sizes(**sizes) -> None:
    for name, value in sizes.items():
        if not np.isfinite(value) or value < 0:
            raise ParameterError(f"must be a finite number >= 0, got {value!r}", parameter=name)


def simulate(chain: Chain, *, count: int = 100, test_count: int = 0, length_error: float = 1e-3,
             angle_error: float = np.deg2rad(0.1), position_noise: float = 5e-5,
             orientation_noise: float = 0.0, kind: str = "pose", markers: dict | None = None,
             limits=None, seed: int = 0, true_chain: Chain | None = None,
             true_poses=None, compliance=None, backlash=None, torques=None, payload=None,
             test_payload=None, temperature=None, expansion: float = 0.0,
             configurations=None, frame=None, components=None,
             planes: int = 3) -> Simulation:
    """Simulate a calibration job on ``chain`` (see the module docstring).

    ``count`` training and ``test_count`` held-out configurations (``set`` column), each
    measured for every marker; ``markers`` ``{id: (3,)}`` defaults to one marker ``"1"`` at the
    tool origin; ``limits`` ``(n, 2)`` defaults to :func:`default_limits`; ``true_chain``
    replaces the drawn true robot (its offsets are then reported as zero). ``true_poses``, a
    function of readings ``(N, n)`` returning true tool poses ``(N, 4, 4)``, replaces the true
    robot altogether (one no chain describes, such as a robot with higher-pair joints); the
    simulation's ``true_chain`` is then ``None``. ``compliance``, ``backlash``, ``torques``,
    ``payload`` ``(mass kg, centre of mass (3,) m in the tool frame)`` of the training readings,
    ``test_payload`` (default ``payload``) of the held-out ones, ``temperature`` and
    ``expansion``: the non-geometric errors of the module docstring. ``configurations``
    ``(k, n)`` (planned ones, say) are the training configurations instead of ``count``
    random ones; the true robot is drawn first, so it is the same for the same ``seed``
    whatever the configurations. ``markers`` values are ``(3,)`` offsets or ``(6,)`` offsets
    and rotation vectors; ``frame`` ``(4, 4)`` the true instrument frame; ``components``,
    ``planes``: see the module docstring.
    """
    if kind not in ("point", "pose", "plane"):
        raise ParameterError(f"kind is 'point', 'pose' or 'plane', not {kind!r}",
                             parameter="kind")
    if count < 1 or test_count < 0:
        raise ParameterError(f"need count >= 1 and test_count >= 0, got {count}, {test_count}",
                             parameter="count")
    from kinmodels.calibration.planning import memory_shortfall, simulation_memory

    training = count if configurations is None else len(configurations)
    short = memory_shortfall(simulation_memory(training + test_count, chain.n))
    if short:  # refused before drawing: a billion readings would fill the machine first
        raise ParameterError(f"{training + test_count} readings {short}",
                             parameter="test_count" if test_count > training else "count")
    if kind == "plane":  # contacts are solved for: options of readings cannot apply
        given = [name for name, value in (
            ("configurations", configurations), ("true_poses", true_poses),
            ("compliance", compliance), ("backlash", backlash), ("torques", torques),
            ("payload", payload), ("temperature", temperature)) if value is not None]
        if given or expansion:
            named = given + (["expansion"] if expansion else [])
            raise ParameterError(f"plane contacts are simulated where the probe meets a "
                                 f"plane (joint readings solved for, of a geometric robot): "
                                 f"{', '.join(named)} cannot apply", parameter=named[0])
    check_sizes(length_error=length_error, angle_error=angle_error,
                position_noise=position_noise, orientation_noise=orientation_noise)
    size = chain.characteristic_length()
    for name, value, bound, what in (
            ("position_noise", position_noise, size, "m, the robot's size"),
            ("length_error", length_error, size, "m, the robot's size"),
            ("orientation_noise", orientation_noise, np.pi / 2, "rad, a quarter turn"),
            ("angle_error", angle_error, np.pi / 2, "rad, a quarter turn")):
        if value > bound:  # as calibrate refuses such a stated noise: a unit mistake
            raise ParameterError(f"{name} {value:g} exceeds {bound:.3g} {what}: a unit "
                                 "mistake? (bare numbers are metres and radians)",
                                 parameter=name)
    rng = np.random.default_rng(seed)
    markers = {"1": np.zeros(6)} if not markers else {
        str(k): _marker_pose(v, k) for k, v in markers.items()}
    # as given: an offset (3,), or an offset and a rotation vector (6,)
    stated = {k: v if np.any(v[3:]) else v[:3] for k, v in markers.items()}
    world = np.eye(4) if frame is None else np.asarray(frame, dtype=float)
    if world.shape != (4, 4) or not np.all(np.isfinite(world)):
        raise ParameterError(f"frame must be a finite (4, 4) transform, got shape "
                             f"{world.shape}", parameter="frame")
    mask = _component_mask(components, kind)
    lim = default_limits(chain) if limits is None else np.asarray(limits, dtype=float)
    if lim.shape != (chain.n, 2) or not np.all(lim[:, 0] <= lim[:, 1]):
        raise ParameterError(f"limits must be ({chain.n}, 2) with lower <= upper, got "
                             f"{lim.tolist()}", parameter="limits")
    if true_chain is None and true_poses is None:
        true_chain, offsets = perturbed_chain(chain, rng, length_error=length_error,
                                              angle_error=angle_error)
    else:
        offsets = np.zeros(chain.n)
    if configurations is None:
        q = rng.uniform(lim[:, 0], lim[:, 1], size=(count + test_count, chain.n))
    else:
        given = np.asarray(configurations, dtype=float)
        if given.ndim != 2 or given.shape[1] != chain.n or len(given) == 0 \
                or not np.all(np.isfinite(given)):
            raise ParameterError(f"configurations must be (k >= 1, {chain.n}) finite, got "
                                 f"shape {given.shape}", parameter="configurations")
        count = len(given)
        q = np.vstack([given, rng.uniform(lim[:, 0], lim[:, 1], size=(test_count, chain.n))])
    total = count + test_count
    q_true, inputs, truth = _nongeometric(q, count, rng, compliance, backlash, torques, payload,
                                          test_payload, temperature, expansion)
    if true_poses is None:
        poses = forward_kinematics(true_chain, q_true)
    else:
        poses = np.asarray(true_poses(q_true), dtype=float)
        if poses.shape != (total, 4, 4) or not np.all(np.isfinite(poses)):
            raise ParameterError(f"true_poses must return {(total, 4, 4)} finite poses, got "
                                 f"shape {poses.shape}", parameter="true_poses")
        true_chain = None
    if "temperature" in inputs:
        poses = poses.copy()
        poses[:, :3, 3] *= (1 + expansion * (inputs["temperature"]
                                             - REFERENCE_TEMPERATURE))[:, None]
    if kind == "plane":
        return _plane_contacts(chain, true_chain, offsets, markers, lim, count, test_count, rng,
                               position_noise, planes, truth, world)
    rows_q, pos, rot, ids, sets = [], [], [], [], []
    for mid, m in markers.items():
        rows_q.append(q)
        pos.append(poses[:, :3, 3] + poses[:, :3, :3] @ m[:3])
        rot.append(poses[:, :3, :3] @ rotation_from_vector(m[3:]))
        ids.append(np.full(total, mid, dtype=object))
        sets.append(np.array(["train"] * count + ["test"] * test_count, dtype=object))
    # interleave so that the rows of one configuration are adjacent
    order = np.arange(total * len(markers)).reshape(len(markers), total).T.ravel()
    q_all = np.concatenate(rows_q)[order]
    p_all = np.concatenate(pos)[order] @ world[:3, :3].T + world[:3, 3]
    r_all = world[:3, :3] @ np.concatenate(rot)[order]
    p_all = p_all + rng.normal(scale=position_noise, size=p_all.shape)
    quats = None
    if kind == "pose":
        noise = rotation_from_vector(rng.normal(scale=orientation_noise, size=(len(p_all), 3)))
        quats = quaternion_from_rotation(noise @ r_all)
    n_rows = len(q_all)
    meas = Measurements(q=q_all, kind=kind, positions=p_all, quaternions=quats,
                        markers=np.concatenate(ids)[order], weights=np.ones(n_rows),
                        sets=np.concatenate(sets)[order], lines=np.zeros(n_rows, int),
                        source="<simulated>",
                        inputs={k: np.concatenate([v] * len(markers))[order]
                                for k, v in inputs.items()},
                        position_mask=None if mask[:3].all() else np.tile(mask[:3], (n_rows, 1)),
                        orientation_mask=None if kind != "pose" or mask[3]
                        else np.zeros(n_rows, bool))
    return Simulation(chain, true_chain, offsets, stated, meas, truth or None, world)


def _marker_pose(value, name) -> np.ndarray:
    """A marker's true pose ``(6,)``: offset and rotation vector (zero if not given)."""
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape not in ((3,), (6,)) or not np.all(np.isfinite(v)):
        raise ParameterError(f"marker {name!r}: a pose is (3,) or (6,) finite numbers, got "
                             f"{value!r}", parameter="markers")
    return np.concatenate([v, np.zeros(6 - v.size)])


def _component_mask(components, kind) -> np.ndarray:
    """Which of x, y, z, orientation are measured ``(4,)`` bool."""
    names = ("x", "y", "z", "orientation")
    if components is None:
        return np.array([True, True, True, kind == "pose"])
    wanted = set(components)
    if not wanted or wanted - set(names) or (kind != "pose" and "orientation" in wanted) \
            or kind == "plane":
        raise ParameterError(f"components are some of x, y, z (and orientation for poses), "
                             f"for point or pose readings, got {sorted(wanted)}",
                             parameter="components")
    return np.array([n in wanted for n in names])


#: Newton's method puts a plane contact's marker on its plane to this fraction of the noise
#: (or of L/1e9 for noise-free readings): far below what is measured.
CONTACT_TOL = 1e-3


def _plane_contacts(chain, true_chain, offsets, markers, lim, count, test_count, rng, noise,
                    planes, truth, world):
    """Plane-contact readings of ``true_chain`` (see the module docstring)."""
    if len(markers) != 1 or not isinstance(planes, (int, np.integer)) or planes < 1:
        raise ParameterError("plane contacts take one marker (the probe's tip) and planes >= 1",
                             parameter="planes")
    if true_chain is None:
        raise ParameterError("plane contacts need a true chain (not true_poses)",
                             parameter="kind")
    (mid, m), = markers.items()
    length = chain.characteristic_length()
    lim_lo, lim_hi = lim[:, 0], lim[:, 1]

    def tip(qq):
        pose = forward_kinematics(true_chain, qq)
        return pose[..., :3, 3] + pose[..., :3, :3] @ m[:3]

    found = {}
    for k in range(planes):
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        found[str(k + 1)] = (normal, float(normal @ tip(rng.uniform(lim_lo, lim_hi))))
    total = count + test_count
    out_q, ids = np.empty((total, chain.n)), []
    for i in range(total):
        pid = str(i % planes + 1)
        normal, offset = found[pid]
        target = offset + rng.normal(scale=noise)
        for _ in range(100):  # a random configuration moved onto the plane
            qi = rng.uniform(lim_lo, lim_hi)
            for _ in range(30):
                p = tip(qi)
                gap = normal @ p - target
                if abs(gap) <= CONTACT_TOL * max(noise, length * 1e-9):
                    break
                jac = spatial_jacobian(true_chain, qi)
                rates = normal @ (jac[:3] + np.cross(jac[3:].T, p).T)
                j = int(np.argmax(np.abs(rates)))
                qi[j] -= gap / rates[j]
            else:
                continue
            if np.all(qi >= lim_lo) and np.all(qi <= lim_hi):
                break
        else:
            raise ParameterError(f"no configuration within the joint limits touches plane "
                                 f"{pid}", parameter="planes")
        out_q[i] = qi
        ids.append(pid)
    placed = {pid: (world[:3, :3] @ n, d + float((world[:3, :3] @ n) @ world[:3, 3]))
              for pid, (n, d) in found.items()}
    meas = Measurements(q=out_q, kind="plane", positions=np.zeros((total, 3)), quaternions=None,
                        markers=np.full(total, mid, dtype=object), weights=np.ones(total),
                        sets=np.array(["train"] * count + ["test"] * test_count, dtype=object),
                        lines=np.zeros(total, int), source="<simulated>",
                        extra={"plane": np.array(ids, dtype=object)})
    return Simulation(chain, true_chain, offsets, {mid: m if np.any(m[3:]) else m[:3]}, meas,
                      truth or None, world, placed)


def _payload_rows(payload, count: int):
    mass, com = payload
    if not (np.isfinite(mass) and mass >= 0) or np.shape(com) != (3,):
        raise ParameterError(f"a payload is (mass >= 0 kg, centre of mass (3,) m), got "
                             f"{payload!r}", parameter="payload")
    return np.full(count, float(mass)), np.tile(np.asarray(com, dtype=float), (count, 1))


def _nongeometric(q, count, rng, compliance, backlash, torques, payload, test_payload,
                  temperature, expansion):
    """True joint positions ``(N, n)``, the readings' inputs and the true errors."""
    total, n = q.shape
    inputs, truth, q_true = {}, {}, q.copy()
    if payload is not None or test_payload is not None:
        train_p = payload if payload is not None else (0.0, np.zeros(3))
        m1, c1 = _payload_rows(train_p, count)
        m2, c2 = _payload_rows(test_payload if test_payload is not None else train_p,
                               total - count)
        inputs["payload_mass"], inputs["payload_com"] = np.r_[m1, m2], np.r_[c1, c2]
    if compliance is not None:
        c = np.asarray(compliance, dtype=float)
        if c.shape != (n,) or not np.all(np.isfinite(c)) or np.any(c < 0):
            raise ParameterError(f"compliance must be ({n},) finite and >= 0 (a joint "
                                 f"yields to its torque), got {c.tolist()}",
                                 parameter="compliance")
        if torques is None:
            raise ParameterError("compliance needs the joint torques: a robot with a URDF",
                                 parameter="torques")
        tau = np.asarray(torques(q, inputs.get("payload_mass"), inputs.get("payload_com")))
        q_true = q_true - c * tau  # the link lags the motor by tau / k
        truth["compliance"] = c
    if backlash is not None:
        b = np.asarray(backlash, dtype=float)
        if b.shape != (n,) or not np.all(np.isfinite(b)) or np.any(b < 0):
            raise ParameterError(f"backlash must be ({n},) >= 0, got {b.tolist()}",
                                 parameter="backlash")
        inputs["direction"] = rng.choice([-1.0, 1.0], size=(total, n))
        q_true = q_true - 0.5 * b * inputs["direction"]
        truth["backlash"] = b
    if temperature is not None:
        low, high = temperature
        inputs["temperature"] = rng.uniform(low, high, size=total)
        truth["expansion"] = float(expansion)
    return q_true, inputs, truth
