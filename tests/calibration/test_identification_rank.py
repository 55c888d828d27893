"""The rank, dependence and condition tools of ``kinmodels/calibration/identification.py`` on matrices
whose answer is known by construction, and on Jacobians whose columns are zero to round-off
(CPC's): the identifiable subset must not depend on memory layout, column order or round-off.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration.identification import (
    RANK_RTOL,
    condition_number,
    dependent_columns,
    fit_parameters,
    identification_jacobian,
    numerical_rank,
    unit_columns,
)


@pytest.fixture
def reg(registry):
    """The session's registry of the installed plugins (tests/conftest.py)."""
    return registry


# ----------------------------------------------------------------------------- rank tools
def _with_singular_values(rng, m, s):
    """An ``m x len(s)`` matrix ``U diag(s) V^T`` with random orthogonal U, V."""
    k = len(s)
    u, _ = np.linalg.qr(rng.standard_normal((m, k)))
    v, _ = np.linalg.qr(rng.standard_normal((k, k)))
    return u @ np.diag(s) @ v.T


@pytest.mark.parametrize("rank", [0, 1, 5, 9, 10])
def test_numerical_rank_of_constructed_matrices(rank):
    rng = np.random.default_rng(rank)
    s = np.r_[np.linspace(3, 1, rank), np.zeros(10 - rank)]
    a = _with_singular_values(rng, 40, s) if rank else np.zeros((40, 10))
    r, sv = numerical_rank(a)
    assert r == rank
    assert sv.shape == (10,) and np.all(np.diff(sv) <= 1e-12)
    if rank < 10:
        assert condition_number(a) > 1 / RANK_RTOL


def test_numerical_rank_ignores_column_units():
    """Columns in wildly different units (1e-4 ... 1e4) do not lose rank: the columns are
    scaled to unit norm before the SVD. (Beyond ZERO_COLUMN_RTOL of the largest, a column is
    round-off: see test_round_off_columns_stay_zero.)"""
    rng = np.random.default_rng(1)
    a = rng.standard_normal((30, 6)) * np.logspace(-4, 4, 6)
    assert numerical_rank(a)[0] == 6
    np.testing.assert_allclose(np.linalg.norm(unit_columns(a), axis=0), 1.0, rtol=1e-14)
    assert condition_number(a) == pytest.approx(condition_number(unit_columns(a)), rel=1e-12)
    assert condition_number(a) < 1e3  # while the raw matrix's is ~1e8
    assert np.linalg.cond(a) > 1e7


@pytest.mark.parametrize("delta, counted", [(1e-7, True), (1e-11, False)])
def test_rank_threshold_between_near_dependence_and_round_off(delta, counted):
    """Unit columns ``e1 .. e4`` and ``(e1 + delta e5)/|.|``: the smallest relative singular
    value is ~delta/2; above RANK_RTOL (1e-9) it counts, below it does not."""
    a = np.zeros((8, 5))
    a[:4, :4] = np.eye(4)
    a[0, 4], a[4, 4] = 1.0, delta
    r, sv = numerical_rank(a)
    assert r == (5 if counted else 4)
    if counted:
        # singular values of the unit pair: sqrt(1 +- c), c = 1/sqrt(1 + delta^2); 1 - c
        # without cancellation
        one_minus_c = -np.expm1(-0.5 * np.log1p(delta**2))
        ratio = np.sqrt(one_minus_c / (2 - one_minus_c))
        assert sv[-1] / sv[0] == pytest.approx(ratio, rel=1e-6)
        assert condition_number(a) == pytest.approx(1 / ratio, rel=1e-6)
    else:
        assert sv[-1] / sv[0] < RANK_RTOL


def test_dependent_columns_name_one_member_of_each_dependence():
    rng = np.random.default_rng(2)
    a = rng.standard_normal((50, 8))
    a[:, 3] = 2 * a[:, 0] - a[:, 1]  # 0, 1, 3 dependent
    a[:, 6] = -5 * a[:, 2]  # 2, 6 dependent (parallel)
    a[:, 7] = 0.0  # a parameter that does nothing
    rank, _ = numerical_rank(a)
    assert rank == 5
    dep = dependent_columns(a, rank)
    assert len(dep) == 3 and dep == sorted(dep)
    assert 7 in dep  # a zero column is always left over
    assert len(set(dep) & {0, 1, 3}) == 1 and len(set(dep) & {2, 6}) == 1
    keep = [j for j in range(8) if j not in dep]
    assert numerical_rank(a[:, keep])[0] == rank == len(keep)
    assert condition_number(a) == np.inf  # the zero column: exactly singular


def test_condition_number_is_that_of_the_unit_column_matrix():
    """Orthogonal columns of any lengths have condition 1 after column scaling."""
    a = np.diag([1.0, 10.0, 1e4, 1e-3])
    assert condition_number(a) == pytest.approx(1.0, rel=1e-14)
    a = np.array([[1.0, 1.0], [0.0, 1.0]])  # unit columns (1, 0) and (1, 1)/sqrt 2
    c = 1 / np.sqrt(2)
    assert condition_number(a) == pytest.approx(np.sqrt((1 + c) / (1 - c)), rel=1e-12)


# ----------------------------------------------------------------------------- round-off
#: A fit to noise-free poses with an identifiable subset reaches the data to round-off
#: amplified by the solver (~1e-13 L seen); a subset missing a genuine direction misses by the
#: geometry error it cannot absorb (mm for the 3e-3 L perturbation below).
FIT_TOL = 1e-9


def _cpc_case(reg, robot, seed):
    from kinmodels.conformance.strategies import perturb_chain

    from kinmodels.calibration.identification import random_configurations
    from kinmodels.kinematics.chain import forward_kinematics
    from kinmodels.kinematics.structure import complete_parameter_count

    chain = reg.robot(robot).chain()
    model = reg.model("cpc")
    structure, p0 = model.structure_for(chain), model.from_screw(chain)
    length = chain.characteristic_length()
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=complete_parameter_count(chain.structure))
    true = perturb_chain(chain, direction / np.linalg.norm(direction), 3e-3)
    q = random_configurations(model.joint_kinds(structure), 40, length, rng)
    return model, structure, p0, length, q, forward_kinematics(true, q)


@pytest.mark.parametrize("robot, seed", [("puma560", 0), ("puma560", 1), ("ur5", 1),
                                         ("ur5", 2)])
def test_identifiable_subset_of_cpc_is_independent_of_layout_and_order(reg, robot, seed):
    """CPC's Jacobian has columns that are zero to round-off (constraint directions such as
    a prismatic-free l or |b|); scaled to unit norm they became random directions, and the
    pivoted QR then picked them over genuine ones depending on the memory layout. A fit with
    such a subset ended mm away from noise-free data (or walked into b_z = -1)."""
    model, structure, p0, length, q, measured = _cpc_case(reg, robot, seed)
    jac = identification_jacobian(model, p0, q, structure, length=length)
    rank, _ = numerical_rank(jac)
    dep = dependent_columns(np.ascontiguousarray(jac), rank)
    assert dep == dependent_columns(np.asfortranarray(jac), rank)
    perm = np.random.default_rng(seed).permutation(jac.shape[1])
    dep_perm = dependent_columns(jac[:, perm], rank, priority=perm)
    assert sorted(perm[dep_perm].tolist()) == dep
    free = np.ones(p0.size, bool)
    free[dep] = False
    assert numerical_rank(jac[:, free])[0] == rank == free.sum()
    params, _ = fit_parameters(model, structure, q, measured, p0, length=length, free=free)
    miss = np.linalg.norm(model.forward(params, q, structure)[:, :3, 3] - measured[:, :3, 3],
                          axis=1)
    assert np.max(miss) <= FIT_TOL * length


def test_round_off_columns_stay_zero():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((30, 4))
    a[:, 2] = 1e-17 * rng.standard_normal(30)  # zero to round-off against O(1) columns
    unit = unit_columns(a)
    assert np.all(unit[:, 2] == 0)
    assert numerical_rank(a)[0] == 3
    assert dependent_columns(a, 3) == [2]
    assert np.asarray(unit_columns(np.zeros((5, 3)))).sum() == 0


@pytest.mark.parametrize("shape", [(0, 5), (6, 0), (0, 0)])
def test_rank_tools_on_empty_input_are_defined(shape):
    a = np.zeros(shape)
    rank, sv = numerical_rank(a)
    assert rank == 0 and sv.size == 0
    assert condition_number(a) == (1.0 if shape[1] == 0 else np.inf)
    assert dependent_columns(a, 0) == list(range(shape[1]))
