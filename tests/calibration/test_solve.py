"""kinmodels.calibration.solve: a fit of many readings starts its solve of all of them from the
pass its choice of unknowns made at the few readings' solution (Objective.jacobian_and_start),
to the fit it reaches from its own start there."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration import (
    CalibrationProblem,
    FitOptions,
    calibrate,
    solve,
    trust_region,
)
from kinmodels.calibration.simulate import simulate
from kinmodels.calibration.tall import ReducedRows, stacked_r
from kinmodels.robots import resolve_nominal

SIGMA = 5e-5
MARKERS = {"t": [0.05, 0.0, 0.1]}
#: The same iterates from a start reduced with its residuals: its R factor differs from the
#: solver's own by round-off (1e-16 relative), which the steps carry to the end at most
#: amplified by the condition number (~1e6): far below the standard deviations.
SAME_START = 1e-6
#: J^T J and J^T f of the reduced start against the solver's own: two Householder QRs of the
#: same rows agree to round-off of the largest entry.
SAME_GRAM = 1e-12


def _fit(registry, robot, meas):
    return calibrate(CalibrationProblem.from_measurements(
        registry.model("mdh"), resolve_nominal(robot), meas,
        FitOptions(sigma_position=SIGMA, markers=MARKERS)))


def test_the_solve_of_all_readings_starts_from_the_choices_pass(registry, monkeypatch):
    robot = registry.robot("puma560")
    meas = simulate(robot.chain(), count=400, test_count=0, kind="point", seed=5,
                    markers=MARKERS, position_noise=SIGMA,
                    limits=robot.joint_limits()).measurements
    monkeypatch.setattr(solve, "COARSE_READINGS", 60)  # the few: 60 of 400
    monkeypatch.setattr(solve, "COARSE_FROM", 120)
    monkeypatch.setattr(trust_region, "TALL_RATIO", 2)  # every Jacobian of all readings tall
    monkeypatch.setattr(trust_region, "TALL_MIN_ROWS", 0)
    starts = []
    real = trust_region.least_squares

    def spy(fun, x0, jac, *, j0=None, f0=None, **kw):
        if isinstance(j0, ReducedRows):  # J^T J and J^T f as the solver's own pass gives
            starts.append(j0)
            r = stacked_r(jac(x0), f0)
            np.testing.assert_allclose(j0.r.T @ j0.r, r.T @ r, rtol=0,
                                       atol=SAME_GRAM * np.max(np.abs(r.T @ r)))
        return real(fun, x0, jac, j0=j0, f0=f0, **kw)

    monkeypatch.setattr(solve, "least_squares", spy)
    reduced = _fit(registry, robot, meas)
    assert starts  # the frames-only fit keeps its unknowns at the few's end
    monkeypatch.setattr(solve.Objective, "jacobian_and_start",
                        lambda self, x, loss: (self.full_jacobian(x), None))
    own = _fit(registry, robot, meas)
    assert [e.status for e in reduced.estimates] == [e.status for e in own.estimates]
    for a, b in zip(reduced.estimates, own.estimates):
        if a.status == "identified":
            assert abs(a.value - b.value) <= SAME_START * a.std, (a.name, a.value, b.value)
    assert reduced.nfev == own.nfev
    assert reduced.residual_scale == pytest.approx(own.residual_scale, rel=1e-12)
    np.testing.assert_allclose([e.std for e in reduced.estimates],
                               [e.std for e in own.estimates], rtol=SAME_START)
