"""The least-squares fit of ``kinmodels/calibration/identification.py`` on synthetic measurements: exact
and noisy, full pose and position only, with and without redundant parameters."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration.identification import (
    dependent_columns,
    fit_parameters,
    identification_jacobian,
    length_scales,
    numerical_rank,
    pose_residuals,
    random_configurations,
)
from kinmodels.kinematics.sampling import random_chain
from kinmodels.kinematics.screw import rotation_from_vector

#: A fit on exact synthetic poses reaches the round-off of the forward kinematics (measured
#: ~1.5e-15 L); 1e-10 L, the convention tests' tolerance, leaves five orders for conditioning
#: (cond ~ 1e2 here).
EXACT_FIT_TOL = 1e-10
#: Recovered parameters (in units of L and rad) vs the truth, for an identifiable parameter
#: set: error <= cond(J) x residual ~ 1e2 x 1e-15; 1e-9 leaves the same five orders.
PARAM_TOL = 1e-9


@pytest.fixture
def reg(registry):
    """The session's registry of the installed plugins (tests/conftest.py)."""
    return registry


def _identifiable(model, p, q, structure, length, measurement="pose"):
    """The free mask leaving out the parameters a pivoted QR calls dependent: an identifiable
    subset (redundant ones fixed at their nominal values)."""
    jac = identification_jacobian(model, p, q, structure, length=length, measurement=measurement)
    rank, _ = numerical_rank(jac)
    free = np.ones(p.size, bool)
    free[dependent_columns(jac, rank)] = False
    assert numerical_rank(jac[:, free])[0] == free.sum() == rank
    return free


@pytest.mark.parametrize("name, spec", [("mdh", ("RRRRRR", "generic", 5)), ("mdh", "puma560"),
                                        ("hayati", "ur5"), ("poe", ("RRPRRR", "generic", 6)),
                                        ("mooring", ("RP", "generic", 8))])
def test_fit_recovers_parameters_from_exact_poses(reg, name, spec):
    model = reg.model(name)
    chain = (reg.robot(spec).chain() if isinstance(spec, str)
             else random_chain(np.random.default_rng(spec[2]), spec[0], relation=spec[1]))
    rng = np.random.default_rng(21)
    structure = model.structure_for(chain)
    length = chain.characteristic_length()
    p0 = model.from_screw(chain)
    q = random_configurations(model.joint_kinds(structure), 40, length, rng)
    free = _identifiable(model, p0, q, structure, length)
    scales = length_scales(model, structure, length)
    truth = p0.copy()
    truth[free] += 1e-3 * rng.standard_normal(free.sum()) * scales[free]
    measured = model.forward(truth, q, structure)
    assert np.max(np.abs(pose_residuals(model, p0, q, structure, measured, length=length))) > 1e-4
    est, result = fit_parameters(model, structure, q, measured, p0, length=length, free=free)
    assert result.success
    res = pose_residuals(model, est, q, structure, measured, length=length)
    assert res.shape == (6 * len(q),)
    assert np.max(np.abs(res)) <= EXACT_FIT_TOL
    np.testing.assert_array_equal(est[~free], p0[~free])
    assert np.max(np.abs((est - truth) / scales)) <= PARAM_TOL
    # and the fitted model predicts poses at configurations it was not fitted on
    q_new = random_configurations(model.joint_kinds(structure), 10, length, rng)
    new = pose_residuals(model, est, q_new, structure, model.forward(truth, q_new, structure),
                         length=length)
    assert np.max(np.abs(new)) <= EXACT_FIT_TOL


def test_fit_with_redundant_parameters_still_reproduces_the_poses(reg):
    """All 36 MDH parameters free (6 redundant): LM's damping copes; the parameters are not
    unique but the poses are recovered."""
    model, chain = reg.model("mdh"), random_chain(np.random.default_rng(5), "RRRRRR")
    rng = np.random.default_rng(22)
    length = chain.characteristic_length()
    p0 = model.from_screw(chain)
    scales = length_scales(model, "RRRRRR", length)
    truth = p0 + 1e-3 * rng.standard_normal(p0.size) * scales
    q = random_configurations("RRRRRR", 40, length, rng)
    measured = model.forward(truth, q, "RRRRRR")
    est, _ = fit_parameters(model, "RRRRRR", q, measured, p0, length=length)
    assert np.max(np.abs(pose_residuals(model, est, q, "RRRRRR", measured,
                                        length=length))) <= EXACT_FIT_TOL


#: Noise of the synthetic measurements: position sigma * L, rotation sigma rad per component.
SIGMA = 1e-5
#: The least-squares residual's RMS is sigma sqrt((m - k) / m) (m rows, k free parameters);
#: its relative spread is ~ 1 / sqrt(2 (m - k)) = 0.039 for 60 poses (m - k = 330): a 20%
#: band is five standard deviations wide.
NOISE_BAND = 0.2


def test_fit_with_noise_leaves_residuals_at_the_noise_level(reg):
    model, chain = reg.model("mdh"), random_chain(np.random.default_rng(5), "RRRRRR")
    rng = np.random.default_rng(23)
    length = chain.characteristic_length()
    p0 = model.from_screw(chain)
    q = random_configurations("RRRRRR", 60, length, rng)
    free = _identifiable(model, p0, q, "RRRRRR", length)
    scales = length_scales(model, "RRRRRR", length)
    truth = p0.copy()
    truth[free] += 1e-3 * rng.standard_normal(free.sum()) * scales[free]
    measured = model.forward(truth, q, "RRRRRR")
    measured[:, :3, 3] += SIGMA * length * rng.standard_normal((len(q), 3))
    measured[:, :3, :3] = rotation_from_vector(SIGMA * rng.standard_normal((len(q), 3))) \
        @ measured[:, :3, :3]
    est, result = fit_parameters(model, "RRRRRR", q, measured, p0, length=length, free=free)
    res = pose_residuals(model, est, q, "RRRRRR", measured, length=length)
    expected = SIGMA * np.sqrt((res.size - free.sum()) / res.size)
    rms = float(np.sqrt(np.mean(res**2)))
    assert abs(rms / expected - 1) <= NOISE_BAND, f"rms {rms:.3g} vs expected {expected:.3g}"
    # the truth fits the noisy data no better than the estimate (it is the LS minimum)
    truth_res = pose_residuals(model, truth, q, "RRRRRR", measured, length=length)
    assert np.sum(res**2) <= np.sum(truth_res**2)
    # parameter error ~ sigma x (J^T J)^-1/2: far below the 1e-3 perturbation
    assert np.max(np.abs((est - truth) / scales)) < 1e-3 / 10


def test_fit_from_positions_only(reg):
    """measurement="position": 3 rows a pose, rank 4R + 2P + 3 for the flange origin (the
    random tool puts it off the joint axes); the identifiable subset is recovered."""
    model, chain = reg.model("mdh"), random_chain(np.random.default_rng(5), "RRRRRR")
    rng = np.random.default_rng(24)
    length = chain.characteristic_length()
    p0 = model.from_screw(chain)
    q = random_configurations("RRRRRR", 40, length, rng)
    jac = identification_jacobian(model, p0, q, "RRRRRR", length=length, measurement="position")
    assert jac.shape == (3 * 40, 36) and numerical_rank(jac)[0] == 27
    free = _identifiable(model, p0, q, "RRRRRR", length, measurement="position")
    assert free.sum() == 27
    scales = length_scales(model, "RRRRRR", length)
    truth = p0.copy()
    truth[free] += 1e-3 * rng.standard_normal(free.sum()) * scales[free]
    measured = model.forward(truth, q, "RRRRRR")
    est, _ = fit_parameters(model, "RRRRRR", q, measured, p0, length=length, free=free,
                            measurement="position")
    res = pose_residuals(model, est, q, "RRRRRR", measured, length=length,
                         measurement="position")
    assert res.shape == (3 * 40,) and np.max(np.abs(res)) <= EXACT_FIT_TOL
    assert np.max(np.abs((est - truth) / scales)) <= PARAM_TOL


