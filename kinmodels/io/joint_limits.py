"""Joints that state their limits, as a URDF's ``<limit>`` does, and chains given the names
and limits of the robot they calibrate."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinmodels.errors import ChainError
from kinmodels.kinematics.chain import Chain, Joint

__all__ = ["LIMIT_FIELDS", "STATED_FIELDS", "LimitedJoint", "joint_limits_of",
           "with_names_and_limits"]

#: The optional limit fields of a joint, in the URDF's words (``<limit lower= upper= effort=
#: velocity=>``).
LIMIT_FIELDS = ("lower", "upper", "effort", "velocity")
#: What a joint of a chain file may state beyond its line: its limits, or that it turns
#: without end.
STATED_FIELDS = (*LIMIT_FIELDS, "continuous")


@dataclass(frozen=True, eq=False)
class LimitedJoint(Joint):
    """A :class:`Joint` with the limits its source states (``None`` where it states none):
    ``lower``/``upper`` (rad or m), ``effort`` (N m or N), ``velocity`` (rad/s or m/s); and
    ``continuous``, a revolute joint that turns without end (a URDF's ``continuous`` joint,
    which has no lower and upper limits), as its source says."""

    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    continuous: bool = False

    def __post_init__(self):
        super().__post_init__()
        if (self.lower is None) != (self.upper is None):
            raise ChainError(f"joint {self.name!r}: give both lower and upper limits or "
                             "neither")
        if self.lower is not None and not self.lower <= self.upper:
            raise ChainError(f"joint {self.name!r}: lower limit {self.lower} is above the "
                             f"upper {self.upper}")
        if self.continuous and (self.kind != "R" or self.lower is not None):
            raise ChainError(f"joint {self.name!r}: a continuous joint is revolute and has no "
                             "lower and upper limits")
        for key in ("effort", "velocity"):
            value = getattr(self, key)
            if value is not None and not value >= 0:
                raise ChainError(f"joint {self.name!r}: {key} {value} is negative")


def joint_limits_of(joint: Joint) -> dict:
    """What a joint states of its limits, ``{field: float}`` and ``continuous: True`` where it
    turns without end (empty for a plain :class:`Joint`)."""
    out = {}
    for key in LIMIT_FIELDS:
        value = getattr(joint, key, None)
        if value is not None and np.isfinite(value):
            out[key] = float(value)
    return out | ({"continuous": True} if getattr(joint, "continuous", False) else {})


def with_names_and_limits(chain: Chain, names=None, limits=None, ratings=None) -> Chain:
    """``chain`` with its joints renamed ``names`` ``(n,)``, given ``limits`` ``(n, 2)``
    (rows of NaN: none) and ``ratings``, per joint a mapping that may hold ``effort``,
    ``velocity`` and ``continuous`` (:func:`joint_limits_of` of the nominal joints, a URDF's
    ``<limit>`` and joint type; a continuous joint takes no ``limits``).
    Raises :class:`~kinmodels.errors.ChainError` for a count that is not the chain's."""
    n = chain.n
    names = list(chain.names if names is None else names)
    rows = np.full((n, 2), np.nan) if limits is None else np.asarray(limits, dtype=float)
    ratings = list(ratings) if ratings is not None else [{}] * n
    if len(names) != n or rows.shape != (n, 2) or len(ratings) != n:
        raise ChainError(f"names, limits and ratings for a chain of {n} joints: got "
                         f"{len(names)}, {rows.shape} and {len(ratings)}")
    joints = []
    for j, name, row, rating in zip(chain.joints, names, rows, ratings):
        extra = {k: float(v) for k, v in (rating or {}).items()
                 if k in ("effort", "velocity") and v is not None}
        if (rating or {}).get("continuous") and j.kind == "R":
            extra["continuous"] = True
        elif not np.any(np.isnan(row)):
            extra |= {"lower": float(row[0]), "upper": float(row[1])}
        joints.append(LimitedJoint(j.kind, j.axis, j.point, name, **extra) if extra
                      else Joint(j.kind, j.axis, j.point, name))
    return Chain(tuple(joints), chain.tool)
