"""The public Hypothesis strategies: each family's geometry measured independently of how it
was built, descriptions, up-front validation, and the deterministic perturbation."""

import math

import numpy as np
import pytest
from hypothesis import Phase, find, given, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument
from kinmodels.conformance import strategies as ks

from kinmodels.errors import ShapeError
from kinmodels.kinematics.chain import Chain, same_robot
from kinmodels.kinematics.sampling import perpendicular_basis
from kinmodels.kinematics.screw import pose_error, vector_from_rotation

EPS = np.finfo(float).eps
#: Angles computed from unit vectors with O(1) entries: a cross or dot product is off by a few
#: eps (~1e-15 rad); 1e-14 rad leaves a margin of ~45 eps and is still far below the smallest
#: misalignment that matters (the default min_angle, 1e-10).
ANGLE_TOL = 1e-14
#: Lengths, in units of L, computed from coordinates up to ~6 L (the construction bounds) and
#: projections on directions good to a few eps / sin(pi/6): ~50 eps ~ 1e-14; 1e-13 leaves a
#: factor of ten and is 1000 times below the smallest default distance (1e-10 L).
LENGTH_TOL = 1e-13
#: The chain's characteristic length over L: the tool lies L/2 to L from the base origin, so at
#: least 1/2; generic points have norm <= sqrt(3) L, so at most 2 sqrt(3); a constructed pair
#: point lies within 2 L + 1 L (meet point + offset) of the origin, so at most 6.
GENERIC_LENGTH = (0.5, 2 * math.sqrt(3))
PAIR_LENGTH = (0.5, 6.0)
#: perturb_chain is exact to first order; its only second-order term is the shift of a line
#: measured across its tilted direction, |s . u'| <= |s| |tilt|, whose sum over joints is at
#: most ||delta||^2 / 2. A coefficient of 1 bounds it with a factor of two.
SECOND_ORDER = 1.0

#: Draws per case: the invariants checked hold exactly for every draw. The branches of a
#: construction are pinned by the cases' parameters (an offset or none, a structure, each
#: length and relation) or taken by a third of the draws or more (a prismatic pair,
#: antiparallel axes), which 30 draws all miss with probability below 1e-5.
FAST = settings(max_examples=30, deadline=None)


_BUILT: dict = {}


def built(factory, **options):
    """``factory(**options)``, built once per arguments and then drawn from again: every call
    of a factory defines an ``@st.composite`` (Hypothesis reads its source each time, more
    than a draw costs), and the same arguments build the same strategy."""
    key = (factory, tuple(sorted((k, tuple(v) if isinstance(v, list) else v)
                                 for k, v in options.items())))
    if key not in _BUILT:
        _BUILT[key] = factory(**options)
    return _BUILT[key]


def line_angle(u1, u2):
    """Angle between two lines (undirected), in [0, pi/2]."""
    return math.atan2(np.linalg.norm(np.cross(u1, u2)), abs(np.dot(u1, u2)))


def point_line_vector(x, p, u):
    """Vector from ``x`` to the nearest point of the line ``(p, u)``."""
    d = p - x
    return d - np.dot(d, u) * u


def skew_distance(p1, u1, p2, u2):
    """Distance between two non-parallel lines, along their common normal."""
    n = np.cross(u1, u2)
    return abs(np.dot(p2 - p1, n / np.linalg.norm(n)))


def pair(case):
    i, j = case.details["joints"]
    a, b = case.chain.joints[i - 1], case.chain.joints[j - 1]
    return a, b


def check_valid(case, family, length, bounds):
    assert isinstance(case, ks.Case) and isinstance(case.chain, Chain)
    assert case.family == family and case.length == length
    assert case.details["structure"] == case.chain.structure
    assert case.description.startswith(case.chain.structure + ";")
    lo, hi = bounds
    assert lo * length * (1 - 1e-12) <= case.chain.characteristic_length() <= hi * length


# ----------------------------------------------------------------------------- families
@pytest.mark.parametrize("length", [0.01, 1.0, 50.0])
@FAST
@given(data=st.data())
def test_generic_cases_are_valid_chains_of_length_about_L(length, data):
    case = data.draw(built(ks.generic_cases, min_joints=2, max_joints=5, length=length))
    check_valid(case, "generic", length, GENERIC_LENGTH)
    assert 2 <= case.chain.n <= 5
    assert np.all(np.linalg.norm(case.chain.points, axis=1) <= math.sqrt(3) * length * (1 + 1e-12))


@pytest.mark.parametrize("options", [
    {}, {"offset": True, "length": 0.3}, {"offset": False, "length": 20.0},
    {"min_angle": 1e-12, "max_angle": 1e-9, "offset": False},
    {"min_angle": 1e-5, "max_angle": 1e-5, "structure": "RPRRP"},
])
@FAST
@given(data=st.data())
def test_near_parallel_cases_have_the_stated_misalignment_and_offset(options, data):
    case = data.draw(built(ks.near_parallel_cases, **options))
    length = options.get("length", 1.0)
    check_valid(case, "near-parallel", length, PAIR_LENGTH)
    a, b = pair(case)
    angle = line_angle(a.axis, b.axis)
    lo, hi = options.get("min_angle", 1e-10), options.get("max_angle", 1e-2)
    assert lo - ANGLE_TOL <= angle <= hi + ANGLE_TOL
    assert abs(angle - case.details["misalignment_rad"]) <= ANGLE_TOL
    assert case.details["antiparallel"] == (np.dot(a.axis, b.axis) < 0)
    gap = case.details["offset_over_L"]
    if options.get("offset") is not None:
        assert (gap > 0) == options["offset"]
    if gap is None:  # a pair with a prismatic joint: only the directions are imposed
        assert "P" in a.kind + b.kind
        return
    assert a.kind == b.kind == "R"
    # the common normal: from a point of line a to line b, perpendicular to both lines
    foot = a.point + case.details["along_over_L"] * length * a.axis
    normal = point_line_vector(foot, b.point, b.axis)
    assert abs(np.linalg.norm(normal) / length - gap) <= LENGTH_TOL
    assert abs(np.dot(normal, a.axis)) <= LENGTH_TOL * length
    assert abs(np.dot(normal, b.axis)) <= LENGTH_TOL * length
    if gap:
        assert ks.OFFSET_RANGE[0] <= gap <= ks.OFFSET_RANGE[1]
        assert f"offset {gap:.2g} L" in case.description
    else:
        assert "lines intersect" in case.description



@pytest.mark.parametrize("options", [
    {}, {"min_distance": 1e-4, "max_distance": 1e-4, "length": 3.0},
    {"structure": "PRRP", "length": 0.05},
])
@FAST
@given(data=st.data())
def test_near_intersecting_cases_pass_at_the_stated_distance(options, data):
    case = data.draw(built(ks.near_intersecting_cases, **options))
    length = options.get("length", 1.0)
    check_valid(case, "near-intersecting", length, PAIR_LENGTH)
    a, b = pair(case)
    assert a.kind == b.kind == "R"
    assert line_angle(a.axis, b.axis) >= ks.MIN_CROSSING - ANGLE_TOL  # far from parallel
    d = skew_distance(a.point, a.axis, b.point, b.axis) / length
    lo, hi = options.get("min_distance", 1e-10), options.get("max_distance", 1e-2)
    assert lo - LENGTH_TOL <= d <= hi + LENGTH_TOL
    assert abs(d - case.details["distance_over_L"]) <= LENGTH_TOL
    i, j = case.details["joints"]
    assert f"joints {i} and {j}" in case.description
    assert f"{case.details['distance_over_L']:.2g} L" in case.description


@pytest.mark.parametrize("relation", ks.SPECIAL_RELATIONS)
@FAST
@given(data=st.data())
def test_special_cases_hold_exactly(relation, data):
    case = data.draw(built(ks.special_cases, relations=[relation], length=2.0))
    check_valid(case, "special", 2.0, PAIR_LENGTH)
    assert case.details["relation"] == relation
    a, b = pair(case)
    if relation in ("parallel", "coincident"):
        assert line_angle(a.axis, b.axis) <= ANGLE_TOL
    if relation == "perpendicular":
        assert abs(np.dot(a.axis, b.axis)) <= ANGLE_TOL
    if relation == "coincident":
        assert np.linalg.norm(point_line_vector(b.point, a.point, a.axis)) <= LENGTH_TOL * 2.0
    if relation == "intersecting":
        assert line_angle(a.axis, b.axis) >= ks.MIN_CROSSING - ANGLE_TOL
        assert skew_distance(a.point, a.axis, b.point, b.axis) <= LENGTH_TOL * 2.0
    if relation in ks.LINE_RELATIONS:
        assert a.kind == b.kind == "R"
    i, j = case.details["joints"]
    assert f"joints {i} and {j}" in case.description and relation[:5] in case.description


@settings(max_examples=20, deadline=None)
@given(ks.special_cases(structure="RPR"))  # no RR pair: the directions-only relations
def test_special_cases_keep_only_the_relations_a_structure_allows(case):
    assert case.chain.structure == "RPR"
    assert case.details["relation"] in ("parallel", "perpendicular")


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_catalogue_cases_are_within_the_stated_errors(registry, data):
    case = data.draw(built(ks.catalogue_cases, registry=registry))
    nominal = registry.robot(case.details["robot"]).chain()
    assert case.details["nominal"] is nominal and case.length == nominal.characteristic_length()
    assert case.chain.structure == nominal.structure and case.family == "catalogue"
    L, angle_error = case.length, ks.DEFAULT_ANGLE_ERROR
    tilts = [line_angle(j0.axis, j1.axis) for j0, j1 in zip(nominal.joints, case.chain.joints)]
    assert abs(max(tilts) - case.details["max_tilt_rad"]) <= ANGLE_TOL
    for j0, j1 in zip(nominal.joints, case.chain.joints):
        assert line_angle(j0.axis, j1.axis) <= angle_error + ANGLE_TOL
        if j0.kind == "R":
            shift = np.linalg.norm(point_line_vector(j0.point, j1.point, j1.axis))
            assert shift <= ks.DEFAULT_LENGTH_ERROR * L + LENGTH_TOL * L
    dp, dr = pose_error(nominal.tool, case.chain.tool)
    assert dp <= ks.DEFAULT_LENGTH_ERROR * L + LENGTH_TOL * L and dr <= angle_error + ANGLE_TOL
    assert case.details["robot"] in case.description
    errors = [case.details[k] for k in ("max_tilt_rad", "max_shift_over_L",
                                        "tool_translation_over_L", "tool_rotation_rad")]
    if max(errors) == 0:
        assert "as designed, without manufacturing errors" in case.description
    else:
        assert f"{case.details['max_tilt_rad']:.2g} rad" in case.description


def test_catalogue_errors_reach_their_stated_size(registry):
    big = find(ks.catalogue_cases(robots="ur5", registry=registry),
               lambda c: c.details["max_tilt_rad"] > 0.9 * ks.DEFAULT_ANGLE_ERROR
               and c.details["max_shift_over_L"] > 0.9 * ks.DEFAULT_LENGTH_ERROR,
               # the first example that qualifies will do: shrinking it costs ~15 s
               settings=settings(max_examples=500, database=None, phases=[Phase.generate]))
    assert not same_robot(big.details["nominal"], big.chain, tol=1e-4)


@settings(max_examples=10, deadline=None)
@given(data=st.data())
def test_catalogue_without_errors_is_the_nominal_robot(registry, data):
    case = data.draw(built(ks.catalogue_cases, robots=["ur5", "so100"], angle_error=0,
                           length_error=0, registry=registry))
    assert case.details["robot"] in ("ur5", "so100")
    assert same_robot(case.details["nominal"], case.chain, tol=1e-15)


# ----------------------------------------------------------------------------- perturbations
def measured_delta(before: Chain, after: Chain) -> np.ndarray:
    """The perturbation read off the two chains, in perturb_chain's components."""
    L, out = before.characteristic_length(), []
    for j0, j1 in zip(before.joints, after.joints):
        e1, e2 = perpendicular_basis(j0.axis)
        c = np.cross(j0.axis, j1.axis)
        s = np.linalg.norm(c)
        tilt = c * (math.atan2(s, np.dot(j0.axis, j1.axis)) / s) if s > 0 else np.zeros(3)
        out += [np.dot(tilt, e1), np.dot(tilt, e2)]
        if j0.kind == "R":
            move = point_line_vector(j0.point, j1.point, j1.axis) / L
            out += [np.dot(move, e1), np.dot(move, e2)]
    out += list((after.tool[:3, 3] - before.tool[:3, 3]) / L)
    out += list(vector_from_rotation(after.tool[:3, :3] @ before.tool[:3, :3].T))
    return np.array(out)


@FAST
@given(data=st.data())
def test_perturb_chain_moves_the_geometry_by_delta_to_first_order(data):
    length = data.draw(st.sampled_from([0.2, 5.0]))
    chain = data.draw(built(ks.generic_cases, max_joints=6, length=length)).chain
    k = ks.perturbation_dimension(chain.structure)
    assert k == 4 * chain.structure.count("R") + 2 * chain.structure.count("P") + 6
    assert len(ks.perturbation_components(chain.structure)) == k
    v = np.array(data.draw(st.lists(st.floats(-1, 1), min_size=k, max_size=k)))
    if np.linalg.norm(v) < 1e-3:
        v[0] = 1.0
    direction = v / np.linalg.norm(v)
    for size in (1e-8, 1e-6, 1e-4, 1e-3):
        moved = ks.perturb_chain(chain, direction, size)
        assert moved == ks.perturb_chain(chain, direction, size)  # deterministic
        got = measured_delta(chain, moved)
        assert np.linalg.norm(got - size * direction) <= SECOND_ORDER * size**2 + LENGTH_TOL
        assert abs(np.linalg.norm(got) / size - 1) <= SECOND_ORDER * size + LENGTH_TOL / size


@FAST
@given(data=st.data())
def test_perturbed_chains_stay_within_size(data):
    chain = data.draw(built(ks.special_cases)).chain
    size = data.draw(st.sampled_from([1e-7, 1e-3]))
    moved = data.draw(ks.perturbed_chains(chain, size=size))
    L = chain.characteristic_length()
    for j0, j1 in zip(chain.joints, moved.joints):
        assert line_angle(j0.axis, j1.axis) <= size + ANGLE_TOL
        if j0.kind == "R":
            shift = np.linalg.norm(point_line_vector(j0.point, j1.point, j1.axis))
            assert shift <= (size + LENGTH_TOL) * L
    dp, dr = pose_error(chain.tool, moved.tool)
    assert dp <= (size + LENGTH_TOL) * L and dr <= size + ANGLE_TOL
    total = np.linalg.norm(measured_delta(chain, moved))
    assert total <= size * (1 + SECOND_ORDER * size) + LENGTH_TOL


def test_perturb_chain_rejects_a_bad_direction():
    chain = Chain.from_arrays("RP", np.eye(3)[:2])
    with pytest.raises(ShapeError, match="4R \\+ 2P \\+ 6"):
        ks.perturb_chain(chain, np.ones(11) / math.sqrt(11), 1e-3)
    with pytest.raises(ValueError, match="unit"):
        ks.perturb_chain(chain, np.ones(12), 1e-3)


# ----------------------------------------------------------------------------- other draws
@FAST
@given(st.data())
def test_structures_and_joint_configurations(data):
    s = data.draw(ks.structures(min_joints=3, max_joints=5, kinds="R"))
    assert 3 <= len(s) <= 5 and set(s) == {"R"}
    q = data.draw(ks.joint_configurations(4, low=-1.0, high=2.0))
    assert q.shape == (4,) and np.all((q >= -1.0) & (q <= 2.0))
    qs = data.draw(ks.joint_configurations(2, count=7))
    assert qs.shape == (7, 2) and np.all(np.abs(qs) <= math.pi)


def test_failures_shrink_to_simple_geometries():
    small = find(ks.near_parallel_cases(), lambda c: c.details["misalignment_rad"] < 1e-6,
                 # the first example that qualifies will do: shrinking it costs ~15 s
               settings=settings(max_examples=500, database=None, phases=[Phase.generate]))
    assert small.chain.structure == "RR" and small.details["joints"] == (1, 2)
    # the simplest draw, axis along x, turned by the fixed frame that keeps drawn axes off
    # the base axes
    assert np.allclose(small.chain.axes[0], ks.GENERIC_FRAME[:, 0], atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(ks.generic_cases())
def test_generic_chains_avoid_special_relations(case):
    from kinmodels.conformance.describe import pair_relations

    assert pair_relations(case.chain) == []
    # and no axis lies along a base axis (where first-frame rules are singular)
    assert np.max(np.abs(case.chain.axes)) < 1 - 1e-9


@pytest.mark.parametrize("family", ks.FAMILIES)
@settings(max_examples=5, deadline=None)
@given(data=st.data())
def test_cases_dispatches_on_the_family(family, data):
    assert data.draw(built(ks.cases, family=family)).family == family


@pytest.mark.parametrize("build, name, value", [
    (lambda: ks.near_parallel_cases(min_angle=1e-3, max_angle=1e-4), "min_angle", 1e-3),
    (lambda: ks.near_parallel_cases(min_angle=-1e-3), "min_angle", -1e-3),
    (lambda: ks.near_parallel_cases(max_angle=1.0), "max_angle", 1.0),
    (lambda: ks.near_parallel_cases(offset="yes"), "offset", "yes"),
    (lambda: ks.near_parallel_cases(max_joints=1), "max_joints", 1),
    (lambda: ks.near_parallel_cases(offset=True, structure="PRP"), "structure", "PRP"),
    (lambda: ks.near_intersecting_cases(min_distance=1e-2, max_distance=1e-3),
     "min_distance", 1e-2),
    (lambda: ks.near_intersecting_cases(min_distance=0), "min_distance", 0),
    (lambda: ks.near_intersecting_cases(max_joints=1), "max_joints", 1),
    (lambda: ks.near_intersecting_cases(structure="RPRP"), "structure", "RPRP"),
    (lambda: ks.special_cases(max_joints=1), "max_joints", 1),
    (lambda: ks.special_cases(relations=("parallel", "skew")), "relations", ("parallel", "skew")),
    (lambda: ks.special_cases(relations=["intersecting"], structure="RP"), "structure", "RP"),
    (lambda: ks.special_cases(structure="RXR"), "structure", "RXR"),
    (lambda: ks.generic_cases(length=0.0), "length", 0.0),
    (lambda: ks.generic_cases(length=float("nan")), "length", float("nan")),
    (lambda: ks.generic_cases(min_joints=5, max_joints=3), "min_joints", 5),
    (lambda: ks.structures(kinds="RX"), "kinds", "RX"),
    (lambda: ks.perturbed_chains(Chain.from_arrays("RR", np.eye(3)[:2]), size=-1.0), "size",
     -1.0),
    (lambda: ks.joint_configurations(0), "n", 0),
    (lambda: ks.joint_configurations(3, low=1.0, high=0.0), "low", 1.0),
    (lambda: ks.cases("nearly-parallel"), "family", "nearly-parallel"),
    (lambda: ks.cases("generic", min_angle=1e-3), "min_angle", 1e-3),
])
def test_bad_options_raise_when_the_strategy_is_built(build, name, value):
    with pytest.raises(InvalidArgument) as info:
        build()  # building alone raises: nothing is drawn
    assert f"{name}={value!r}" in str(info.value)


@pytest.mark.parametrize("name, value", [("robots", ["ur5", "r2d2"]), ("angle_error", -1e-3)])
def test_bad_catalogue_options_raise_when_the_strategy_is_built(registry, name, value):
    with pytest.raises(InvalidArgument) as info:
        ks.catalogue_cases(registry=registry, **{name: value})
    assert f"{name}={value!r}" in str(info.value)

