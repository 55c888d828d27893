"""Hsu-Everett: Denavit-Hartenberg with a free frame location along each axis.

Source: T. W. Hsu and L. J. Everett, "Identification of the kinematic parameters of a robot
manipulator for positional accuracy improvement", Proc. 1985 Computers in Engineering
Conference and Exhibition (ASME), Boston MA, August 1985, pp. 263-267. The implementation
follows the description in the seed (Everett, Driels and Mooring, ref. [8]): the DH formalism
is modified for all joints so that "the location of the coordinate system along any coordinate
axis is treated as a variable rather than being implicitly specified. This results in four
geometric parameters and one joint variable for each link." (The paper itself was not
available; no other description was found.)

The link transform from frame ``i - 1`` (z on axis ``i``) to frame ``i`` (z on axis ``i + 1``) is
DH's followed by a translation ``b_i`` along the new z axis, which moves frame ``i`` along axis
``i + 1`` away from the foot of the common normal::

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) Tz(b_i)

    revolute: theta_i = q_i + theta_i(offset);  prismatic: d_i = q_i + d_i(offset)

and ``T(q) = B A_1 ... A_n E`` with six-parameter base and tool transforms
(``plugins/_frames.py``, as for ``dh``). Parameters: base (6), per joint
``theta{i}, d{i}, a{i}, alpha{i}, b{i}``, tool (6): ``5n + 12``.

``b_i`` is kept although ``Tz(b_i)`` commutes with the next joint's ``Rz(q)``/``Tz(q)`` and so
looks interchangeable with ``d_{i+1}``: the seed notes that Hsu and Everett do not address the
independence of the extra parameter, and the conformance harness answers it (Jacobian rank)
rather than this module hiding it.

Extraction (``from_screw``): the frame location is free, so a rule must fix it; the nominal
location is DH's, ``b_i = 0``, and every other rule of ``dh`` applies (``plugins/_dh_frames.py``:
frame 0 on axis 1 at the point nearest the base origin; common normals; intersecting axes
``x = z_{i-1} x z_i``; parallel axes: the normal through the previous origin; prismatic lines
through the previous frame origin; last link zero, tool the rest). The extraction thus
inherits DH's growth of ``d`` for nearly parallel axes; the free ``b`` changes where a frame
sits, not where the common normal is.
"""

from __future__ import annotations

import numpy as np

from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import serial as S
from kinmodels.kinematics import twists as T
from kinmodels.model import SerialLinkModel

from . import _dh_frames as F

#: The link transform Rz(theta) Tz(d) Tx(a) Rx(alpha) Tz(b), factor by factor.
LINK_FACTORS = ("rz", "tz", "tx", "rx", "tz")


class HsuEverett(SerialLinkModel):
    """DH plus a translation ``b`` along each new z axis (free frame location)."""

    name = "hsu_everett"
    summary = "Hsu-Everett: DH with a free frame location b along each axis, Rz Tz Tx Rx Tz(b)"
    reference = ("T. W. Hsu and L. J. Everett, Identification of the kinematic parameters of a "
                 "robot manipulator for positional accuracy improvement, Proc. 1985 Computers "
                 "in Engineering Conference and Exhibition, Boston MA, August 1985, pp. 263-267")

    def parameters(self, structure):
        def fields(i, kind):
            return F.dh_fields(i, kind) + [(f"b{i}", "m", "link")]
        return F.layout_parameters(self.joint_kinds(structure), fields)

    def link_constants(self, params, structure):
        return S.distal_constants(params, len(structure), LINK_FACTORS)

    def link_derivatives(self, params, structure):
        return T.distal_derivatives(params, len(structure), LINK_FACTORS)

    def _from_screw(self, chain, structure):
        base, links, tool = F.dh_walk(chain)
        rows = [(*v, 0.0) for v in links] + [np.zeros(5)]
        return F.pack(base, rows, tool)


@hookimpl
def register_models(register):
    register(HsuEverett())
