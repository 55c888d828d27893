"""Whitney-Lozinski-Rourke: frames on the joint axes, consecutive axes related by rotations and
displacements instead of the Denavit-Hartenberg procedure.

Sources: D. E. Whitney, C. A. Lozinski and J. M. Rourke, "Industrial robot calibration method
and results", Proc. 1984 International Computers in Engineering Conference, ASME, vol. 1,
pp. 92-100; "Industrial robot forward calibration method and results", ASME J. Dynamic
Systems, Measurement and Control 108 (1986) 1-8. As the seed (Everett, Driels, Mooring)
summarises them: "the geometric errors were modeled by placing coordinate frames on each joint
axis and then expressing the relationship between consecutive axes with a sequence of
rotations and displacements. The parallel axis problem was avoided by not adhering to the
Denavit-Hartenberg procedure."

**What is the source's and what is ours.** The papers themselves are not among the stored
sources this implementation could consult, so the exact order of their factors, which of them
they leave free and how they place base and tool could not be checked. What follows is the
closest reading of the documented description (frame ``i`` on axis ``i``; a general sequence
of rotations and displacements to frame ``i + 1``, no common normal); the choices marked
[choice] are this implementation's, not the authors'.

Link transform from frame ``i`` (z on axis ``i``, origin on it) to frame ``i + 1`` (z on axis
``i + 1``, origin on it)::

    A_i = Rz(theta_i) Tx(x_i) Ty(y_i) Tz(z_i) Rx(alpha_i) Ry(beta_i)

    revolute:  Rz(q_i + theta_i)  (theta_i is the joint offset)
    prismatic: Tz(q_i + z_i)      (Tz commutes with Rz: z_i is the joint offset)

and ``T(q) = B A_1 ... A_n E`` with six-parameter base ``B`` and tool ``E`` transforms
(``plugins/_frames.py``) [choice: the seed requires a geometry-independent reference frame and
an arbitrary tool frame]. Parameters: ``base_x ... base_rz``, per joint ``i``:
``theta{i}, x{i}, y{i}, z{i}, alpha{i}, beta{i}``, then ``tool_x ... tool_rz``: ``6n + 12``
[choice: every joint carries the same six, the last joint's included, as the DH family here
keeps its last link]. That is ``2n + 6`` more than the ``4R + 2P + 6`` of a complete minimal
model (for 6R: 48 against 30): the position of each frame along its own axis, its rotation
about that axis, and the base and tool overlaps are free, and the harness sees them as
dependent columns.

Extraction (``from_screw``) [choices throughout]:

* frame 1 on axis 1 at the point nearest the base origin, x from the base x axis (as the DH
  family, ``plugins/_dh_frames.py``); the base transform carries it;
* the origin of frame ``i + 1`` is the point of axis ``i + 1`` nearest the origin of frame ``i``
  (a prismatic joint's line passes through the origin of the previous frame, so the
  displacement to it is zero); ``(x_i, y_i, z_i)`` is that displacement in the frame turned by
  ``theta_i``. The nearest point exists for every pair of lines, so no pair is singular;
* axes within :data:`NEAR_PARALLEL_ANGLE` of parallel: ``theta_i = 0``, and ``alpha_i``,
  ``beta_i`` turn z onto axis ``i + 1`` (both small for nearly parallel axes); other pairs:
  ``theta_i`` turns x onto ``z_i x z_{i+1}`` so that ``beta_i = 0`` and ``alpha_i`` is the
  angle between the axes (Ry(beta) alone would meet its gimbal singularity when axis ``i + 1``
  lies along ``x_i``);
* the last joint's six are zero; the tool transform is the rest.

Near parallel axes every parameter stays O(L) and changes by O(eps L) when an axis tilts by
eps: the model is proportional where DH's offset ``d ~ L / eps`` is not.
"""

from __future__ import annotations

import numpy as np

from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics.geometry import cross3, dot3, norm3, signed_angle
from kinmodels.kinematics.screw import rot_x, rot_y, rot_z, trans_x, trans_y, trans_z
from kinmodels.model import SerialLinkModel

from . import _dh_frames as F

#: The factors of link ``i``, in order, one parameter each.
LINK_CODES = ("rz", "tx", "ty", "tz", "rx", "ry")

#: Angle (rad) between consecutive axis lines below which the extraction keeps ``theta = 0``
#: and turns z with ``alpha`` and ``beta``; above it ``theta`` aligns x with ``z_i x z_{i+1}``
#: and ``beta = 0``. pi/4 keeps ``|beta| <= pi/4`` in the first case (far from the gimbal
#: singularity of Rx(alpha) Ry(beta) at +-pi/2) and ``|z_i x z_{i+1}| >= sin(pi/4)`` in the
#: second (theta well defined): both branches are equally well conditioned at the switch.
NEAR_PARALLEL_ANGLE = F.NEAR_PARALLEL_ANGLE


def link_transform(theta, x, y, z, alpha, beta):
    """``Rz(theta) Tx(x) Ty(y) Tz(z) Rx(alpha) Ry(beta)`` ``(4, 4)``; complex-step safe."""
    return (rot_z(theta) @ trans_x(x) @ trans_y(y) @ trans_z(z) @ rot_x(alpha)
            @ rot_y(beta))


def whitney_link(frame, p, u, length) -> tuple[float, ...]:
    """``(theta, x, y, z, alpha, beta)`` from ``frame`` (z on axis i) to the line through ``p``
    along unit ``u``, by the extraction rules of the module docstring."""
    zi, x0, o = frame[:3, 2], frame[:3, 0], frame[:3, 3]
    p = np.asarray(p, dtype=float)
    nearest = p + dot3(o - p, u) * u
    if F.line_angle(zi, u) < NEAR_PARALLEL_ANGLE:
        theta = 0.0
    else:
        n = cross3(zi, u)
        theta = signed_angle(x0, n / norm3(n), zi)
    xr = np.cos(theta) * x0 + np.sin(theta) * cross3(zi, x0)  # x turned by theta about z
    yr = cross3(zi, xr)
    w = nearest - o
    ux, uy, uz = dot3(u, xr), dot3(u, yr), dot3(u, zi)
    # Rx(alpha) Ry(beta) e_z = (sin b, -sin a cos b, cos a cos b) in the turned frame
    alpha = float(np.arctan2(-uy, uz))
    beta = float(np.arctan2(ux, np.hypot(uy, uz)))
    return theta, dot3(w, xr), dot3(w, yr), dot3(w, zi), alpha, beta


class Whitney(SerialLinkModel):
    """Whitney-Lozinski-Rourke: ``Rz(theta) Tx Ty Tz Rx(alpha) Ry(beta)`` between joint frames."""

    name = "whitney"
    summary = ("Whitney-Lozinski-Rourke: frames on the joint axes, Rz(theta) Tx(x) Ty(y) Tz(z) "
               "Rx(alpha) Ry(beta) between them, base and tool")
    reference = ("D. E. Whitney, C. A. Lozinski, J. M. Rourke, Industrial robot forward "
                 "calibration method and results, ASME J. Dynamic Systems, Measurement and "
                 "Control 108 (1986) 1-8; Proc. 1984 Int. Computers in Engineering Conf., "
                 "vol. 1, pp. 92-100 (link factor order: this implementation's reading)")

    NEAR_PARALLEL_ANGLE = NEAR_PARALLEL_ANGLE

    def parameters(self, structure):
        def fields(i, kind):
            rt, rz = F.theta_d_roles(kind)
            return [(f"theta{i}", "rad", rt), (f"x{i}", "m", "link"), (f"y{i}", "m", "link"),
                    (f"z{i}", "m", rz), (f"alpha{i}", "rad", "link"),
                    (f"beta{i}", "rad", "link")]
        return F.layout_parameters(self.joint_kinds(structure), fields)

    def link_constants(self, params, structure):
        n = len(self.joint_kinds(structure))
        return F.distal_constants(params, [6] * n, lambda i, v: link_transform(*v))

    def link_derivatives(self, params, structure):
        return F.distal_derivatives(params, [LINK_CODES] * len(self.joint_kinds(structure)))

    def _from_screw(self, chain, structure):
        def link(i, frame, point, axis, length):
            v = whitney_link(frame, point, axis, length)
            return v, link_transform(*v)
        base, links, tool = F.walk(chain, link)
        return F.pack(base, links + [np.zeros(6)], tool)


@hookimpl
def register_models(register):
    register(Whitney())
