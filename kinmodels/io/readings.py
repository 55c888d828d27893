"""The readings of a measurement file, validated: :class:`Measurements` (the formats that
give them are in :mod:`kinmodels.io.measurements`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from kinmodels.errors import MeasurementFileError
from kinmodels.kinematics.quaternions import rotation_from_quaternion


@dataclass(frozen=True, eq=False)
class Measurements:
    """Parsed readings, in metres and radians.

    ``q`` ``(N, n)``; ``kind`` ``"point"`` or ``"pose"`` (a measured marker), ``"plane"``
    (plane contacts) or a third-party reading kind's name; ``positions`` ``(N, 3)``;
    ``quaternions`` ``(N, 4)`` unit, scalar first (``None`` but for poses); ``markers``
    ``(N,)`` marker ids (str); ``weights`` ``(N,)`` positive; ``sets`` ``(N,)``
    ``"train"``/``"test"``; ``lines`` ``(N,)`` the line of each reading in ``source`` (0 when
    not from a file). ``inputs``: per-reading inputs read from the file (``torque`` ``(N, n)``,
    ``direction`` ``(N, n)``, ``payload_mass`` ``(N,)``, ``payload_com`` ``(N, 3)``,
    ``temperature`` ``(N,)``, ``sequence`` ``(N,)`` the order taken; see
    :mod:`kinmodels.io.measurement_inputs`) and those completed for a model
    (:func:`kinmodels.calibration.inputs.complete_inputs`). ``header_line``: the header's line in
    ``source`` (0 when not from a file).

    Partial readings: ``position_mask`` ``(N, 3)`` bool, the coordinates measured (``None``:
    all), and ``orientation_mask`` ``(N,)`` bool, the poses whose orientation was measured
    (``None``: all). ``extra``: the columns of another reading kind, ``{name: (N,)}`` (numbers
    in SI, or ids as ``str`` objects: ``"plane"``). ``column_units``: each column's unit as
    the file wrote it (``None`` for none), for the checks that know the robot.
    """

    q: np.ndarray
    kind: str
    positions: np.ndarray
    quaternions: np.ndarray | None
    markers: np.ndarray
    weights: np.ndarray
    sets: np.ndarray
    lines: np.ndarray
    source: str = "<measurements>"
    inputs: dict = field(default_factory=dict)
    header_line: int = 0
    position_mask: np.ndarray | None = None
    orientation_mask: np.ndarray | None = None
    extra: dict = field(default_factory=dict)
    column_units: dict = field(default_factory=dict)

    def __post_init__(self):
        n = len(self.q)
        rows = {name: len(getattr(self, name)) for name in ("positions", "markers", "weights",
                                                             "sets", "lines")}
        rows.update({f"input {k}": len(v) for k, v in self.inputs.items()})
        rows.update({f"column {k}": len(v) for k, v in self.extra.items()})
        for name in ("position_mask", "orientation_mask"):
            if getattr(self, name) is not None:
                rows[name] = len(getattr(self, name))
        for name, count in rows.items():
            if count != n:
                raise MeasurementFileError(f"{name} has {count} rows, q has {n}",
                                           file=self.source)
        if not isinstance(self.kind, str) or not self.kind:
            raise MeasurementFileError(f"kind is a reading kind's name ('point', 'pose', "
                                       f"'plane', ...), not {self.kind!r}", file=self.source)
        if (self.kind == "pose") != (self.quaternions is not None):
            raise MeasurementFileError("a pose measurement needs quaternions, other kinds none",
                                       file=self.source)
        if self.kind == "plane" and "plane" not in self.extra:
            raise MeasurementFileError("plane contacts need the id of each plane touched "
                                       "(extra['plane'])", file=self.source)

    @property
    def count(self) -> int:
        """Number of readings N."""
        return len(self.q)

    @property
    def joint_count(self) -> int:
        return self.q.shape[1]

    @property
    def marker_ids(self) -> tuple[str, ...]:
        """The distinct marker ids, in order of first appearance."""
        return tuple(dict.fromkeys(self.markers.tolist()))

    def position_measured(self) -> np.ndarray:
        """The coordinates measured ``(N, 3)`` bool (none for kinds other than point and
        pose)."""
        if self.kind not in ("point", "pose"):
            return np.zeros((self.count, 3), bool)
        if self.position_mask is None:
            return np.ones((self.count, 3), bool)
        return np.asarray(self.position_mask, bool)

    def orientation_measured(self) -> np.ndarray:
        """The readings whose orientation was measured ``(N,)`` bool (none but for poses)."""
        if self.kind != "pose":
            return np.zeros(self.count, bool)
        if self.orientation_mask is None:
            return np.ones(self.count, bool)
        return np.asarray(self.orientation_mask, bool)

    def rotations(self) -> np.ndarray:
        """Measured rotations ``(N, 3, 3)``, read-only (poses only; identity where none was
        measured)."""
        if self.quaternions is None:
            raise MeasurementFileError("these readings carry no orientation",
                                       file=self.source)
        cached = self.__dict__.get("_rotations")
        if cached is None:  # once: every residual evaluation of a fit asks for them
            cached = rotation_from_quaternion(self.quaternions)
            cached.flags.writeable = False
            object.__setattr__(self, "_rotations", cached)
        return cached

    def subset(self, mask) -> "Measurements":
        """The readings selected by a boolean mask or index array."""
        sel = np.asarray(mask)

        def cut(a):
            return None if a is None else np.asarray(a)[sel]

        return replace(self, q=self.q[sel], positions=self.positions[sel],
                       quaternions=cut(self.quaternions), markers=self.markers[sel],
                       weights=self.weights[sel], sets=self.sets[sel], lines=self.lines[sel],
                       inputs={k: np.asarray(v)[sel] for k, v in self.inputs.items()},
                       position_mask=cut(self.position_mask),
                       orientation_mask=cut(self.orientation_mask),
                       extra={k: np.asarray(v)[sel] for k, v in self.extra.items()})


# ------------------------------------------------------------------------- reading
