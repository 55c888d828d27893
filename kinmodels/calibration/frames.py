"""The frames-only fit: the nominal robot as it is, the instrument frame, the markers' poses
and the reading kind's own unknowns fitted to the readings.

It is every calibration's baseline (:mod:`.levels`) and its start: the model's fit begins
from the nominal parameters with these frames, so a camera or motion-capture frame far from
the robot's base, or a camera turned on the flange, is found before any model parameter moves
(a local fit from an identity frame can stall a half turn away).

Its own start is the better of the stated frame and a closed-form one: the rotation and
translation that best map the nominal robot's predicted points onto the measured ones
(Horn's, or Kabsch's, least-squares absolute orientation, by the SVD of their covariance:
B. K. P. Horn, "Closed-form solution of absolute orientation using unit quaternions", JOSA A
4(4), 1987), then, for poses, each marker's rotation as the chordal mean of
``(R_W R_T)^T R_meas`` over its readings.
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.problem import Problem
from kinmodels.kinematics.rotations import frame_rotation
from kinmodels.kinematics.screw import vector_from_rotation


def _nearest_rotation(m: np.ndarray) -> np.ndarray:
    """The rotation nearest ``m`` ``(3, 3)`` in the Frobenius norm (SVD projection)."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return u @ np.diag([1.0, 1.0, d]) @ vt


def closed_form_frames(problem: Problem, x: np.ndarray, free: set) -> np.ndarray | None:
    """``x`` with the instrument frame (if all six of its unknowns are in ``free``) mapped by
    the best rigid alignment of the predicted points onto the measured ones, and each free
    marker rotation set to its mean; ``None`` where fewer than three readings measure a whole
    point, or the points are too close to a line to orient a frame."""
    meas, k = problem.meas, problem.k
    frame_idx = list(range(k, k + 6))
    if meas.kind not in ("point", "pose") or not all(i in free for i in frame_idx):
        return None
    full = meas.position_measured().all(axis=1)
    if full.sum() < 3:
        return None
    out = x.copy()
    out[frame_idx] = 0.0
    p, _ = problem.predict(out)  # in the robot's base frame
    a, b = p[full], meas.positions[full]
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    s = np.linalg.svd(a - ca, compute_uv=False)  # (3,): an (N, N) U is 75 GiB at 10^5
    if s[1] <= 1e-9 * max(s[0], 1e-300):
        return None
    rot = _nearest_rotation((b - cb).T @ (a - ca))
    out[k:k + 3] = cb - rot @ ca
    out[k + 3:k + 6] = vector_from_rotation(rot)
    if problem.marker_width == 6 and meas.orientation_measured().any():
        _, predicted = problem.predict(out)
        seen = meas.orientation_measured()
        measured = meas.rotations()
        mi = problem._marker_index()
        parts = problem.split(out)
        for j in range(len(problem.marker_ids)):
            c = k + 6 + 6 * j + 3
            if not all(i in free for i in range(c, c + 3)):
                continue
            sel = seen & (mi == j)
            if not sel.any():
                continue
            # predicted = R_W R_T R_M, so R_M's estimate is (R_W R_T)^T R_meas per reading
            current = frame_rotation(parts.rotations[j])
            arm = predicted[sel] @ current.T
            mean = np.sum(np.swapaxes(arm, 1, 2) @ measured[sel], axis=0)
            out[c:c + 3] = vector_from_rotation(_nearest_rotation(mean))
    return out


def frames_start(problem: Problem, x0: np.ndarray, free: set) -> np.ndarray:
    """The better start of the frames-only fit: ``x0`` or its closed-form frames, by their
    sums of squared residuals."""
    candidate = closed_form_frames(problem, x0, free)
    if candidate is None:
        return x0
    cost = [float(np.sum(problem.residuals(c) ** 2)) for c in (x0, candidate)]
    return candidate if cost[1] < cost[0] else x0
