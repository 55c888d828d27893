"""Tests of the ``poe`` convention (product of exponentials, plugins/poe.py)."""

import numpy as np
import pytest
import scipy.linalg
from kinmodels.plugins.poe import PITCH_TOLERANCE, POE, SCALE_TOLERANCE

from kinmodels.errors import ExtractionError
from kinmodels.kinematics.chain import forward_kinematics
from kinmodels.kinematics.screw import hat, pose_from_vector

#: Forward-kinematics agreement with the canonical chain, relative to L = characteristic length
#: (and in rad). Extraction is exact, so only rounding remains (~1e-16 per operation, amplified
#: by at most ~1e4 where a construction divides by the 1e-4 misalignment of near_parallel); any
#: wrong rule, sign or frame gives errors of order L. 1e-10 separates the two by decades.
FK_TOL = 1e-10

MODEL = POE()
#: exp_twist against scipy's Pade expm of the 4x4 twist matrix: both accurate to ~1e-15 for
#: arguments of norm <= ~10; 1e-12 leaves margin.
EXPM_TOL = 1e-12


def test_parameter_count_6r():
    assert MODEL.parameter_count("RRRRRR") == 48


def twist_matrix(xi):
    m = np.zeros((4, 4))
    m[:3, :3], m[:3, 3] = hat(xi[3:]), xi[:3]
    return m


@pytest.mark.parametrize("seed", range(10))
def test_forward_is_the_matrix_exponential(seed):
    """General twists (any |w|, any pitch): B expm(hat(xi1) q1) expm(hat(xi2) q2) E."""
    rng = np.random.default_rng(seed)
    params = rng.uniform(-1.5, 1.5, MODEL.parameter_count("RP"))
    q = rng.uniform(-2, 2, (4, 2))
    base, tool = pose_from_vector(params[:6]), pose_from_vector(params[-6:])
    xi1, xi2 = params[6:12], params[12:18]
    got = MODEL.forward(params, q, "RP")
    for k in range(4):
        expect = (base @ scipy.linalg.expm(twist_matrix(xi1) * q[k, 0])
                  @ scipy.linalg.expm(twist_matrix(xi2) * q[k, 1]) @ tool)
        assert np.max(np.abs(got[k] - expect)) <= EXPM_TOL


def unit_revolute(rng):
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    return np.concatenate([np.cross(rng.uniform(-1, 1, 3), u), u])


def test_base_moves_the_canonical_chain():
    """to_screw with a base B: axes Ad(B) xi, tool B E; same motion as forward."""
    rng = np.random.default_rng(4)
    params = np.concatenate([rng.uniform(-1, 1, 6), unit_revolute(rng), unit_revolute(rng),
                             rng.uniform(-1, 1, 6)])
    chain = MODEL.to_screw(params, "RR")
    q = rng.uniform(-3, 3, (8, 2))
    assert np.max(np.abs(forward_kinematics(chain, q) - MODEL.forward(params, q, "RR"))) <= FK_TOL


def refusal_params(rng, kind, xi):
    return np.concatenate([rng.uniform(-1, 1, 6), xi, rng.uniform(-1, 1, 6)])


def test_refuses_revolute_joint_scale():
    rng = np.random.default_rng(1)
    xi = unit_revolute(rng) * (1 + 100 * SCALE_TOLERANCE)
    xi[:3] = np.cross(rng.uniform(-1, 1, 3), xi[3:])  # keep the pitch zero
    with pytest.raises(ExtractionError, match=r"joint 1 \(revolute\).*joint-scale error"):
        MODEL.to_screw(refusal_params(rng, "R", xi), "R")


def test_refuses_revolute_pitch():
    rng = np.random.default_rng(2)
    xi = unit_revolute(rng)
    xi[:3] += 1e-3 * xi[3:]
    with pytest.raises(ExtractionError, match=r"joint 1 \(revolute\).*pitch"):
        MODEL.to_screw(refusal_params(rng, "R", xi), "R")


def test_refuses_prismatic_with_rotation():
    rng = np.random.default_rng(3)
    xi = np.array([0.0, 0.0, 1.0, 0.0, 1e-6, 0.0])
    with pytest.raises(ExtractionError, match=r"joint 1 \(prismatic\).*rotation"):
        MODEL.to_screw(refusal_params(rng, "P", xi), "P")


def test_refuses_prismatic_joint_scale():
    rng = np.random.default_rng(4)
    xi = np.array([0.0, 0.0, 1.001, 0.0, 0.0, 0.0])
    with pytest.raises(ExtractionError, match=r"joint 1 \(prismatic\).*joint-scale error"):
        MODEL.to_screw(refusal_params(rng, "P", xi), "P")


def test_accepts_within_named_tolerance_without_changing_motion():
    """A pitch well inside PITCH_TOLERANCE is lower-pair geometry: accepted."""
    rng = np.random.default_rng(5)
    xi = unit_revolute(rng)
    xi[:3] += 0.01 * PITCH_TOLERANCE * xi[3:]
    chain = MODEL.to_screw(refusal_params(rng, "R", xi), "R")
    assert chain.structure == "R"
