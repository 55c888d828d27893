"""Tests of the ``sheth_uicker`` convention (nominal + displacement links, plugins/sheth_uicker.py)."""

import numpy as np
import pytest
from kinmodels.plugins._link_frames import place_frames, relative_constants
from kinmodels.plugins.sheth_uicker import ShethUicker

from kinmodels.errors import ParameterError
from kinmodels.kinematics.chain import forward_kinematics, same_robot
from kinmodels.kinematics.sampling import random_chain
from kinmodels.kinematics.screw import hat, pose_from_vector, rot_z, trans_z

#: Forward-kinematics agreement with the canonical chain, relative to L = characteristic length
#: (and in rad). Extraction is exact, so only rounding remains (~1e-16 per operation, amplified
#: by at most ~1e4 where a construction divides by the 1e-4 misalignment of near_parallel); any
#: wrong rule, sign or frame gives errors of order L. 1e-10 separates the two by decades.
FK_TOL = 1e-10

#: Products of O(1) matrices: a few ulps of rounding; 1e-12 leaves margin.
CLOSED_FORM_TOL = 1e-12


def test_with_nominal_reproduces_chain(random_cases):
    """The round trip of test_contract.py, with a nominal of the same structure drawn after
    each case's chain: every case whose joints are drawn R or P."""
    failures = []
    for case in [c for c in random_cases.CASES if c[2] == 0]:
        rng, chain = random_cases.chain(*case, seed=52)
        model = ShethUicker.with_nominal(random_chain(rng, chain.structure))
        failures += random_cases.round_trip_failures(model, [case], fk_tol=FK_TOL, seed=52)
    assert not failures, "\n".join(failures)


def test_zero_displacement_gives_the_nominal(random_cases):
    """All displacements zero: the model is the nominal chain, exactly."""
    rng = np.random.default_rng(8)
    nominal = random_chain(rng, "RRPRR")
    model = ShethUicker.with_nominal(nominal)
    params = np.zeros(model.parameter_count("RRPRR"))
    q = random_cases.readings(rng, nominal)
    got = model.forward(params, q, "RRPRR")
    assert np.max(np.abs(got - forward_kinematics(nominal, q))) <= FK_TOL * \
        nominal.characteristic_length()
    assert same_robot(model.to_screw(params, "RRPRR"), nominal)


def test_nominal_near_chain_gives_small_displacements():
    """A chain a small rigid perturbation away from its nominal has displacements of that
    size (the point of the convention): perturb every constant by ~1e-6."""
    rng = np.random.default_rng(9)
    nominal = random_chain(rng, "RRRRRR")
    consts = relative_constants(place_frames(nominal), nominal.tool)
    model = ShethUicker(consts)
    delta = 1e-6 * rng.normal(size=6 * 7)
    actual = model.to_screw(delta, "RRRRRR")
    back = model.from_screw(actual)
    # the frame rule need not return the same displacements, but they stay of the same order
    assert np.max(np.abs(back)) <= 1e-4


def test_exact_displacement_matches_hand_product():
    """One joint: T = N1 D1 Rz(q) N2 D2, D = [rot(dt), d] built by hand (Rodrigues)."""
    rng = np.random.default_rng(10)
    n1, n2 = pose_from_vector(rng.uniform(-1, 1, 6)), pose_from_vector(rng.uniform(-1, 1, 6))
    model = ShethUicker([n1, n2])
    params = rng.uniform(-0.5, 0.5, 12)

    def disp(p6):
        w = p6[3:]
        th = np.linalg.norm(w)
        k = hat(w / th)
        out = np.eye(4)
        out[:3, :3] = np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k
        out[:3, 3] = p6[:3]
        return out

    for q in (-1.0, 0.4):
        expect = n1 @ disp(params[:6]) @ rot_z(q) @ n2 @ disp(params[6:])
        assert np.max(np.abs(model.forward(params, [q], "R") - expect)) <= CLOSED_FORM_TOL
        expect_p = n1 @ disp(params[:6]) @ trans_z(q) @ n2 @ disp(params[6:])
        assert np.max(np.abs(model.forward(params, [q], "P") - expect_p)) <= CLOSED_FORM_TOL


def test_nominal_of_wrong_length_is_refused():
    model = ShethUicker([np.eye(4)] * 3)
    with pytest.raises(ParameterError, match="nominal chain has 2 joints"):
        model.forward(np.zeros(6 * 4), np.zeros(3), "RRR")
