"""Identification in one place: the identification Jacobian of a model's pose with respect to
its parameters, pose residuals, rank and dependence analysis, and a least-squares fit.

The conformance harness measures completeness and proportionality with it, and calibration
builds on the same functions. Pure numpy/scipy.

Rows and columns, so that numbers mean the same in metres and in millimetres:

* A pose is measured by 6 rows per configuration: the position (divided by the characteristic
  length ``L``) and the rotation as a small rotation vector in the base frame (rad). With
  ``measurement="position"`` only the 3 position rows are kept.
* Column ``j`` is the derivative with respect to parameter ``j``; a length parameter's column is
  multiplied by ``L`` (the derivative with respect to ``p_j / L``), so columns are
  dimensionless. For rank decisions the columns are further scaled to unit norm, except
  columns that are zero to round-off (:data:`ZERO_COLUMN_RTOL`, or a ``weak`` mask): those
  stay zero, so that round-off never becomes a direction.

Rank decisions that say how sure they are (a gap in the singular values, weak columns found
by moving the parameters, so that no unit choice moves them) are
:mod:`kinmodels.calibration.rank`'s.

Small dense linear algebra (SVD, QR of a few hundred rows) runs single-threaded: on 2 cores a
threaded BLAS spends far more time starting threads than computing
(:func:`~.blas.single_threaded`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from kinmodels.calibration.blas import single_threaded
from kinmodels.calibration.tall import TallJacobian
from kinmodels.calibration.trust_region import is_tall
from kinmodels.errors import ParameterError
from kinmodels.kinematics.screw import pose_error, vee
from kinmodels.model.checked import checked

#: Complex-step size. The derivative is exact to round-off for any step this small.
COMPLEX_STEP = 1e-30
#: Relative singular-value threshold for numerical rank after column scaling. Exact Jacobians
#: are exact to ~1e-15; genuine directions of 6R arms of the catalogue have relative singular
#: values above ~1e-5 at random configurations, so 1e-9 separates the two with several orders
#: of margin on both sides.
RANK_RTOL = 1e-9
#: A column whose norm is below this fraction of the largest column norm is zero to round-off
#: (an exact Jacobian's zero columns carry ~1e-16 relative; genuine columns of a length-scaled
#: Jacobian are O(1)): it is not scaled to unit norm, so it cannot pose as a direction. This
#: judges by norm, in the model's units; a structural zero computed with cancellation can sit
#: above it (Mooring's along the Kinova's axes, at 1.1e-11), which only the column's own
#: round-off shows: pass ``weak`` from :func:`kinmodels.calibration.rank.round_off_columns`
#: to exclude it.
ZERO_COLUMN_RTOL = 1e-11
#: Candidate pivots whose remaining norms are within this fraction of the largest are a tie;
#: ties go to the column of lowest priority (by default the first parameter), so the chosen
#: subset does not depend on round-off (memory layout, column order). Round-off in the
#: remaining norms is ~1e-15; distinct genuine columns differ by far more than 1e-8.
PIVOT_TIE_RTOL = 1e-8
#: Central-difference step of the fourth-order stencil (:func:`_central_column`), relative to
#: max(scale, |p_j|) (scale: L for lengths, else 1).
CENTRAL_STEP = 1e-3
#: The complex-step check: the directional complex-step derivative must agree with central
#: differences within this fraction of the latter's norm. Central differences err by ~h^2
#: + eps/h ~ 1e-10 relative at h = 1e-6; a model that mishandles complex input misses by O(1).
COMPLEX_CHECK_RTOL = 1e-6

class JacobianChoice(NamedTuple):
    """How an identification Jacobian was computed: ``method`` is ``"analytic"``,
    ``"complex-step"`` or ``"central"``; ``reason`` says why, in words."""

    method: str
    reason: str


def random_configurations(kinds: str, count: int, length: float,
                          rng: np.random.Generator) -> np.ndarray:
    """``(count, n)`` joint readings: revolute uniform in [-pi, pi] rad, prismatic uniform in
    [-L, L]."""
    q = rng.uniform(-np.pi, np.pi, size=(count, len(kinds)))
    q[:, [i for i, c in enumerate(kinds) if c == "P"]] *= length / np.pi
    return q


def length_scales(model, structure, length: float) -> np.ndarray:
    """Per-parameter scale: ``length`` for parameters in metres, 1 otherwise. ``(k,)``."""
    return np.array([length if u == "m" else 1.0 for u in model.parameter_units(structure)])


def pose_rows(poses: np.ndarray, derivative: np.ndarray, length: float) -> np.ndarray:
    """Rows of one Jacobian column from poses ``(N, 4, 4)`` and their derivatives
    ``dT (N, 4, 4)``: position derivative / L and ``vee(dR R^T)``. Returns ``(N, 6)``."""
    dpos = derivative[:, :3, 3] / length
    drot = vee(derivative[:, :3, :3] @ np.swapaxes(poses[:, :3, :3], -1, -2))
    return np.concatenate([dpos, drot], axis=1)


def _complex_step_column(model, params, q, structure, direction):
    """``(N, 6)`` pose derivative along ``direction`` by complex step (unscaled rows)."""
    p = params.astype(complex) + 1j * COMPLEX_STEP * direction
    out = np.asarray(model.forward(p, q, structure))
    poses = np.real(out)
    return pose_rows(poses, np.imag(out) / COMPLEX_STEP, 1.0)


def _central_column(model, params, q, structure, direction, step, poses=None):
    # fourth-order stencil: truncation ~h^4, round-off ~eps/h; at h = 1e-3 both near 1e-13,
    # a thousand times below the second-order stencil's ~eps/1e-6, so that rank decisions on
    # a model that is not complex-step safe match those of the exact Jacobian. ``poses``: the
    # poses at ``params``, the same for every column
    def at(t):
        return model.forward(params + t * direction, q, structure)

    poses = model.forward(params, q, structure) if poses is None else poses
    return pose_rows(poses, (8 * (at(step) - at(-step)) - (at(2 * step) - at(-2 * step)))
                     / (12 * step), 1.0)


def _check_complex_step(model, params, q, structure, scales) -> JacobianChoice:
    """Complex step along one fixed direction against central differences along it."""
    direction = np.random.default_rng(12345).normal(size=params.size) * scales
    direction /= np.linalg.norm(direction)
    step = CENTRAL_STEP * max(1.0, float(np.max(np.abs(params) / scales)))
    central = _central_column(model, params, q, structure, direction, step)
    size = float(np.linalg.norm(central))
    try:
        with np.errstate(all="ignore"):
            cs = _complex_step_column(model, params, q, structure, direction)
    except Exception as exc:  # noqa: BLE001 - any failure on complex input means "unsafe"
        return JacobianChoice("central", f"forward fails on complex parameters "
                                         f"({type(exc).__name__}: {exc}); central differences")
    miss = float(np.linalg.norm(cs - central)) if np.all(np.isfinite(cs)) else np.inf
    if miss <= COMPLEX_CHECK_RTOL * max(size, 1e-300) or (size == 0 and miss == 0):
        return JacobianChoice("complex-step", "no analytic Jacobian; complex step agrees with "
                                              "central differences on a check column")
    what = ("forward drops the imaginary part" if float(np.linalg.norm(cs)) == 0
            else "complex step disagrees with central differences")
    return JacobianChoice("central", f"{what}: check column {float(np.linalg.norm(cs)):.3g} "
                                     f"by complex step, {size:.3g} by central differences; "
                                     "central differences used")


def jacobian_method(model, params, q, structure) -> JacobianChoice:
    """The method ``identification_jacobian(method="auto")`` uses for this model, and why."""
    return identification_jacobian(model, params, q, structure, return_method=True)[1]


def _raw_columns(model, params, q, structure, method, scales):
    """``(N, 6, k)`` unscaled rows (position derivative, rotation rate) and the choice."""
    if method in ("auto", "analytic"):
        jac = model.pose_jacobian(params, q, structure)  # checked by the model's facade
        if jac is not None:
            return jac, JacobianChoice("analytic", "the model's exact pose Jacobian")
        if method == "analytic":
            raise ParameterError("method 'analytic': the model offers no analytic parameter "
                                 "Jacobian", model=model.name)
        choice = _check_complex_step(model, params, q, structure, scales)
        method = choice.method
    elif method == "complex-step":
        choice = JacobianChoice("complex-step", "asked for")
    elif method == "central":
        choice = JacobianChoice("central", "asked for")
    else:
        raise ParameterError(f"unknown method {method!r}; expected 'auto', 'analytic', "
                             "'complex-step' or 'central'", parameter="method")
    k = params.size
    cols = []
    eye = np.eye(k)
    poses = model.forward(params, q, structure) if method == "central" else None
    for j in range(k):
        if method == "complex-step":
            cols.append(_complex_step_column(model, params, q, structure, eye[j]))
        else:
            h = CENTRAL_STEP * max(scales[j], abs(params[j]))
            cols.append(_central_column(model, params, q, structure, eye[j], h, poses))
    return np.stack(cols, axis=-1), choice


def identification_jacobian(model, params, q, structure, *, length: float = 1.0,
                            method: str = "auto", measurement: str = "pose",
                            return_method: bool = False):
    """The identification Jacobian ``(N * rows, k)`` of the model's pose at readings ``q``
    ``(N, n)``, columns scaled by :func:`length_scales`.

    ``method``: ``"auto"`` (the model's :meth:`~kinmodels.Model.pose_jacobian` if it offers
    one, else complex step checked against central differences on one directional column,
    else central differences), ``"analytic"``, ``"complex-step"`` or ``"central"``. With
    ``return_method`` the result is ``(jac, JacobianChoice)``.
    """
    if measurement not in ("pose", "position"):
        raise ParameterError(f"is 'pose' or 'position', not {measurement!r}",
                             parameter="measurement")
    model = checked(model)  # every call below runs the model's code in the plugin boundary
    structure = model.check_model_structure(structure)
    params = np.asarray(model.check_params(params, structure), dtype=float)
    # copies: the model's code below never sees (and cannot change) the caller's readings
    q = np.array(q, dtype=float, ndmin=2)
    scales = length_scales(model, structure, length)
    jac, choice = _raw_columns(model, params, q, structure, method, scales)
    # scaled in place: the array is this call's own (the facade returns a copy of the
    # model's, CheckedModel.pose_jacobian; the differences are stacked here), so the model's
    # array is never changed, and the largest array of a fit is not copied once more
    factor = np.empty((6, params.size))
    factor[:3], factor[3:] = scales / length, scales
    jac *= factor
    if measurement == "position":
        jac = jac[:, :3]
    jac = jac.reshape(-1, params.size)
    return (jac, choice) if return_method else jac


def zero_columns(norms: np.ndarray, floor: float = ZERO_COLUMN_RTOL) -> np.ndarray:
    """Which columns of norms ``(k,)`` are at most ``floor`` of the largest: ``(k,)`` bool."""
    top = float(np.max(norms, initial=0.0))
    return norms <= floor * top


def gram_factor(jac: np.ndarray) -> np.ndarray:
    """``jac`` ``(m, k)`` itself, or for a tall one (:data:`~.trust_region.TALL_RATIO`) its R
    factor ``(k, k)``: a matrix whose columns have the same inner products, all that the
    decisions of rank, pivots and held combinations depend on (``J^T J = R^T R``); a
    :class:`~.tall.TallJacobian`'s own."""
    if isinstance(jac, TallJacobian):
        return jac.r
    jac = np.asarray(jac, dtype=float)
    if jac.ndim != 2 or not is_tall(*jac.shape):
        return jac
    with single_threaded():
        return np.linalg.qr(jac, mode="r")


def unit_columns(jac: np.ndarray, floor: float = ZERO_COLUMN_RTOL,
                 weak: np.ndarray | None = None) -> np.ndarray:
    """Columns scaled to unit norm; columns zero to round-off become exactly zero: those of
    ``weak`` ``(k,)`` bool when given, else those within ``floor`` of the largest column norm
    (:data:`ZERO_COLUMN_RTOL`). ``(m, k) -> (m, k)``."""
    jac = np.asarray(jac, dtype=float)
    norms = np.linalg.norm(jac, axis=0)
    zero = zero_columns(norms, floor) if weak is None else (np.asarray(weak) | (norms == 0))
    return np.where(zero, 0.0, jac / np.where(zero, 1.0, norms))


def singular_values(jac: np.ndarray, floor: float = ZERO_COLUMN_RTOL,
                    weak: np.ndarray | None = None) -> np.ndarray:
    """Singular values (descending) of the unit-column Jacobian (:func:`unit_columns`);
    ``(0,)`` for empty input."""
    jac = np.asarray(jac, dtype=float)
    if jac.size == 0:
        return np.zeros(0)
    with single_threaded():
        return np.linalg.svd(unit_columns(jac, floor, weak), compute_uv=False)


def numerical_rank(jac: np.ndarray, rtol: float = RANK_RTOL,
                   weak: np.ndarray | None = None) -> tuple[int, np.ndarray]:
    """Rank of the unit-column Jacobian (``weak`` as in :func:`unit_columns`) and its singular
    values (descending). Empty input (no rows or no columns) has rank 0 and no singular
    values."""
    s = singular_values(jac, weak=weak)
    if s.size == 0 or s[0] == 0:
        return 0, s
    return int(np.sum(s > rtol * s[0])), s


def independent_columns(jac: np.ndarray, rank: int, priority=None,
                        weak: np.ndarray | None = None) -> list[int]:
    """The ``rank`` columns a pivoted QR of the unit-column Jacobian picks, in pivot order.

    Zero-to-round-off columns (``weak`` as in :func:`unit_columns`) are never picked. Among
    candidates whose remaining norms tie (within :data:`PIVOT_TIE_RTOL`) the one of lowest
    ``priority`` (``(k,)``, default the column index) wins, so the subset does not depend on memory
    layout or round-off; pass the priorities of the parameters to make it independent of column
    order too."""
    with single_threaded():
        return pivoted_columns(np.array(unit_columns(jac, weak=weak), dtype=float), rank, priority)


def pivoted_columns(unit, rank, priority, floor: float = 0.0):
    """Businger-Golub pivots of ``unit`` ``(m, k)`` (overwritten): at most ``rank`` columns,
    each with more than ``floor`` of its norm left after projecting out those before it."""
    k = unit.shape[1]
    prio = np.arange(k) if priority is None else np.asarray(priority)
    remaining = np.linalg.norm(unit, axis=0)
    free = remaining > 0
    chosen: list[int] = []
    for _ in range(min(rank, k)):
        if not free.any():
            break
        top = float(np.max(remaining[free]))
        if top <= floor:
            break
        ties = np.flatnonzero(free & (remaining >= (1 - PIVOT_TIE_RTOL) * top))
        j = int(ties[np.argmin(prio[ties])])
        chosen.append(j)
        free[j] = False
        v = unit[:, j] / np.linalg.norm(unit[:, j])
        for _ in range(2):  # twice: Gram-Schmidt keeps orthogonality to round-off
            unit -= np.outer(v, v @ unit)
        unit[:, j] = 0.0
        remaining = np.linalg.norm(unit, axis=0)
    return chosen


def dependent_columns(jac: np.ndarray, rank: int, priority=None,
                      weak: np.ndarray | None = None) -> list[int]:
    """Indices (sorted) of the columns a pivoted QR of the unit-column Jacobian leaves after
    the first ``rank`` pivots: each is a combination of the others (a redundant parameter).
    See :func:`independent_columns` for ties, ``priority`` and ``weak``."""
    k = np.shape(jac)[1]
    keep = set(independent_columns(jac, rank, priority, weak))
    return sorted(i for i in range(k) if i not in keep)


#: Two unit columns whose inner product is within this of +-1 are the same direction: one
#: parameter duplicates the other (exact columns are exact to ~1e-15).
PARALLEL_COLUMNS_TOL = 1e-10


def parallel_columns(jac: np.ndarray, tol: float = PARALLEL_COLUMNS_TOL,
                     weak: np.ndarray | None = None) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j``, of non-zero columns (``weak`` ones are zero, as in
    :func:`unit_columns`) that are parallel: parameter ``j`` moves the pose exactly as
    parameter ``i`` does (up to scale)."""
    unit = unit_columns(jac, weak=weak)
    nonzero = np.linalg.norm(unit, axis=0) > 0
    gram = np.abs(unit.T @ unit)
    i, j = np.nonzero(np.triu(gram > 1 - tol, k=1) & nonzero[:, None] & nonzero[None, :])
    return list(zip(i.tolist(), j.tolist()))


def condition_number(jac: np.ndarray, rtol: float = RANK_RTOL) -> float:
    """Condition number of the unit-column Jacobian; ``inf`` when it is numerically
    rank-deficient (its smallest singular value below ``rtol`` times the largest, or fewer
    rows than columns). Empty input (no columns) has condition number 1: no parameters,
    nothing ill-conditioned."""
    jac = np.asarray(jac, dtype=float)
    if jac.ndim != 2 or jac.shape[1] == 0:
        return 1.0
    if jac.shape[0] < jac.shape[1]:
        return float("inf")
    s = singular_values(jac)
    return float(s[0] / s[-1]) if s[0] > 0 and s[-1] > rtol * s[0] else float("inf")


def pose_residuals(model, params, q, structure, measured, *, length: float = 1.0,
                   measurement: str = "pose") -> np.ndarray:
    """Residual vector of measured poses ``(N, 4, 4)`` against the model: position difference
    / L and the rotation vector of ``R_measured R_model^T`` expressed in the base frame."""
    poses = model.forward(params, q, structure)
    dpos = (measured[:, :3, 3] - poses[:, :3, 3]) / length
    rel = measured[:, :3, :3] @ np.swapaxes(poses[:, :3, :3], -1, -2)
    _, angle = pose_error(poses, measured)
    axis = vee(rel)
    norm = np.linalg.norm(axis, axis=1, keepdims=True)
    drot = np.where(norm > 1e-300, axis / np.where(norm > 0, norm, 1) * angle[:, None], 0)
    rows = np.concatenate([dpos, drot], axis=1)
    return (rows[:, :3] if measurement == "position" else rows).ravel()


def fit_parameters(model, structure, q, measured, p0, *, length: float = 1.0,
                   measurement: str = "pose", free: np.ndarray | None = None,
                   max_nfev: int = 200):
    """Least-squares identification (Levenberg-Marquardt with the exact Jacobian) of the
    parameters from measured poses. ``free`` is a boolean mask of the parameters to fit (the
    others stay at ``p0``). Returns ``(params, scipy OptimizeResult)``."""
    p0 = np.asarray(p0, dtype=float)
    mask = np.ones(p0.size, bool) if free is None else np.asarray(free, bool)
    scales = length_scales(model, structure, length)[mask]

    def expand(x):
        p = p0.copy()
        p[mask] = x * scales
        return p

    def fun(x):
        return pose_residuals(model, expand(x), q, structure, measured, length=length,
                              measurement=measurement)

    def jac(x):
        full = identification_jacobian(model, expand(x), q, structure, length=length,
                                       measurement=measurement)
        return -full[:, mask]

    import scipy.optimize  # here, not at import: a command that fits nothing never loads it

    with single_threaded():
        result = scipy.optimize.least_squares(fun, p0[mask] / scales, jac=jac, method="lm",
                                              max_nfev=max_nfev, xtol=1e-15, ftol=1e-15,
                                              gtol=1e-15)
    return expand(result.x), result
