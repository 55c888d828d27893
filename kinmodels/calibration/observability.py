"""Observability indices of a set of measurement configurations, and predicted parameter
standard deviations, from an identification Jacobian. Pure numpy.

The Jacobian ``J`` ``(m_rows, m)`` maps small parameter errors to measurement residuals over
the configurations of the set (``n`` configurations; rows as in
:mod:`kinmodels.calibration.identification`: position / L and rotation in rad per configuration).
Its columns are scaled first (:func:`scaled_columns`): by default to unit norm, or by given scales
(for comparing sets, the same scales for every set, e.g. those of all the candidates), so that
the indices do not depend on the units of the parameters. With ``s_1 >= ... >= s_m`` the
singular values of the scaled Jacobian, the indices implemented are, larger meaning better:

* ``O1`` Borm & Menq: ``(s_1 s_2 ... s_m)^(1/m) / sqrt(n)`` (J. H. Borm and C. H. Menq,
  "Determination of optimal measurement configurations for robot calibration based on
  observability measure", Int. J. Robotics Research 10(1), 1991; related to D-optimality).
* ``O2`` Driels & Pathre: the inverse condition number ``s_m / s_1`` (M. R. Driels and
  U. S. Pathre, "Significance of observation strategy on the design of robot calibration
  experiments", J. Robotic Systems 7(2), 1990).
* ``O3`` Nahvi et al.: the minimum singular value ``s_m`` (A. Nahvi, J. M. Hollerbach and
  V. Hayward, "Calibration of a parallel robot using multiple kinematic closed loops", ICRA
  1994; E-optimality).
* ``O4`` Nahvi & Hollerbach, the noise amplification index: ``s_m^2 / s_1`` (A. Nahvi and
  J. M. Hollerbach, "The noise amplification index for optimal pose selection in robot
  calibration", ICRA 1996: the maximum singular value divided by the condition number).
* ``O5`` Sun & Hollerbach: ``1 / (1/s_1 + ... + 1/s_m)`` (Y. Sun and J. M. Hollerbach,
  "Observability index selection for robot calibration", ICRA 2008, who relate it to
  A-optimality).

Besides them the classical optimal-design criteria of the information matrix ``J^T J``:
``D`` = ``det(J^T J)^(1/m)``, ``A`` = ``m / trace((J^T J)^-1)``, ``E`` = ``s_m^2``. A set
whose scaled Jacobian is numerically rank-deficient (``s_m <= RANK_RTOL s_1``: a parameter
combination it cannot see) has every index zero except ``D``/``O1`` where round-off leaves a
tiny positive product; those are set to zero too.
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ParameterError, ShapeError

#: The literature's five indices and the three design criteria, in display order.
INDEX_NAMES = ("O1", "O2", "O3", "O4", "O5", "D", "A", "E")
#: Relative singular-value threshold below which a set cannot see a parameter combination.
#: The same threshold as identification's numerical rank (exact Jacobians are exact to
#: ~1e-15; genuine directions of catalogue arms stay above ~1e-5 relative).
RANK_RTOL = 1e-9


def _check_jacobian(jac) -> np.ndarray:
    arr = np.asarray(jac, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ShapeError(f"identification Jacobian: expected a non-empty (rows, parameters) "
                         f"matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError("identification Jacobian: non-finite entry")
    return arr


def column_norms(jac) -> np.ndarray:
    """Norms of the columns ``(m,)``, zero columns given norm 1 (so they stay zero)."""
    norms = np.linalg.norm(_check_jacobian(jac), axis=0)
    return np.where(norms > 0, norms, 1.0)


def scaled_columns(jac, scales=None) -> np.ndarray:
    """``J`` with column ``j`` divided by ``scales[j]`` (default: its norm). ``(r, m)``."""
    arr = _check_jacobian(jac)
    s = column_norms(arr) if scales is None else np.asarray(scales, dtype=float)
    if s.shape != (arr.shape[1],) or not np.all(s > 0):
        raise ShapeError(f"column scales: expected {arr.shape[1]} positive numbers, got "
                         f"shape {s.shape}")
    return arr / s


def indices_from_eigenvalues(lam, configurations) -> dict[str, np.ndarray]:
    """The indices of :data:`INDEX_NAMES` from the eigenvalues ``(..., m)`` of information
    matrices ``J^T J`` (the squared singular values of scaled Jacobians), batched over leading
    axes; ``configurations`` (scalar or broadcastable) is the number of configurations of
    each set. A rank-deficient set (``s_m <= RANK_RTOL s_1``) scores zero on every index."""
    lam = np.sort(np.maximum(np.asarray(lam, dtype=float), 0.0), axis=-1)
    lo, hi = lam[..., 0], lam[..., -1]
    seen = (hi > 0) & (lo > RANK_RTOL**2 * hi)
    safe = np.where(seen[..., None], lam, 1.0)
    s = np.sqrt(safe)
    log_mean = np.mean(np.log(safe), axis=-1)
    m = lam.shape[-1]
    values = {
        "O1": np.exp(log_mean / 2) / np.sqrt(configurations),
        "O2": s[..., 0] / s[..., -1],
        "O3": s[..., 0],
        "O4": safe[..., 0] / s[..., -1],
        "O5": 1.0 / np.sum(1.0 / s, axis=-1),
        "D": np.exp(log_mean),
        "A": m / np.sum(1.0 / safe, axis=-1),
        "E": safe[..., 0],
    }
    return {k: np.where(seen, v, 0.0) for k, v in values.items()}


def indices_from_singular_values(s, configurations: int) -> dict[str, float]:
    """The indices of :data:`INDEX_NAMES` from the singular values ``(m,)`` (any order) of a
    scaled Jacobian over ``configurations`` configurations."""
    s = np.asarray(s, dtype=float)
    if s.size == 0:
        return dict.fromkeys(INDEX_NAMES, 0.0)
    return {k: float(v) for k, v in indices_from_eigenvalues(s**2, configurations).items()}


def observability_indices(jacobian, *, configurations: int | None = None,
                          scales=None, rows_per_configuration: int = 6) -> dict[str, float]:
    """Observability indices of one configuration set from its identification Jacobian
    ``(rows, m)`` (rows of all the configurations stacked). ``configurations``: their number
    ``n`` (O1 divides by ``sqrt(n)``; default ``rows / rows_per_configuration``). ``scales``:
    column scales ``(m,)`` (default: each column's norm). Returns ``{name: value}`` for
    :data:`INDEX_NAMES`, larger meaning better."""
    scaled = scaled_columns(jacobian, scales)
    n = configurations if configurations is not None else max(
        1, scaled.shape[0] // rows_per_configuration)
    s = np.linalg.svd(scaled, compute_uv=False)
    if s.size < scaled.shape[1]:  # fewer rows than parameters: singular values of zero
        s = np.concatenate([s, np.zeros(scaled.shape[1] - s.size)])
    return indices_from_singular_values(s, n)


def row_noise(configurations: int, *, measurement: str = "pose", position_sigma: float,
              rotation_sigma: float | None = None, length: float = 1.0) -> np.ndarray:
    """Standard deviation of each Jacobian row ``(configurations * rows,)``: ``position_sigma
    / length`` for the position rows (identification divides positions by ``L``) and
    ``rotation_sigma`` (rad) for the rotation rows of a pose measurement."""
    if measurement not in ("pose", "position"):
        raise ParameterError(f"is 'pose' or 'position', not {measurement!r}",
                             parameter="measurement")
    if not position_sigma > 0:
        raise ParameterError(f"a noise standard deviation must be positive, got "
                             f"{position_sigma!r}", parameter="position_sigma")
    if measurement == "pose" and not (rotation_sigma or 0) > 0:
        raise ParameterError(f"a pose measurement needs a positive noise standard deviation "
                             f"of its rotations, got {rotation_sigma!r}",
                             parameter="rotation_sigma")
    per = [position_sigma / length] * 3
    if measurement == "pose":
        per += [rotation_sigma] * 3
    return np.tile(per, configurations)


def parameter_covariance(jacobian, noise) -> np.ndarray:
    """Covariance ``(m, m)`` of least-squares parameter estimates, ``(J^T W J)^-1`` with
    ``W = diag(1/noise^2)``, in the units of ``J``'s columns. ``noise``: a scalar or the
    standard deviation of each row ``(rows,)``. Directions the Jacobian cannot see (singular
    values below :data:`RANK_RTOL` of the largest, after unit column scaling) get infinite
    variance, so every parameter with a component along them is reported unidentifiable."""
    jac = _check_jacobian(jacobian)
    sig = np.broadcast_to(np.asarray(noise, dtype=float), (jac.shape[0],))
    if not np.all(sig > 0):
        raise ParameterError("noise standard deviations must be positive", parameter="noise")
    norms = column_norms(jac / sig[:, None])
    white = jac / sig[:, None] / norms
    m = jac.shape[1]
    # fewer rows than parameters: the full V, whose last rows span the null space
    _, s, vt = np.linalg.svd(white, full_matrices=jac.shape[0] < m)
    s = np.concatenate([s, np.zeros(m - s.size)])
    seen = s > RANK_RTOL * s[0] if s[0] > 0 else np.zeros(m, bool)
    v = vt.T
    cov = (v[:, seen] / s[seen] ** 2) @ v[:, seen].T
    blind = np.any(np.abs(v[:, ~seen]) > 1e-8, axis=1)
    cov[blind, :] = np.inf
    cov[:, blind] = np.inf
    return cov / np.outer(norms, norms)


def predicted_standard_deviations(jacobian, noise, scales=None) -> np.ndarray:
    """Predicted standard deviation ``(m,)`` of each parameter: the square root of the
    diagonal of :func:`parameter_covariance`, times ``scales`` (e.g. ``L`` for length
    parameters whose columns identification multiplies by ``L``); ``inf`` for a parameter
    the configurations cannot identify."""
    std = np.sqrt(np.diag(parameter_covariance(jacobian, noise)))
    return std if scales is None else std * np.asarray(scales, dtype=float)

