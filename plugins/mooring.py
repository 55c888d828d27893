"""Mooring's zero-reference model (Mooring 1983; Mooring & Tang 1984; Mooring, Roth & Driels 1991).

Source: B. W. Mooring, "The effect of joint axis misalignment on robot positioning accuracy",
Proc. ASME Int. Computers in Engineering Conf., 1983, vol. 2, pp. 151-155; B. W. Mooring and
G. R. Tang, "An improved method for identifying the kinematic parameters in a six axis robot",
ibid. 1984, vol. 1, pp. 79-84; B. W. Mooring, Z. S. Roth, M. R. Driels, *Fundamentals of
Manipulator Calibration*, Wiley, 1991. As given in the seed (Everett, Driels & Mooring, eqs. 3-7):
each joint axis is a unit vector ``u`` and a point ``r`` through which the axis passes, both in
the base frame at the zero position; the displacement of joint ``i`` is the screw matrix::

    S_i = [ R(phi, u_i)   r_i + s u_i - R(phi, u_i) r_i ]
          [ 0  0  0                 1                  ]

with ``phi = q_i, s = 0`` (revolute) or ``phi = 0, s = q_i`` (prismatic, eq. 7: ``[I, s u]``),
and the tool pose is ``T(q) = S(q_1) S(q_2) ... S(q_n) T0`` (the seed's eq. 6 lists the same
factors in the order they act on the tool). ``T0`` is the tool pose at zero readings.

Parameter vector (the components of the seed's eq. 4, our choice of layout):

* revolute joint ``i``: ``u{i}_x, u{i}_y, u{i}_z`` (unit ``'1'``) and ``r{i}_x, r{i}_y, r{i}_z``
  (``'m'``);
* prismatic joint ``i``: ``u{i}_x, u{i}_y, u{i}_z`` only (eq. 7 has no point);
* ``T0`` as the six-parameter pose of ``plugins/_frames.py`` (``tool_x ... tool_rz``).

The seed counts four *independent* parameters a revolute joint (two of ``u`` since ``|u| = 1``,
two of ``r`` since ``r`` may be any point of the axis) and two a prismatic one, so the
independent count is ``4R + 2P + 6``; the vector holds all components, as eq. 4 writes them.
``u`` enters the forward kinematics through its direction ``u / |u|`` (so the unit constraint
holds by construction; ``|u|`` and ``r`` along the axis are gauge freedoms, and ``u = 0`` is a
ParameterError). Which two components Mooring & Tang kept independent we could not check.
There are no joint offsets: the zero position is encoded in the axes and ``T0``.

Extraction (exact): ``u_i`` = the canonical axis, ``r_i`` = the canonical point (the point of the
axis closest to the base origin), ``T0`` = the canonical tool pose. No rule is needed for
parallel, intersecting or coincident axes: every axis is described independently in the base
frame. Prismatic joints: direction only, as in the canonical chain.
"""

from __future__ import annotations

import numpy as np

from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import serial as S
from kinmodels.kinematics import twists as T
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.model import Model, Parameter

from ._frames import params_from_pose, pose_from_params, pose_parameters
from ._link_frames import unit_or_error


class Mooring(Model):
    """Zero-reference model: each axis as a unit vector and a point at the zero position."""

    name = "mooring"
    summary = "Mooring's zero-reference model: axis direction u and point r per joint, tool T0"
    reference = ("B. W. Mooring, 'The effect of joint axis misalignment on robot positioning "
                 "accuracy', ASME Computers in Engineering Conf. 1983, vol. 2, pp. 151-155; "
                 "B. W. Mooring, G. R. Tang, 'An improved method for identifying the kinematic "
                 "parameters in a six axis robot', ASME Computers in Engineering Conf. 1984, "
                 "vol. 1, pp. 79-84; B. W. Mooring, Z. S. Roth, M. R. Driels, Fundamentals of "
                 "Manipulator Calibration, Wiley, 1991")

    def parameters(self, structure):
        out = []
        for i, kind in enumerate(structure, start=1):
            out += [Parameter(f"u{i}_{c}", "1", i, "link") for c in "xyz"]
            if kind == "R":
                out += [Parameter(f"r{i}_{c}", "m", i, "link") for c in "xyz"]
        return tuple(out) + pose_parameters("tool")

    def _axes(self, params, structure):
        """Per joint ``(kind, unit u, r or None)``; complex-step safe."""
        out, k = [], 0
        for i, kind in enumerate(structure, start=1):
            u = unit_or_error(params[k:k + 3], self.name, f"u{i}_x")
            k += 3
            r = None
            if kind == "R":
                r = params[k:k + 3]
                k += 3
            out.append((kind, u, r))
        return out, params[k:k + 6]

    def _forward(self, params, q, structure):
        # the seed's screw matrices S(u, r, q, 0) (R) and S(u, 0, 0, q) (P) are motions about /
        # along the z axis of a frame on each line: a serial link product
        axes, tool = self._axes(params, structure)
        units = np.stack([u for _, u, _ in axes])
        points = np.stack([np.zeros(3) if r is None else r for _, _, r in axes])
        consts, signs = S.line_constants(units, points, pose_from_params(tool))
        return S.link_product(consts, structure, q, signs=signs)

    def pose_jacobian(self, params, q, structure):
        """Exact ``(N, 6, k)``: the product is ``M_0 J_1 M_1 ... J_n M_n`` with ``M_0 = F_1``,
        ``M_i = F_i^-1 F_{i+1}``, ``M_n = F_n^-1 T0``
        (:func:`kinmodels.kinematics.serial.line_constants`, ``F_i`` a frame on joint ``i``'s
        line). A left twist ``zeta`` of ``F_i`` in the base frame (``(r x w, w)`` for a rotation
        rate ``w`` of ``u``, ``(e_k, 0)`` for ``r_k``) moves ``M_{i-1}`` by ``Ad(F_{i-1}^-1) zeta``
        and ``M_i`` by ``-Ad(F_i^-1) zeta`` in the frames where they start; the tool pose's twists
        move ``M_n``. Carried to the tool by
        :func:`kinmodels.kinematics.twists.link_pose_jacobian`."""
        params = np.asarray(params, dtype=float)
        axes, tool = self._axes(params, structure)
        units = np.stack([u for _, u, _ in axes])
        points = np.stack([np.zeros(3) if r is None else r for _, _, r in axes])
        pose, ptw = T.pose_with_twists(tool[None])
        consts, signs = S.line_constants(units, points, pose[0])
        n, cols, joint_twists = len(axes), [], []
        raw = np.stack([params[k:k + 3] for k in self._axis_columns(structure)])
        rates = signs[:, None, None] * T.line_frame_rates(signs[:, None] * raw)  # d/d raw u
        for i, (kind, _, r) in enumerate(axes):
            start = self._axis_columns(structure)[i]
            zeta = np.concatenate([np.cross(points[i], rates[i]), rates[i]], axis=1)
            if kind == "R":
                zeta = np.concatenate([zeta, np.hstack([np.eye(3), np.zeros((3, 3))])])
            cols.append(start + np.arange(len(zeta)))
            joint_twists.append(zeta)
        frame = np.eye(4)
        frames = []  # F_1 .. F_n
        for c in consts[:n]:
            frame = frame @ c
            frames.append(frame)
        derivs = [(cols[0], joint_twists[0])]
        for i in range(1, n + 1):  # M_i = F_i^-1 (F_{i+1} or T0): 0-based F's i - 1 and i
            back = T.adjoint(np.linalg.inv(frames[i - 1]))
            nxt = (cols[i], joint_twists[i]) if i < n else (params.size - 6 + np.arange(6),
                                                             ptw[0])
            derivs.append((np.concatenate([cols[i - 1], nxt[0]]),
                           np.concatenate([-joint_twists[i - 1], nxt[1]]) @ back.T))
        return T.link_pose_jacobian(consts, structure, q, derivs, params.size, signs)

    def _axis_columns(self, structure) -> list[int]:
        """The first column of each joint's ``u``."""
        out, k = [], 0
        for kind in structure:
            out.append(k)
            k += 6 if kind == "R" else 3
        return out

    def _to_screw(self, params, structure):
        axes, tool = self._axes(params, structure)
        joints = tuple(Joint(kind, np.real(u), np.zeros(3) if r is None else np.real(r),
                             f"j{i + 1}") for i, (kind, u, r) in enumerate(axes))
        return Chain(joints, pose_from_params(np.real(tool)))

    def _from_screw(self, chain, structure):
        out = []
        for j in chain.joints:
            out.append(j.axis)
            if j.kind == "R":
                out.append(j.point)
        out.append(params_from_pose(chain.tool))
        return np.concatenate(out)


@hookimpl
def register_models(register):
    register(Mooring())
