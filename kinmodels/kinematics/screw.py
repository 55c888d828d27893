"""Screw algebra on homogeneous transforms: pure numpy, batched over leading axes.

Conventions used throughout kinmodels:

* A twist is ``xi = (v, w)``, linear part first (as Pinocchio's ``Motion``), shape ``(..., 6)``.
  For a revolute joint of unit axis ``u`` through the point ``r``: ``w = u``, ``v = r x u``
  (``= -u x r``); for a prismatic joint of direction ``u``: ``w = 0``, ``v = u``.
* Transforms are ``(..., 4, 4)`` homogeneous matrices; rotations ``(..., 3, 3)``.
* Angles in radians, lengths in the unit of the chain (metres for the catalogue robots).

Every function accepts complex input where it says so, so that complex-step derivatives of
the models built on it are exact.
"""

from __future__ import annotations

import numpy as np

from kinmodels.kinematics.geometry import cross3


def hat(w: np.ndarray) -> np.ndarray:
    """Skew matrix of a 3-vector: ``hat(w) @ x == cross(w, x)``. ``(..., 3) -> (..., 3, 3)``."""
    w = np.asarray(w)
    lead = w.shape[:-1]
    out = np.zeros(lead + (9,), dtype=w.dtype)  # row-major entries: few indexing calls
    w0, w1, w2 = w[..., 0], w[..., 1], w[..., 2]
    out[..., 1], out[..., 2] = -w2, w1
    out[..., 3], out[..., 5] = w2, -w0
    out[..., 6], out[..., 7] = -w1, w0
    return out.reshape(lead + (3, 3))


def vee(m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat` for the skew part of ``m``. ``(..., 3, 3) -> (..., 3)``."""
    m = np.asarray(m)
    return 0.5 * np.stack(
        [m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]],
        axis=-1,
    )


#: The identity, shared (read-only) rather than built at every call.
_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def _rodrigues_coefficients(theta_sq: np.ndarray):
    """``sin(t)/t``, ``(1-cos t)/t^2``, ``(t - sin t)/t^3`` as analytic functions of ``t^2``.

    Works for complex ``theta_sq`` (complex step). Below ``t^2 = 1e-2`` their Taylor series
    (truncation below 1e-17 relative), above it closed forms without cancellation:
    ``(1 - cos t)/t^2 = (sin(t/2) / (t/2))^2 / 2``; ``t - sin t`` keeps 12 digits at t = 0.1.
    """
    x = np.asarray(theta_sq)
    small = np.abs(x) < 1e-2
    any_small = bool(small.any())
    if any_small:
        sa = 1 - x / 6 * (1 - x / 20 * (1 - x / 42 * (1 - x / 72)))
        sb = 0.5 * (1 - x / 12 * (1 - x / 30 * (1 - x / 56 * (1 - x / 90))))
        sc = (1 - x / 20 * (1 - x / 42 * (1 - x / 72 * (1 - x / 110)))) / 6
        if bool(small.all()):  # only the series is needed
            return sa, sb, sc
    safe = np.where(small, 1.0, x) if any_small else x
    t = np.sqrt(safe)
    sin_t = np.sin(t)
    t_half = t / 2
    half = np.sin(t_half) / t_half
    a, b, c = sin_t / t, 0.5 * half * half, (t - sin_t) / (safe * t)
    if any_small:
        a, b, c = np.where(small, sa, a), np.where(small, sb, b), np.where(small, sc, c)
    return a, b, c


def rotation_about_axis(u: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Rotation by ``phi`` about the unit axis ``u`` (the seed's eq. 5, Rodrigues' formula).

    ``u``: ``(..., 3)`` unit vectors; ``phi``: ``(...)`` angles. Returns ``(..., 3, 3)``.
    """
    u = np.asarray(u)
    phi = np.asarray(phi)
    k = hat(u)
    s = np.sin(phi)[..., None, None]
    v = (1 - np.cos(phi))[..., None, None]
    return np.eye(3) + s * k + v * (k @ k)


def rotation_from_vector(rv: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis times angle). ``(..., 3) -> (..., 3, 3)``.

    Complex-step safe.
    """
    rv = np.asarray(rv)
    k = hat(rv)
    a, b, _ = _rodrigues_coefficients(np.add.reduce(rv * rv, axis=-1))
    return _EYE3 + a[..., None, None] * k + b[..., None, None] * (k @ k)


def vector_from_rotation(r: np.ndarray) -> np.ndarray:
    """Rotation vector (axis times angle, angle in [0, pi]) of a rotation matrix. ``(3, 3) ->
    (3,)``.

    The angle is ``atan2(|skew part|, (trace - 1) / 2)``, accurate to round-off at every angle
    (``arccos`` of the trace alone loses ~1e-8 rad near 0 and pi). For angles beyond pi/2 the
    axis comes from the symmetric part, ``(R + R^T)/2 - cos(t) I = (1 - cos t) a a^T``, its sign
    from the skew part; at exactly pi the sign is chosen so that the largest component is
    positive (both choices describe the same rotation).
    """
    r = np.asarray(r, dtype=float)
    w = vee(r)  # = sin(theta) * axis
    sin_t, cos_t = float(np.linalg.norm(w)), (float(np.trace(r)) - 1) / 2
    theta = float(np.arctan2(sin_t, cos_t))
    if cos_t > 0:
        return w * (theta / sin_t) if sin_t > 1e-300 else w
    b = (r + r.T) / 2 - cos_t * np.eye(3)
    i = int(np.argmax(np.diag(b)))
    axis = b[i] / np.linalg.norm(b[i])
    along = float(np.dot(axis, w))
    if along < 0 or (along == 0 and axis[np.argmax(np.abs(axis))] < 0):
        axis = -axis
    return axis * theta


def transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Homogeneous transform from ``(..., 3, 3)`` and ``(..., 3)``. Returns ``(..., 4, 4)``."""
    rotation = np.asarray(rotation)
    translation = np.asarray(translation)
    shape = rotation.shape[:-2]
    if shape != translation.shape[:-1]:
        shape = np.broadcast_shapes(shape, translation.shape[:-1])
    dtype = np.result_type(rotation, translation)
    out = np.zeros(shape + (4, 4), dtype=dtype)
    out[..., :3, :3] = rotation
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1
    return out


def inverse_transform(t: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms ``(..., 4, 4)``, using ``R^T`` (no general inverse)."""
    t = np.asarray(t)
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    return transform(rt, -np.einsum("...ij,...j->...i", rt, t[..., :3, 3]))


def pose_from_vector(x: np.ndarray) -> np.ndarray:
    """Transform from ``(tx, ty, tz, rx, ry, rz)``: translation, then rotation vector.

    ``(..., 6) -> (..., 4, 4)``. Complex-step safe.
    """
    x = np.asarray(x)
    return transform(rotation_from_vector(x[..., 3:]), x[..., :3])


def vector_from_pose(t: np.ndarray) -> np.ndarray:
    """Inverse of :func:`pose_from_vector` for one transform. ``(4, 4) -> (6,)``."""
    t = np.asarray(t, dtype=float)
    return np.concatenate([t[:3, 3], vector_from_rotation(t[:3, :3])])


def exp_twist(xi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Exponential ``exp(hat(xi) * theta)`` of a general twist (any ``|w|``, any pitch).

    ``xi``: ``(..., 6)`` as ``(v, w)``; ``theta``: ``(...)``. Returns ``(..., 4, 4)``.
    Complex-step safe. With a unit ``w`` and ``v = r x w`` this is the seed's screw matrix
    (eq. 4) with ``s = (w . v) theta`` and ``phi = theta``.
    """
    xi = np.asarray(xi)
    theta = np.asarray(theta)[..., None]
    v = xi[..., :3] * theta
    w = xi[..., 3:] * theta
    k = hat(w)
    k2 = k @ k
    a, b, c = _rodrigues_coefficients(np.add.reduce(w * w, axis=-1))
    a, b, c = a[..., None, None], b[..., None, None], c[..., None, None]
    rot = _EYE3 + a * k + b * k2
    jac = _EYE3 + b * k + c * k2
    return transform(rot, np.einsum("...ij,...j->...i", jac, v))


def log_transform(t: np.ndarray) -> np.ndarray:
    """Twist ``xi`` with ``exp_twist(xi, 1) == t`` for one transform. ``(4, 4) -> (6,)``."""
    t = np.asarray(t, dtype=float)
    w = vector_from_rotation(t[:3, :3])
    k = hat(w)
    a, b, _ = _rodrigues_coefficients(np.dot(w, w))  # sin(t)/t, (1 - cos t)/t^2
    theta_sq = float(np.dot(w, w))
    if theta_sq < 1e-2:  # series of (1 - a / 2b) / t^2, which cancels badly for small t
        c = 1 / 12 + theta_sq / 720 + theta_sq**2 / 30240
    else:
        c = (1 - a / (2 * b)) / theta_sq
    jinv = np.eye(3) - 0.5 * k + c * (k @ k)
    return np.concatenate([jinv @ t[:3, 3], w])


def adjoint(t: np.ndarray) -> np.ndarray:
    """Adjoint ``(..., 6, 6)`` of transforms ``(..., 4, 4)`` for twists ordered ``(v, w)``.

    ``adjoint(T) @ xi`` expresses in the base frame a twist given in the frame ``T``.
    """
    t = np.asarray(t)
    r = t[..., :3, :3]
    out = np.zeros(t.shape[:-2] + (6, 6), dtype=t.dtype)
    out[..., :3, :3] = r
    out[..., 3:, 3:] = r
    out[..., :3, 3:] = hat(t[..., :3, 3]) @ r
    return out


def twist_of_line(kind: str, axis: np.ndarray, point: np.ndarray | None = None) -> np.ndarray:
    """Unit twist of a lower-pair joint: ``(r x u, u)`` for ``"R"``, ``(u, 0)`` for ``"P"``.

    ``axis``, ``point``: ``(3,)``. Returns ``(6,)``.
    """
    u = np.asarray(axis, dtype=float)
    if kind == "P":
        return np.concatenate([u, np.zeros(3)])
    return np.concatenate([cross3(np.asarray(point, dtype=float), u), u])


def screw_matrix(u: np.ndarray, r: np.ndarray, phi: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The seed's screw matrix (eq. 4): rotate ``phi`` about, and slide ``s`` along, the line
    through ``r`` with unit direction ``u``. ``u``, ``r``: ``(3,)``; ``phi``, ``s``: ``(...)``.
    Returns ``(..., 4, 4)``.
    """
    rot = rotation_about_axis(u, phi)
    trans = np.asarray(r) + np.asarray(s)[..., None] * np.asarray(u) - rot @ np.asarray(r)
    return transform(rot, trans)


def _elementary(axis: int, kind: str, value: np.ndarray) -> np.ndarray:
    value = np.asarray(value)
    out = np.zeros(value.shape + (16,), dtype=np.result_type(value, float))
    out[..., ::5] = 1  # the diagonal of the row-major 4x4
    out = out.reshape(value.shape + (4, 4))
    if kind == "t":
        out[..., axis, 3] = value
        return out
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    c, s = np.cos(value), np.sin(value)
    out[..., i, i], out[..., j, j] = c, c
    out[..., i, j], out[..., j, i] = -s, s
    return out


def rot_x(a):
    """Rotation about x by ``a``: ``(...) -> (..., 4, 4)``. Complex-step safe (so are the
    others)."""
    return _elementary(0, "r", a)


def rot_y(a):
    """Rotation about y by ``a``: ``(...) -> (..., 4, 4)``."""
    return _elementary(1, "r", a)


def rot_z(a):
    """Rotation about z by ``a``: ``(...) -> (..., 4, 4)``."""
    return _elementary(2, "r", a)


def trans_x(a):
    """Translation along x by ``a``: ``(...) -> (..., 4, 4)``."""
    return _elementary(0, "t", a)


def trans_y(a):
    """Translation along y by ``a``: ``(...) -> (..., 4, 4)``."""
    return _elementary(1, "t", a)


def trans_z(a):
    """Translation along z by ``a``: ``(...) -> (..., 4, 4)``."""
    return _elementary(2, "t", a)


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error (length) and rotation error (rad) between transforms ``(..., 4, 4)``.

    Returns two arrays of shape ``(...)``.
    """
    a, b = np.asarray(a), np.asarray(b)
    dp = np.linalg.norm(a[..., :3, 3] - b[..., :3, 3], axis=-1)
    rel = np.swapaxes(a[..., :3, :3], -1, -2) @ b[..., :3, :3]
    cos_t = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    # arccos is ill-conditioned near 0; use the skew part for small angles
    sin_t = np.linalg.norm(vee(rel), axis=-1)
    return dp, np.arctan2(sin_t, cos_t)
