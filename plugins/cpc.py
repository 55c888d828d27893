"""The CPC model (Zhuang, Roth & Hamano 1992).

Source: H. Zhuang, Z. S. Roth, F. Hamano, "A complete and parametrically continuous kinematic
model for robot manipulators", *IEEE Trans. Robotics and Automation* 8(4), 1992, pp. 451-463.
The CPC link is restated in a later paper of the same group (Zhuang, Roth & Hamano, IEEE TRA
9(2), 1993, p. 176, on wenku.csdn.net): the origin of frame {i} is where a plane ("B_i-plane")
meets joint axis i+1, z_i is along that axis, and the rotation R_i = rot(k_i, alpha_i) with
k_i = e x b_i / |e x b_i| (``e = (0, 0, 1)``, alpha_i the twist angle), written without
reference to ``k_i`` as the matrix below, "undefined whenever z_i = -e". The rest is our
reading of the model; where the sources leave a choice open, ours is marked as such.

Forward kinematics, ``T = B_0 B_1 ... B_n`` with ``B_i = Q_i V_i``::

    Q_i = Rz(s_i q_i) (revolute) or Tz(s_i q_i) (prismatic),  i = 1..n;  Q_0 = I
    V_i = [ R(b_i)  l_i ; 0 1 ],  i = 0..n-1;     V_n = [ R(b_n) Rz(beta_n)  l_n ; 0 1 ]
    R(b) = [[1 - bx^2/(1+bz), -bx by/(1+bz), bx],
            [-bx by/(1+bz), 1 - by^2/(1+bz), by],
            [-bx,           -by,             bz]]

``R(b)`` is the rotation taking z onto the unit vector ``b``. ``b`` enters through ``b / |b|``
(the unit constraint holds by construction). Frame {i} (i < n) has ``z = s_{i+1} u_{i+1}``; the
tool needs a sixth parameter, ``beta_n`` about its z (our reading of the paper's 6 tool
parameters). Parameter vector: ``b{i}_x, b{i}_y, b{i}_z, l{i}_x, l{i}_y, l{i}_z`` for
``i = 0..n`` and ``beta{n}``: ``6 n + 7`` entries. Constraints (the paper's): ``|b_i| = 1``; for a
revolute axis ``b_i . l_i = 0``; a prismatic axis has ``l_i = 0``. So the independent count is
4 per revolute, 2 per prismatic joint and 6 for the tool: ``4R + 2P + 6``, as the paper states.
No joint offsets: the zero of joint ``i`` lies in ``V_i``'s placement of the next axis.

Singularity ``b_z = -1`` (an axis antiparallel to the previous z): handled, as the paper
suggests, by reversing the link frame's z axis (a line can carry either direction). So that the
joint readings keep their sense, a reversed joint has ``s_i = -1``: the model takes a
:class:`~kinmodels.kinematics.structure.Structure` whose per-joint choice (:data:`FRAME_CHOICE`) is
``"kept"`` or ``"reversed"``, e.g. ``CPC().make_structure("RRR", {3: "reversed"})`` (a plain
string keeps every frame); :meth:`CPC.structure_for` reverses axis ``i`` when its
``b_z`` would be below :data:`REVERSE_BELOW` (our choice of threshold). The last axis is reversed
if that keeps both its own ``b_z`` and the tool's ``b_z`` above the threshold, or else whichever
way keeps the smaller of the two larger; when even that is within :data:`SINGULAR_TOL` of -1
(last two axes antiparallel *and* tool z along the last axis) extraction raises ExtractionError.

**Serial-link form.** ``Rz(-q) = X Rz(q) X`` and ``Tz(-q) = X Tz(q) X`` with ``X = Rx(pi)``, so
the product is ``M_0 J_1(q_1) M_1 ... J_n(q_n) M_n`` with ``J_i`` about/along the local z and
``M_i = X^[s_i = -1] V_i X^[s_{i+1} = -1]``: CPC is a :class:`~kinmodels.SerialLinkModel`
whose joint frames have z along the chain's (signed) joint axes, so it carries higher-pair
corrections like the other serial-link conventions.

Extraction (exact), frame by frame from the base: ``b_i`` = the (signed) next axis in frame
{i-1} (the world for ``i = 0``); ``l_i`` = the foot of the perpendicular from the origin of
{i-1} onto that axis (so ``b_i . l_i = 0``: the "B_i-plane" read as the plane through the
previous origin normal to the axis, our reading); a prismatic axis (direction only) is taken
through the previous origin, ``l_i = 0``. Parallel, intersecting and coincident axes need no
special rule. Tool: ``b_n`` its z and ``l_n`` its origin in {n-1}, ``beta_n`` the remaining
rotation about its z.
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ExtractionError, ParameterError
from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics.screw import inverse_transform, rot_z, transform
from kinmodels.kinematics.serial import unit_line_rotation
from kinmodels.kinematics.structure import JointChoice
from kinmodels.kinematics.twists import line_frame_rates
from kinmodels.model import Parameter, SerialLinkModel

from ._link_frames import foot_on_line, unit_or_error

#: A link frame's z is reversed when the axis would have ``b_z`` below this.
REVERSE_BELOW = -0.9
#: ``1 + b_z`` below this (dimensionless) is the singularity ``b_z = -1``.
SINGULAR_TOL = 1e-12
#: CPC's per-joint choice: whether the link frame's z is the joint axis or its reverse.
FRAME_CHOICE = JointChoice("link frame", ("kept", "reversed"), (
    "the frame's z is the joint axis; the joint turns by +q about it",
    "the frame's z is the reversed joint axis (avoids b_z = -1); the joint turns by -q"))
#: Right or left product with Rx(pi) = diag(1, -1, -1, 1): a sign per column or row.
_FLIP = np.array([1.0, -1.0, -1.0, 1.0])


def cpc_rotation(b) -> np.ndarray:
    """``R(b)`` of a unit ``b`` (the matrix of the module docstring); complex-step safe."""
    return unit_line_rotation(np.asarray(b))


class CPC(SerialLinkModel):
    """Complete and parametrically continuous model: axis direction b and location l a link."""

    name = "cpc"
    summary = "CPC: per link the axis direction b (rotation z -> b) and location l, 4R+2P+6"
    reference = ("H. Zhuang, Z. S. Roth, F. Hamano, 'A complete and parametrically continuous "
                 "kinematic model for robot manipulators', IEEE Transactions on Robotics and "
                 "Automation 8(4), 1992, pp. 451-463")

    joint_choice = FRAME_CHOICE

    # ---------------------------------------------------------------- structure
    @staticmethod
    def _signs(structure):
        return [-1.0 if c == "reversed" else 1.0 for c in structure.choices]

    def structure_for(self, chain):
        out, frame = [], np.eye(4)
        for i, j in enumerate(chain.joints):
            b = frame[:3, :3].T @ j.axis
            last = i == chain.n - 1
            flip = b[2] < REVERSE_BELOW
            if last:
                def margin(s):
                    if 1 + s * b[2] < SINGULAR_TOL:
                        return 1 + s * b[2]
                    f = frame @ self._link(s * b, frame, j)
                    tz = inverse_transform(f)[:3, :3] @ chain.tool[:3, 2]
                    return min(1 + s * b[2], 1 + tz[2])
                m_keep, m_flip = margin(1.0), margin(-1.0)
                flip = m_keep < 1 + REVERSE_BELOW and m_flip > m_keep
            s = -1.0 if flip else 1.0
            out.append(flip)
            if not last:
                frame = frame @ self._link(s * b, frame, j)
        return self.make_structure(chain.structure,
                                   {i: "reversed" for i, f in enumerate(out, start=1) if f})

    @staticmethod
    def _link(b, frame, joint):
        """``V`` placing the next frame (z = ``b`` in ``frame``) on ``joint``'s axis."""
        if joint.kind == "P":
            loc = np.zeros(3)
        else:
            foot = foot_on_line(frame[:3, 3], joint.point, joint.axis)
            loc = inverse_transform(frame) @ np.append(foot, 1.0)
        return transform(cpc_rotation(b), loc[:3])

    # ---------------------------------------------------------------- parameters
    def parameters(self, structure):
        out = []
        n = len(structure)
        for i in range(n + 1):
            role, joint = ("base", None) if i == 0 else ("tool", None) if i == n else ("link", i)
            out += [Parameter(f"b{i}_{c}", "1", joint, role) for c in "xyz"]
            out += [Parameter(f"l{i}_{c}", "m", joint, role) for c in "xyz"]
        out.append(Parameter(f"beta{n}", "rad", None, "tool"))
        return tuple(out)

    def _links(self, params, structure):
        """``V_0 ... V_n`` (complex-step safe)."""
        n = len(self.joint_kinds(structure))
        vs = []
        for i in range(n + 1):
            b = unit_or_error(params[6 * i: 6 * i + 3], self.name, f"b{i}_x")
            if np.real(1 + b[2]) < SINGULAR_TOL:
                raise ParameterError("b_z = -1: the CPC rotation is singular there (reverse "
                                     "the link frame: the choice 'reversed' of the Structure)",
                                     model=self.name, parameter=f"b{i}_z")
            rot = cpc_rotation(b)
            if i == n:
                rot = rot @ rot_z(params[6 * n + 6])[:3, :3]
            vs.append(transform(rot, params[6 * i + 3: 6 * i + 6]))
        return vs

    def link_constants(self, params, structure):
        """``M_i = X^[s_i = -1] V_i X^[s_{i+1} = -1]`` (module docstring); complex-step safe."""
        signs = self._signs(self.check_model_structure(structure))
        consts = self._links(params, structure)
        for i, s in enumerate(signs):  # joint i + 1 reversed: flip around its motion
            if s < 0:
                consts[i] = consts[i] * _FLIP
                consts[i + 1] = _FLIP[:, None] * consts[i + 1]
        return consts

    def link_derivatives(self, params, structure):
        """Left twists of ``M_i``: ``l`` translates, ``(l x w, w)`` for a rotation rate ``w``
        of ``b`` (or of ``beta_n``, ``w = b_n / |b_n|``); ``X`` on the left of ``M_i`` turns
        them by ``Rx(pi)``, on the right leaves them."""
        signs = self._signs(self.check_model_structure(structure))
        p = np.asarray(params, dtype=float)
        n = len(signs)
        links = p[:6 * (n + 1)].reshape(n + 1, 6)
        b, loc = links[:, :3], links[:, 3:]
        norm2 = np.sum(b * b, axis=1)
        if np.any(norm2 < 1e-18) or np.any(1 + b[:, 2] / np.sqrt(norm2) < SINGULAR_TOL):
            self._links(p, structure)  # raises the ParameterError naming the parameter
        rates = line_frame_rates(b)  # (n + 1, 3, 3)
        tw = np.zeros((n + 1, 6, 6))
        tw[:, :3, :3] = np.cross(loc[:, None, :], rates)  # (l x w, w) per component of b
        tw[:, :3, 3:] = rates
        tw[:, 3:, :3] = np.eye(3)  # l translates
        flip = np.concatenate([_FLIP[:3], _FLIP[:3]])
        for i, s in enumerate(signs, start=1):
            if s < 0:
                tw[i] = tw[i] * flip
        out = [(np.arange(6 * i, 6 * i + 6), tw[i]) for i in range(n)]
        w = b[n] / np.sqrt(norm2[n])  # beta_n turns about b_n
        last = np.concatenate([tw[n], np.concatenate([np.cross(loc[n], w), w])[None]])
        if signs[n - 1] < 0:
            last[6] = last[6] * flip
        out.append((np.arange(6 * n, 6 * n + 7), last))
        return out

    def _from_screw(self, chain, structure):
        signs = self._signs(self.check_model_structure(structure))
        out, frame = [], np.eye(4)
        for j, s in zip(chain.joints, signs):
            b = s * (frame[:3, :3].T @ j.axis)
            if 1 + b[2] < SINGULAR_TOL:
                raise ExtractionError(f"joint {j.name!r} is antiparallel to the previous link "
                                      "z (b_z = -1, the CPC singularity)", model=self.name)
            v = self._link(b, frame, j)
            out += [b, v[:3, 3]]
            frame = frame @ v
        rel = inverse_transform(frame) @ chain.tool
        b = rel[:3, 2]
        if 1 + b[2] < SINGULAR_TOL:
            raise ExtractionError("the tool z is antiparallel to the last link z (b_z = -1, the "
                                  "CPC singularity) and reversing the last link frame would "
                                  "make that link singular", model=self.name)
        m = cpc_rotation(b).T @ rel[:3, :3]
        out += [b, rel[:3, 3], [np.arctan2(m[1, 0], m[0, 0])]]
        return np.concatenate(out)


@hookimpl
def register_models(register):
    register(CPC())
