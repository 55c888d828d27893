"""Diagnoses that say what is true: a stated noise in the wrong unit (which leaves the
standard deviations as they are), outliers listed only beyond their bound (studentized
residuals against a steady robust variance), and the quantiles behind them."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate, quantiles, uncertainty
from kinmodels.calibration.simulate import simulate
from kinmodels.errors import ParameterError
from kinmodels.robots import resolve_nominal

#: The smoke job's noise: 0.05 mm and 0.05 mrad.
SIGMA = 5e-5
#: The unit slip of the issue: a noise meant in millimetres given as a bare number (metres).
SLIP = 1e3
#: Standard deviations of two fits whose stated noises differ by a common factor: the fits
#: stop at points within the solver's tolerance of each other (their restart tests, judged
#: against the stated noise, differ), where the Jacobian behind the covariance differs in the
#: fourth digit (measured: 1e-4 relative); a unit slip would move them by 1000x.
SAME_STD = 1e-2


def _fit(registry, meas, robot, **kw):
    return calibrate(CalibrationProblem.from_measurements(
        registry.model("dh"), resolve_nominal(robot), meas, FitOptions(**kw)))


@pytest.fixture(scope="module")
def puma_poses(registry):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=20, test_count=10, position_noise=SIGMA,
                   orientation_noise=SIGMA, seed=4, limits=robot.joint_limits())
    return robot, sim.measurements


def test_a_noise_stated_in_the_wrong_unit_is_called_so_and_the_deviations_stand(
        registry, puma_poses):
    robot, meas = puma_poses
    right = _fit(registry, meas, robot, sigma_position=SIGMA, sigma_orientation=SIGMA)
    slipped = _fit(registry, meas, robot, sigma_position=SIGMA * SLIP,
                   sigma_orientation=SIGMA * SLIP)
    a = {e.name: e.std for e in right.estimates if e.status == "identified"}
    b = {e.name: e.std for e in slipped.estimates if e.status == "identified"}
    # which of a pair identified only as a sum (d1 + base_z) is held may differ
    common = set(a) & set(b)
    assert len(common) >= 20
    assert all(b[n] == pytest.approx(a[n], rel=SAME_STD) for n in common)
    text = " ".join(slipped.diagnoses)
    assert "standard deviations are too large" not in text
    # residuals 1000x below the stated noise are not "at" it (that note read as the opposite
    # of the one on the noise beside it)
    assert "at the stated noise" not in text and "within the stated noise" not in text
    said = [d for d in slipped.diagnoses if "times what the readings show" in d]
    assert len(said) == 1 and "check its unit" in said[0]
    factor = float(said[0].split("the stated noise is ")[1].split(" times")[0])
    assert factor == pytest.approx(1 / slipped.residual_scale, rel=1e-2)
    assert SLIP / 3 < factor < SLIP * 3
    # the held-out readings agree with the fit; they do not "confirm" a noise 1000x off
    assert "confirm the fit" not in text and "say the stated noise is too large" in text
    assert not any("times what the readings show" in d for d in right.diagnoses)


def test_one_noise_in_the_wrong_unit_is_named_as_a_wrong_weighting(registry, puma_poses):
    robot, meas = puma_poses
    res = _fit(registry, meas, robot, sigma_position=SIGMA * SLIP, sigma_orientation=SIGMA)
    said = [d for d in res.diagnoses if d.startswith("positions are fitted to")]
    assert len(said) == 1 and "weighs positions against orientations" in said[0]
    assert res.unit_scales["m"] < 0.01 < 0.3 < res.unit_scales["rad"] < 3


def test_no_outlier_is_listed_inside_its_bound(registry):
    """60 plane contacts (one row each) and 30 unknowns: the raw residuals shrink unevenly
    with their leverage, and their median put the robust variance at a quarter of the
    residual variance, listing two readings 1.4 stated sigmas out at 3.8 'sigma'."""
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=60, test_count=0, position_noise=SIGMA, kind="plane",
                   seed=0, limits=robot.joint_limits())
    # hayati, proportional at the PUMA's parallel axes 2 and 3: it reaches the minimum MDH
    # reaches (the same residual scale, 0.7514) in 15 evaluations where MDH walks its
    # valley for ~2000
    res = calibrate(CalibrationProblem.from_measurements(
        registry.model("hayati"), resolve_nominal(robot), sim.measurements,
        # no held-out folds or lower levels: the outliers are the fit's own
        FitOptions(sigma_position=SIGMA, cross_validation=False, baselines=False)))
    assert res.outliers == []
    bound = quantiles.normal_upper_quantile(uncertainty.OUTLIER_TAIL / 2)
    assert np.all(res.reading_sigmas <= bound)
    assert np.max(res.reading_sigmas) > 1.0  # the deviates are there, only inside the bound


@pytest.mark.parametrize("dof", [1, 6, 1000, 10000])
def test_quantiles_near_a_tail_of_one_come_from_the_lower_tail(dof):
    """Above a tail of 1/2 the quantile inverts the lower tail, where ``1 - tail`` is exact:
    inverting the upper tail's logarithm, round-off there, once gave 124 for scipy's 676."""
    for tail in (0.9, 1 - 1e-6, 1 - 1e-10, 1 - 1e-16):
        assert quantiles.chi2_upper_quantile(tail, dof) == pytest.approx(
            scipy.stats.chi2.isf(tail, dof), rel=1e-11)
        assert quantiles.f_upper_quantile(tail, dof, 40) == pytest.approx(
            scipy.stats.f.isf(tail, dof, 40), rel=1e-8)


def test_quantiles_at_their_edges_answer_as_scipy_or_name_the_input():
    # where w = n / (n + m x) rounds to 0 or 1 the F quantile once took log(0)
    for tail, dfn, dfd in [(1 - 1e-12, 1, 1), (1 - 1e-6, 1, 10000)]:
        assert quantiles.f_upper_quantile(tail, dfn, dfd) == pytest.approx(
            scipy.stats.f.isf(tail, dfn, dfd), rel=1e-8)
    # F(2, 1) has the closed form P(F > x) = (1 + 2x)^(-1/2), which scipy misses by 4e-5 here
    assert quantiles.f_upper_quantile(1e-12, 2, 1) == pytest.approx((1e24 - 1) / 2, rel=1e-12)
    assert np.isnan(quantiles.f_upper_quantile(np.nan, 3, 4))
    assert np.isnan(quantiles.chi2_upper_quantile(np.nan, 3))
    for dof in (2.5, 0, -1, np.nan):
        with pytest.raises(ParameterError, match="whole numbers >= 1"):
            quantiles.chi2_tail(3.0, dof)
        with pytest.raises(ParameterError, match="whole numbers >= 1"):
            quantiles.chi2_upper_quantile(0.5, dof)
    with pytest.raises(ParameterError, match="F degrees of freedom"):
        quantiles.f_upper_quantile(0.5, 0, 4)


def test_studentized_residuals_divide_by_the_leverage():
    rng = np.random.default_rng(0)
    jac = rng.normal(size=(12, 3))
    res = rng.normal(size=12)
    hat = jac @ np.linalg.solve(jac.T @ jac, jac.T)
    expected = res / np.sqrt(1 - np.diag(hat))
    assert np.allclose(uncertainty.studentized(res, jac, 12), expected, rtol=1e-12)
    # prior rows after the readings take leverage too, but are not returned
    prior = np.vstack([jac, np.eye(3)])
    hat = prior @ np.linalg.solve(prior.T @ prior, prior.T)
    expected = res / np.sqrt(1 - np.diag(hat)[:12])
    assert np.allclose(uncertainty.studentized(res, prior, 12), expected, rtol=1e-12)
    # a row the fit reproduces exactly says nothing of the noise
    exact = np.zeros((4, 1))
    exact[0, 0] = 1.0
    assert uncertainty.studentized(np.array([1e-17, 1.0, 1.0, 1.0]), exact, 4)[0] == 0.0


@pytest.mark.parametrize("dof", [1, 2, 3, 6, 90, 3001])
def test_quantiles_are_scipy_stats_ones(dof):
    assert quantiles.chi2_upper_quantile(1e-3, dof) == pytest.approx(
        scipy.stats.chi2.isf(1e-3, dof), rel=1e-12)
    assert quantiles.chi2_median(dof) == pytest.approx(scipy.stats.chi2.median(dof), rel=1e-12)
    assert quantiles.chi2_tail(4.0, dof) == pytest.approx(scipy.stats.chi2.sf(4.0, dof),
                                                          rel=1e-12)
    assert quantiles.f_upper_quantile(1e-3, dof, 40) == pytest.approx(
        scipy.stats.f.isf(1e-3, dof, 40), rel=1e-9)
    # the whole line: no mass below 0, none at infinity, nan for nan; the median as numpy's
    x = np.array([-1.0, 0.0, 1e-300, 0.5, dof, 3.0 * dof + 30, np.inf, np.nan])
    np.testing.assert_allclose(quantiles.chi2_tail(x, dof), scipy.stats.chi2.sf(x, dof),
                               rtol=1e-12, atol=0)
    for tail in (1e-9, 0.05, 0.9):
        assert quantiles.chi2_upper_quantile(tail, dof) == pytest.approx(
            scipy.stats.chi2.isf(tail, dof), rel=1e-12)
    values = np.random.default_rng(dof).normal(size=dof)
    assert quantiles.sample_median(values) == np.median(values)
    z = quantiles.normal_upper_quantile(np.array([5e-4, 0.5, 1e-300]))
    assert np.allclose(z, scipy.stats.norm.isf([5e-4, 0.5, 1e-300]), rtol=1e-12)
    assert not np.signbit(z[1])
