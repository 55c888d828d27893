"""Random canonical chains for tests and the harness: generic, and with special consecutive
axis pairs (parallel, nearly parallel, intersecting, nearly intersecting, perpendicular,
coincident). Pure numpy.

The geometry is in two pure functions shared by :func:`random_chain` (numpy random draws) and
the Hypothesis strategies of :mod:`kinmodels.conformance.strategies` (shrinkable draws):
:func:`impose_relation` puts a relation between two consecutive axes, :func:`displace_chain`
moves every axis, line and the tool pose by given small amounts, and :func:`perturb_chain`
does so along one of the ``4R + 2P + 6`` geometry directions. None of them draws anything:
every choice is an argument, so the same numbers give the same chain.
"""

from __future__ import annotations

import math

import numpy as np

from kinmodels.errors import ParameterError, ShapeError
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.screw import pose_from_vector, rotation_about_axis, rotation_from_vector
from kinmodels.kinematics.structure import check_structure

#: The special relations between consecutive axes that :func:`random_chain` can impose.
RELATIONS = ("generic", "parallel", "near_parallel", "intersecting", "near_intersecting",
             "perpendicular", "coincident")


def random_unit(rng: np.random.Generator, size=None) -> np.ndarray:
    """Uniform unit vectors, ``(3,)`` or ``(size, 3)``."""
    v = rng.normal(size=(3,) if size is None else (size, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def perpendicular_basis(u) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic right-handed orthonormal pair ``(e1, e2)`` perpendicular to the unit
    vector ``u`` (``e1 x e2 = u``): ``e1`` is ``u`` crossed with the base axis least aligned
    with ``u``, normalised; ``e2 = u x e1``."""
    u = np.asarray(u, dtype=float)
    e1 = np.cross(u, np.eye(3)[int(np.argmin(np.abs(u)))])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def impose_relation(axes, points, pair: int, relation: str, *, length: float = 1.0,
                    size: float = 0.0, sign: float = 1.0, helper=None, along: float = 0.0,
                    slide: float = 0.0, offset: float | None = None):
    """Copies of ``axes`` and ``points`` ``(n, 3)`` with ``relation`` between axes ``pair`` and
    ``pair + 1`` (0-based). Pure: every choice is an argument. With ``u``, ``p`` the axis and
    point of joint ``pair``:

    * ``parallel``: axis ``pair + 1`` becomes ``sign * u`` (its point is kept);
    * ``near_parallel``: ``sign * u`` tilted by ``size`` rad about ``w = unit(u x helper)``;
      with ``offset`` (a length) not None, the next line passes through
      ``p + along u + offset w``: ``w`` is the common normal, so ``offset`` is the distance
      between the lines and ``0`` makes them intersect;
    * ``perpendicular``: axis ``pair + 1`` becomes ``w``;
    * ``coincident``: ``sign * u`` through ``p + along u`` (the same line);
    * ``intersecting`` / ``near_intersecting``: the next line (direction kept, it must not be
      parallel to ``u``) passes through ``p + along u + size * length * n``,
      ``n = unit(u x u_next)``, i.e. it meets line ``pair`` (or misses it by
      ``size * length``).

    ``slide`` moves the point given along the new axis (the line is unchanged). ``along``,
    ``slide`` and ``offset`` are lengths; ``size`` is in rad or in units of ``length``.
    """
    axes = np.array(axes, dtype=float)
    points = np.array(points, dtype=float)
    i = pair
    u, p = axes[i], points[i]
    w = None
    if relation in ("near_parallel", "perpendicular"):
        w = np.cross(u, helper)
        w /= np.linalg.norm(w)
    if relation in ("parallel", "coincident"):
        axes[i + 1] = u * sign
    elif relation == "near_parallel":
        axes[i + 1] = (rotation_about_axis(w, size) @ u) * sign
        if offset is not None:
            points[i + 1] = p + along * u + offset * w + slide * axes[i + 1]
    elif relation == "perpendicular":
        axes[i + 1] = w
    if relation == "coincident":
        points[i + 1] = p + along * u
    elif relation in ("intersecting", "near_intersecting"):
        meet = p + along * u
        off = np.zeros(3)
        if relation == "near_intersecting":
            normal = np.cross(u, axes[i + 1])
            off = size * length * normal / np.linalg.norm(normal)
        points[i + 1] = meet + off + slide * axes[i + 1]
    return axes, points


def displace_chain(chain: Chain, tilts, shifts, tool_translation, tool_rotation) -> Chain:
    """``chain`` with every joint moved by a small displacement. Pure and deterministic.

    For joint ``k`` with axis ``u`` and point ``p`` (nearest the base origin) and
    ``(e1, e2) = perpendicular_basis(u)``: the axis is rotated about ``p`` by the rotation
    vector ``tilts[k, 0] e1 + tilts[k, 1] e2`` (so by the angle ``|tilts[k]|`` rad) and, for a
    revolute joint, the line is then moved by ``shifts[k, 0] e1 + shifts[k, 1] e2`` (a length;
    ignored for prismatic joints). The tool pose is translated by ``tool_translation`` and
    rotated, in the base frame, by the rotation vector ``tool_rotation``:
    ``R' = exp(tool_rotation) R``. ``tilts``, ``shifts``: ``(n, 2)``; the others ``(3,)``.
    """
    tilts = np.asarray(tilts, dtype=float).reshape(chain.n, 2)
    shifts = np.asarray(shifts, dtype=float).reshape(chain.n, 2)
    axes, points = chain.axes, chain.points
    for k, joint in enumerate(chain.joints):
        e1, e2 = perpendicular_basis(joint.axis)
        axes[k] = rotation_from_vector(tilts[k, 0] * e1 + tilts[k, 1] * e2) @ joint.axis
        if joint.kind == "R":
            points[k] = joint.point + shifts[k, 0] * e1 + shifts[k, 1] * e2
    tool = np.array(chain.tool)
    tool[:3, 3] += np.asarray(tool_translation, dtype=float)
    tool[:3, :3] = rotation_from_vector(np.asarray(tool_rotation, dtype=float)) @ tool[:3, :3]
    return Chain.from_arrays(chain.structure, axes, points, tool, names=list(chain.names))


def perturbation_dimension(structure: str) -> int:
    """Number of independent geometry directions of a chain, ``4R + 2P + 6`` (the seed's
    eq. 8): the length of the ``direction`` of :func:`perturb_chain`."""
    check_structure(structure)
    return 4 * structure.count("R") + 2 * structure.count("P") + 6


def perturbation_components(structure: str) -> tuple[str, ...]:
    """Names of the components of a perturbation direction, in order (see
    :func:`perturb_chain`); lengths are in units of L."""
    names = []
    for k, kind in enumerate(check_structure(structure), start=1):
        names += [f"joint {k} tilt e1", f"joint {k} tilt e2"]
        if kind == "R":
            names += [f"joint {k} shift e1 (L)", f"joint {k} shift e2 (L)"]
    return tuple(names + ["tool x (L)", "tool y (L)", "tool z (L)", "tool rx", "tool ry",
                          "tool rz"])


def perturb_chain(chain: Chain, direction, size: float) -> Chain:
    """The chain moved by ``delta = size * direction``, deterministically; ``||delta|| = size``.

    ``direction`` is a unit vector of :func:`perturbation_dimension` components (named by
    :func:`perturbation_components`): per joint, in order, 2 for the axis tilt (rad; the axis
    turns about its point nearest the base origin, by the rotation vector
    ``d1 e1 + d2 e2`` with ``(e1, e2) = perpendicular_basis(axis)``) and, for a revolute
    joint, 2 for the line shift along ``e1``, ``e2`` (units of L); then 6 for the tool: its
    translation (units of L) and a rotation vector (rad) applied in the base frame. L is
    ``chain.characteristic_length()``. So each axis turns by at most ``size`` rad and each
    line, and the tool, moves by at most ``size * L``, to first order exactly as ``delta``
    says: scaling ``size`` scales the change, which makes it a probe of parameter
    amplification ``||p(g + delta) - p(g)|| / ||delta||``. Pure numpy (see
    :func:`kinmodels.kinematics.sampling.displace_chain`).
    """
    k = perturbation_dimension(chain.structure)
    d = np.asarray(direction, dtype=float)
    if d.shape != (k,):
        raise ShapeError(f"direction: structure {chain.structure!r} has {k} geometry "
                         f"directions (4R + 2P + 6); got shape {d.shape}")
    if not np.all(np.isfinite(d)) or abs(np.linalg.norm(d) - 1) > 1e-9:
        raise ParameterError(f"must be a finite unit vector; its norm is "
                             f"{np.linalg.norm(d)!r}", parameter="direction")
    if (isinstance(size, bool) or not isinstance(size, (int, float, np.integer, np.floating))
            or not math.isfinite(size) or size < 0):
        raise ParameterError(f"must be a finite number >= 0, got {size!r}", parameter="size")
    delta = float(size) * d
    L = chain.characteristic_length()
    tilts, shifts, pos = np.zeros((chain.n, 2)), np.zeros((chain.n, 2)), 0
    for j, joint in enumerate(chain.joints):
        tilts[j] = delta[pos:pos + 2]
        if joint.kind == "R":
            shifts[j] = L * delta[pos + 2:pos + 4]
        pos += 4 if joint.kind == "R" else 2
    return displace_chain(chain, tilts, shifts, L * delta[pos:pos + 3], delta[pos + 3:])


def random_chain(
    rng: np.random.Generator,
    structure: str,
    *,
    length: float = 1.0,
    relation: str = "generic",
    pair: int | None = None,
    size: float = 1e-4,
) -> Chain:
    """A random chain of characteristic length about ``length``.

    ``relation`` is imposed between axes ``pair`` and ``pair + 1`` (0-based; random if None),
    which must both be revolute for the line relations (a prismatic axis has no line; for
    ``parallel``/``near_parallel``/``perpendicular`` the directions are still imposed).
    ``size`` is the misalignment (rad) of ``near_parallel`` or the distance between the lines
    (in units of ``length``) of ``near_intersecting``.
    """
    check_structure(structure)
    if relation not in RELATIONS:
        raise ParameterError(f"must be one of {RELATIONS}, got {relation!r}",
                             parameter="relation")
    n = len(structure)
    axes = random_unit(rng, n)
    points = rng.uniform(-length, length, size=(n, 3))
    if relation != "generic":
        if n < 2:
            raise ParameterError(f"{relation!r} needs at least two joints, the structure "
                                 f"{structure!r} has {n}", parameter="relation")
        i = int(rng.integers(0, n - 1)) if pair is None else pair
        if not 0 <= i < n - 1:
            raise ParameterError(f"must be in [0, {n - 2}], got {pair}", parameter="pair")
        # the draws, in the order random_chain has always made them
        sign, helper, along, slide = 1.0, None, 0.0, 0.0
        if relation in ("parallel", "coincident"):
            sign = rng.choice([-1.0, 1.0])
        elif relation == "near_parallel":
            helper = random_unit(rng)
            sign = rng.choice([-1.0, 1.0])
        elif relation == "perpendicular":
            helper = random_unit(rng)
        if relation == "coincident":
            along = rng.uniform(-length, length)
        elif relation in ("intersecting", "near_intersecting"):
            along = rng.uniform(-length, length)
            slide = rng.uniform(-length, length)
        axes, points = impose_relation(axes, points, i, relation, length=length, size=size,
                                       sign=sign, helper=helper, along=along, slide=slide)
    tool = pose_from_vector(np.concatenate([rng.uniform(-length, length, 3),
                                            random_unit(rng) * rng.uniform(0, np.pi)]))
    return Chain.from_arrays(structure, axes, points, tool)


def random_structure(rng: np.random.Generator, min_joints: int = 1, max_joints: int = 8) -> str:
    """A random structure of R and P joints (R three times as likely as P)."""
    n = int(rng.integers(min_joints, max_joints + 1))
    return "".join(rng.choice(["R", "R", "R", "P"], size=n))
