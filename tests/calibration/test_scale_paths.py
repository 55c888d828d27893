"""The paths a fit of many readings takes, checked on a small job where both can run: the start
from an evenly spread subset of the readings (kinmodels.calibration.solve.COARSE_FROM),
and the tall Jacobian reduced to its R factor for the solver's step and for the choice of
unknowns (trust_region.TALL_RATIO, TALL_MIN_ROWS). Each must end at the fit the plain path
ends at: only the way there differs."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration import (
    CalibrationProblem,
    FitOptions,
    calibrate,
    identification,
    solve,
    trust_region,
)
from kinmodels.calibration.simulate import simulate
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


def _fit(registry, robot, meas):
    return calibrate(CalibrationProblem.from_measurements(
        registry.model("mdh"), resolve_nominal(robot), meas,
        FitOptions(sigma_position=SIGMA, markers={"t": [0.05, 0.0, 0.1]})))


def _same(a, b):
    assert [e.status for e in a.estimates] == [e.status for e in b.estimates]
    for x, y in zip(a.estimates, b.estimates):
        if x.status == "identified":
            assert abs(x.value - y.value) <= SAME_FIT * x.std, (x.name, x.value, y.value)
    assert b.residual_scale == pytest.approx(a.residual_scale, rel=1e-9)


def test_a_start_from_a_subset_ends_at_the_fit_of_all_readings(registry, puma_points,
                                                               monkeypatch):
    robot, meas = puma_points
    plain = _fit(registry, robot, meas)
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
    _same(plain, coarse)
    # the fits of all readings (frames, levels and the model) started near their ends, and
    # took fewer evaluations together than the model's fit alone from the nominal; the
    # result counts the subset's evaluations too
    of_all = sum(nfev for count, nfev in seen if count == meas.count)
    assert of_all < plain.nfev and coarse.nfev > of_all


def test_a_tall_jacobian_reduced_to_its_r_factor_steps_and_chooses_alike(
        registry, puma_points, monkeypatch):
    robot, meas = puma_points
    plain = _fit(registry, robot, meas)
    monkeypatch.setattr(trust_region, "TALL_RATIO", 2)  # the solver's step and the choice
    monkeypatch.setattr(trust_region, "TALL_MIN_ROWS", 0)
    reduced = _fit(registry, robot, meas)
    _same(plain, reduced)
    assert reduced.nfev == plain.nfev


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
