"""Hypothesis strategies drawing robot geometries, for your own tests and for the harness.

Each ``*_cases`` strategy draws a :class:`Case`: a canonical
:class:`~kinmodels.kinematics.chain.Chain`, its family (one of :data:`FAMILIES`), a description in
words and the numbers behind it in ``details``. Lengths are relative to a characteristic length
``L`` (``length=``; the catalogue uses each robot's own), angles are in radians. Example::

    from hypothesis import given
    from kinmodels.conformance import strategies as ks

    @given(ks.near_parallel_cases(max_angle=1e-6))
    def test_round_trip(case):
        params = my_model.from_screw(case.chain)  # on failure the report shows the Case
        ...

Near a geometry, :func:`perturbed_chains` draws chains and :func:`perturb_chain` moves one
deterministically along a direction of the ``4R + 2P + 6`` geometry directions (to measure how
much a convention amplifies a small change); :func:`joint_configurations` draws joint readings.

Every option is keyword-only and checked when the strategy is built (a bad one raises
:class:`hypothesis.errors.InvalidArgument` naming it). Draws are simple (floats, integers,
``sampled_from``) so that failures shrink to meaningful examples: directions shrink toward the
x axis, points toward the base origin, structures toward ``"RR..."``, a misalignment or a
distance toward a round power of ten (its base-10 exponent is drawn as a float).

The geometry itself is pure numpy, shared with :func:`kinmodels.kinematics.sampling.random_chain`:
:func:`~kinmodels.kinematics.sampling.impose_relation` and
:func:`~kinmodels.kinematics.sampling.displace_chain`.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument
from hypothesis.extra import numpy as hnp

from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.sampling import (
    displace_chain,
    impose_relation,
    perturb_chain,
    perturbation_components,
    perturbation_dimension,
)
from kinmodels.kinematics.screw import rotation_about_axis
from kinmodels.kinematics.structure import MAX_JOINTS

from ._draws import (
    _across,
    _arrays,
    _bad,
    _default_registry,
    _direction,
    _floats,
    _integer,
    _joints,
    _log_uniform,
    _pairs,
    _range,
    _real,
    _sampled,
    _structure,
    _structure_and_pair,
    _tool,
)
from .cases import (
    GENERIC_FRAME,
    Case,
    away_from_gimbal_lock,
    break_designed_relations,
    drawn_case,
    only_the_drawn_pair,
)
from .describe import NEAR, pair_relations, tool_gimbal_clearance

__all__ = [
    "FAMILIES", "SPECIAL_RELATIONS", "DEFAULT_ANGLE_ERROR", "DEFAULT_LENGTH_ERROR", "Case",
    "GENERIC_FRAME",
    "structures", "generic_cases", "near_parallel_cases", "near_intersecting_cases",
    "special_cases", "catalogue_cases", "perturbed_chains", "perturb_chain",
    "perturbation_dimension", "perturbation_components", "joint_configurations", "cases",
]

FAMILIES = ("generic", "near-parallel", "near-intersecting", "special", "catalogue")
#: The exact relations of :func:`special_cases`; those of :data:`LINE_RELATIONS` need two
#: revolute joints (a prismatic joint has a direction but no line).
SPECIAL_RELATIONS = ("parallel", "intersecting", "perpendicular", "coincident")
LINE_RELATIONS = ("intersecting", "coincident")
#: Manufacturing errors of :func:`catalogue_cases` (see its docstring for the sources):
#: largest axis misalignment (rad, 0.1 deg) and largest line/tool displacement (units of L).
DEFAULT_ANGLE_ERROR = 1.7e-3
DEFAULT_LENGTH_ERROR = 1e-3
#: Each manufacturing error is at least this fraction of its bound.
MIN_ERROR_FRACTION = 0.1
#: Intersecting and nearly intersecting axes cross at an angle in [pi/6, 5pi/6] (rad), so that
#: they are far from parallel and the distance between the lines is well conditioned.
MIN_CROSSING = math.pi / 6
#: Generic tools keep their x axis at least this angle (rad) from the lines of the last joint
#: axis and of the base z axis (:func:`~kinmodels.conformance.describe.tool_gimbal_clearance`),
#: so that the tool's roll-pitch-yaw angles relative to the last joint's frame or to the base
#: are that far from gimbal lock (pitch +-pi/2): the margin of the "nearly" relations.
TOOL_GIMBAL_MARGIN = NEAR
#: Distance between the lines of near-parallel axes drawn with ``offset=True`` (units of L).
OFFSET_RANGE = (0.05, 1.0)


# ----------------------------------------------------------------------------- strategies
def structures(*, min_joints=1, max_joints=8, kinds="RP"):
    """Structure strings such as ``"RRPRRR"`` of ``min_joints`` to ``max_joints`` joints whose
    kinds are taken from ``kinds`` (``"RP"``, ``"R"`` or ``"P"``); shrinks toward ``"R"``."""
    lo, hi = _joints(min_joints, max_joints, 1)
    if not isinstance(kinds, str) or not kinds or set(kinds) - {"R", "P"}:
        _bad("kinds", kinds, "expected a non-empty string of 'R' and 'P'")
    letters = sorted(set(kinds), key=kinds.index)
    return st.integers(lo, hi).flatmap(
        lambda n: st.lists(st.sampled_from(letters), min_size=n, max_size=n).map("".join))


def generic_cases(*, structure=None, min_joints=1, max_joints=8, length=1.0):
    """Chains in a workspace of characteristic length ``L = length``: uniform axis directions,
    axis points in ``[-L, L]^3``, a tool pose at ``L/2`` to ``L`` from the base origin with any
    orientation but roll-pitch-yaw gimbal lock (:data:`TOOL_GIMBAL_MARGIN`). ``structure``
    fixes the joint kinds (then ``min_joints``/``max_joints`` are not used). The chain's
    characteristic length lies between ``L/2`` and ``2 sqrt(3) L``."""
    lo, hi = _joints(min_joints, max_joints, 1)
    length = _real("length", length, positive=True)
    fixed = None if structure is None else _structure(structure, 1)
    kinds = st.just(fixed) if fixed else structures(min_joints=lo, max_joints=hi)

    @st.composite
    def draw_case(draw):
        s = draw(kinds)
        axes, points = _arrays(draw, s, length)
        case = drawn_case("generic", s, axes, points, _tool(draw, length), length,
                          f"generic geometry, L = {length:g}", {"relation": "generic"})
        return away_from_gimbal_lock(case, TOOL_GIMBAL_MARGIN)

    # generic means away from the special sets the other families are about: no consecutive
    # axes parallel, intersecting or perpendicular, exactly or nearly (see conformance.describe),
    # and a tool whose roll-pitch-yaw angles are TOOL_GIMBAL_MARGIN from their singularity
    # (turned there by away_from_gimbal_lock; the filter only catches what no turn clears)
    return draw_case().filter(lambda case: not pair_relations(case.chain)
                              and tool_gimbal_clearance(case.chain) >= TOOL_GIMBAL_MARGIN)


def near_parallel_cases(*, min_angle=1e-10, max_angle=1e-2, offset=None, structure=None,
                        min_joints=2, max_joints=8, length=1.0):
    """Generic chains but for two consecutive axes nearly parallel (or antiparallel): the
    misalignment is log-uniform in ``[min_angle, max_angle]`` rad (at most pi/4). With
    ``offset=True`` the two (revolute) lines are ``OFFSET_RANGE`` x L apart along their common
    normal; with ``offset=False`` they intersect (the case where the Denavit-Hartenberg common
    normal jumps); with ``None`` either, or a pair with a prismatic joint (directions only)."""
    min_angle, max_angle = _range("min_angle", min_angle, "max_angle", max_angle, 0, math.pi / 4)
    if offset not in (None, True, False):
        _bad("offset", offset, "expected True, False or None")
    revolute = offset is not None
    lo, hi = _joints(min_joints, max_joints, 2)
    length = _real("length", length, positive=True)
    if structure is not None and not _pairs(_structure(structure, 2), revolute):
        _bad("structure", structure, f"offset={offset!r} needs two consecutive revolute joints")
    pick = _structure_and_pair(structure, lo, hi, revolute)

    @st.composite
    def draw_case(draw):
        s, i = draw(pick)
        axes, points = _arrays(draw, s, length)
        angle = _log_uniform(draw, min_angle, max_angle)
        sign = draw(_sampled((1.0, -1.0)))
        helper = _across(draw, axes[i])
        has_offset = offset if offset is not None or s[i:i + 2] != "RR" else draw(st.booleans())
        gap = along = slide = None
        if has_offset is not None:
            gap = draw(_floats(*OFFSET_RANGE)) if has_offset else 0.0
            along, slide = (draw(_floats(-1.0, 1.0)) for _ in range(2))
        axes, points = impose_relation(
            axes, points, i, "near_parallel", length=length, size=angle, sign=sign,
            helper=helper, offset=None if gap is None else gap * length,
            along=(along or 0.0) * length, slide=(slide or 0.0) * length)
        kind = "antiparallel" if sign < 0 else "parallel"
        text = f"joints {i + 1} and {i + 2} nearly {kind}: misalignment {angle:.2g} rad"
        if gap is None:
            text += f" ({s[i:i + 2]}: directions only)"
        else:
            text += f", offset {gap:.2g} L" if gap else ", lines intersect"
        details = {"relation": "near-parallel", "joints": (i + 1, i + 2),
                   "misalignment_rad": angle, "antiparallel": sign < 0, "offset_over_L": gap,
                   "along_over_L": along}
        return drawn_case("near-parallel", s, axes, points, _tool(draw, length), length, text,
                          details)

    return draw_case().filter(only_the_drawn_pair)


def near_intersecting_cases(*, min_distance=1e-10, max_distance=1e-2, structure=None,
                            min_joints=2, max_joints=8, length=1.0):
    """Generic chains but for two consecutive revolute axes whose lines cross at an angle in
    ``[pi/6, 5 pi/6]`` (far from parallel) and pass at a distance log-uniform in
    ``[min_distance L, max_distance L]`` (``max_distance`` at most 1)."""
    min_d, max_d = _range("min_distance", min_distance, "max_distance", max_distance, 0, 1.0)
    lo, hi = _joints(min_joints, max_joints, 2)
    length = _real("length", length, positive=True)
    if structure is not None and not _pairs(_structure(structure, 2), True):
        _bad("structure", structure, "nearly intersecting lines need two consecutive "
             "revolute joints")
    pick = _structure_and_pair(structure, lo, hi, True)

    @st.composite
    def draw_case(draw):
        s, i = draw(pick)
        axes, points = _arrays(draw, s, length)
        distance = _log_uniform(draw, min_d, max_d)
        crossing = draw(_floats(MIN_CROSSING, math.pi - MIN_CROSSING))
        axes[i + 1] = rotation_about_axis(_across(draw, axes[i]), crossing) @ axes[i]
        along, slide = (draw(_floats(-1.0, 1.0)) for _ in range(2))
        axes, points = impose_relation(axes, points, i, "near_intersecting", length=length,
                                       size=distance, along=along * length,
                                       slide=slide * length)
        text = (f"joints {i + 1} and {i + 2} nearly intersecting: lines {distance:.2g} L "
                f"apart, crossing at {math.degrees(crossing):.0f} deg")
        details = {"relation": "near-intersecting", "joints": (i + 1, i + 2),
                   "distance_over_L": distance, "crossing_angle_rad": crossing,
                   "along_over_L": along}
        return drawn_case("near-intersecting", s, axes, points, _tool(draw, length), length,
                          text, details)

    return draw_case().filter(only_the_drawn_pair)


def special_cases(*, relations=SPECIAL_RELATIONS, structure=None, min_joints=2, max_joints=8,
                  length=1.0):
    """Generic chains but for one exact relation, drawn from ``relations``, between two
    consecutive axes: ``parallel`` (or antiparallel) directions, ``perpendicular`` directions,
    ``intersecting`` lines (crossing at pi/6 to 5 pi/6) or ``coincident`` lines (the last two
    between revolute joints). Exact up to round-off."""
    names = (relations,) if isinstance(relations, str) else relations
    if not isinstance(names, (tuple, list)) or not names:
        _bad("relations", relations, f"expected a non-empty list of {SPECIAL_RELATIONS}")
    for r in names:
        if r not in SPECIAL_RELATIONS:
            _bad("relations", relations, f"unknown relation {r!r}; known: {SPECIAL_RELATIONS}")
    lo, hi = _joints(min_joints, max_joints, 2)
    length = _real("length", length, positive=True)
    names = list(dict.fromkeys(names))
    if structure is not None:
        names = [r for r in names if _pairs(_structure(structure, 2), r in LINE_RELATIONS)]
        if not names:
            _bad("structure", structure, f"relations {relations!r} need two consecutive "
                 "revolute joints")

    @st.composite
    def draw_case(draw):
        relation = draw(_sampled(tuple(names)))
        s, i = draw(_structure_and_pair(structure, lo, hi, relation in LINE_RELATIONS))
        axes, points = _arrays(draw, s, length)
        u = axes[i]
        kw = {"sign": 1.0, "helper": None, "along": 0.0, "slide": 0.0}
        if relation in ("parallel", "coincident"):
            kw["sign"] = draw(_sampled((1.0, -1.0)))
        if relation == "perpendicular":
            kw["helper"] = _across(draw, u)
        details = {"relation": relation, "joints": (i + 1, i + 2)}
        text = f"joints {i + 1} and {i + 2} exactly {relation}"
        if relation == "intersecting":
            crossing = draw(_floats(MIN_CROSSING, math.pi - MIN_CROSSING))
            axes[i + 1] = rotation_about_axis(_across(draw, u), crossing) @ u
            details["crossing_angle_rad"] = crossing
            text = f"joints {i + 1} and {i + 2} intersect, crossing at " \
                   f"{math.degrees(crossing):.0f} deg"
        if relation in LINE_RELATIONS:
            kw["along"] = draw(_floats(-1.0, 1.0)) * length
            details["along_over_L"] = kw["along"] / length
        if relation == "intersecting":
            kw["slide"] = draw(_floats(-1.0, 1.0)) * length
        if relation in ("parallel", "coincident") and kw["sign"] < 0:
            details["antiparallel"] = True
            text += " (antiparallel)"
        axes, points = impose_relation(axes, points, i, relation, length=length, **kw)
        return drawn_case("special", s, axes, points, _tool(draw, length), length, text, details)

    return draw_case().filter(only_the_drawn_pair)


def catalogue_cases(*, robots=None, angle_error=DEFAULT_ANGLE_ERROR,
                    length_error=DEFAULT_LENGTH_ERROR, registry=None):
    """Catalogue robots as nominal geometries with manufacturing errors: every axis tilted by
    up to ``angle_error`` rad about its point nearest the base origin, every revolute line then
    moved by up to ``length_error * L`` (L: the nominal chain's characteristic length), the
    tool pose moved by up to ``length_error * L`` and turned by up to ``angle_error``. Each
    error has a drawn size (a tenth of its bound to the bound) and direction, and every
    relation the robot is designed with between consecutive axes (parallel, perpendicular,
    intersecting, coincident) is broken by at least a tenth of its bound
    (:func:`~kinmodels.conformance.cases.break_designed_relations`): equal draws, which
    Hypothesis favours, would keep two parallel axes exactly parallel.

    ``robots``: names (or one name) from ``registry.robots``, None for all; ``registry``:
    a :class:`~kinmodels.model.registry.Registry`, by default ``load_registry()`` (loaded once).
    ``details["nominal"]`` is the nominal chain.

    Defaults, 0.1 deg (1.7e-3 rad) and 1e-3 L (0.84 mm on the UR5, 0.2 mm on the SO-100),
    are per-axis errors of the size quoted for serial arms. Drawn with them, the catalogue
    arms' tool is off the nominal by a median 0.4 mm (SO-100) to 3 mm (Panda) over random
    configurations, at most ~8 mm: the size of the errors of uncalibrated arms:

    * nominal against factory-calibrated UR5/UR5e/UR3e DH parameters: up to a couple of
      millimetres at the tool (worst under 3 mm), 2 to 10 mm reported on the UR forum
      (robotics.stackexchange.com/questions/109557, "Deviation from real vs nominal DH
      parameters");
    * uncalibrated Franka Panda and KUKA arms: mean absolute error of the order of 10 mm,
      0.2 mm after calibration (Franzese, Spahn, Kober, Della Santina, "MUKCa: accurate and
      affordable cobot calibration without external measurement devices", arXiv:2503.12584);
    * manufacturing errors quoted for a 6-axis arm: a 400.0 mm link measuring 400.12 mm, axes
      misaligned by 0.03 deg (Mech-Mind, "Calibration methods for robot arms: achieving
      accurate positioning");
    * simulated uncalibrated 6-DoF arm: 14.6 mm and 4.05 deg mean error (Lembono,
      Suarez-Ruiz, Pham, "SCALAR", arXiv:1803.00747), an upper end.
    """
    angle_error = _real("angle_error", angle_error, 0.0, 0.1)
    length_error = _real("length_error", length_error, 0.0, 0.1)
    registry = _default_registry() if registry is None else registry
    if not hasattr(registry, "robots"):
        _bad("registry", registry, "expected a kinmodels Registry (with .robots)")
    known = sorted(registry.robots)
    names = known if robots is None else [robots] if isinstance(robots, str) else robots
    if not isinstance(names, (list, tuple)) or not names:
        _bad("robots", robots, f"expected a non-empty list of robot names from {known}")
    for name in names:
        if name not in registry.robots:
            _bad("robots", robots, f"unknown robot {name!r}; the catalogue has {known}")

    def error(draw, bound, count):  # ``count`` components, total size in [bound/10, bound]
        # never exactly zero: a manufactured robot has some error everywhere (the nominal
        # geometry itself, with its exact parallel axes, is what the other families are about)
        size = bound * draw(_floats(MIN_ERROR_FRACTION, 1.0))
        if count == 3:
            return _direction(draw) * size
        psi = draw(_floats(-math.pi, math.pi))
        return np.array([math.cos(psi), math.sin(psi)]) * size

    @st.composite
    def draw_case(draw):
        name = draw(_sampled(tuple(names)))
        nominal = registry.robots[name].chain()
        L = nominal.characteristic_length()
        tilts = np.array([error(draw, angle_error, 2) for _ in nominal.joints])
        shifts = np.array([error(draw, length_error * L, 2) if j.kind == "R" else np.zeros(2)
                           for j in nominal.joints])
        dp, dr = error(draw, length_error * L, 3), error(draw, angle_error, 3)
        tilts, shifts = break_designed_relations(nominal, tilts, shifts, angle_error,
                                                 length_error * L)
        chain = displace_chain(nominal, tilts, shifts, dp, dr)
        tilt, shift = np.linalg.norm(tilts, axis=1).max(), np.linalg.norm(shifts, axis=1).max()
        if max(tilt, shift, np.linalg.norm(dp), np.linalg.norm(dr)) == 0:
            text = f"{name} (L = {L:.3g} m) as designed, without manufacturing errors"
        else:
            text = (f"{name} (L = {L:.3g} m) with manufacturing errors: axis tilts up to "
                    f"{tilt:.2g} rad, line shifts up to {shift * 1e3:.2g} mm, tool moved "
                    f"{np.linalg.norm(dp) * 1e3:.2g} mm and turned {np.linalg.norm(dr):.2g} rad")
        details = {"structure": nominal.structure, "relation": "catalogue", "robot": name,
                   "nominal": nominal, "angle_error_rad": angle_error,
                   "length_error_over_L": length_error, "max_tilt_rad": float(tilt),
                   "max_shift_over_L": float(shift / L),
                   "tool_translation_over_L": float(np.linalg.norm(dp) / L),
                   "tool_rotation_rad": float(np.linalg.norm(dr))}
        return Case(chain, "catalogue", f"{nominal.structure}; {text}", details, L)

    return draw_case()


# ----------------------------------------------------------------------------- perturbations
def perturbed_chains(chain: Chain, *, size: float):
    """Chains near ``chain``: :func:`perturb_chain` along a drawn direction (its components
    shrink to 0, i.e. toward one basis direction) by a drawn fraction of ``size``: every axis
    turned by at most ``size`` rad, every revolute line and the tool moved by at most
    ``size * L`` and the tool turned by at most ``size`` rad."""
    if not isinstance(chain, Chain):
        _bad("chain", chain, "expected a kinmodels Chain")
    size = _real("size", size, 0.0, 1.0)
    k = perturbation_dimension(chain.structure)

    @st.composite
    def draw_chain(draw):
        v = np.array([draw(_floats(-1.0, 1.0)) for _ in range(k)])
        norm = np.linalg.norm(v)
        direction = v / norm if norm > 1e-150 else np.eye(k)[0]
        return perturb_chain(chain, direction, draw(_floats(0.0, 1.0)) * size)

    return draw_chain()


def joint_configurations(n, *, count=None, low=-math.pi, high=math.pi):
    """Joint readings in ``[low, high]``: arrays ``(n,)``, or ``(count, n)`` if ``count``."""
    n = _integer("n", n, 1, MAX_JOINTS)
    count = None if count is None else _integer("count", count, 1, 100_000)
    low, high = _real("low", low), _real("high", high)
    if low >= high:
        raise InvalidArgument(f"low={low!r} must be smaller than high={high!r}")
    shape = (n,) if count is None else (count, n)
    return hnp.arrays(np.float64, shape, elements=st.floats(low, high, width=64))


_BY_FAMILY = dict(zip(FAMILIES, (generic_cases, near_parallel_cases, near_intersecting_cases,
                                 special_cases, catalogue_cases)))


def cases(family, **options):
    """The strategy of ``family`` (one of :data:`FAMILIES`) built with ``options``."""
    if not isinstance(family, str) or family not in _BY_FAMILY:
        _bad("family", family, f"expected one of {FAMILIES}")
    build = _BY_FAMILY[family]
    accepted = inspect.signature(build).parameters
    for name, value in options.items():
        if name not in accepted:
            raise InvalidArgument(f"{name}={value!r} is not an option of family {family!r}; "
                                  f"its options: {sorted(accepted)}")
    return build(**options)
