"""Line geometry for extracting convention parameters from a canonical chain.

Pure numpy, unbatched (extraction runs once per chain). Lines are given by a point ``(3,)`` and
a unit direction ``(3,)``.
"""

from __future__ import annotations

import math

import numpy as np

from kinmodels.errors import ParameterError

#: Below this sine of the angle between two lines (rad) they are treated as parallel when a
#: construction (the common normal) is undefined for exactly parallel lines.
PARALLEL_SINE = 1e-12


def cross3(a, b) -> np.ndarray:
    """``a x b`` of two 3-vectors ``(3,)`` by its components: ``np.cross`` spends ~10 us on
    broadcasting and axis handling per call, which dominated extraction."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def cross_last(a, b) -> np.ndarray:
    """``a x b`` over the last axis of broadcastable arrays ``(..., 3)``, by components:
    the same numbers as ``np.cross`` without its per-call axis handling, which dominated the
    exact Jacobians of short batches."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def dot3(a, b) -> float:
    """``a . b`` of two 3-vectors ``(3,)``, as a Python float."""
    return float(a[0]) * float(b[0]) + float(a[1]) * float(b[1]) + float(a[2]) * float(b[2])


def norm3(a) -> float:
    """``|a|`` of a 3-vector ``(3,)`` (``math.hypot``: no overflow or underflow)."""
    return math.hypot(float(a[0]), float(a[1]), float(a[2]))


def common_normal(p1, u1, p2, u2, parallel_sine: float = PARALLEL_SINE):
    """Feet of the common normal of line 1 and line 2.

    Returns ``(t1, t2, parallel)``: the foot on line 1 is ``p1 + t1 u1``, on line 2
    ``p2 + t2 u2``. For (numerically) parallel lines the normal through ``p1`` is used
    (``t1 = 0``) and ``parallel`` is True.
    """
    p1, u1, p2, u2 = (np.asarray(x, dtype=float) for x in (p1, u1, p2, u2))
    n = cross3(u1, u2)
    nn = dot3(n, n)  # sin^2 of the angle, computed without cancellation
    w = p2 - p1
    if math.sqrt(nn) < parallel_sine:
        return 0.0, -dot3(u2, w), True
    # p1 + t1 u1 - (p2 + t2 u2) is parallel to n: cross with u2 (resp. u1) and project on n.
    # (The textbook form divides by 1 - (u1.u2)^2, which cancels for nearly parallel lines.)
    t1 = dot3(cross3(w, u2), n) / nn
    t2 = dot3(cross3(w, u1), n) / nn
    return t1, t2, False


def perpendicular_unit(z, hint=None) -> np.ndarray:
    """A unit vector perpendicular to ``z``: ``hint`` projected off ``z`` when that is not
    degenerate, else the base axis least aligned with ``z`` projected."""
    z = np.asarray(z, dtype=float)
    candidates = [] if hint is None else [np.asarray(hint, dtype=float)]
    candidates += [np.eye(3)[int(np.argmin(np.abs(z)))]]
    for c in candidates:
        x = c - dot3(c, z) * z
        n = norm3(x)
        if n > 1e-9:
            return x / n
    # reached only for a z that is not finite
    raise ParameterError(f"no unit vector is perpendicular to {z.tolist()} (a finite unit "
                         "vector expected)", parameter="z")


def frame(origin, z, x) -> np.ndarray:
    """Right-handed frame ``(4, 4)`` with the given origin, unit z and unit x (x is made exactly
    perpendicular to z)."""
    z = np.asarray(z, dtype=float)
    x = np.asarray(x, dtype=float)
    x = x - dot3(x, z) * z
    x = x / norm3(x)
    out = np.eye(4)
    out[:3, 0], out[:3, 1], out[:3, 2], out[:3, 3] = x, cross3(z, x), z, origin
    return out


def signed_angle(a, b, axis) -> float:
    """Angle (rad, in (-pi, pi]) rotating unit vector ``a`` onto ``b`` about unit ``axis``
    (both perpendicular to ``axis``)."""
    a, b, axis = (np.asarray(x, dtype=float) for x in (a, b, axis))
    return math.atan2(dot3(cross3(a, b), axis), dot3(a, b))


def rms_spread(points) -> float:
    """The RMS distance of points ``(N, 3)`` from their centre (0 for none): the size of a
    cloud of positions, whatever frame it is in."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if not len(p):
        return 0.0
    return float(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1))))
