"""The calibration problem: unknowns, weighted residuals and their exact Jacobian.

Unknowns, in order: the model's ``k`` parameters; the measurement frame ``W`` (6: its
translation and rotation vector, the pose of the robot's base in the instrument's frame); per
marker its offset ``m`` (3) in the model's tool frame and, for readings that see orientation,
its rotation vector ``rho_M`` (3); then the reading kind's own unknowns (a touched plane's
pose; :mod:`.kinds`). A reading of marker ``m`` at joint readings ``q`` predicts the marker's
pose in the instrument's frame::

    p = R_W (t_T(q) + R_T(q) m) + t_W        R = R_W R_T(q) R_M      (T = the model's pose)

and its kind compares that with what was measured (:class:`~.kinds.MarkerReadings`: the
position ``p`` and rotation ``R``, any subset of them per reading). Residuals are the kind's
errors times ``sqrt(w) / sigma`` (``sigma_position`` for rows in metres, ``sigma_orientation``
for rows in radians), only the rows each reading measured: dimensionless, so position and
orientation enter in consistent units.

The Jacobian is exact: the model's columns come from
:func:`kinmodels.calibration.identification.identification_jacobian` (its analytic Jacobian where
the model has one) as ``(dt_T, w_T)``, the derivative of the tool position and its rotation rate
in the base frame, then ``dp = R_W (dt_T + w_T x R_T m)`` and ``w = R_W w_T``; the frame
rotation's rate is ``J_l(rho) e_i`` (the left Jacobian of SO(3)); a marker rotation's is
``R_W R_T J_l(rho_M) e_i``; the kind maps ``(dp, w)`` to its rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kinmodels.calibration import tall
from kinmodels.io.measurements import Measurements
from kinmodels.kinematics.geometry import rms_spread
from kinmodels.kinematics.rotations import frame_left_jacobian, frame_rotation, left_jacobian
from kinmodels.kinematics.screw import hat
from kinmodels.kinematics.structure import StructureLike
from kinmodels.model.kinds import ReadingKind, kind_for

FRAME_NAMES = ("frame_x", "frame_y", "frame_z", "frame_rx", "frame_ry", "frame_rz")
FRAME_UNITS = ("m", "m", "m", "rad", "rad", "rad")


def unknown_scales(units, length: float) -> np.ndarray:
    """The scale of each unknown in the solver: ``L`` for a length (``"m"``), 1 otherwise."""
    return np.array([length if u == "m" else 1.0 for u in units])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` along axis 1 of broadcastable ``(N, 3, ...)`` arrays (numpy's cross moves
    axes and copies; this is three products per component)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


class Parts(NamedTuple):
    """The unknowns of :class:`Problem` by role: model ``params`` ``(k,)``, frame
    ``translation`` ``(3,)`` and ``rotation`` vector ``(3,)``, marker ``offsets`` ``(M, 3)``,
    marker ``rotations`` ``(M, 3)`` (``None`` for readings without orientation) and the kind's
    ``own`` unknowns ``(o,)``."""

    params: np.ndarray
    translation: np.ndarray
    rotation: np.ndarray
    offsets: np.ndarray
    rotations: np.ndarray | None
    own: np.ndarray


@dataclass(frozen=True, eq=False)
class Problem:
    """A model and a set of readings; evaluates residuals and the Jacobian of all unknowns.

    ``sigma_position`` (m) and ``sigma_orientation`` (rad) normalise the residuals; ``kind``
    is the readings' :class:`~.kinds.ReadingKind` (default: the built-in one of
    ``meas.kind``), bound to their features (:meth:`~.kinds.ReadingKind.prepare`)."""

    model: object
    structure: StructureLike
    meas: Measurements
    marker_ids: tuple[str, ...]
    sigma_position: float
    sigma_orientation: float
    kind: ReadingKind | None = None

    def __post_init__(self):
        if self.kind is None:
            object.__setattr__(self, "kind", kind_for(self.meas))

    def with_readings(self, meas: Measurements) -> "Problem":
        """The same unknowns on other readings (a fold, held-out readings)."""
        return Problem(self.model, self.structure, meas, self.marker_ids, self.sigma_position,
                       self.sigma_orientation, self.kind)

    def with_model(self, model, structure) -> "Problem":
        """The same readings and non-model unknowns with another model."""
        return Problem(model, structure, self.meas, self.marker_ids, self.sigma_position,
                       self.sigma_orientation, self.kind)

    @property
    def k(self) -> int:
        """The model's parameter count (cached: the solver asks for it at every step)."""
        return self._cached("_k", lambda: self.model.parameter_count(self.structure))

    @property
    def marker_width(self) -> int:
        """Unknowns per marker: its offset, and its rotation where the readings see it."""
        return 6 if self.kind.orientation else 3

    @property
    def shared(self) -> int:
        """Number of unknowns the kind's rows depend on through the marker's pose."""
        return self._cached("_shared", lambda: self.k + 6 + self.marker_width
                            * len(self.marker_ids))

    @property
    def size(self) -> int:
        """Number of unknowns: ``k + 6 + (3 or 6) * markers + own``."""
        return self._cached("_size", lambda: self.shared + len(self.kind.unknowns()))

    def names(self) -> tuple[str, ...]:
        comps = "xyz" if self.marker_width == 3 else ("x", "y", "z", "rx", "ry", "rz")
        marker = tuple(f"marker_{m}_{c}" for m in self.marker_ids for c in comps)
        own = tuple(name for name, _ in self.kind.unknowns())
        return tuple(self.model.parameter_names(self.structure)) + FRAME_NAMES + marker + own

    def units(self) -> tuple[str, ...]:
        marker = ("m",) * 3 + ("rad",) * (self.marker_width - 3)
        return (tuple(self.model.parameter_units(self.structure)) + FRAME_UNITS
                + marker * len(self.marker_ids) + tuple(u for _, u in self.kind.unknowns()))

    def roles(self) -> tuple[str, ...]:
        """Per unknown ``"model"``, ``"frame"``, ``"marker"`` or ``"kind"``."""
        k, m = self.k, self.marker_width * len(self.marker_ids)
        return (("model",) * k + ("frame",) * 6 + ("marker",) * m
                + ("kind",) * (self.size - self.shared))

    def split(self, x: np.ndarray) -> Parts:
        k, width = self.k, self.marker_width
        markers = x[k + 6:self.shared].reshape(-1, width)
        return Parts(x[:k], x[k:k + 3], x[k + 3:k + 6], markers[:, :3],
                     markers[:, 3:] if width == 6 else None, x[self.shared:])

    def _cached(self, name, build):
        value = self.__dict__.get(name)
        if value is None:
            value = build()
            object.__setattr__(self, name, value)
        return value

    def _marker_index(self) -> np.ndarray:
        """Per reading the position of its marker in ``marker_ids`` ``(N,)`` (cached)."""
        def build():
            index = {m: i for i, m in enumerate(self.marker_ids)}
            return np.array([index[m] for m in self.meas.markers.tolist()], dtype=int)
        return self._cached("_marker_rows", build)

    def _distinct(self) -> tuple[np.ndarray, np.ndarray | None]:
        """The distinct configurations ``(M, n)`` and, per reading, its row among them
        ``(N,)`` (None when every reading is distinct, or readings carry inputs): each
        configuration measured for several markers is computed once (cached). Readings of
        one marker are taken as distinct: two alike would be one reading written twice."""
        def build():
            q = self.meas.q
            if not self.meas.inputs and len(q) and len(self.marker_ids) > 1:
                unique, inverse = np.unique(q, axis=0, return_inverse=True)
                if len(unique) < len(q):
                    return unique, inverse.reshape(-1)
            return q, None
        return self._cached("_distinct_rows", build)

    def mask(self) -> np.ndarray:
        """The rows each reading measured ``(N, r)`` bool (cached)."""
        return self._cached("_mask", lambda: np.asarray(self.kind.mask(self.meas), bool))

    def _complete(self) -> bool:
        """Whether every reading measured every row (then no row is masked out)."""
        return self._cached("_all_rows", lambda: np.array(self.mask().all()))[()]

    def _measured(self, rows: np.ndarray) -> np.ndarray:
        """The measured rows of ``(N, r, ...)``: ``(equations, ...)``."""
        if self._complete():
            return rows.reshape(-1, *rows.shape[2:])
        return rows[self.mask()]

    def reading_of_rows(self) -> np.ndarray:
        """The reading of each residual row ``(equations,)``, in :meth:`residuals`' order."""
        index = np.broadcast_to(np.arange(self.meas.count)[:, None], self.mask().shape)
        return self._measured(index)

    @property
    def equations(self) -> int:
        """Number of residual rows (measured components of all readings)."""
        return int(self.mask().sum())

    def _poses(self, params: np.ndarray) -> np.ndarray:
        """The model's tool poses ``(N, 4, 4)`` at the readings; the last one is kept, since
        the solver asks for residuals and Jacobian at the same point."""
        last = self.__dict__.get("_last_poses")
        if last is not None and np.array_equal(last[0], params):
            return last[1]
        q, inverse = self._distinct()
        poses = self.model.forward(params, q, self.structure, inputs=self.meas.inputs)
        if inverse is not None:
            poses = poses[inverse]
        object.__setattr__(self, "_last_poses", (params.copy(), poses))
        return poses

    def predict(self, x: np.ndarray):
        """Predicted marker positions ``(N, 3)`` and rotations ``(N, 3, 3)`` (instrument
        frame). The last prediction is kept: the solver asks for residuals and Jacobian at
        the same point."""
        last = self.__dict__.get("_last_prediction")
        if last is not None and np.array_equal(last[0], x):
            return last[1]
        out = self._predict(x)
        object.__setattr__(self, "_last_prediction", (np.array(x, dtype=float), out))
        return out

    def _predict(self, x):
        parts = self.split(x)
        poses = self._poses(parts.params)
        r_w = frame_rotation(parts.rotation)
        mi = self._marker_index()
        local = poses[:, :3, 3] + np.einsum("nij,nj->ni", poses[:, :3, :3], parts.offsets[mi])
        rot = r_w @ poses[:, :3, :3]
        if parts.rotations is not None:
            from kinmodels.kinematics.screw import rotation_from_vector

            rot = rot @ rotation_from_vector(parts.rotations)[mi]
        return local @ r_w.T + parts.translation, rot

    def errors(self, x: np.ndarray) -> np.ndarray:
        """Per reading the kind's errors, measured minus predicted ``(N, r)`` (metres,
        radians; rows not measured are set to zero)."""
        p, rot = self.predict(x)
        errors = self.kind.errors(self.meas, p, rot, self.split(x).own)
        return errors if self._complete() else np.where(self.mask(), errors, 0.0)

    def row_scale(self) -> np.ndarray:
        """Per reading and row the factor ``sqrt(w) / sigma``: ``(N, r)`` (cached)."""
        def build():
            sigma = np.array([self.sigma_position if u == "m" else self.sigma_orientation
                              for u in self.kind.row_units])
            return np.sqrt(self.meas.weights)[:, None] / sigma
        return self._cached("_row_scale", build)

    def normalized_errors(self, x: np.ndarray) -> np.ndarray:
        """The errors in units of the stated noise and weight ``(N, r)``, zero where not
        measured."""
        return self.errors(x) * self.row_scale()

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Weighted, normalised residuals of the measured rows ``(equations,)``."""
        return self._measured(self.normalized_errors(x))

    def jacobian(self, x: np.ndarray, columns=None) -> tuple[np.ndarray, str]:
        """Exact Jacobian of :meth:`residuals` ``(equations, size)`` and the method of the
        model's columns (``"analytic"``, ``"complex-step"``, ``"central"``; ``"none"`` when
        ``columns``, the unknowns asked for, include none of the model's: its columns are then
        left zero, and so are the other columns not asked for)."""
        dp, w, method = self.marker_derivatives(x, columns, self.kind.rotation_rates)
        p, rot = self.predict(x)
        own = self.split(x).own
        errors = self.kind.errors(self.meas, p, rot, own)
        jac_shared, jac_own = self.kind.jacobian(self.meas, p, rot, dp, w, own, errors)
        if jac_own.shape[2]:
            jac_shared = np.concatenate([jac_shared, jac_own], axis=2)
        jac_shared *= self.row_scale()[:, :, None]
        return self._measured(jac_shared), method

    def reading_blocks(self) -> list["Problem"]:
        """The readings in consecutive blocks of :data:`~.tall.BLOCK_READINGS`, each the same
        unknowns on them (cached): the rows of :meth:`residuals`, block after block."""
        def build():
            n, size = self.meas.count, tall.BLOCK_READINGS
            return [self.with_readings(self.meas.subset(np.arange(a, min(a + size, n))))
                    for a in range(0, n, size)]
        return self._cached("_reading_blocks", build)

    def block_equations(self) -> tuple[int, ...]:
        """The residual rows of each of :meth:`reading_blocks` (cached)."""
        return self._cached("_block_equations",
                            lambda: tuple(b.equations for b in self.reading_blocks()))

    def jacobian_block(self, i: int, x: np.ndarray, columns=None):
        """:meth:`jacobian` of the readings of block ``i`` (:meth:`reading_blocks`): its
        ``(jacobian (rows, size), method)``. The block keeps only its tool poses (16
        numbers a reading, which a fit of the frames alone asks for again at every step):
        its model Jacobian and predictions are dropped, so that one block's are in memory."""
        block = self.reading_blocks()[i]
        out = block.jacobian(x, columns)
        for name in ("_last_prediction", "_last_model_jacobian"):
            block.__dict__.pop(name, None)
        return out

    def spread(self, x: np.ndarray) -> float:
        """The predicted marker positions' RMS distance from their centre (m): the size of
        what the robot does across these readings, whatever the instrument frame."""
        return rms_spread(self.predict(x)[0])

    def spread_jacobian(self, x: np.ndarray, columns=None) -> np.ndarray:
        """The derivative of :meth:`spread` with respect to every unknown ``(size,)``:
        ``sum_i (p_i - c) . dp_i / (N S)`` (the centre's own change sums to zero); the
        model's columns come from the Jacobian of the same point, computed once."""
        dp, _, _ = self.marker_derivatives(x, columns, rates=False)
        p, _ = self.predict(x)
        d = p - p.mean(axis=0)
        out = np.zeros(self.size)
        out[:self.shared] = np.einsum("ni,nis->s", d, dp) / (len(p) * max(self.spread(x),
                                                                          1e-300))
        return out

    def _model_jacobian(self, params: np.ndarray):
        """The model's pose Jacobian at the readings ``(N, 6, k)`` (unscaled: length 1) and
        its method; the last one is kept, as :meth:`_poses`."""
        last = self.__dict__.get("_last_model_jacobian")
        if last is not None and np.array_equal(last[0], params):
            return last[1]
        from kinmodels.calibration.identification import identification_jacobian
        from kinmodels.model.bound import bind_inputs

        q, inverse = self._distinct()
        # a model of per-reading inputs, with those of these readings
        model = bind_inputs(self.model, self.structure, self.meas.inputs)
        jm, method = identification_jacobian(model, params, q, self.structure, length=1.0,
                                             measurement="pose", return_method=True)
        jm = jm.reshape(len(q), 6, -1)
        if inverse is not None:
            jm = jm[inverse]
        out = (jm, getattr(method, "method", str(method)))
        object.__setattr__(self, "_last_model_jacobian", (params.copy(), out))
        return out

    def marker_derivatives(self, x: np.ndarray, columns=None, rates: bool = True):
        """The derivatives of the predicted marker positions and the rotation rates with
        respect to the shared unknowns, ``dp`` and ``w`` ``(N, 3, shared)`` (``w`` None
        unless ``rates``), and the method of the model's columns (see :meth:`jacobian`)."""
        parts = self.split(x)
        n, k, shared = self.meas.count, self.k, self.shared
        poses = self._poses(parts.params)
        r_w = frame_rotation(parts.rotation)
        mi = self._marker_index()
        arm = np.einsum("nij,nj->ni", poses[:, :3, :3], parts.offsets[mi])  # R_T m, base frame
        dp = np.zeros((n, 3, shared))
        w = np.zeros((n, 3, shared)) if rates else None
        wanted = np.zeros(self.size, bool)
        wanted[slice(None) if columns is None else np.asarray(columns, dtype=int)] = True
        method = "none"
        if wanted[:k].any():
            method = self._model_columns(parts.params, r_w, arm, dp, w)
        if wanted[k:k + 6].any():
            dp[:, :, k:k + 3] = np.eye(3)
            rate = frame_left_jacobian(parts.rotation)  # columns: rotation rates of the frame
            world = (poses[:, :3, 3] + arm) @ r_w.T
            dp[:, :, k + 3:k + 6] = _cross(rate[None, :, :], world[:, :, None])
            if rates:
                w[:, :, k + 3:k + 6] = rate
        width = self.marker_width
        if wanted[k + 6:shared].any():
            in_world = r_w @ poses[:, :3, :3]  # d p / d m and the marker rotations' frame
            if width == 6 and rates:
                marker_rate = in_world @ left_jacobian(parts.rotations)[mi]
            for j in range(len(self.marker_ids)):
                sel = mi == j
                c = k + 6 + width * j
                dp[sel, :, c:c + 3] = in_world[sel]
                if width == 6 and rates:
                    w[sel, :, c + 3:c + 6] = marker_rate[sel]
        return dp, w, method

    def _model_columns(self, params, r_w, arm, dp, w) -> str:
        """Fill the model's columns of ``dp`` and ``w`` ``(N, 3, shared)`` (``w`` where not
        None); the method."""
        jm, method = self._model_jacobian(params)
        k = self.k
        # dp = R_W (dt + wt x arm) = [R_W, -R_W hat(arm)] (dt; wt): one (3, 6) per reading
        carry = np.empty((len(arm), 3, 6))
        carry[:, :, :3] = r_w
        np.matmul(-r_w, hat(arm), out=carry[:, :, 3:])
        np.matmul(carry, jm, out=dp[:, :, :k])
        if w is not None:
            np.matmul(r_w, jm[:, 3:], out=w[:, :, :k])
        return method
