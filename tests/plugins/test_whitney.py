"""Tests of the ``whitney`` convention (Whitney-Lozinski-Rourke, plugins/whitney.py).

No worked numerical example of the authors' own tables was available (see the plugin's
docstring), so the independent checks are hand-derived: the link transform written out as
explicit matrices, and two-joint geometries whose parameters follow from elementary geometry.
"""

import math

import numpy as np
import pytest
from kinmodels.plugins.dh import DH
from kinmodels.plugins.whitney import Whitney, link_transform

from kinmodels.kinematics.chain import Chain, forward_kinematics

MODEL = Whitney()

#: Forward-kinematics agreement with the canonical chain, relative to L (and in rad): every
#: frame stays within O(L) (nearest points, no common normals), so only rounding of ~1e-16 per
#: operation remains; 1e-10 leaves a wide margin and a wrong rule gives O(L) errors.
FK_TOL = 1e-10
#: Hand-derived examples: a handful of O(1) matrix products and trigonometric values, ulps only.
EXACT_TOL = 1e-13


def explicit_link(theta, x, y, z, alpha, beta) -> np.ndarray:
    """``Rz(theta) Tx(x) Ty(y) Tz(z) Rx(alpha) Ry(beta)`` multiplied out by hand: rotation
    ``Rz Rx Ry`` and translation ``Rz (x, y, z)``."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    cb, sb = math.cos(beta), math.sin(beta)
    return np.array([
        [ct * cb - st * sa * sb, -st * ca, ct * sb + st * sa * cb, ct * x - st * y],
        [st * cb + ct * sa * sb, ct * ca, st * sb - ct * sa * cb, st * x + ct * y],
        [-ca * sb, sa, ca * cb, z],
        [0.0, 0.0, 0.0, 1.0]])


def test_link_transform_matches_hand_multiplied_matrix():
    rng = np.random.default_rng(3)
    for _ in range(20):
        v = rng.uniform(-2, 2, 6)
        assert np.max(np.abs(link_transform(*v) - explicit_link(*v))) <= EXACT_TOL


def test_forward_matches_hand_built_product():
    """``B Rz(q1) A_1 Rz(q2) A_2 E`` of a 2R arm built from explicit matrices."""
    rng = np.random.default_rng(5)
    params = rng.uniform(-1, 1, MODEL.parameter_count("RR"))
    params[:6] = 0.0  # identity base and tool: B = E = I
    params[-6:] = 0.0
    q = np.array([0.4, -1.1])
    expected = (explicit_link(q[0] + params[6], *params[7:12])
                @ explicit_link(q[1] + params[12], *params[13:18]))
    assert np.max(np.abs(MODEL.forward(params, q, "RR") - expected)) <= EXACT_TOL


def test_parameter_names_and_count():
    params = MODEL.parameters("RP")
    assert [(p.name, p.unit, p.role) for p in params[6:18]] == [
        ("theta1", "rad", "offset"), ("x1", "m", "link"), ("y1", "m", "link"),
        ("z1", "m", "link"), ("alpha1", "rad", "link"), ("beta1", "rad", "link"),
        ("theta2", "rad", "link"), ("x2", "m", "link"), ("y2", "m", "link"),
        ("z2", "m", "offset"), ("alpha2", "rad", "link"), ("beta2", "rad", "link")]
    assert MODEL.parameter_count("RRRRRR") == 6 * 6 + 12


def _two_axes(u2, p2) -> Chain:
    return Chain.from_arrays("RR", [[0, 0, 1], u2], [[0, 0, 0], p2])


def test_parallel_axes_hand_derived():
    # axis 2 parallel to axis 1 through (1, 0, 0.5): the nearest point to the origin of frame
    # 1 is (1, 0, 0), theta = alpha = beta = 0
    p = MODEL.from_screw(_two_axes([0, 0, 1], [1, 0, 0.5]))
    assert np.max(np.abs(p[6:12] - [0, 1, 0, 0, 0, 0])) <= EXACT_TOL


@pytest.mark.parametrize("eps", [1e-2, 1e-4, 1e-7])
def test_tilted_parallel_axis_is_proportional(eps):
    """Axis 2 tilted by eps about y: beta = eps, and the nearest point to the origin is
    (1 - sin^2 eps, 0, -sin eps cos eps); DH's offset runs off like 1/eps instead."""
    u = [math.sin(eps), 0.0, math.cos(eps)]
    chain = _two_axes(u, [1, 0, 0])
    p = MODEL.from_screw(chain)
    s, c = math.sin(eps), math.cos(eps)
    assert np.max(np.abs(p[6:12] - [0, 1 - s * s, 0, -s * c, 0, eps])) <= EXACT_TOL
    d_dh = abs(DH().from_screw(chain)[7])
    assert d_dh > 0.5 / eps  # the contrast the model exists for


def test_perpendicular_axes_hand_derived():
    # axis 2 along y through (0.3, 0, 0.7): theta turns x onto z x y = -x (theta = pi),
    # alpha turns z onto y about -x: alpha = pi/2, beta = 0; nearest point (0.3, 0, 0.7) is
    # (-0.3, 0, 0.7) in the turned frame
    p = MODEL.from_screw(_two_axes([0, 1, 0], [0.3, 2.0, 0.7]))
    assert abs(abs(p[6]) - math.pi) <= EXACT_TOL
    assert np.max(np.abs(p[7:12] - [-0.3, 0, 0.7, math.pi / 2, 0])) <= EXACT_TOL


#: Corke's consensus PUMA 560 (the catalogue's puma560, kinmodels/robots.py), metres.
PUMA_D1, PUMA_A2, PUMA_D3, PUMA_A3, PUMA_D4 = 0.67183, 0.4318, 0.15005, 0.0203, 0.4318


def test_puma560_links_hand_derived_from_its_published_dh_table(registry):
    """Links 1-4 of the PUMA 560, derived by hand from Corke's DH table: each frame's origin
    is the nearest point of the next axis, theta turns x onto z_i x z_{i+1} for the
    perpendicular pairs (a half turn at links 3 and 4), the parallel pair 2-3 has theta =
    alpha = beta = 0."""
    p = MODEL.from_screw(registry.robot("puma560").chain())
    links = p[6:6 + 36].reshape(6, 6)
    expected = np.array([
        [0.0, 0.0, 0.0, PUMA_D1, math.pi / 2, 0.0],
        [0.0, PUMA_A2, 0.0, 0.0, 0.0, 0.0],
        [math.pi, -PUMA_A3, 0.0, PUMA_D3, math.pi / 2, 0.0],
        [math.pi, 0.0, 0.0, PUMA_D4, math.pi / 2, 0.0]])
    diff = links[:4] - expected
    diff[:, 0] = np.angle(np.exp(1j * diff[:, 0]))  # theta = +-pi are the same half turn
    assert np.max(np.abs(diff)) <= EXACT_TOL


def test_last_joint_parameters_are_zero(random_cases):
    _, chain = random_cases.chain(4, "generic", 0, stride=4000)
    p = MODEL.from_screw(chain)
    assert np.all(p[6 + 18:6 + 24] == 0.0)
    q = np.array([0.1, 0.2, -0.3, 0.4])
    assert np.allclose(MODEL.forward(p, q, chain.structure), forward_kinematics(chain, q),
                       atol=FK_TOL * chain.characteristic_length())


def test_analytic_jacobian_matches_complex_step(random_cases):
    random_cases.assert_complex_step_matches_fd(MODEL, "RPR", seed=11)
    rng = np.random.default_rng(2)
    p = rng.uniform(-1, 1, MODEL.parameter_count("RPR"))
    q = rng.uniform(-1, 1, (3, 3))
    jac = MODEL.pose_jacobian(p, q, "RPR")
    assert jac is not None and jac.shape == (3, 6, p.size)
