"""Product of exponentials with unconstrained twists (Brockett 1984; Park & Okamura 1994).

Source: R. W. Brockett, "Robotic manipulators and the product of exponentials formula", in
*Mathematical Theory of Networks and Systems*, Lecture Notes in Control and Information Sciences
58, Springer, 1984, pp. 120-129; F. C. Park and K. Okamura, "Kinematic calibration and the
product of exponentials formula", in *Advances in Robot Kinematics and Computational Geometry*,
Kluwer, 1994, pp. 119-128; K. Okamura and F. C. Park, "Kinematic calibration using the product
of exponentials formula", *Robotica* 14(4), 1996, pp. 415-421. The POE formula writes the
forward kinematics as a product of matrix exponentials whose parameters "vary smoothly with
changes in the joint axes" (Park & Okamura's abstract).

Forward kinematics (twists ordered ``(v, w)`` as in :mod:`kinmodels.kinematics.screw`)::

    T(q) = B exp(hat(xi_1) q_1) exp(hat(xi_2) q_2) ... exp(hat(xi_n) q_n) E

``B`` and ``E`` are the six-parameter base and tool poses of ``plugins/_frames.py``; each
``xi_i = (v_i, w_i)`` is an unconstrained element of R^6, and the exponential is the general one
(:func:`kinmodels.kinematics.screw.exp_twist`: any ``|w|``, any pitch), so a calibration may find
joint scale errors (``|w| != 1``) and helical motion. Parameters: ``6 + 6 n + 6`` (48 for 6R).
There are no joint offsets: the zero position is in the twists and the tool.

:meth:`POE._to_screw` refuses what a lower-pair chain cannot hold (ExtractionError), within the
named tolerances below, and never normalises: a revolute joint needs ``| |w| - 1 | <=``
:data:`SCALE_TOLERANCE` (else a joint-scale error) and a pitch ``|w . v| <=``
:data:`PITCH_TOLERANCE` ``* L`` (``L`` the largest translation among ``B``, ``E`` and the
``v_i``); a prismatic joint needs ``|w| <= SCALE_TOLERANCE`` (else it rotates) and
``| |v| - 1 | <= SCALE_TOLERANCE`` (a joint-scale error). The canonical twists are
``Ad(B) xi_i`` and ``T0 = B E``.

Extraction (exact): ``B = I``, ``xi_i`` = the canonical unit twists ``(r_i x u_i, u_i)`` or
``(u_i, 0)``, ``E = T0``. Every joint is described independently, so parallel, intersecting and
coincident axes need no rule; a prismatic joint is its direction alone.
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ExtractionError
from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import serial as S
from kinmodels.kinematics import twists as T
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.kinematics.screw import adjoint, exp_twist
from kinmodels.model import Model, Parameter

from ._frames import params_from_pose, pose_from_params, pose_parameters

#: Allowed deviation (dimensionless) of |w| from 1 (R), of |v| from 1 and of |w| from 0 (P).
SCALE_TOLERANCE = 1e-9
#: Allowed pitch |w . v| of a revolute twist, relative to the parameters' length scale.
PITCH_TOLERANCE = 1e-9

#: A joint rotating slower than this (|w|, rad per unit of reading) is evaluated by the
#: matrix exponential: as a screw motion its axis point w x v / |w|^2 would lie ~|v| / |w|
#: away and amplify round-off by that ratio (below 1e2 with this floor).
SCREW_FLOOR = 1e-2

TWIST_FIELDS = ("vx", "vy", "vz", "wx", "wy", "wz")


class POE(Model):
    """Product of exponentials of unconstrained joint twists, with base and tool poses."""

    name = "poe"
    summary = "Product of exponentials: an unconstrained twist (v, w) per joint, base and tool"
    reference = ("R. W. Brockett, 'Robotic manipulators and the product of exponentials "
                 "formula', Mathematical Theory of Networks and Systems, LNCIS 58, Springer, "
                 "1984, pp. 120-129; F. C. Park, K. Okamura, 'Kinematic calibration and the "
                 "product of exponentials formula', Advances in Robot Kinematics and "
                 "Computational Geometry, Kluwer, 1994, pp. 119-128; K. Okamura, F. C. Park, "
                 "'Kinematic calibration using the product of exponentials formula', Robotica "
                 "14(4), 1996, pp. 415-421")

    def parameters(self, structure):
        out = list(pose_parameters("base"))
        for i in range(1, len(structure) + 1):
            out += [Parameter(f"xi{i}_{f}", "m" if f[0] == "v" else "1", i, "link")
                    for f in TWIST_FIELDS]
        return tuple(out) + pose_parameters("tool")

    @staticmethod
    def _split(params, n):
        return params[:6], params[6:6 + 6 * n].reshape(n, 6), params[6 + 6 * n:]

    def _forward(self, params, q, structure):
        base, twists, tool = self._split(params, len(structure))
        w2 = np.sum(twists[:, 3:] * twists[:, 3:], axis=1)
        if np.all((np.real(w2) == 0) | (np.real(w2) >= SCREW_FLOOR ** 2)):
            return self._screw_forward(base, twists, tool, w2, q)
        out = np.broadcast_to(pose_from_params(base), (q.shape[0], 4, 4))
        for i, xi in enumerate(twists):
            out = out @ exp_twist(xi, q[:, i])
        return out @ pose_from_params(tool)

    @staticmethod
    def _screw_forward(base, twists, tool, w2, q):
        """Each ``exp(hat(xi) q)`` as a screw motion ``Rz(|w| q) Tz(h |w| q)`` in a frame on
        its axis (through ``w x v / |w|^2`` along ``w``, pitch ``h = w . v / |w|^2``), or a
        translation along ``v`` when ``w = 0``: a serial link product (complex-step safe)."""
        v, w = twists[:, :3], twists[:, 3:]
        rotating = np.real(w2) > 0
        omega = np.sqrt(np.where(rotating, w2, 1.0))
        vnorm = np.sqrt(np.sum(v * v, axis=1))
        moving = rotating | (np.real(vnorm) > 0)
        safe_v = np.where(np.real(vnorm) > 0, vnorm, 1.0)
        axes = np.where(rotating[:, None], w / omega[:, None],
                        np.where(moving[:, None], v / safe_v[:, None], [0.0, 0.0, 1.0]))
        points = np.where(rotating[:, None], np.cross(w, v) / (omega * omega)[:, None], 0.0)
        pitch_rate = np.sum(w * v, axis=1) / omega  # h |w|
        angular = np.where(rotating, omega, 0.0)
        linear = np.where(rotating, pitch_rate, np.where(moving, vnorm, 0.0))
        b = pose_from_params(base)
        consts, signs = S.line_constants(axes, points, pose_from_params(tool))
        consts[0] = b @ consts[0]
        return S.screw_product(consts, signs * angular, signs * linear, q)

    def pose_jacobian(self, params, q, structure):
        """Exact ``(N, 6, k)``: a twist's left derivative is ``q_i J(q_i xi_i)`` with the SE(3)
        left Jacobian ``J`` (:func:`kinmodels.kinematics.twists.se3_left_jacobian`); base and tool
        as
        six-parameter poses; all carried to the tool through the prefix products."""
        params = np.asarray(params, dtype=float)
        n, nconf = len(structure), q.shape[0]
        base, twists, tool = self._split(params, n)
        (b, e), ptw = T.pose_with_twists(np.stack([base, tool]))
        factors = exp_twist(twists[None], q)  # (N, n, 4, 4)
        lefts = q[..., None, None] * T.se3_left_jacobian(q[..., None] * twists)  # (N, n, 6, 6)
        frames = []
        acc = np.broadcast_to(b, (nconf, 4, 4))
        for i in range(n):
            frames.append(acc)
            acc = acc @ factors[:, i]
        frames.append(acc)
        p_tool = (acc @ e)[:, :3, 3]
        jac = np.zeros((nconf, 6, params.size))
        eye, zero = np.broadcast_to(np.eye(3), (nconf, 3, 3)), np.zeros((nconf, 3))
        T.carry_to_tool(jac, np.arange(6), ptw[0], eye, zero, p_tool)
        for i in range(n):
            f = frames[i]
            T.carry_to_tool(jac, 6 + 6 * i + np.arange(6), np.swapaxes(lefts[:, i], 1, 2),
                            f[:, :3, :3], f[:, :3, 3], p_tool)
        f = frames[-1]
        T.carry_to_tool(jac, 6 + 6 * n + np.arange(6), ptw[1], f[:, :3, :3], f[:, :3, 3],
                        p_tool)
        return jac

    def _to_screw(self, params, structure):
        base, twists, tool = (np.real(x) for x in self._split(params, len(structure)))
        scale = max(1e-12, float(np.linalg.norm(base[:3])), float(np.linalg.norm(tool[:3])),
                    *(float(np.linalg.norm(xi[:3])) for xi in twists))
        b = pose_from_params(base)
        ad = adjoint(b)
        joints = []
        for i, (kind, xi) in enumerate(zip(structure, twists), start=1):
            v, w = xi[:3], xi[3:]
            nw, nv = float(np.linalg.norm(w)), float(np.linalg.norm(v))
            if kind == "R":
                if abs(nw - 1) > SCALE_TOLERANCE:
                    raise ExtractionError(
                        f"joint {i} (revolute) has |w| = {nw:.12g}: a joint-scale error "
                        f"(|w| != 1 beyond tolerance {SCALE_TOLERANCE:g}), which a lower-pair "
                        "chain cannot hold", model=self.name)
                pitch = float(np.dot(w, v))
                if abs(pitch) > PITCH_TOLERANCE * scale:
                    raise ExtractionError(
                        f"joint {i} (revolute) has w . v = {pitch:.6g}: a pitch (helical "
                        f"motion, tolerance {PITCH_TOLERANCE:g} x length scale {scale:.6g}), "
                        "which a lower-pair chain cannot hold", model=self.name)
                xi_b = ad @ xi
                u = xi_b[3:]
                joints.append(Joint("R", u, np.cross(u, xi_b[:3]), f"j{i}"))
            else:
                if nw > SCALE_TOLERANCE:
                    raise ExtractionError(
                        f"joint {i} (prismatic) has |w| = {nw:.6g}: a prismatic joint with "
                        f"rotation (tolerance {SCALE_TOLERANCE:g}), which a lower-pair chain "
                        "cannot hold", model=self.name)
                if abs(nv - 1) > SCALE_TOLERANCE:
                    raise ExtractionError(
                        f"joint {i} (prismatic) has |v| = {nv:.12g}: a joint-scale error "
                        f"(|v| != 1 beyond tolerance {SCALE_TOLERANCE:g}), which a lower-pair "
                        "chain cannot hold", model=self.name)
                joints.append(Joint("P", b[:3, :3] @ v, np.zeros(3), f"j{i}"))
        return Chain(tuple(joints), b @ pose_from_params(tool))

    def _from_screw(self, chain, structure):
        return np.concatenate([np.zeros(6), chain.twists().ravel(),
                               params_from_pose(chain.tool)])


@hookimpl
def register_models(register):
    register(POE())
