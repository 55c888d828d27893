"""The drawn geometry (:class:`Case`) and how the strategies build one: the fixed frame that
keeps drawn axes off the base axes, and the filter that keeps a family's relation to its pair.

:class:`Case` is re-exported by :mod:`kinmodels.conformance.strategies`, its public home.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.sampling import perpendicular_basis
from kinmodels.kinematics.screw import rot_z, rotation_from_vector

from .describe import line_distance, relations, tool_gimbal_clearance

#: The drawn geometries are turned by this fixed rotation about the base origin. Hypothesis
#: favours simple values (an axis along x, a point at the origin), and every convention's rule
#: for its first frame is singular for *some* axis direction (no rule can pick a perpendicular
#: continuously for all directions); without the turn, those simple values would land on the
#: base axes and the families would test the base frame's alignment instead of the relation
#: they are about. Relations between the axes are unchanged by a common rotation.
GENERIC_FRAME = rotation_from_vector(np.array([0.6154, -0.4142, 0.3183]))


@dataclass(frozen=True, eq=False)
class Case:
    """A drawn geometry: ``chain``; ``family`` (one of the strategies' ``FAMILIES``);
    ``description`` in a calibration researcher's words; ``details``, the same
    machine-readable (``structure``, ``relation``, ``joints`` as a 1-based pair,
    ``misalignment_rad``, ``offset_over_L``, ``distance_over_L``, ``robot``, ... as they
    apply); ``length``, the L used."""

    chain: Chain
    family: str
    description: str
    details: dict = field(default_factory=dict)
    length: float = 1.0


def drawn_case(family, structure, axes, points, tool, length, text, details) -> Case:
    """The case of drawn arrays, turned by :data:`GENERIC_FRAME`."""
    axes = np.asarray(axes) @ GENERIC_FRAME.T
    points = np.asarray(points) @ GENERIC_FRAME.T
    turn = np.eye(4)
    turn[:3, :3] = GENERIC_FRAME
    chain = Chain.from_arrays(structure, axes, points, turn @ tool)
    details = {"structure": structure, **details}
    return Case(chain, family, f"{structure}; {text}", details, length)


def only_the_drawn_pair(case: Case) -> bool:
    """The family's relation holds between its pair only: the other consecutive axes stay
    generic, also while Hypothesis shrinks (which would otherwise make them coincide), so a
    counterexample is about the relation the family names."""
    pair = case.details["joints"][0] - 1
    return all(i == pair for i, _ in relations(case.chain))


#: A relation between consecutive axes of a nominal robot within this (rad, or fraction of L)
#: is a designed one: robot description files write angles and lengths to 6-10 digits.
DESIGNED = 1e-6
#: Every designed relation of a manufactured copy is broken by at least this fraction of the
#: error bound (of the angle bound for parallel and perpendicular axes, of the length bound
#: for intersecting lines): a copy with errors everywhere keeps no relation of its design.
BROKEN_FRACTION = 0.1


def _line_angle(u, v) -> float:
    """Angle between two unit directions, in [0, pi]."""
    return float(np.arctan2(np.linalg.norm(np.cross(u, v)), float(np.dot(u, v))))


def designed_relations(nominal: Chain) -> list[tuple[int, str]]:
    """``(i, relation)`` for the designed relations of joints ``i``, ``i + 1`` (0-based):
    ``"parallel"`` (or antiparallel), ``"perpendicular"``, ``"intersecting"`` (revolute lines
    that meet, coincident ones included)."""
    out, length = [], nominal.characteristic_length()
    for i in range(nominal.n - 1):
        a, b = nominal.joints[i], nominal.joints[i + 1]
        angle = _line_angle(a.axis, b.axis)
        if min(angle, np.pi - angle) < DESIGNED:
            out.append((i, "parallel"))
        elif abs(angle - np.pi / 2) < DESIGNED:
            out.append((i, "perpendicular"))
        if a.kind == b.kind == "R" and \
                line_distance(a.point, a.axis, b.point, b.axis) < DESIGNED * length:
            out.append((i, "intersecting"))
    return out


def relation_breaks(nominal: Chain, axes, points) -> list[tuple[int, str, float, str]]:
    """``(i, relation, broken_by, unit)`` for each designed relation of ``nominal`` in the
    geometry ``axes``, ``points`` ``(n, 3)``: how far the axes have moved off it (rad, or in
    units of the nominal L)."""
    length = nominal.characteristic_length()
    out = []
    for i, relation in designed_relations(nominal):
        out.append((i, relation, *_broken_by(relation, axes[i], axes[i + 1], points[i],
                                              points[i + 1], length)))
    return out


def _broken_by(relation, u1, u2, p1, p2, length) -> tuple[float, str]:
    angle = _line_angle(u1, u2)
    if relation == "parallel":
        return min(angle, np.pi - angle), "rad"
    if relation == "perpendicular":
        return abs(angle - np.pi / 2), "rad"
    return line_distance(p1, u1, p2, u2) / length, "L"


def _turned(v, turn: float):
    c, s = np.cos(turn), np.sin(turn)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _candidates(v, bound: float):
    """The drawn 2-vector ``v``, then turned by eighths of a turn, then the same at the full
    ``bound``: deterministic alternatives to a draw that keeps a designed relation."""
    turns = [np.pi / 4 * m for m in range(8)]
    out = [_turned(v, t) for t in turns]
    norm = float(np.linalg.norm(v))
    if norm > 0:
        out += [_turned(v, t) * (bound / norm) for t in turns]
    return out


def break_designed_relations(nominal: Chain, tilts, shifts, angle_bound: float,
                             length_bound: float):
    """Tilts and shifts ``(n, 2)`` (as :func:`kinmodels.kinematics.sampling.displace_chain` takes
    them) that break every designed relation between consecutive axes of ``nominal`` by at least
    :data:`BROKEN_FRACTION` of its bound (``angle_bound`` rad, ``length_bound`` a length).

    Drawn errors of equal size and direction keep a relation exactly (two parallel axes
    tilted alike stay parallel). Joint by joint, a draw that breaks the relations with the
    previous joint by enough is kept as drawn; otherwise the first of its
    :func:`_candidates` that does is taken. Tilts come first (they move the lines too), then
    the shifts of the lines. Pure: the same draws give the same errors."""
    tilts = np.array(tilts, dtype=float)
    shifts = np.array(shifts, dtype=float)
    length = nominal.characteristic_length()
    relations: dict[int, list[str]] = {}
    for i, relation in designed_relations(nominal):
        relations.setdefault(i, []).append(relation)
    bases = [np.array(perpendicular_basis(j.axis)) for j in nominal.joints]  # (2, 3) each
    axes = np.array([rotation_from_vector(t @ e) @ j.axis
                     for t, e, j in zip(tilts, bases, nominal.joints)])
    points = nominal.points + np.einsum("ki,kij->kj", shifts, np.array(bases))

    def margin(k, wanted, u, p) -> float:
        """How much more than needed joint k (axis u, point p) breaks its relations with k-1
        (the least over ``wanted``; negative if one is not broken enough)."""
        worst = np.inf
        for relation in wanted:
            need = BROKEN_FRACTION * (angle_bound if relation != "intersecting"
                                      else length_bound / length)
            got, _ = _broken_by(relation, axes[k - 1], u, points[k - 1], p, length)
            worst = min(worst, got - need)
        return worst

    for phase in ("tilt", "shift"):
        for k in range(1, nominal.n):
            wanted = [r for r in relations.get(k - 1, [])
                      if (r == "intersecting") == (phase == "shift")]
            if not wanted:
                continue
            joint, e = nominal.joints[k], bases[k]
            best = None
            for v in _candidates(tilts[k] if phase == "tilt" else shifts[k],
                                 angle_bound if phase == "tilt" else length_bound):
                u = rotation_from_vector(v @ e) @ joint.axis if phase == "tilt" else axes[k]
                p = points[k] if phase == "tilt" else joint.point + v @ e
                score = margin(k, wanted, u, p)
                if best is None or score > best[0]:
                    best = (score, v, u, p)
                if score >= 0:
                    break
            _, v, axes[k], points[k] = best
            (tilts if phase == "tilt" else shifts)[k] = v
    return tilts, shifts


def away_from_gimbal_lock(case: Case, margin: float) -> Case:
    """``case`` with its tool turned about its own z axis by the first eighth of a turn that
    puts the tool's x axis ``margin`` rad from the lines of the last joint axis and of the
    base z axis (:func:`~kinmodels.conformance.describe.tool_gimbal_clearance`); ``case``
    itself if it is clear already (or if no eighth turn clears it). Deterministic, so a draw
    keeps its place in the seeded sample."""
    if tool_gimbal_clearance(case.chain) >= margin:
        return case
    for m in range(1, 8):
        chain = case.chain.with_tool(np.asarray(case.chain.tool) @ rot_z(np.pi / 4 * m))
        if tool_gimbal_clearance(chain) >= margin:
            return replace(case, chain=chain,
                           details={**case.details, "tool_turned_rad": np.pi / 4 * m})
    return case
