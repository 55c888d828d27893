"""Five-parameter DH links: Denavit-Hartenberg plus Hayati's rotation beta about y, on every link.

Link transform from frame ``i - 1`` (z on axis ``i``) to frame ``i`` (z on axis ``i + 1``)::

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) Ry(beta_i)

    revolute: theta_i = q_i + theta_i(offset);  prismatic: d_i = q_i + d_i(offset)

with ``T(q) = B A_1 ... A_n E``, six-parameter base and tool transforms (``plugins/_frames.py``).
Parameters: base (6), per joint ``theta{i}, d{i}, a{i}, alpha{i}, beta{i}``, tool (6):
``5n + 12``. Unlike ``hayati`` every link carries both ``d`` and ``beta``, whatever the geometry;
the model does not need a geometry-dependent structure, at the price of one parameter per link
that a complete model does not need (the conformance harness measures the rank).

**Attribution.** The beta rotation is Hayati's (S. A. Hayati, Proc. 22nd IEEE CDC, 1983;
Hayati and Mirmirani, J. Robotic Systems 2(4), 1985), who use it *instead of* ``d`` and only
between nearly parallel axes (seed: Everett, Driels, Mooring). Carrying ``theta, d, a, alpha,
beta`` on every link is the error model of W. K. Veitschegger and C. H. Wu: the search (code
corpus) found a public implementation of "Robot accuracy analysis based on kinematics", IEEE J.
Robotics and Automation RA-2(3), 1986, pp. 171-179, whose first-order position error, its
eq. (38), is a sum over the five per-link errors d(theta), d(d), d(a), d(alpha), d(beta); the
seed credits Veitschegger and Wu (1985 conference version, its ref. [19]) with extending Wu's
DH error model to second order. Their calibration paper, "Robot calibration and compensation",
IEEE J. Robotics and Automation 4(6), 1988, pp. 643-656, uses the same five-parameter link; that
citation is from the literature record, the search found no copy of it. Stone, Sanderson and
Neuman's S-model (ICRA 1986) is a different six-parameter link (seed), not this one.

Extraction (``from_screw``): the nominal values put each link in the form its source gives it:
between axes within ``NEAR_PARALLEL_ANGLE`` (the constant of ``hayati``, pi/4) of parallel,
Hayati's rule with ``d_i = 0`` (the new origin where axis ``i + 1`` pierces the x-y plane of
frame ``i - 1``); otherwise the DH rule with ``beta_i = 0`` (common normal; intersecting:
``x = z_{i-1} x z_i``). Frame 0 on axis 1 nearest the base origin, prismatic lines through the
previous frame origin, last link zero and tool the rest, all as in ``plugins/_dh_frames.py``.
"""

from __future__ import annotations

import numpy as np

from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import serial as S
from kinmodels.kinematics import twists as T
from kinmodels.kinematics.screw import rot_y
from kinmodels.model import SerialLinkModel

from . import _dh_frames as F

#: The link transform Rz(theta) Tz(d) Tx(a) Rx(alpha) Ry(beta), factor by factor.
LINK_FACTORS = ("rz", "tz", "tx", "rx", "ry")


class DH5(SerialLinkModel):
    """DH with an extra rotation beta about y on every link (five parameters a link)."""

    name = "dh5"
    summary = "Five-parameter DH (Veitschegger-Wu): Rz(theta) Tz(d) Tx(a) Rx(alpha) Ry(beta)"
    reference = ("W. K. Veitschegger and C. H. Wu, Robot accuracy analysis based on kinematics, "
                 "IEEE J. Robotics and Automation RA-2(3) (1986) 171-179; W. K. Veitschegger "
                 "and C. H. Wu, Robot calibration and compensation, IEEE J. Robotics and "
                 "Automation 4(6) (1988) 643-656; beta after S. A. Hayati, Proc. 22nd IEEE "
                 "CDC (1983) 1477-1483")

    NEAR_PARALLEL_ANGLE = F.NEAR_PARALLEL_ANGLE

    def parameters(self, structure):
        def fields(i, kind):
            return F.dh_fields(i, kind) + [(f"beta{i}", "rad", "link")]
        return F.layout_parameters(self.joint_kinds(structure), fields)

    def link_constants(self, params, structure):
        return S.distal_constants(params, len(structure), LINK_FACTORS)

    def link_derivatives(self, params, structure):
        return T.distal_derivatives(params, len(structure), LINK_FACTORS)

    def _from_screw(self, chain, structure):
        def link(i, frame, point, axis, length):
            if F.line_angle(frame[:3, 2], axis) < self.NEAR_PARALLEL_ANGLE:
                theta, a, alpha, beta = F.hayati_link(frame, point, axis, length)
                v = (theta, 0.0, a, alpha, beta)
            else:
                v = (*F.dh_link(frame, point, axis, length), 0.0)
            return v, F.dh_transform(*v[:4]) @ rot_y(v[4])
        base, links, tool = F.walk(chain, link)
        return F.pack(base, links + [np.zeros(5)], tool)


@hookimpl
def register_models(register):
    register(DH5())
