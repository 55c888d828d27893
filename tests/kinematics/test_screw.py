"""The screw algebra against independent computations (scipy's expm and Rotation)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from kinmodels.kinematics import screw

#: Double-precision round-off of a few chained 4x4 products of O(1) entries.
TIGHT = 1e-12

vec3 = st.lists(st.floats(-3, 3), min_size=3, max_size=3).map(np.array)
vec6 = st.lists(st.floats(-3, 3), min_size=6, max_size=6).map(np.array)


def twist_matrix(xi):
    m = np.zeros((4, 4))
    m[:3, :3] = screw.hat(xi[3:])
    m[:3, 3] = xi[:3]
    return m


@given(vec6, st.floats(-4, 4))
def test_exp_twist_is_the_matrix_exponential(xi, theta):
    assert np.allclose(screw.exp_twist(xi, theta), expm(twist_matrix(xi) * theta), atol=1e-10)


@given(vec3)
def test_rotation_vector_matches_scipy(rv):
    assert np.allclose(screw.rotation_from_vector(rv), Rotation.from_rotvec(rv).as_matrix(),
                       atol=TIGHT)


@given(vec3)
def test_rotation_vector_round_trip(rv):
    r = screw.rotation_from_vector(rv)
    back = screw.vector_from_rotation(r)
    assert np.linalg.norm(back) <= np.pi + TIGHT
    assert np.allclose(screw.rotation_from_vector(back), r, atol=1e-10)


def test_rotation_vector_at_half_turn():
    for axis in np.eye(3):
        r = screw.rotation_from_vector(np.pi * axis)
        back = screw.vector_from_rotation(r)
        assert np.allclose(np.abs(back), np.pi * axis, atol=1e-9)


@given(vec6)
@settings(max_examples=50)
def test_log_inverts_exp(xi):
    xi = xi.copy()
    if np.linalg.norm(xi[3:]) > 3.0:  # keep the angle below pi, where the log is unique
        xi[3:] *= 3.0 / np.linalg.norm(xi[3:])
    assert np.allclose(screw.log_transform(screw.exp_twist(xi, 1.0)), xi, atol=1e-9)


@given(vec6, vec6)
def test_adjoint_maps_twists_between_frames(x, xi):
    t = screw.pose_from_vector(x)
    lhs = t @ twist_matrix(xi) @ screw.inverse_transform(t)
    assert np.allclose(twist_matrix(screw.adjoint(t) @ xi), lhs, atol=1e-10)


def test_screw_matrix_is_seed_eq4_and_matches_exponential():
    rng = np.random.default_rng(3)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    r, phi, s = rng.normal(size=3), 0.7, 0.3
    # a screw of pitch s/phi about the line (u, r): twist (r x u + (s/phi) u, u) times phi
    xi = np.concatenate([np.cross(r, u) + (s / phi) * u, u])
    assert np.allclose(screw.screw_matrix(u, r, phi, s), screw.exp_twist(xi, phi), atol=TIGHT)
    # eq. 5 element (0, 1): ux uy V - uz S (the printed "- ux S" there is a scan error)
    rot = screw.rotation_about_axis(u, phi)
    v = 1 - np.cos(phi)
    assert rot[0, 1] == pytest.approx(u[0] * u[1] * v - u[2] * np.sin(phi), abs=TIGHT)


def test_batched_shapes():
    q = np.linspace(-1, 1, 7)
    assert screw.rot_x(q).shape == (7, 4, 4)
    assert screw.exp_twist(np.ones(6), q).shape == (7, 4, 4)
    assert screw.rotation_about_axis(np.array([0, 0, 1.0]), q).shape == (7, 3, 3)
    t = screw.pose_from_vector(np.random.default_rng(0).normal(size=(5, 6)))
    assert screw.inverse_transform(t).shape == (5, 4, 4)
    assert np.allclose(screw.inverse_transform(t) @ t, np.eye(4), atol=TIGHT)


def test_complex_step_gives_exact_derivative():
    # d/dx of exp_twist at a generic point, by complex step vs central differences
    rng = np.random.default_rng(1)
    xi, theta, h = rng.normal(size=6), 0.4, 1e-30
    for k in range(6):
        e = np.zeros(6)
        e[k] = 1
        cs = np.imag(screw.exp_twist(xi + 1j * h * e, theta)) / h
        fd = (screw.exp_twist(xi + 1e-6 * e, theta) - screw.exp_twist(xi - 1e-6 * e, theta)) / 2e-6
        assert np.allclose(cs, fd, atol=1e-8)


def test_elementary_rotations_match_scipy():
    for f, ax in ((screw.rot_x, "x"), (screw.rot_y, "y"), (screw.rot_z, "z")):
        assert np.allclose(f(0.3)[:3, :3], Rotation.from_euler(ax, 0.3).as_matrix(), atol=TIGHT)


def test_pose_error_small_angles_are_accurate():
    a = np.eye(4)
    b = screw.rot_z(1e-9)
    dp, dr = screw.pose_error(a, b)
    assert dp == 0 and dr == pytest.approx(1e-9, rel=1e-6)
