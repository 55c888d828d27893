"""SO(3) pieces of the calibration residuals: the Jacobians of the exponential map and a
vectorised logarithm. Rotation vectors ``(..., 3)``, matrices ``(..., 3, 3)``."""

from __future__ import annotations

import math

import numpy as np

from kinmodels.kinematics.screw import hat, vector_from_rotation


def so3_coefficients(theta: np.ndarray):
    """``(1 - cos t)/t^2`` and ``(t - sin t)/t^3``, by their series below t = 1e-3 (truncation
    error below 1e-13 relative there)."""
    t = np.asarray(theta, dtype=float)
    small = t < 1e-3
    ts = np.where(small, 1.0, t)
    b = np.where(small, 0.5 - t * t / 24, (1 - np.cos(ts)) / ts ** 2)
    c = np.where(small, 1 / 6 - t * t / 120, (ts - np.sin(ts)) / ts ** 3)
    return b, c


def left_jacobian(rv: np.ndarray) -> np.ndarray:
    """Left Jacobian of SO(3) at rotation vectors ``(..., 3)``: ``(..., 3, 3)``, so that
    ``d R(rv) / d rv_i = hat(J_l e_i) R``."""
    rv = np.asarray(rv, dtype=float)
    k = hat(rv)
    b, c = so3_coefficients(np.linalg.norm(rv, axis=-1))
    return np.eye(3) + b[..., None, None] * k + c[..., None, None] * (k @ k)


def inverse_right_jacobian(rv: np.ndarray) -> np.ndarray:
    """``J_r(rv)^{-1}`` ``(..., 3, 3)``: ``I + K/2 + (1/t^2 - (1 + cos t)/(2 t sin t)) K^2``
    with ``K = hat(rv)`` (series ``1/12 + t^2/720`` below t = 1e-3)."""
    rv = np.asarray(rv, dtype=float)
    k = hat(rv)
    t = np.linalg.norm(rv, axis=-1)
    small = t < 1e-3
    ts = np.where(small, 1.0, t)
    d = np.where(small, 1 / 12 + t * t / 720,
                 1 / ts ** 2 - (1 + np.cos(ts)) / (2 * ts * np.sin(ts)))
    return np.eye(3) + 0.5 * k + d[..., None, None] * (k @ k)


def _scalar_coefficients(t: float) -> tuple[float, float, float]:
    """``sin t / t``, ``(1 - cos t)/t^2`` and ``(t - sin t)/t^3`` of one angle, by their series
    below 1e-3 (as :func:`so3_coefficients`)."""
    if t < 1e-3:
        t2 = t * t
        return 1 - t2 / 6, 0.5 - t2 / 24, 1 / 6 - t2 / 120
    s, c = math.sin(t), math.cos(t)
    return s / t, (1 - c) / (t * t), (t - s) / (t * t * t)


def _hat3(v) -> np.ndarray:
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def frame_rotation(rho: np.ndarray) -> np.ndarray:
    """``rotation_from_vector`` of one rotation vector ``(3,)``, by Rodrigues' formula (in
    Python floats: one vector is cheaper so than through numpy's batched path)."""
    a, b, _ = _scalar_coefficients(math.sqrt(float(np.dot(rho, rho))))
    k = _hat3(rho)
    return np.eye(3) + a * k + b * (k @ k)


def frame_left_jacobian(rho: np.ndarray) -> np.ndarray:
    """:func:`left_jacobian` of one rotation vector ``(3,)``."""
    _, b, c = _scalar_coefficients(math.sqrt(float(np.dot(rho, rho))))
    k = _hat3(rho)
    return np.eye(3) + b * k + c * (k @ k)


def rotation_log(rot: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(N, 3)`` of rotations ``(N, 3, 3)``."""
    return np.array([vector_from_rotation(r) for r in rot]).reshape(-1, 3)


def small_rotation_log(rot: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(N, 3)`` of rotations below a half turn, vectorised: the angle is
    ``atan2(|vee(R)|, (tr R - 1)/2)``; exact to round-off for every angle below pi."""
    w = 0.5 * np.stack([rot[:, 2, 1] - rot[:, 1, 2], rot[:, 0, 2] - rot[:, 2, 0],
                        rot[:, 1, 0] - rot[:, 0, 1]], axis=-1)
    s = np.linalg.norm(w, axis=1)
    angle = np.arctan2(s, (np.trace(rot, axis1=1, axis2=2) - 1) / 2)
    out = w * np.where(s > 1e-300, angle / np.where(s > 0, s, 1), 1.0)[:, None]
    big = angle > 3.0  # near a half turn the axis comes from the symmetric part
    if np.any(big):
        out[big] = rotation_log(rot[big])
    return out
