"""Private helpers of :mod:`kinmodels.conformance.strategies`: up-front validation of options
(raising :class:`hypothesis.errors.InvalidArgument` that names the option and its value) and
the simple, shrink-friendly draws the strategies are built from."""

from __future__ import annotations

import functools
import math

import numpy as np
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from kinmodels.errors import StructureError
from kinmodels.kinematics.sampling import perpendicular_basis
from kinmodels.kinematics.screw import pose_from_vector
from kinmodels.kinematics.structure import MAX_JOINTS, check_structure

#: Distance of the tool origin from the base origin (units of L): it keeps the chain's
#: characteristic length at least L/2 even when every point shrinks to the origin.
TOOL_DISTANCE = (0.5, 1.0)


def _bad(name, value, why):
    raise InvalidArgument(f"{name}={value!r}: {why}")


def _integer(name, value, low, high):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        _bad(name, value, "expected an integer")
    if not low <= value <= high:
        _bad(name, value, f"expected an integer in [{low}, {high}]")
    return int(value)


def _real(name, value, low=None, high=None, *, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        _bad(name, value, "expected a real number")
    value = float(value)
    if not math.isfinite(value):
        _bad(name, value, "expected a finite number")
    if positive and value <= 0:
        _bad(name, value, "expected a positive number")
    if (low is not None and value < low) or (high is not None and value > high):
        _bad(name, value, f"expected a number in [{low}, {high}]")
    return value


def _range(lo_name, lo, hi_name, hi, low, high):
    lo = _real(lo_name, lo, low, high, positive=True)
    hi = _real(hi_name, hi, low, high, positive=True)
    if lo > hi:
        raise InvalidArgument(f"{lo_name}={lo!r} is larger than {hi_name}={hi!r}")
    return lo, hi


def _joints(min_joints, max_joints, need):
    lo = _integer("min_joints", min_joints, 1, MAX_JOINTS)
    hi = _integer("max_joints", max_joints, 1, MAX_JOINTS)
    if hi < need:
        _bad("max_joints", max_joints, f"a consecutive axis pair needs at least {need} joints")
    if lo > hi:
        raise InvalidArgument(f"min_joints={min_joints!r} is larger than max_joints={max_joints!r}")
    return max(lo, need), hi


def _structure(structure, need):
    try:
        check_structure(structure)
    except StructureError as exc:
        _bad("structure", structure, str(exc))
    if len(structure) < need:
        _bad("structure", structure, f"a consecutive axis pair needs at least {need} joints")
    return structure


def _pairs(structure, revolute):
    """0-based pairs ``(i, i + 1)`` of ``structure``, both revolute if ``revolute``."""
    return [i for i in range(len(structure) - 1) if not revolute or structure[i:i + 2] == "RR"]


#: The draw primitives, built once per set of arguments: building a Hypothesis strategy on every
#: draw (its argument checks and cache lookup) cost as much as drawing the float itself.
_floats = functools.lru_cache(maxsize=512)(st.floats)
_integers = functools.lru_cache(maxsize=512)(st.integers)
_sampled = functools.lru_cache(maxsize=512)(st.sampled_from)  # of tuples or strings


@functools.lru_cache(maxsize=1)
def _default_registry():
    from kinmodels.model.registry import load_registry  # loaded once, on first use

    return load_registry()


def _direction(draw):
    """A unit vector: uniform ``z`` and azimuth (Archimedes), shrinking toward the x axis."""
    z = draw(_floats(-1.0, 1.0))
    phi = draw(_floats(-math.pi, math.pi))
    s = math.sqrt(max(0.0, 1.0 - z * z))
    return np.array([s * math.cos(phi), s * math.sin(phi), z])


def _across(draw, u):
    """A unit vector perpendicular to ``u``, at a drawn azimuth about it."""
    e1, e2 = perpendicular_basis(u)
    psi = draw(_floats(-math.pi, math.pi))
    return math.cos(psi) * e1 + math.sin(psi) * e2


def _log_uniform(draw, low, high):
    """``10 ** e`` for a float exponent ``e`` (so Hypothesis shrinks the exponent), clipped to
    ``[low, high]`` against the round-off of ``10 ** log10(x)``."""
    e = draw(_floats(math.log10(low), math.log10(high)))
    return min(max(10.0 ** e, low), high)


def _arrays(draw, structure, length):
    """Generic axes, and points in ``[-L, L]^3`` moved to the line's foot (nearest the base
    origin; zero for prismatic joints): the same lines, as :class:`Chain` stores them."""
    axes = np.array([_direction(draw) for _ in structure])
    points = np.zeros((len(structure), 3))
    for k, kind in enumerate(structure):
        if kind == "R":
            p = np.array([draw(_floats(-length, length)) for _ in range(3)])
            points[k] = p - np.dot(p, axes[k]) * axes[k]
    return axes, points


def _tool(draw, length):
    distance = draw(_floats(*TOOL_DISTANCE)) * length
    translation = _direction(draw) * distance
    rotation = _direction(draw) * draw(_floats(0.0, math.pi))
    return pose_from_vector(np.concatenate([translation, rotation]))


@st.composite
def _structure_and_pair(draw, structure, lo, hi, revolute):
    if structure is not None:
        return structure, draw(_sampled(tuple(_pairs(structure, revolute))))
    n = draw(_integers(lo, hi))
    i = draw(_integers(0, n - 2))
    kinds = [draw(_sampled("RP")) for _ in range(n)]
    if revolute:
        kinds[i] = kinds[i + 1] = "R"
    return "".join(kinds), i


