"""kinmodels/kinematics/twists.py and the frames of kinmodels/kinematics/serial.py: the SE(3)
left Jacobian and the pose Jacobian of a chain whose joints carry corrections on the left of
their motions, against complex step through the product itself; the pose Jacobian of many
readings, link by link, against the one product of few."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinmodels.kinematics.screw import exp_twist, hat, pose_from_vector
from kinmodels.kinematics.serial import link_frames, link_product
from kinmodels.kinematics.twists import corrected_pose_jacobian, se3_left_jacobian

#: Exact derivatives against complex step, relative to the column's norm: both are exact to
#: round-off (~1e-16 per operation on unit-scale chains, L ~ 1, a few hundred operations).
EXACT_RTOL = 1e-12
#: Complex-step size: exact to round-off for any step this small.
STEP = 1e-30


def _twist_matrix(x):
    """``hat`` of a 6-vector ``(v, w)`` as a (4, 4) matrix."""
    out = np.zeros((4, 4), dtype=np.result_type(x, float))
    out[:3, :3] = hat(x[3:])
    out[:3, 3] = x[:3]
    return out


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 32 - 1), st.sampled_from([1e-3, 0.05, 0.5, 2.0]))
def test_se3_left_jacobian_is_the_derivative_of_exp(seed, size):
    # sizes on both sides of the series switch at |w|^2 = 1e-2
    rng = np.random.default_rng(seed)
    x, dx = size * rng.normal(size=6), rng.normal(size=6)
    one = np.ones(())
    # d/dt exp(x + t dx) at t = 0 by complex step (exact to round-off)
    diff = np.imag(exp_twist(x + 1j * STEP * dx, one)) / STEP
    expected = _twist_matrix(se3_left_jacobian(x) @ dx) @ exp_twist(x, one)
    assert np.max(np.abs(diff - expected)) <= EXACT_RTOL * max(1.0, size ** 2)


def _random_chain(rng, kinds):
    n = len(kinds)
    p6 = rng.normal(size=(n + 1, 6)) * np.r_[0.4, 0.4, 0.4, 1.0, 1.0, 1.0]
    return np.array([pose_from_vector(v) for v in p6])


def _corrected_chain(rng, kinds, corrected):
    """A chain and a parameter vector: per constant ``M_i`` a left perturbation ``exp(hat(
    e_i))`` (6 parameters each), per corrected joint a twist ``A_i (q_i) @ c_i`` (6 x 2)."""
    n = len(kinds)
    consts = _random_chain(rng, kinds)
    gains = {i: rng.normal(size=(6, 2)) for i in corrected}
    k = 6 * (n + 1) + 2 * len(corrected)
    params = 0.1 * rng.normal(size=k)

    def twists(p, q):
        out = {}
        for a, i in enumerate(corrected):
            c = p[6 * (n + 1) + 2 * a:6 * (n + 1) + 2 * a + 2]
            out[i] = (np.stack([q[:, i], np.sin(q[:, i])], 1) * c) @ gains[i].T
        return out

    def forward(p, q):
        ms = np.array([exp_twist(p[6 * i:6 * i + 6], np.ones(())) @ consts[i]
                       for i in range(n + 1)])
        corr = {i: exp_twist(xi, np.ones(q.shape[0])) for i, xi in twists(p, q).items()}
        return link_product(ms, kinds, q, corr)

    return consts, params, forward, twists, gains


@pytest.mark.parametrize("kinds,corrected", [("RRR", (0, 2)), ("RPRP", (1, 3)),
                                             ("PRRRRR", (0, 1, 2, 3, 4, 5)), ("RR", ())])
def test_corrected_pose_jacobian_equals_complex_step(kinds, corrected):
    rng = np.random.default_rng(len(kinds) + len(corrected))
    n = len(kinds)
    consts, params, forward, twists, gains = _corrected_chain(rng, kinds, corrected)
    q = rng.uniform(-np.pi, np.pi, (7, n))
    ms = np.array([exp_twist(params[6 * i:6 * i + 6], np.ones(())) @ consts[i]
                   for i in range(n + 1)])
    # d(exp(e) M)/de = hat(J_l(e) de) exp(e) M: left twists J_l(e) columns, frame of M_i
    derivs = [(6 * i + np.arange(6), se3_left_jacobian(params[6 * i:6 * i + 6]).T)
              for i in range(n + 1)]
    xi = twists(params, q)
    corrections = {}
    for a, i in enumerate(corrected):
        basis = np.stack([q[:, i], np.sin(q[:, i])], 1)  # (N, 2)
        # d xi / d c_j = basis_j * gains[:, j]; twist J_l(xi) of that
        zeta = np.einsum("nst,tc,nc->ncs", se3_left_jacobian(xi[i]), gains[i], basis)
        corrections[i] = (exp_twist(xi[i], np.ones(q.shape[0])),
                          6 * (n + 1) + 2 * a + np.arange(2), zeta)
    jac = corrected_pose_jacobian(ms, kinds, q, derivs, params.size, corrections)
    poses = forward(params, q)
    for j in range(params.size):
        p = params.astype(complex)
        p[j] += 1j * STEP
        d = np.imag(forward(p, q)) / STEP
        col = np.concatenate([d[:, :3, 3], _vee_rate(d, poses)], axis=1)
        err = np.max(np.abs(jac[:, :, j] - col))
        assert err <= EXACT_RTOL * np.linalg.norm(col), (j, err)


def _vee_rate(d, poses):
    w = d[:, :3, :3] @ np.swapaxes(poses[:, :3, :3], 1, 2)
    return np.stack([w[:, 2, 1], w[:, 0, 2], w[:, 1, 0]], axis=1)


def test_link_frames_match_the_product():
    rng = np.random.default_rng(3)
    kinds = "RPR"
    consts = _random_chain(rng, kinds)
    q = rng.uniform(-1, 1, (5, 3))
    corr = {1: exp_twist(0.1 * rng.normal(size=(5, 6)), np.ones(5))}
    signs = np.array([1.0, -1.0, 1.0])
    before, after, tool = link_frames(consts, kinds, q, corr, signs)
    np.testing.assert_allclose(tool, link_product(consts, kinds, q, corr, signs), atol=1e-14)
    # the frame where joint 2 starts is M_0 J_1(q_1) M_1; after it, its correction and motion
    j1 = link_product(consts[:2], "R", q[:, :1])
    np.testing.assert_allclose(before[:, 1], j1, atol=1e-14)
    tz = np.broadcast_to(np.eye(4), (5, 4, 4)).copy()
    tz[:, 2, 3] = -q[:, 1]
    np.testing.assert_allclose(after[:, 1], j1 @ corr[1] @ tz, atol=1e-14)


def test_link_frames_are_refused_with_corrections():
    consts = np.broadcast_to(np.eye(4), (3, 4, 4))
    q = np.zeros((4, 2))
    frames = (np.empty((2, 3, 3, 4)), np.empty((2, 3, 4)))
    with pytest.raises(ValueError, match="not recorded for corrected joints"):
        link_product(consts, "RR", q, {0: np.broadcast_to(np.eye(4), (4, 4, 4))},
                     frames=frames)


def test_a_link_derivative_repeating_an_index_is_a_contract_error():
    from kinmodels.errors import ModelContractError
    from kinmodels.kinematics.twists import link_pose_jacobian

    consts = np.broadcast_to(np.eye(4), (2, 4, 4))
    twist = np.eye(6)[:2]
    with pytest.raises(ModelContractError, match="unique parameter indices"):
        link_pose_jacobian(consts, "R", np.zeros((3, 1)), [(np.array([0, 0]), twist),
                                                             (np.zeros(0, int), np.zeros((0, 6)))],
                           2)
    with pytest.raises(ModelContractError, match="unique parameter indices"):
        link_pose_jacobian(consts, "R", np.zeros((3, 1)), [(np.array([0, 5]), twist),
                                                             (np.zeros(0, int), np.zeros((0, 6)))],
                           2)


@pytest.mark.parametrize("model_name", ["mdh", "hayati", "cpc"])
def test_the_link_by_link_jacobian_is_the_one_product(registry, model_name, monkeypatch):
    """Many readings take the link-by-link sums (twists.BY_LINK_FROM), few the one product of
    all frames by all twists: the same derivatives to round-off of the same products."""
    from kinmodels.kinematics import twists

    model = registry.model(model_name)
    chain = registry.robot("puma560").chain()
    structure = model.structure_for(chain)
    params = model.from_screw(chain)
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, size=(40, chain.n))
    product = model.pose_jacobian(params, q, structure)
    monkeypatch.setattr(twists, "BY_LINK_FROM", 1)
    by_link = model.pose_jacobian(params, q, structure)
    scale = np.max(np.abs(product))
    np.testing.assert_allclose(by_link, product, rtol=0, atol=EXACT_RTOL * scale)
