"""Unit quaternions (w, x, y, z; scalar first) and rotation matrices, vectorised: the
orientation columns of measurement files (:mod:`kinmodels.io.measurements`, which re-exports
both functions)."""

from __future__ import annotations

import numpy as np


def rotation_from_quaternion(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)`` (w, x, y, z)."""
    w, x, y, z = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def quaternion_from_rotation(rot: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` (w, x, y, z, ``w >= 0``) of rotations ``(..., 3, 3)``.

    Shepperd's method: of ``4w^2, 4x^2, 4y^2, 4z^2`` (all from the diagonal) the largest is
    taken as the pivot, so no division is by a small number."""
    r = np.asarray(rot, dtype=float)
    t = np.stack([1 + r[..., 0, 0] + r[..., 1, 1] + r[..., 2, 2],
                  1 + r[..., 0, 0] - r[..., 1, 1] - r[..., 2, 2],
                  1 - r[..., 0, 0] + r[..., 1, 1] - r[..., 2, 2],
                  1 - r[..., 0, 0] - r[..., 1, 1] + r[..., 2, 2]], -1)
    k = np.argmax(t, axis=-1)
    s = np.sqrt(np.take_along_axis(t, k[..., None], -1)[..., 0]) * 2  # = 4 * |pivot|
    a = r[..., 2, 1] - r[..., 1, 2]
    b = r[..., 0, 2] - r[..., 2, 0]
    c = r[..., 1, 0] - r[..., 0, 1]
    xy = r[..., 0, 1] + r[..., 1, 0]
    xz = r[..., 0, 2] + r[..., 2, 0]
    yz = r[..., 1, 2] + r[..., 2, 1]
    cand = np.stack([
        np.stack([s / 4, a / s, b / s, c / s], -1),
        np.stack([a / s, s / 4, xy / s, xz / s], -1),
        np.stack([b / s, xy / s, s / 4, yz / s], -1),
        np.stack([c / s, xz / s, yz / s, s / 4], -1)], -2)
    q = np.take_along_axis(cand, k[..., None, None], -2)[..., 0, :]
    return np.where(q[..., :1] < 0, -q, q)
