"""Tests of the ``mooring`` convention (zero-reference model, plugins/mooring.py)."""

import numpy as np
import pytest
from kinmodels.plugins.mooring import Mooring

from kinmodels.errors import ParameterError
from kinmodels.kinematics.sampling import random_chain

#: Forward-kinematics agreement with the canonical chain, relative to L = characteristic length
#: (and in rad). Extraction is exact, so only rounding remains (~1e-16 per operation, amplified
#: by at most ~1e4 where a construction divides by the 1e-4 misalignment of near_parallel); any
#: wrong rule, sign or frame gives errors of order L. 1e-10 separates the two by decades.
FK_TOL = 1e-10

MODEL = Mooring()
#: Closed forms of O(1) quantities: a few ulps of rounding; 1e-12 leaves margin.
CLOSED_FORM_TOL = 1e-12


def test_parameter_layout():
    names = MODEL.parameter_names("RP")
    assert names == ("u1_x", "u1_y", "u1_z", "r1_x", "r1_y", "r1_z", "u2_x", "u2_y", "u2_z",
                     "tool_x", "tool_y", "tool_z", "tool_rx", "tool_ry", "tool_rz")


def seed_eq5(u, phi):
    """The seed's eq. 5 written out entry by entry (V = 1 - cos, S = sin, C = cos). The seed's
    scan prints the (2, 1) entry as u_x u_y V + u_x S; Rodrigues' formula (and orthogonality)
    needs u_x u_y V + u_z S, which is used here."""
    ux, uy, uz = u
    s, c, v = np.sin(phi), np.cos(phi), 1 - np.cos(phi)
    return np.array([[ux * ux * v + c, ux * uy * v - uz * s, ux * uz * v + uy * s],
                     [ux * uy * v + uz * s, uy * uy * v + c, uy * uz * v - ux * s],
                     [ux * uz * v - uy * s, uy * uz * v + ux * s, uz * uz * v + c]])


def test_single_joint_is_the_seed_screw_matrix():
    """One revolute joint: T(q) = S(q) T0 with S of eq. 4, [R, r - R r]."""
    rng = np.random.default_rng(5)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    r = rng.uniform(-1, 1, 3)
    params = np.concatenate([u, r, np.zeros(6)])
    for phi in rng.uniform(-np.pi, np.pi, 5):
        rot = seed_eq5(u, phi)
        expect = np.eye(4)
        expect[:3, :3], expect[:3, 3] = rot, r - rot @ r
        assert np.max(np.abs(MODEL.forward(params, [phi], "R") - expect)) <= CLOSED_FORM_TOL


def test_planar_rp_closed_form():
    """Joint 1 about z through (1, 0, 0), joint 2 sliding along x, tool at (2, 0, 0) at zero:
    p = (1, 0, 0) + Rz(q1) ((1 + q2), 0, 0)."""
    params = np.zeros(MODEL.parameter_count("RP"))
    params[:6] = [0, 0, 1, 1, 0, 0]
    params[6:9] = [1, 0, 0]
    params[9] = 2.0
    q = np.array([[0.3, 0.5], [-2.0, -0.25]])
    t = MODEL.forward(params, q, "RP")
    expect = np.stack([1 + (1 + q[:, 1]) * np.cos(q[:, 0]), (1 + q[:, 1]) * np.sin(q[:, 0]),
                       np.zeros(2)], axis=1)
    assert np.max(np.abs(t[:, :3, 3] - expect)) <= CLOSED_FORM_TOL


def test_axis_enters_by_its_direction_and_its_line(random_cases):
    """A scaled u and a point moved along the axis describe the same robot."""
    rng = np.random.default_rng(3)
    chain = random_chain(rng, "RRPR")
    p = MODEL.from_screw(chain)
    p2 = p.copy()
    p2[0:3] *= 2.5
    p2[3:6] += 0.7 * p[0:3]
    q = random_cases.readings(rng, chain)
    assert np.max(np.abs(MODEL.forward(p2, q, chain.structure)
                         - MODEL.forward(p, q, chain.structure))) <= FK_TOL


def test_zero_axis_is_a_parameter_error():
    p = np.zeros(MODEL.parameter_count("R"))
    with pytest.raises(ParameterError, match="'u1_x'"):
        MODEL.forward(p, [0.0], "R")
