"""The issue-8 PUMA 560 calibration job, made with numpy alone so that every tool (kinmodels
and the peers, each in its own environment) reads the same numbers; and its scores.

The job: the PUMA 560 of its standard DH table; a true robot with 1 mm on every DH length
(d, a) and 0.1 deg on every DH angle (theta offset, alpha), each of random sign; one tool
point 5 cm / 3 cm / 10 cm off the flange; 100 identification and 100 held-out configurations
uniform within the PUMA's joint limits (kinmodels.robots' puma560); 0.05 mm Gaussian noise per
coordinate. Two kinds: ``position`` (the point's position) and ``pose`` (the point's position
and the flange's orientation, 0.05 mrad of noise per rotation component, as a rotation vector
applied on the right).
"""

from __future__ import annotations

import time

import numpy as np

#: PUMA 560 standard DH rows (theta offset, d, a, alpha), metres and radians (the table of
#: kinmodels.robots.PUMA560_DH, repeated so that a peer's environment needs no kinmodels).
PUMA_DH = np.array([
    (0.0, 0.67183, 0.0, np.pi / 2),
    (0.0, 0.0, 0.4318, 0.0),
    (0.0, 0.15005, 0.0203, -np.pi / 2),
    (0.0, 0.4318, 0.0, np.pi / 2),
    (0.0, 0.0, 0.0, -np.pi / 2),
    (0.0, 0.0, 0.0, 0.0),
])
#: The PUMA 560's joint limits (deg), those of kinmodels.robots' puma560.
PUMA_LIMITS_DEG = np.array([(-160.0, 160.0), (-45.0, 225.0), (-225.0, 45.0), (-110.0, 170.0),
                            (-100.0, 100.0), (-266.0, 266.0)])
TOOL_POINT = np.array([0.05, 0.03, 0.10])
LENGTH_ERROR, ANGLE_ERROR, NOISE, ROTATION_NOISE = 1e-3, np.radians(0.1), 5e-5, 5e-5
COUNT = 100
KINDS = ("position", "pose")


def dh_poses(dh: np.ndarray, q: np.ndarray, point: np.ndarray):
    """Positions ``(N, 3)`` of ``point`` (flange frame) and flange rotations ``(N, 3, 3)`` for
    readings ``q`` ``(N, 6)``."""
    out, rot = np.empty((len(q), 3)), np.empty((len(q), 3, 3))
    for k, row in enumerate(q):
        t = np.eye(4)
        for (theta, d, a, alpha), qi in zip(dh, row):
            ct, st, ca, sa = np.cos(theta + qi), np.sin(theta + qi), np.cos(alpha), np.sin(alpha)
            t = t @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                              [0, sa, ca, d], [0, 0, 0, 1]])
        out[k], rot[k] = t[:3, :3] @ point + t[:3, 3], t[:3, :3]
    return out, rot


def dh_points(dh: np.ndarray, q: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Positions ``(N, 3)`` of ``point`` (flange frame) for readings ``q`` ``(N, 6)``."""
    return dh_poses(dh, q, point)[0]


def rotation(v: np.ndarray) -> np.ndarray:
    """The rotation ``(3, 3)`` of rotation vector ``v`` (Rodrigues)."""
    angle = float(np.linalg.norm(v))
    if angle == 0.0:
        return np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / angle
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def make_job(seed: int, kind: str = "position") -> dict:
    """The job of ``seed`` (the same true robot and configurations for both kinds); a
    ``pose`` job adds the flange rotations ``R_train``, ``R_test`` (measured) and
    ``R_test_true``."""
    rng = np.random.default_rng(seed)
    signs = rng.choice([-1.0, 1.0], size=PUMA_DH.shape)
    true_dh = PUMA_DH + signs * np.array([ANGLE_ERROR, LENGTH_ERROR, LENGTH_ERROR, ANGLE_ERROR])
    low, high = np.radians(PUMA_LIMITS_DEG).T
    q = rng.uniform(low, high, size=(2 * COUNT, 6))
    exact, rot = dh_poses(true_dh, q, TOOL_POINT)
    measured = exact + rng.normal(scale=NOISE, size=exact.shape)
    job = {"nominal_dh": PUMA_DH, "true_dh": true_dh, "tool_point": TOOL_POINT,
           "q_train": q[:COUNT], "p_train": measured[:COUNT], "q_test": q[COUNT:],
           "p_test": measured[COUNT:], "p_test_true": exact[COUNT:], "noise": NOISE,
           "kind": kind}
    if kind == "pose":
        turned = np.array([r @ rotation(rng.normal(scale=ROTATION_NOISE, size=3)) for r in rot])
        job.update(R_train=turned[:COUNT], R_test=turned[COUNT:], R_test_true=rot[COUNT:],
                   rotation_noise=ROTATION_NOISE)
    return job


def scores(job: dict, predicted_test: np.ndarray, rotations_test=None) -> dict:
    """Held-out RMS position errors (m) against the readings and the truth; for a pose job
    given predicted flange rotations ``(N, 3, 3)``, the RMS rotation angles (rad) too."""
    rms = lambda d: float(np.sqrt(np.mean(np.sum(d**2, axis=1))))  # noqa: E731
    out = {"held_out_rms_m": rms(predicted_test - job["p_test"]),
           "truth_rms_m": rms(predicted_test - job["p_test_true"])}
    if rotations_test is not None and "R_test" in job:
        def angles(ref):
            cos = (np.einsum("nij,nij->n", np.asarray(rotations_test), ref) - 1) / 2
            return float(np.sqrt(np.mean(np.arccos(np.clip(cos, -1, 1)) ** 2)))
        out.update(held_out_rms_rad=angles(job["R_test"]), truth_rms_rad=angles(job["R_test_true"]))
    return out


def timed_fit(setup, fit, warm=None):
    """Wall time (s) of ``fit(setup())`` after one untimed warm-up (``warm(setup())``, default
    the fit itself; a truncated fit where one takes minutes): the boundary of every tool in
    benchmarks/bench_calibration.py is the fit alone, from parsed arrays, after the tool's
    setup (constructors, file reading) and its first call (lazy imports, caches). Returns
    ``(seconds, fit's result)``."""
    (warm or fit)(setup())
    state = setup()
    start = time.perf_counter()
    out = fit(state)
    return time.perf_counter() - start, out


def best_of(fn, repeats: int):
    best, out = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out
