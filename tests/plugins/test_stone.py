"""Tests of the ``stone`` convention (Stone's S-model, plugins/stone.py)."""

import numpy as np
import pytest
from kinmodels.plugins.stone import Stone, s_decompose, s_link

MODEL = Stone()
#: Entries of products of O(1) matrices agree to a few ulps; 1e-12 leaves margin.
CLOSED_FORM_TOL = 1e-12


def test_parameter_count_and_layout():
    names = MODEL.parameter_names("RPR")
    assert len(names) == 6 + 6 * 2 + 6
    assert names[6:12] == ("theta1", "d1", "a1", "alpha1", "beta1", "b1")
    roles = {p.name: p.role for p in MODEL.parameters("RPR")}
    assert roles["theta1"] == "offset" and roles["d2"] == "offset" and roles["theta2"] == "link"


def test_planar_2r_closed_form():
    """Planar 2R arm, link lengths L1, L2, with the second frame turned by beta and raised by b
    (the two S-model additions): x = L1 c1 + L2 cos(q1 + beta + q2), z = b, yaw q1+beta+q2."""
    l1, l2, beta, b = 0.7, 0.4, 0.3, 0.25
    params = np.zeros(MODEL.parameter_count("RR"))
    params[6:12] = [0.0, 0.0, l1, 0.0, beta, b]
    params[12] = l2  # tool_x
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, size=(10, 2))
    t = MODEL.forward(params, q, "RR")
    phi = q[:, 0] + beta + q[:, 1]
    expect = np.stack([l1 * np.cos(q[:, 0]) + l2 * np.cos(phi),
                       l1 * np.sin(q[:, 0]) + l2 * np.sin(phi), np.full(10, b)], axis=1)
    assert np.max(np.abs(t[:, :3, 3] - expect)) <= CLOSED_FORM_TOL
    assert np.max(np.abs(t[:, 0, 0] - np.cos(phi))) <= CLOSED_FORM_TOL
    assert np.max(np.abs(t[:, 1, 0] - np.sin(phi))) <= CLOSED_FORM_TOL


@pytest.mark.parametrize("seed", range(20))
def test_link_decomposition_is_exact_and_dh_shaped(seed):
    """s_decompose inverts s_link, and its DH part places x on the common normal: for a
    random S-link with a > 0, the recovered (d, a, alpha) equal the ones put in, up to the
    DH sign symmetry (theta + pi, a, -alpha)."""
    rng = np.random.default_rng(seed)
    p6 = np.concatenate([rng.uniform(-3, 3, 1), rng.uniform(-1, 1, 1), rng.uniform(0.1, 1, 1),
                         rng.uniform(-3, 3, 3)])
    p6[5] = rng.uniform(-1, 1)
    t = s_link(p6)
    out = s_decompose(t, 1.0)
    assert np.max(np.abs(s_link(out) - t)) <= CLOSED_FORM_TOL
    assert abs(out[1] - p6[1]) <= 1e-9 and abs(out[2] - p6[2]) <= 1e-9
    assert abs(abs(out[3]) - abs(p6[3])) <= 1e-9


def test_coincident_axes_rule():
    """Coincident consecutive axes: theta = 0, a = 0 and alpha in {0, pi}."""
    out = s_decompose(s_link([0.0, 0.0, 0.0, np.pi, 0.4, 0.3]), 1.0)
    assert out[0] == 0.0 and out[2] == 0.0 and abs(abs(out[3]) - np.pi) < 1e-12
