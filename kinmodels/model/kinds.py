"""Reading kinds: what one kind of reading measures, behind one small interface.

:class:`~kinmodels.calibration.problem.Problem` predicts, per reading, the marker's pose in
the instrument's frame (position ``p`` ``(N, 3)``, rotation ``R`` ``(N, 3, 3)``) and its
derivatives with respect to the shared unknowns (the model's parameters, the instrument
frame, the markers' poses): ``dp`` ``(N, 3, s)`` and ``w`` ``(N, 3, s)``, the rotation rate in
the instrument's frame (``dR = hat(w) R``). A :class:`ReadingKind` turns these into errors,
measured minus predicted, of its ``rows`` components per reading (metres for a row of unit
``"m"``, radians for ``"rad"``; calibration divides them by the stated noise), says which rows
each reading measured, and gives the errors' derivatives, with respect to the shared
unknowns and to unknowns of its own (a touched plane's pose).

Built in: :class:`MarkerReadings` (a measured point, ``point``, or pose, ``pose``; any subset
of the coordinates and the orientation per reading) and :class:`PlaneContacts` (the tool
touches planes whose poses are unknown: the error is the distance to the plane). A new kind,
such as distances between readings or a camera's image coordinates, is a subclass registered
by a plugin's ``register_reading_kinds`` hook (:mod:`kinmodels.hookspecs`); the columns it
reads from a measurement file are its :attr:`ReadingKind.columns`.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import numpy as np

from kinmodels.errors import MeasurementFileError
from kinmodels.kinematics.rotations import (
    inverse_right_jacobian,
    left_jacobian,
    small_rotation_log,
)
from kinmodels.kinematics.screw import rotation_from_vector


class ReadingKind(abc.ABC):
    """One kind of reading (module docstring). Subclasses set :attr:`name`, :attr:`rows`,
    :attr:`row_units` and implement :meth:`errors` and :meth:`jacobian`."""

    #: The readings' ``Measurements.kind`` this kind handles.
    name: ClassVar[str] = ""
    #: Names of the components of one reading's error, ``(r,)``.
    rows: ClassVar[tuple[str, ...]] = ()
    #: Per row ``"m"`` (normalised by the stated position noise) or ``"rad"`` (orientation).
    row_units: ClassVar[tuple[str, ...]] = ()
    #: Whether the readings see the marker's orientation (then each marker's rotation is an
    #: unknown besides its position).
    orientation: ClassVar[bool] = False
    #: Columns read from a measurement file: ``{name: "length" | "angle" | "number" |
    #: "label"}`` (values in ``Measurements.extra``, numbers in SI, labels as ``str``).
    columns: ClassVar[dict[str, str]] = {}
    #: Whether the readings leave the robot's scale free: every error shrinks with the robot
    #: and the kind's own unknowns (distances to planes of unknown pose), so calibration
    #: holds the robot's size (:mod:`.constraints`) and runs no pilot restart.
    scale_free: ClassVar[bool] = False
    #: Whether :meth:`jacobian` reads the rotation rates ``w``: a kind of positions alone sets
    #: False and is given ``w=None``: the rates are then not computed.
    rotation_rates: ClassVar[bool] = True

    def prepare(self, meas, p: np.ndarray, rot: np.ndarray) -> "ReadingKind":
        """This kind bound to ``meas``, given the nominal robot's predictions ``p`` ``(N, 3)``
        and ``rot`` ``(N, 3, 3)`` (a plane's reference normal, say); raises
        :class:`MeasurementFileError` for readings it cannot use. Default: itself."""
        return self

    def unknowns(self) -> tuple[tuple[str, str], ...]:
        """Own unknowns ``(name, unit)`` after :meth:`prepare`; none by default."""
        return ()

    def start(self) -> np.ndarray:
        """Start values of the own unknowns ``(o,)``."""
        return np.zeros(len(self.unknowns()))

    def mask(self, meas) -> np.ndarray:
        """Rows measured by each reading ``(N, r)`` bool; all by default."""
        return np.ones((meas.count, len(self.rows)), bool)

    @abc.abstractmethod
    def errors(self, meas, p, rot, own) -> np.ndarray:
        """Errors, measured minus predicted, ``(N, r)`` (rows not measured: any finite
        value)."""

    @abc.abstractmethod
    def jacobian(self, meas, p, rot, dp, w, own, errors) -> tuple[np.ndarray, np.ndarray]:
        """Derivatives of :meth:`errors`: ``(N, r, s)`` with respect to the shared unknowns
        (from ``dp``, ``w`` ``(N, 3, s)``) and ``(N, r, o)`` with respect to the own ones;
        ``errors`` are those at this point."""


class MarkerReadings(ReadingKind):
    """A measured point (``point``: rows x, y, z) or pose (``pose``: also the rotation error
    ``log(R_meas R^T)``, a rotation vector in the instrument's frame), any subset of the
    coordinates and the orientation per reading."""

    def __init__(self, pose: bool):
        self.name = "pose" if pose else "point"
        self.rows = ("x", "y", "z", "rx", "ry", "rz")[:6 if pose else 3]
        self.row_units = ("m",) * 3 + ("rad",) * (3 if pose else 0)
        self.orientation = self.rotation_rates = pose

    def mask(self, meas) -> np.ndarray:
        pos = meas.position_measured()
        if not self.orientation:
            return pos
        return np.concatenate([pos, np.repeat(meas.orientation_measured()[:, None], 3, 1)], 1)

    def errors(self, meas, p, rot, own) -> np.ndarray:
        dpos = meas.positions - p
        if not self.orientation:
            return dpos
        return np.concatenate([dpos, small_rotation_log(meas.rotations()
                                                        @ np.swapaxes(rot, -1, -2))], axis=1)

    def jacobian(self, meas, p, rot, dp, w, own, errors):
        no_own = np.zeros((meas.count, len(self.rows), 0))  # a marker kind has no unknowns
        if not self.orientation:
            return np.negative(dp), no_own
        rates = np.einsum("nij,njk->nik", inverse_right_jacobian(errors[:, 3:]), w)
        return -np.concatenate([dp, rates], axis=1), no_own


def _plane_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``(3,)`` perpendicular to the unit ``n`` and to each other."""
    seed = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(n, seed)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


class PlaneContacts(ReadingKind):
    """The tool's marker touches a plane ``n . p = d`` (unknown, per ``plane`` id) at each
    reading: the error is the distance ``d - n . p``, measured zero.

    Each plane's unit normal is ``n = exp(hat(a u + b v)) n0`` about a reference ``n0`` (the
    plane the nominal robot's points of that plane fit best; ``u, v`` perpendicular to it), so
    its unknowns ``plane_{id}_a``, ``plane_{id}_b`` (rad) and ``plane_{id}_d`` (m) are zero and the
    nominal offset at the start, and a small change of the plane is a small change of them."""

    name = "plane"
    rotation_rates = False
    rows = ("distance",)
    row_units = ("m",)
    columns = {"plane": "label"}
    scale_free = True
    #: A plane needs three touches at least; points of a plane's touches predicted by the
    #: nominal robot within this fraction of their spread from a line cannot orient it.
    COLLINEAR = 1e-6

    def __init__(self, references: dict | None = None):
        self.references = dict(references or {})  # id -> (n0, u, v, d0)

    def prepare(self, meas, p, rot) -> "PlaneContacts":
        ids = meas.extra["plane"]
        refs = {}
        for pid in dict.fromkeys(ids.tolist()):
            pts = p[ids == pid]
            lines = meas.lines[ids == pid]
            if len(pts) < 3:
                raise MeasurementFileError(
                    f"plane {pid!r} is touched {len(pts)} time(s): a plane needs at least 3 "
                    "touches (more, spread over it, to locate it)", file=meas.source,
                    line=int(lines[0]) if len(lines) else None)
            centre = pts.mean(axis=0)
            _, s, vt = np.linalg.svd(pts - centre, full_matrices=False)  # no (N, N) U
            if s[1] <= self.COLLINEAR * max(s[0], 1e-300):
                raise MeasurementFileError(f"the touches of plane {pid!r} lie on a line: they "
                                           "cannot orient the plane", file=meas.source)
            n0 = vt[2]
            u, v = _plane_basis(n0)
            refs[pid] = (n0, u, v, float(n0 @ centre))
        return PlaneContacts(refs)

    def _ids(self):
        return list(self.references)

    def unknowns(self):
        return tuple((f"plane_{pid}_{c}", "m" if c == "d" else "rad")
                     for pid in self._ids() for c in ("a", "b", "d"))

    def start(self) -> np.ndarray:
        return np.array([x for pid in self._ids() for x in (0.0, 0.0, self.references[pid][3])])

    def _planes(self, meas, own):
        """Per reading its plane's normal ``(N, 3)``, offset ``(N,)``, index ``(N,)``, and per
        plane the rotation vector ``(P, 3)`` and the frame rates ``(P, 2, 3)``."""
        ids = self._ids()
        index = {pid: i for i, pid in enumerate(ids)}
        try:
            row = np.array([index[pid] for pid in meas.extra["plane"].tolist()], dtype=int)
        except KeyError as exc:
            raise MeasurementFileError(f"plane {exc.args[0]!r} is touched by no training "
                                       "reading: its pose is unknown", file=meas.source) from None
        own = np.asarray(own, float).reshape(-1, 3)
        refs = [self.references[pid] for pid in ids]
        phi = np.array([a * r[1] + b * r[2] for (a, b, _), r in zip(own, refs)]).reshape(-1, 3)
        normals = np.einsum("pij,pj->pi", rotation_from_vector(phi),
                            np.array([r[0] for r in refs]).reshape(-1, 3))
        return normals, own[:, 2], row, phi, refs

    def errors(self, meas, p, rot, own) -> np.ndarray:
        normals, offsets, row, _, _ = self._planes(meas, own)
        return (offsets[row] - np.einsum("ni,ni->n", normals[row], p))[:, None]

    def jacobian(self, meas, p, rot, dp, w, own, errors):
        normals, _, row, phi, refs = self._planes(meas, own)
        shared = -np.einsum("ni,nis->ns", normals[row], dp)[:, None, :]
        jl = left_jacobian(phi)  # (P, 3, 3): dn = (J_l e) x n for a rate e of phi
        mine = np.zeros((meas.count, 1, 3 * len(refs)))
        for k, r in enumerate(refs):
            sel = row == k
            for c, axis in enumerate((r[1], r[2])):
                dn = np.cross(jl[k] @ axis, normals[k])
                mine[sel, 0, 3 * k + c] = -p[sel] @ dn
            mine[sel, 0, 3 * k + 2] = 1.0
        return shared, mine


BUILTIN_KINDS = (MarkerReadings(False), MarkerReadings(True), PlaneContacts())


def kind_for(meas, kinds=()) -> ReadingKind:
    """The reading kind of ``meas.kind``: among ``kinds`` (third-party ones), else built in;
    :class:`MeasurementFileError` if none is known by that name."""
    for kind in (*kinds, *BUILTIN_KINDS):
        if kind.name == meas.kind:
            return kind
    known = ", ".join(k.name for k in (*kinds, *BUILTIN_KINDS))
    raise MeasurementFileError(f"no reading kind {meas.kind!r} is registered (known: {known})",
                               file=meas.source)


def check_reading_kind(item, taken: dict) -> None:
    """Refuse (:class:`~kinmodels.errors.PluginError`) a registered reading kind that is no
    :class:`ReadingKind`, takes a built-in kind's name, or declares columns that are no
    ``{name: 'length' | 'angle' | 'number' | 'label'}``, are already read (``taken``: the
    other kinds' columns; the readings' own) or are not lower case (headers are read so)."""
    from kinmodels.errors import PluginError
    from kinmodels.io.measurement_table import builtin_column

    if not isinstance(item, ReadingKind):
        raise PluginError(f"register() was given {item!r}, not a "
                          "kinmodels.model.kinds.ReadingKind instance")
    name = getattr(item, "name", None)
    if name in {k.name for k in BUILTIN_KINDS}:
        raise PluginError(f"reading kind name {name!r} is built in")
    columns = getattr(item, "columns", None)
    if not isinstance(columns, dict) or not columns or any(
            t not in ("length", "angle", "number", "label") for t in columns.values()):
        raise PluginError(f"reading kind {name!r}: columns must be a non-empty "
                          "{name: 'length' | 'angle' | 'number' | 'label'}")
    clash = [c for c in columns if not isinstance(c, str) or c != c.lower() or c in taken
             or builtin_column(c)]
    if clash:
        raise PluginError(f"reading kind {name!r}: column(s) {clash} are taken, or not "
                          "lower-case names")
