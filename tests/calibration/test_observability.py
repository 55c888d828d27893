"""Observability indices and predicted standard deviations, on Jacobians whose singular values
are known by construction and against a Monte Carlo of linear least squares."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from kinmodels.calibration.observability import (
    INDEX_NAMES,
    indices_from_eigenvalues,
    observability_indices,
    parameter_covariance,
    predicted_standard_deviations,
    row_noise,
    scaled_columns,
)
from kinmodels.errors import ShapeError

#: Indices computed from an SVD agree with closed forms to a few units of round-off of the
#: SVD of a small well-conditioned matrix (~1e-15 relative); 1e-12 leaves margin.
REL_TOL = 1e-12
#: Monte Carlo of 4000 least-squares fits: the sample standard deviation of each parameter is
#: within 1/sqrt(2 * 4000) ~ 1.1% of the true one (one sigma); 6% is over five sigma.
MONTE_CARLO_RTOL = 0.06


def with_singular_values(s, rows, rng):
    """A (rows, m) matrix with exactly the singular values s, and orthonormal columns of V."""
    m = len(s)
    u, _ = np.linalg.qr(rng.normal(size=(rows, m)))
    v, _ = np.linalg.qr(rng.normal(size=(m, m)))
    return u @ np.diag(s) @ v.T


def test_the_five_indices_match_their_definitions():
    rng = np.random.default_rng(0)
    s = np.array([4.0, 2.0, 1.0, 0.5])
    jac = with_singular_values(s, 24, rng)
    got = observability_indices(jac, scales=np.ones(4))  # 24 rows = 4 pose configurations
    expected = {
        "O1": (4 * 2 * 1 * 0.5) ** 0.25 / np.sqrt(4),  # Borm & Menq
        "O2": 0.5 / 4,                                   # Driels & Pathre
        "O3": 0.5,                                       # Nahvi et al.
        "O4": 0.5**2 / 4,                                # Nahvi & Hollerbach
        "O5": 1 / (1 / 4 + 1 / 2 + 1 + 2),               # Sun & Hollerbach
        "D": (16 * 4 * 1 * 0.25) ** 0.25,
        "A": 4 / (1 / 16 + 1 / 4 + 1 + 4),
        "E": 0.25,
    }
    assert set(got) == set(INDEX_NAMES)
    for name, value in expected.items():
        assert got[name] == pytest.approx(value, rel=REL_TOL), name
    # O1's sqrt(n): the same Jacobian said to hold 16 configurations scores half
    assert observability_indices(jac, scales=np.ones(4), configurations=16)["O1"] == \
        pytest.approx(expected["O1"] / 2, rel=REL_TOL)


def test_default_scaling_makes_the_indices_unit_free():
    rng = np.random.default_rng(1)
    jac = rng.normal(size=(30, 5))
    metres = observability_indices(jac)
    millimetres = observability_indices(jac * np.array([1e3, 1, 1, 1e3, 1]))
    for name in INDEX_NAMES:
        assert millimetres[name] == pytest.approx(metres[name], rel=1e-10)


def test_a_set_blind_to_a_parameter_scores_zero():
    rng = np.random.default_rng(2)
    jac = rng.normal(size=(30, 4))
    jac[:, 3] = jac[:, 0] - 2 * jac[:, 1]  # the fourth parameter only as a combination
    assert all(v == 0.0 for v in observability_indices(jac).values())
    zero = jac.copy()
    zero[:, 2] = 0.0
    assert observability_indices(zero)["O1"] == 0.0


@settings(max_examples=40, deadline=None)
@given(arrays(float, (18, 4), elements=st.floats(-10, 10)))
def test_index_relations_hold(jac):
    values = observability_indices(jac)
    if values["O3"] == 0.0:
        return
    s = np.linalg.svd(scaled_columns(jac), compute_uv=False)
    assert values["O2"] <= 1.0 + 1e-12
    assert values["O4"] == pytest.approx(values["O3"] * values["O2"], rel=1e-9)
    # the harmonic-mean-like O5 is at most s_min (each term 1/s_i >= 0)
    assert values["O5"] <= values["O3"] * (1 + 1e-12)
    assert values["E"] == pytest.approx(s[-1] ** 2, rel=1e-9)
    batched = indices_from_eigenvalues(np.stack([s**2, s**2]), 3)
    assert np.allclose(batched["O1"], values["O1"], rtol=1e-9)


def test_predicted_standard_deviations_match_a_monte_carlo_of_least_squares():
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(60, 5)) * np.array([1.0, 3.0, 0.2, 1.0, 5.0])
    sigma = rng.uniform(0.5, 2.0, size=60)
    predicted = predicted_standard_deviations(jac, sigma)
    np.testing.assert_allclose(parameter_covariance(jac, sigma),
                               np.linalg.inv(jac.T @ (jac / sigma[:, None] ** 2)), rtol=1e-9)
    white = jac / sigma[:, None]
    noise = rng.normal(size=(4000, 60)) * sigma
    estimates = np.linalg.lstsq(white, (noise / sigma).T, rcond=None)[0].T
    np.testing.assert_allclose(estimates.std(axis=0), predicted, rtol=MONTE_CARLO_RTOL)
    # scales multiply: a length column scaled by L gives the parameter in metres
    np.testing.assert_allclose(predicted_standard_deviations(jac, sigma, scales=[2.0] * 5),
                               2 * predicted)


def test_an_unidentifiable_parameter_has_infinite_deviation():
    rng = np.random.default_rng(4)
    jac = rng.normal(size=(30, 4))
    jac[:, 3] = jac[:, 2]  # parameters 2 and 3 only as a sum
    std = predicted_standard_deviations(jac, 1.0)
    assert np.all(np.isfinite(std[:2])) and np.all(np.isinf(std[2:]))
    # fewer rows than parameters: something is blind
    assert np.isinf(predicted_standard_deviations(rng.normal(size=(3, 5)), 1.0)).sum() >= 2


def test_row_noise_follows_the_identification_rows():
    rows = row_noise(2, position_sigma=5e-5, rotation_sigma=1e-4, length=0.5)
    np.testing.assert_allclose(rows, [1e-4] * 3 + [1e-4] * 3 + [1e-4] * 6)
    assert row_noise(3, measurement="position", position_sigma=1e-3).shape == (9,)
    with pytest.raises(ValueError, match="positive"):
        row_noise(1, position_sigma=1e-3)  # a pose needs a rotation noise too


def test_bad_jacobians_are_typed_errors():
    with pytest.raises(ShapeError, match="non-empty"):
        observability_indices(np.zeros(5))
    with pytest.raises(ShapeError, match="non-finite"):
        observability_indices(np.array([[1.0, np.nan]]))
    with pytest.raises(ShapeError, match="2 positive"):
        observability_indices(np.eye(2), scales=[1.0, 0.0])


def test_the_docs_example_runs_as_written():
    import re
    from pathlib import Path

    page = Path(__file__).resolve().parents[2] / "docs" / "observability.md"
    (code,) = re.findall(r"```python\n(.*?)```", page.read_text(), re.S)
    scope: dict = {}
    exec(compile(code, str(page), "exec"), scope)  # the page's own assertions must hold
    assert set(scope["indices"]) == set(INDEX_NAMES) and scope["std"].size > 20
