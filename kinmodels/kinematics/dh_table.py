"""Canonical chains from standard Denavit-Hartenberg tables (pure numpy).

A standard DH row ``(theta_offset, d, a, alpha, kind)`` gives the link transform::

    A_i(q_i) = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

with ``theta_i = theta_offset + q_i`` for a revolute joint (``kind == "R"``) and
``d_i = d + q_i`` for a prismatic one (``"P"``). The tool pose is
``A_1(q_1) ... A_n(q_n) @ tool``. Joint i moves about/along the z axis of frame ``i - 1``,
``F_{i-1} = A_1(0) ... A_{i-1}(0)`` (the base frame for i = 1), so at zero readings its
axis is the third column of ``F_{i-1}`` and its line passes through the origin of
``F_{i-1}``. Then ``A_1(q_1)...A_n(q_n) = exp(xi_1 q_1)...exp(xi_n q_n) F_n``, the canonical
product of exponentials with ``T0 = F_n @ tool``.

Lengths in the unit of the table (metres for the catalogue), angles in radians.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from kinmodels.errors import ChainError
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.kinematics.screw import rot_x, rot_z, trans_x, trans_z


def dh_link_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """The standard DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``, ``(4, 4)``."""
    return rot_z(theta) @ trans_z(d) @ trans_x(a) @ rot_x(alpha)


def screw_from_dh(rows: Iterable[Sequence], *, names: Sequence[str] | None = None,
                  tool=None) -> Chain:
    """Canonical chain of a standard DH table.

    ``rows``: ``n`` rows ``(theta_offset, d, a, alpha, kind)``, ``kind`` ``"R"`` or ``"P"``
    (the offset of the joint variable is ``theta_offset`` for R and ``d`` for P).
    ``names``: joint names (default ``j1 ... jn``). ``tool``: a ``(4, 4)`` transform after
    the last DH frame (default identity). Returns a :class:`Chain` whose forward kinematics at
    readings ``q`` is ``A_1(q_1) ... A_n(q_n) @ tool``.
    """
    rows = [tuple(r) for r in rows]
    if not rows:
        raise ChainError("a DH table needs at least one row")
    names = list(names) if names is not None else [f"j{i + 1}" for i in range(len(rows))]
    if len(names) != len(rows):
        raise ChainError(f"{len(rows)} DH rows but {len(names)} names")
    frame = np.eye(4)
    joints = []
    for i, (row, name) in enumerate(zip(rows, names)):
        if len(row) != 5:
            raise ChainError(f"DH row {i + 1}: expected (theta_offset, d, a, alpha, kind), "
                             f"got {len(row)} entries")
        *values, kind = row
        try:
            theta, d, a, alpha = (float(v) for v in values)
        except (TypeError, ValueError):
            raise ChainError(f"DH row {i + 1}: theta_offset, d, a, alpha must be numbers, "
                             f"got {values!r}") from None
        if not np.all(np.isfinite([theta, d, a, alpha])):
            raise ChainError(f"DH row {i + 1}: non-finite value in {values!r}")
        if kind not in ("R", "P"):
            raise ChainError(f"DH row {i + 1}: kind must be 'R' or 'P', not {kind!r}")
        # joint i acts about z of the frame before it, through that frame's origin
        joints.append(Joint(kind, frame[:3, 2], frame[:3, 3], str(name)))
        frame = frame @ dh_link_transform(theta, d, a, alpha)
    tool = np.eye(4) if tool is None else np.asarray(tool, dtype=float)
    return Chain(tuple(joints), frame @ tool)
