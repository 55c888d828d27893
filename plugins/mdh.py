"""Modified (proximal) Denavit-Hartenberg parameters, as Craig defines them.

Source: J. J. Craig, *Introduction to Robotics: Mechanics and Control*, Addison-Wesley, 1986
(3rd ed. Pearson Prentice Hall, 2005), section 3.4.

Frame ``i`` is attached to link ``i`` with its z axis on joint ``i``'s axis, its origin where the
common normal of axes ``i`` and ``i + 1`` meets axis ``i`` and its x axis along that normal, from
axis ``i`` towards axis ``i + 1``. The transform from frame ``i - 1`` to frame ``i`` is::

    A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)

    revolute:  theta_i = q_i + theta_i(offset);  prismatic: d_i = q_i + d_i(offset)

and ``T(q) = B A_1 ... A_n E`` with six-parameter base ``B`` and tool ``E`` transforms
(``plugins/_frames.py``): Craig's frame 0 is chosen to coincide with frame 1 at zero, so it
depends on the robot; the seed (Everett, Driels, Mooring) requires a geometry-independent
reference frame and joint offsets for a common zero position.

Parameters: ``base_x ... base_rz``, then per joint ``i``: ``alpha{i-1}, a{i-1}, theta{i}, d{i}``
(Craig's table row ``i``; ``alpha0``, ``a0`` belong to joint 1), then ``tool_x ... tool_rz``:
``4n + 12``, more than the ``4R + 2P + 6`` of a complete model. ``alpha0, a0`` overlap ``B``,
``theta_n, d_n`` overlap ``E``; nothing is dropped.

Extraction (``from_screw``, shared with ``dh`` through ``plugins/_dh_frames.py``):

* ``alpha0 = a0 = 0``: ``B`` is the frame on axis 1 at the point nearest the base origin with x
  from the base x axis;
* skew axes: the unique common normal; intersecting: ``x_i = z_i x z_{i+1}``, ``a_i = 0``;
  parallel: the normal through the point where the previous normal meets axis ``i`` (so
  ``d_i = 0``, Craig's choice when the location is free); coincident: also ``theta_i = 0``;
* a prismatic joint's line passes through the point where the previous normal meets the
  previous axis (for joint 1: the base origin): ``a`` and ``d`` before it vanish;
* last joint: ``theta_n = d_n = 0`` (frame n coincides with the frame the last joint turns);
  the tool transform is the rest.

Like DH, the modified form is not proportional: nearly parallel axes put the common normal
``~ L/eps`` away, and ``d`` follows.
"""

from __future__ import annotations

import numpy as np

from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import serial as S
from kinmodels.kinematics import twists as T
from kinmodels.model import SerialLinkModel

from . import _dh_frames as F

#: Factors of the constants: ``B Rx(alpha0) Tx(a0)``, ``Rz(theta_i) Tz(d_i) Rx(alpha_i)
#: Tx(a_i)`` (Tx and Rx commute, Craig's row i + 1 in this order), ``Rz(theta_n) Tz(d_n) E``.
HEAD, MIDDLE, TAIL = ("rx", "tx"), ("rz", "tz", "rx", "tx"), ("rz", "tz")


class MDH(SerialLinkModel):
    """Craig's modified Denavit-Hartenberg with base and tool transforms."""

    name = "mdh"
    summary = "Modified DH (Craig): Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i), base and tool"
    reference = ("J. J. Craig, Introduction to Robotics: Mechanics and Control, Addison-Wesley, "
                 "Reading MA, 1986 (3rd ed., Pearson Prentice Hall, 2005), section 3.4")

    def parameters(self, structure):
        def fields(i, kind):
            rt, rd = F.theta_d_roles(kind)
            # alpha{i-1}, a{i-1} carry Craig's index but belong to joint i's row
            return [(f"alpha{i - 1}", "rad", "link"), (f"a{i - 1}", "m", "link"),
                    (f"theta{i}", "rad", rt), (f"d{i}", "m", rd)]
        return F.layout_parameters(self.joint_kinds(structure), fields)

    @staticmethod
    def _layout(n):
        """Parameter positions of ``M_0 = B Rx(alpha0) Tx(a0)``, of the middle links
        ``Rz(theta_i) Tz(d_i) Rx(alpha_i) Tx(a_i)`` ``(n - 1, 4)``, of ``Rz(theta_n) Tz(d_n)``
        before the tool, and where the tool starts."""
        row = 6 + 4 * np.arange(n)
        middle = np.stack([row[:-1] + 2, row[:-1] + 3, row[1:], row[1:] + 1], axis=1)
        return np.array([6, 7]), middle, np.array([row[-1] + 2, row[-1] + 3]), 6 + 4 * n

    def link_constants(self, params, structure):
        first, middle, last, tool = self._layout(len(structure))
        poses = S.base_tool_poses(params, len(structure), 4)
        head = S.factor_chain(HEAD, params[first][None])[0]
        tail = S.factor_chain(TAIL, params[last][None])[0]
        return np.concatenate([(poses[0] @ head)[None],
                               S.factor_chain(MIDDLE, params[middle]),
                               (tail @ poses[1])[None]])

    def link_derivatives(self, params, structure):
        first, middle, last, tool = self._layout(len(structure))
        (base, tool_pose), ptw = T.pose_with_twists(np.stack([params[:6], params[tool:]]))
        head, htw = S.factor_chain(HEAD, params[first][None], twists=True)
        mids, mtw = S.factor_chain(MIDDLE, params[middle], twists=True)
        tail, ttw = S.factor_chain(TAIL, params[last][None], twists=True)
        out = [T.compose((base, np.arange(6), ptw[0]), (head[0], first, htw[0]))[1:]]
        out += [(middle[i], mtw[i]) for i in range(len(middle))]
        out.append(T.compose((tail[0], last, ttw[0]),
                             (tool_pose, tool + np.arange(6), ptw[1]))[1:])
        return out

    def _from_screw(self, chain, structure):
        base, links, tool = F.dh_walk(chain)
        # walk link i (i = 1..n-1) is (theta_i, d_i, a_i, alpha_i): Craig's theta_i, d_i of row
        # i and alpha_i, a_i of row i + 1 (Rz Tz Tx Rx = Rz Tz Rx Tx: Tx and Rx commute)
        rows, prev = [], (0.0, 0.0)
        for theta, d, a, alpha in links + [(0.0, 0.0, 0.0, 0.0)]:
            rows.append((prev[0], prev[1], theta, d))
            prev = (alpha, a)
        return F.pack(base, rows, tool)


@hookimpl
def register_models(register):
    register(MDH())
