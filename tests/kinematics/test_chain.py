"""The canonical chain: validation, normalisation, batched FK and Jacobians."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinmodels import Chain, Joint, body_jacobian, forward_kinematics, same_robot, spatial_jacobian
from kinmodels.errors import ChainError, ShapeError
from kinmodels.kinematics.chain import robot_difference
from kinmodels.kinematics.sampling import random_chain, random_structure
from kinmodels.kinematics.screw import exp_twist, inverse_transform, vee

#: Round-off of products of up to 8 rigid transforms with O(1) entries (L = 1 here).
FK_TOL = 1e-12
#: Central differences with step 1e-6: truncation ~h^2 = 1e-12, round-off ~eps/h = 1e-10.
FD_TOL = 1e-8


def naive_fk(chain, q):
    t = np.eye(4)
    for xi, qi in zip(chain.twists(), q):
        t = t @ exp_twist(xi, qi)
    return t @ chain.tool


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=40)
def test_batched_fk_matches_product_of_exponentials(seed):
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, random_structure(rng))
    q = rng.uniform(-np.pi, np.pi, size=(6, chain.n))
    batched = forward_kinematics(chain, q)
    assert batched.shape == (6, 4, 4)
    for qi, ti in zip(q, batched):
        assert np.allclose(ti, naive_fk(chain, qi), atol=FK_TOL)
    assert np.allclose(forward_kinematics(chain, q[0]), batched[0], atol=0)


def test_zero_readings_give_the_tool_pose():
    chain = random_chain(np.random.default_rng(0), "RRPRRR")
    assert np.allclose(forward_kinematics(chain, np.zeros(6)), chain.tool, atol=FK_TOL)


def test_revolute_point_is_normalised_to_closest_point():
    j = Joint("R", [0, 0, 1], [1.0, 2.0, 5.0], "j1")
    assert np.allclose(j.point, [1, 2, 0])
    assert np.dot(j.point, j.axis) == pytest.approx(0)
    assert np.all(Joint("P", [1, 0, 0], [3, 3, 3], "p").point == 0)


@pytest.mark.parametrize("axis,match", [([0, 0, 2], "length"), ([0, np.nan, 1], "non-finite"),
                                         ([0, 1], "3 components")])
def test_invalid_axes_are_refused(axis, match):
    with pytest.raises(ChainError, match=match):
        Joint("R", axis, [0, 0, 0], "j1")


def test_invalid_chains_are_refused():
    j = Joint("R", [0, 0, 1], [0, 0, 0], "j")
    with pytest.raises(ChainError, match="unique"):
        Chain((j, j))
    with pytest.raises(ChainError, match="at least one"):
        Chain(())
    bad_tool = np.eye(4)
    bad_tool[0, 0] = 2
    with pytest.raises(ChainError, match="rotation"):
        Chain((j,), bad_tool)
    with pytest.raises(ChainError, match="kind"):
        Joint("S", [0, 0, 1], [0, 0, 0], "s")


def test_chain_is_immutable():
    chain = random_chain(np.random.default_rng(1), "RR")
    with pytest.raises(ValueError):
        chain.tool[0, 3] = 1.0
    with pytest.raises(AttributeError):
        chain.joints = ()


@pytest.mark.parametrize("q", [np.zeros(3), np.zeros((2, 4)), np.zeros((2, 2, 3)),
                               np.array([0, np.nan])])
def test_joint_reading_shapes_are_checked(q):
    chain = random_chain(np.random.default_rng(2), "RP")
    with pytest.raises(ShapeError):
        forward_kinematics(chain, q)


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=25)
def test_spatial_and_body_jacobians_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, random_structure(rng))
    q = rng.uniform(-np.pi, np.pi, chain.n)
    js, jb = spatial_jacobian(chain, q), body_jacobian(chain, q)
    t = forward_kinematics(chain, q)
    tinv = inverse_transform(t)
    for i in range(chain.n):
        dq = np.zeros(chain.n)
        dq[i] = 1e-6
        dt = (forward_kinematics(chain, q + dq) - forward_kinematics(chain, q - dq)) / 2e-6
        s, b = dt @ tinv, tinv @ dt
        assert np.allclose(js[:, i], np.r_[s[:3, 3], vee(s[:3, :3])], atol=FD_TOL)
        assert np.allclose(jb[:, i], np.r_[b[:3, 3], vee(b[:3, :3])], atol=FD_TOL)


def test_jacobians_are_batched():
    chain = random_chain(np.random.default_rng(4), "RRPR")
    q = np.random.default_rng(5).normal(size=(3, 4))
    assert spatial_jacobian(chain, q).shape == (3, 6, 4)
    assert np.allclose(body_jacobian(chain, q)[1], body_jacobian(chain, q[1]), atol=FK_TOL)


def test_same_robot_detects_each_kind_of_difference():
    rng = np.random.default_rng(6)
    chain = random_chain(rng, "RRPR")
    assert same_robot(chain, Chain.from_arrays("RRPR", chain.axes, chain.points, chain.tool))
    moved = chain.points.copy()
    moved[1] += 1e-6 * np.cross(chain.axes[1], [1, 0, 0])
    assert not same_robot(chain, Chain.from_arrays("RRPR", chain.axes, moved, chain.tool))
    # sliding a point along its own axis is the same line
    slid = chain.points.copy()
    slid[0] += 0.5 * chain.axes[0]
    assert same_robot(chain, Chain.from_arrays("RRPR", chain.axes, slid, chain.tool))
    flipped = chain.axes.copy()
    flipped[2] *= -1
    assert not same_robot(chain, Chain.from_arrays("RRPR", flipped, chain.points, chain.tool))
    assert not same_robot(chain, Chain.from_arrays("RRRR", chain.axes, chain.points, chain.tool))
    assert robot_difference(chain, chain)["line_distance"] == 0


def test_the_characteristic_length_of_a_huge_chain_is_finite():
    tool = np.eye(4)
    tool[0, 3] = 1e300
    chain = Chain.from_arrays("R", [[0, 0, 1]], [[-1e300, 0, 0]], tool)
    assert chain.characteristic_length() == pytest.approx(2e300, rel=1e-15)


@pytest.mark.parametrize("name,words", [
    ("\ud800", "lone surrogate"), ("a\x07b", "control character U+0007"),
    ("a\nb", "control character U+000A"), ("", "non-empty string"), (7, "non-empty string"),
    ("x" * 257, "257 characters long"),
])
def test_a_joint_name_no_file_or_library_can_hold_is_refused(name, words):
    """A lone surrogate reached Pinocchio's C++ strings as a UnicodeEncodeError traceback; a
    control character reached a URDF that no XML parser reads back."""
    with pytest.raises(ChainError, match=re.escape(words)):
        Joint("R", np.array([0.0, 0.0, 1.0]), np.zeros(3), name)


def test_names_of_real_robots_pass():
    for name in ("shoulder_pan_joint", "panda_joint1", "Gelenk_ä", "関節1", "j" * 256):
        assert Joint("R", np.array([0.0, 0.0, 1.0]), np.zeros(3), name).name == name


def test_a_reflected_tool_is_called_a_reflection_not_deviation_0():
    tool = np.diag([-1.0, 1.0, 1.0, 1.0])
    with pytest.raises(ChainError, match="determinant -1: a reflection"):
        Chain.from_arrays("R", [[0, 0, 1]], [[0, 0, 0]], tool=tool)
    skewed = np.eye(4)
    skewed[0, 1] = 0.1
    with pytest.raises(ChainError, match="not orthonormal"):
        Chain.from_arrays("R", [[0, 0, 1]], [[0, 0, 0]], tool=skewed)
