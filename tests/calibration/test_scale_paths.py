"""The paths a fit of many readings takes, checked on a small job where both can run: the start
from an evenly spread subset of the readings (kinmodels.calibration.solve.COARSE_FROM),
and the tall Jacobian reduced to its R factor for the solver's step and for the choice of
unknowns (trust_region.TALL_RATIO, TALL_MIN_ROWS), accumulated block by block of readings
(tall.BLOCK_READINGS) for the solver, the choice, the covariance and the leverages. Each must
end at the fit the plain path ends at: only the way there differs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kinmodels.calibration import (
    CalibrationProblem,
    FitOptions,
    calibrate,
    identification,
    solve,
    tall,
    trust_region,
)
from kinmodels.calibration.simulate import simulate
from kinmodels.errors import CalibrationError
from kinmodels.kinematics.chain import forward_kinematics
from kinmodels.robots import resolve_nominal

SIGMA = 5e-5
#: Two fits to the same minimum stop within the solver's tolerance (1e-7 relative) of it: far
#: inside their standard deviations (a thousandth of one).
SAME_FIT = 1e-3


@pytest.fixture(scope="module")
def puma_points(registry):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=400, test_count=0, kind="point", seed=5,
                   markers={"t": [0.05, 0.0, 0.1]}, position_noise=SIGMA,
                   limits=robot.joint_limits())
    return robot, sim.measurements


def _fit(registry, robot, meas, loss="linear", **options):
    return calibrate(CalibrationProblem.from_measurements(
        registry.model("mdh"), resolve_nominal(robot), meas,
        FitOptions(sigma_position=SIGMA, markers={"t": [0.05, 0.0, 0.1]}, loss=loss,
                   **options)))


def _same(a, b):
    assert [e.status for e in a.estimates] == [e.status for e in b.estimates]
    for x, y in zip(a.estimates, b.estimates):
        if x.status == "identified":
            assert abs(x.value - y.value) <= SAME_FIT * x.std, (x.name, x.value, y.value)
    assert b.residual_scale == pytest.approx(a.residual_scale, rel=1e-9)


def _predicted(result, meas) -> np.ndarray:
    """The positions ``(N, 3)`` of the fitted robot's marker at the readings' joints."""
    poses = result.frame @ forward_kinematics(result.chain, meas.q)
    return poses[:, :3, :3] @ result.markers["t"] + poses[:, :3, 3]


@pytest.fixture(scope="module")
def plain_fits(registry, puma_points):
    """The fit of the plain path by loss (computed when first asked for), and the readings:
    for the robust loss with a blunder of 200 sigmas at reading 37, which it leaves out."""
    robot, meas = puma_points
    blunder = dataclasses.replace(meas, positions=meas.positions + np.where(
        np.arange(meas.count)[:, None] == 37, [0.01, 0.0, 0.0], 0.0))
    fits = {}

    def fit(loss):
        job = meas if loss == "linear" else blunder
        if loss not in fits:
            fits[loss] = _fit(registry, robot, job, loss)
        return fits[loss], job
    return fit


def test_a_start_from_a_subset_ends_at_the_fit_of_all_readings(registry, puma_points,
                                                               plain_fits, monkeypatch):
    robot, meas = puma_points
    plain, _ = plain_fits("linear")
    seen = []
    real = solve.solve

    def counting(obj, *args, **kw):
        sol = real(obj, *args, **kw)
        seen.append((obj.problem.meas.count, sol.nfev))
        return sol

    monkeypatch.setattr(solve, "COARSE_READINGS", 60)
    monkeypatch.setattr(solve, "COARSE_FROM", 120)
    monkeypatch.setattr(solve, "solve", counting)
    coarse = _fit(registry, robot, meas)
    assert 60 in {count for count, _ in seen}  # the subsets were fitted first
    # the same robot, to a thousandth of the noise at every reading, with as many unknowns
    # identified; where two unknowns move the readings only together (a6 and tool_x here),
    # which of them is held is the pivoting's near-tie at the point where it is chosen
    assert coarse.rank == plain.rank and len(coarse.identified) == len(plain.identified)
    assert np.max(np.abs(_predicted(coarse, meas) - _predicted(plain, meas))) < SAME_FIT * SIGMA
    assert coarse.residual_scale == pytest.approx(plain.residual_scale, rel=1e-9)
    # the fits of all readings (frames, levels and the model) started near their ends, and
    # took fewer evaluations together than the model's fit alone from the nominal; the
    # result counts the subset's evaluations too
    of_all = sum(nfev for count, nfev in seen if count == meas.count)
    assert of_all < plain.nfev and coarse.nfev > of_all


#: The covariance from the R factor and from the whole Jacobian: the same SVD to round-off of
#: a condition number ~1e6 (1e-16 * 1e6^2 relative on the smallest directions' variance, far
#: less on the standard deviations printed).
SAME_SPREAD = 1e-6


#: The solver's steps that fork (one in this many, from the first): a fork costs ~20 ms and
#: a fit takes ~110 steps. A child computes its half of the blocks with the same code on the
#: same numbers, so a step it took part in is bit for bit the step without it, and a wrong
#: half at any forked step moves the fit; the choice of unknowns, the covariance, the restart
#: test and the leverages fork at every pass.
FORK_STEPS = 8


def _forks_at_some_steps(monkeypatch) -> dict:
    """Fork at every pass of a fit of two blocks except the solver's steps, of which one in
    :data:`FORK_STEPS`; each fork checked to be the child's (this process computed only the
    first half: no fall-back to computing the second itself). Returns the forks counted."""
    from kinmodels.io import table_columns

    real, real_step = table_columns.in_two_processes, trust_region.stacked_r
    forks = {"steps": 0, "other": 0}
    step = {"n": 0, "in": False}

    def in_two_processes(func, first, second, parallel=True):
        fork = parallel and (not step["in"] or step["n"] % FORK_STEPS == 1)
        asked = []

        def traced(indices):
            asked.append(indices)  # in this process only: the child's list is its own
            return func(indices)

        out = real(traced, first, second, parallel=fork)
        if fork:
            assert asked == [first], "the forked child did not answer"
            forks["steps" if step["in"] else "other"] += 1
        return out

    def stacked_r(*args, **kw):
        step["n"] += 1
        step["in"] = True
        try:
            return real_step(*args, **kw)
        finally:
            step["in"] = False

    monkeypatch.setattr(table_columns, "in_two_processes", in_two_processes)
    monkeypatch.setattr(trust_region, "stacked_r", stacked_r)
    return forks


@pytest.mark.parametrize("block, loss, forked", [(16_384, "linear", False),
                                                 (200, "linear", True), (200, "soft_l1", False)])
def test_a_tall_jacobian_reduced_to_its_r_factor_steps_and_chooses_alike(
        registry, puma_points, plain_fits, monkeypatch, block, loss, forked):
    robot, _ = puma_points
    plain, meas = plain_fits(loss)
    monkeypatch.setattr(trust_region, "TALL_RATIO", 2)  # the solver's step and the choice
    monkeypatch.setattr(trust_region, "TALL_MIN_ROWS", 0)
    monkeypatch.setattr(tall, "BLOCK_READINGS", block)  # one block, or two
    if forked:  # the second block computed by a forked child (the lower levels' fits,
        # which change nothing of the model's, are left out)
        monkeypatch.setattr(tall, "PARALLEL_ROWS", 0)
        forks = _forks_at_some_steps(monkeypatch)
    reduced = _fit(registry, robot, meas, loss, baselines=not forked)
    if forked:  # every pass but the solver's steps forked, and a step every FORK_STEPS
        assert forks["other"] >= 4 and forks["steps"] >= 8, forks
    _same(plain, reduced)
    assert reduced.nfev == plain.nfev
    np.testing.assert_allclose([e.std for e in reduced.estimates],
                               [e.std for e in plain.estimates], rtol=SAME_SPREAD)
    assert reduced.condition_number == pytest.approx(plain.condition_number, rel=SAME_SPREAD)
    # the leverages streamed block by block name the same readings, as many sigmas out
    assert [(o.index, o.excluded) for o in reduced.outliers] == \
        [(o.index, o.excluded) for o in plain.outliers]
    np.testing.assert_allclose([o.sigmas for o in reduced.outliers],
                               [o.sigmas for o in plain.outliers], rtol=SAME_SPREAD)
    if loss != "linear":
        assert 37 in [o.index for o in plain.outliers]


def test_blocks_stack_to_the_r_factor_of_the_whole_matrix():
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(230, 5)) * [1.0, 1e-6, 3.0, 1e-11, 2.0]
    f, w = rng.normal(size=230), rng.uniform(0.5, 2.0, size=230)
    blocks = tall.RowBlocks(5, (64, 64, 64, 38), lambda i: jac[64 * i:64 * i + 64])
    r = tall.stacked_r(blocks, f, w)
    whole = np.column_stack([jac * w[:, None], f])
    norms = np.linalg.norm(whole, axis=0)
    np.testing.assert_allclose(r.T @ r, whole.T @ whole, rtol=0,
                               atol=1e-14 * np.outer(norms, norms).max())
    # the leverages of the rows, streamed, are the hat matrix's diagonal
    u, s, vt = np.linalg.svd(jac[:, [0, 2, 4]], full_matrices=False)
    h = tall.leverages(blocks, [0, 2, 4], vt.T, s, 200)
    np.testing.assert_allclose(h, np.sum(u[:200] ** 2, axis=1), rtol=1e-12)


def test_a_tall_skinny_qr_keeps_every_column_s_inner_products(monkeypatch):
    rng = np.random.default_rng(6)
    a = rng.normal(size=(1000, 5)) * [1.0, 1e-6, 3.0, 1e-11, 2.0]
    monkeypatch.setattr(tall, "LEAF_ROWS", 8)  # leaves of 4 x 5 = 20 rows: 50 of them
    r = tall.block_r(a)
    assert r.shape == (5, 5) and np.allclose(r, np.triu(r))
    gram, norms = a.T @ a, np.linalg.norm(a, axis=0)
    # backward stable as one Householder QR: each inner product to round-off of its columns'
    # norms, the column 1e-11 of the largest included
    assert np.all(np.abs(r.T @ r - gram) <= 1e-14 * np.outer(norms, norms))
    np.testing.assert_allclose(np.linalg.norm(r, axis=0), norms, rtol=1e-13)
    short = a[:30]  # one leaf: the plain QR
    np.testing.assert_array_equal(tall.block_r(short), np.linalg.qr(short, mode="r"))


def test_the_r_factor_of_a_few_columns_asked_for_is_theirs_alone():
    rng = np.random.default_rng(7)
    jac = np.zeros((200, 6))
    jac[:, [1, 4]] = rng.normal(size=(200, 2)) * [1.0, 1e-9]  # the others not asked for
    blocks = tall.RowBlocks(6, (64, 64, 72), lambda i: jac[64 * i:64 * i + (72 if i == 2 else 64)])
    r = solve._tall_of(blocks, *solve._columns_r(blocks, [1, 4])).r
    norms = np.linalg.norm(jac, axis=0)
    assert r.shape == (6, 6) and not r[:, [0, 2, 3, 5]].any()
    assert np.all(np.abs(r.T @ r - jac.T @ jac) <= 1e-14 * np.outer(norms, norms))


def test_residuals_of_many_blocks_are_the_blocks_end_to_end(monkeypatch):
    sizes = (3, 5, 4, 2)
    asked = []

    def value(i):
        asked.append(i)
        return np.full(sizes[i], float(i))

    expected = np.repeat(np.arange(4.0), sizes)
    np.testing.assert_array_equal(tall.stacked_values(sizes, value), expected)
    assert asked == [0, 1, 2, 3]
    monkeypatch.setattr(tall, "PARALLEL_VALUES", 0)
    asked.clear()
    np.testing.assert_array_equal(tall.stacked_values(sizes, value), expected)
    assert asked == [0, 1]  # the child computed blocks 2 and 3


def test_two_processes_share_the_blocks_and_stack_alike(monkeypatch):
    rng = np.random.default_rng(4)
    jac, f = rng.normal(size=(230, 5)), rng.normal(size=230)
    asked = []

    def block(i):
        asked.append(i)  # in this process only: the child's list is its own
        return jac[64 * i:64 * i + 64]

    blocks = tall.RowBlocks(5, (64, 64, 64, 38), block)
    alone = tall.stacked_r(blocks, f)
    assert asked == [0, 1, 2, 3]
    monkeypatch.setattr(tall, "PARALLEL_ROWS", 0)
    asked.clear()
    both = tall.stacked_r(blocks, f)
    assert asked == [0, 1]  # the child computed blocks 2 and 3
    np.testing.assert_allclose(np.abs(both), np.abs(alone), rtol=1e-12, atol=1e-13)
    u, s, vt = np.linalg.svd(jac[:, [1, 3]], full_matrices=False)
    np.testing.assert_allclose(tall.leverages(blocks, [1, 3], vt.T, s, 230),
                               np.sum(u ** 2, axis=1), rtol=1e-12)


def test_a_block_that_is_not_finite_is_named_by_its_row():
    jac = np.ones((40, 2))
    jac[33, 1] = np.nan
    blocks = tall.RowBlocks(2, (16, 16, 8), lambda i: jac[16 * i:16 * i + 16])
    with pytest.raises(CalibrationError, match=r"entry \(33, 1\) is nan"):
        tall.stacked_r(blocks, np.zeros(40))
    jac[33, 1] = 1.0
    short = tall.RowBlocks(2, (16, 16, 9), lambda i: jac[16 * i:16 * i + 16])
    with pytest.raises(CalibrationError, match=r"block 2 .* shape \(8, 2\), not \(9, 2\)"):
        tall.stacked_r(short)


def test_the_r_factor_has_the_columns_inner_products(monkeypatch):
    jac = np.random.default_rng(0).normal(size=(50, 4)) * [1.0, 1e-6, 3.0, 1e-11]
    assert identification.gram_factor(jac) is jac  # below the limits: the matrix itself
    monkeypatch.setattr(trust_region, "TALL_RATIO", 2)
    monkeypatch.setattr(trust_region, "TALL_MIN_ROWS", 0)
    r = identification.gram_factor(jac)
    assert r.shape == (4, 4)
    gram, norms = jac.T @ jac, np.linalg.norm(jac, axis=0)
    # columnwise backward stable: each inner product to round-off of its columns' norms
    np.testing.assert_allclose(r.T @ r, gram, rtol=0, atol=1e-14 * np.outer(norms, norms).max())
    np.testing.assert_allclose(np.linalg.norm(r, axis=0), norms, rtol=1e-13)


def test_a_tall_calibration_counts_the_memory_of_one_block_not_of_the_jacobian():
    from kinmodels.calibration.setup import calibration_bytes

    # 10^6 point readings, 48 unknowns: 1.47 GB measured in blocks (docs/calibration.md), the
    # whole Jacobian's copies would be 128 bytes an entry (18 GB)
    need = calibration_bytes(10 ** 6, 3, 48)
    assert 1.47e9 < need < 0.2 * 128 * 3e6 * 48
    # below the tall limit the whole Jacobian is held and counted
    assert calibration_bytes(1000, 3, 48) > 128 * 3000 * 48
