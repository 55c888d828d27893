"""Line geometry helpers (kinmodels/kinematics/geometry.py): the component formulas against numpy, and the
common normal on lines whose answer is known."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from kinmodels.kinematics.geometry import common_normal, cross3, dot3, frame, norm3, signed_angle

#: Component formulas and numpy's do the same few products in a different order: ulps of the
#: operands' scale (up to 1e3 here, so 1e3 * 1e-16 with margin).
SCALE_TOL = 1e-12

vectors = st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=3, max_size=3).map(np.array)


@given(vectors, vectors)
def test_component_formulas_equal_numpy(a, b):
    scale = max(1.0, norm3(a) * norm3(b))
    assert np.max(np.abs(cross3(a, b) - np.cross(a, b))) <= SCALE_TOL * scale
    assert abs(dot3(a, b) - float(np.dot(a, b))) <= SCALE_TOL * scale
    assert abs(norm3(a) - float(np.linalg.norm(a))) <= SCALE_TOL * max(1.0, norm3(a))


def test_cross3_is_right_handed_and_returns_an_array():
    x, y, z = np.eye(3)
    assert np.array_equal(cross3(x, y), z) and np.array_equal(cross3(y, x), -z)
    assert cross3([1, 2, 3], [4, 5, 6]).shape == (3,)


def test_common_normal_of_skew_and_parallel_lines():
    # z axis and the line through (1, 0, 0.5) along y: the normal is the x axis at z = 0.5
    t1, t2, parallel = common_normal([0, 0, 0], [0, 0, 1], [1, 2, 0.5], [0, 1, 0])
    assert not parallel and abs(t1 - 0.5) <= 1e-15 and abs(t2 + 2) <= 1e-15
    _, t2, parallel = common_normal([0, 0, 0], [0, 0, 1], [1, 0, 3], [0, 0, 1])
    assert parallel and t2 == -3.0


def test_frame_and_signed_angle():
    f = frame([1, 2, 3], [0, 0, 1], [1, 1, 0])
    assert np.allclose(f[:3, :3] @ f[:3, :3].T, np.eye(3), atol=1e-15)
    assert np.allclose(f[:3, 1], [-np.sqrt(0.5), np.sqrt(0.5), 0], atol=1e-15)
    assert abs(signed_angle([1, 0, 0], [0, 1, 0], [0, 0, 1]) - np.pi / 2) <= 1e-15


def test_cross_last_is_numpys_cross_over_broadcast_shapes():
    from kinmodels.kinematics.geometry import cross_last

    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(4, 1, 3)), rng.normal(size=(5, 3))
    assert np.array_equal(cross_last(a, b), np.cross(a, b))
