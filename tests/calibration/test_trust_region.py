"""kinmodels.calibration.trust_region: the trust-region least squares a calibration runs
without scipy. Checked against scipy.optimize.least_squares (method "trf", which runs the
same algorithm without bounds) on fits with a known answer, for every loss."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from kinmodels.calibration.options import LOSSES
from kinmodels.calibration.tall import ReducedRows
from kinmodels.calibration.trust_region import least_squares
from kinmodels.errors import CalibrationError

T = np.linspace(0.0, 4.0, 60)
#: Both solvers stop at the same relative tolerance, 1e-7, from the same iterates; their
#: ends agree to round-off amplified by the last step, far below that tolerance.
AGREE = 1e-7


def _curve(noise):
    """A decaying exponential plus a sine (5 unknowns), its data and analytic Jacobian."""
    y = 2.5 * np.exp(-1.3 * T) + 0.5 * np.sin(2 * T + 0.3) + noise

    def fun(p):
        return p[0] * np.exp(-p[1] * T) + p[2] * np.sin(p[3] * T + p[4]) - y

    def jac(p):
        e, s, c = np.exp(-p[1] * T), np.sin(p[3] * T + p[4]), np.cos(p[3] * T + p[4])
        return np.stack([e, -p[0] * T * e, s, p[2] * T * c, p[2] * c], axis=1)

    return fun, jac


@pytest.mark.parametrize("loss", LOSSES)
def test_the_solver_ends_where_scipys_trf_ends(loss):
    noise = 0.01 * np.random.default_rng(1).standard_normal(T.size)
    noise[::10] += 1.0  # outliers, which the robust losses weigh down
    fun, jac = _curve(noise)
    x0 = np.array([1.0, 1.0, 1.0, 1.8, 0.0])
    tol = dict(max_nfev=200, xtol=1e-7, ftol=1e-7, gtol=1e-10, loss=loss, f_scale=0.03)
    ref = scipy.optimize.least_squares(fun, x0, jac=jac, method="trf", x_scale=1.0, **tol)
    got = least_squares(fun, x0, jac, **tol)
    assert got.nfev == ref.nfev and got.status == ref.status and got.success
    np.testing.assert_allclose(got.x, ref.x, rtol=AGREE, atol=AGREE)
    assert got.cost == pytest.approx(ref.cost, rel=AGREE)
    np.testing.assert_allclose(got.fun, ref.fun, atol=AGREE)
    assert got.njev < got.nfev or got.status == 1  # no Jacobian at the end point


def test_a_given_start_is_the_same_fit():
    fun, jac = _curve(np.zeros(T.size))
    x0 = np.array([1.0, 1.0, 1.0, 1.8, 0.0])
    tol = dict(max_nfev=100, xtol=1e-9, ftol=1e-9, gtol=1e-12)
    plain = least_squares(fun, x0, jac, **tol)
    given = least_squares(fun, x0, jac, f0=fun(x0), j0=jac(x0), **tol)
    np.testing.assert_array_equal(given.x, plain.x)
    assert (given.nfev, given.njev) == (plain.nfev, plain.njev)
    np.testing.assert_allclose(plain.x, [2.5, 1.3, 0.5, 2.0, 0.3], atol=1e-8)


def test_a_start_reduced_with_its_residuals_is_the_same_fit():
    # the R factor of [J | f] at the start (tall.ReducedRows) is all a step of the plain loss
    # needs there: the same steps as from J and f themselves, to round-off
    fun, jac = _curve(np.zeros(T.size))
    x0 = np.array([1.0, 1.0, 1.0, 1.8, 0.0])
    tol = dict(max_nfev=100, xtol=1e-9, ftol=1e-9, gtol=1e-12)
    plain = least_squares(fun, x0, jac, **tol)
    r = np.linalg.qr(np.column_stack([jac(x0), fun(x0)]), mode="r")
    reduced = least_squares(fun, x0, jac, f0=fun(x0), j0=ReducedRows(r, T.size), **tol)
    np.testing.assert_allclose(reduced.x, plain.x, rtol=AGREE, atol=0)
    assert (reduced.nfev, reduced.njev) == (plain.nfev, plain.njev)
    with pytest.raises(CalibrationError, match="no start for the soft_l1 loss"):
        least_squares(fun, x0, jac, f0=fun(x0), j0=ReducedRows(r, T.size), loss="soft_l1",
                      **tol)


def test_rosenbrock_and_the_budget():
    def fun(x):
        return np.array([10 * (x[1] - x[0] ** 2), 1 - x[0]])

    def jac(x):
        return np.array([[-20 * x[0], 10.0], [-1.0, 0.0]])

    x0 = np.array([-1.2, 1.0])
    done = least_squares(fun, x0, jac, max_nfev=500, xtol=1e-12, ftol=1e-12, gtol=1e-12)
    np.testing.assert_allclose(done.x, [1.0, 1.0], atol=1e-9)
    short = least_squares(fun, x0, jac, max_nfev=5, xtol=1e-12, ftol=1e-12, gtol=1e-12)
    assert short.nfev == 5 and short.status == 0 and not short.success
    assert "budget" in short.message


def test_a_step_to_non_finite_residuals_is_shortened():
    # log(x) is not finite beyond x = -1 + ..., so the first full steps from far away fail
    def fun(x):
        with np.errstate(invalid="ignore"):
            return np.array([np.log(x[0]) - 1.0, x[1] - 2.0])

    def jac(x):
        return np.array([[1 / x[0], 0.0], [0.0, 1.0]])

    done = least_squares(fun, np.array([50.0, 0.0]), jac, max_nfev=200, xtol=1e-12,
                         ftol=1e-14, gtol=1e-14)
    np.testing.assert_allclose(done.x, [np.e, 2.0], rtol=1e-8)


def test_an_unknown_loss_is_a_calibration_error():
    with pytest.raises(CalibrationError, match="unknown loss 'l1'"):
        least_squares(lambda x: x, np.ones(2), lambda x: np.eye(2), max_nfev=5, xtol=1e-8,
                      ftol=1e-8, gtol=1e-8, loss="l1")


def test_residuals_or_a_jacobian_that_are_not_finite_are_named():
    # scipy refuses the first; an SVD of the second fails without saying why
    with pytest.raises(CalibrationError, match=r"residuals are not finite at the start "
                                               r"\(entry \(1,\) is nan\)"):
        least_squares(lambda x: np.array([x[0], np.nan]), np.ones(1),
                      lambda x: np.ones((2, 1)), max_nfev=50, xtol=1e-8, ftol=1e-8, gtol=1e-8)

    def jac(x):
        return np.array([[1.0], [np.inf if x[0] < 0.5 else 1.0]])

    with pytest.raises(CalibrationError, match=r"Jacobian is not finite at step 2 "
                                               r"\(entry \(1, 0\) is inf\)"):
        least_squares(lambda x: np.array([x[0], x[0]]), np.ones(1), jac, max_nfev=50,
                      xtol=1e-12, ftol=1e-12, gtol=1e-12)
