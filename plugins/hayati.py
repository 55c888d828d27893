"""Hayati-Mirmirani's modified Denavit-Hartenberg parameters (beta for nearly parallel axes).

Sources: S. A. Hayati, "Robot arm geometric link parameter estimation", Proc. 22nd IEEE
Conference on Decision and Control, San Antonio, 1983, pp. 1477-1483; S. Hayati and
M. Mirmirani, "Improving the absolute positioning accuracy of robot manipulators", Journal of
Robotic Systems 2(4), 1985, pp. 397-413. As the seed (Everett, Driels, Mooring) summarises them:
DH for every pair of axes except nearly parallel ones, where "the origin of the coordinate frame
is defined to be in the X-Y plane of the previous coordinate frame", so that small
misalignments give small parameter changes; still three geometric parameters and one joint
variable per link.

Link transforms from frame ``i - 1`` (z on axis ``i``) to frame ``i`` (z on axis ``i + 1``)::

    axes i, i+1 not nearly parallel:  A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)     (DH)
    axes i, i+1 nearly parallel:      A_i = Rz(theta_i) Tx(a_i) Rx(alpha_i) Ry(beta_i)

    revolute: theta_i = q_i + theta_i(offset);  prismatic: the joint slides along z_{i-1}
    (DH link: d_i = q_i + d_i(offset); beta link: Tz(q_i) precedes A_i, no offset parameter)

with ``T(q) = B A_1 ... A_n E``: six-parameter base and tool transforms (``plugins/_frames.py``),
since the reference frame must not depend on the robot's geometry (seed).

**Structure.** Which links use beta depends on the nominal geometry, so the model takes a
:class:`~kinmodels.kinematics.structure.Structure` whose per-joint choice (:data:`LINK_CHOICE`) is
the form of the link from joint ``i`` to joint ``i + 1``: ``"dh"`` or ``"beta"`` (axis ``i`` nearly
parallel to axis ``i + 1``), e.g. ``Hayati().make_structure("RPR", {1: "beta"})``; a plain
string means DH links throughout. The last joint's link is always ``"dh"`` (its "link" is the
tool). ``structure_for(chain)`` chooses beta for the pairs whose lines are within
:attr:`Hayati.NEAR_PARALLEL_ANGLE` of parallel. Parameters: base (6), per joint
``theta{i}, d{i}, a{i}, alpha{i}`` (DH link) or ``theta{i}, a{i}, alpha{i}, beta{i}`` (beta
link), tool (6): ``4n + 12``.

Extraction (``plugins/_dh_frames.py``): frame 0 on axis 1 at the point nearest the base origin;
DH links by the DH rules (common normal; intersecting: ``x = z_{i-1} x z_i``; exactly parallel
but unmarked: the normal through the previous origin); beta links: the new origin is where axis
``i + 1`` pierces the x-y plane of frame ``i - 1`` (``theta_i = 0, a_i = 0`` if that is the
frame origin itself), ``alpha_i``, ``beta_i`` turn z onto axis ``i + 1``; a prismatic joint's line
passes through the previous frame origin (base origin for joint 1); last link zero, tool the
rest. The marked links' parameters stay O(L) as the misalignment goes to zero, and are
continuous through exactly parallel axes, where DH's ``d`` runs off like 1/eps and then jumps.
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import StructureError
from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics.structure import JointChoice
from kinmodels.model import SerialLinkModel

from . import _dh_frames as F

#: Hayati's per-joint choice: the form of the link from joint i to joint i + 1.
LINK_CHOICE = JointChoice("link", ("dh", "beta"), (
    "Rz(theta) Tz(d) Tx(a) Rx(alpha): a DH link",
    "Rz(theta) Tx(a) Rx(alpha) Ry(beta): axes i and i + 1 nearly parallel"))


class Hayati(SerialLinkModel):
    """Hayati-Mirmirani: DH links, and ``Rz Tx Rx Ry`` links between nearly parallel axes."""

    name = "hayati"
    summary = ("Hayati-Mirmirani: DH links; Rz(theta) Tx(a) Rx(alpha) Ry(beta) between nearly "
               "parallel axes")
    reference = ("S. Hayati and M. Mirmirani, Improving the absolute positioning accuracy of "
                 "robot manipulators, Journal of Robotic Systems 2(4) (1985) 397-413; "
                 "S. A. Hayati, Robot arm geometric link parameter estimation, Proc. 22nd IEEE "
                 "Conf. Decision and Control, San Antonio TX, 1983, pp. 1477-1483")

    #: Angle (rad) between consecutive axis lines below which the link uses beta. The sources
    #: give no number ("nearly parallel"). pi/4 is where the two link forms are equally well
    #: conditioned: for lines at angle phi, DH's offset d grows like L/sin(phi) and the beta
    #: link's in-plane intersection like L/cos(phi) (sensitivities L cos/sin^2 and
    #: L sin/cos^2); at pi/4 both are about sqrt(2) L, and |beta| <= pi/4 stays far from the
    #: +-pi/2 singularity of Rx(alpha) Ry(beta). A smaller threshold would leave DH's 1/phi
    #: growth unchecked between it and pi/4; a larger one would push beta towards pi/2.
    NEAR_PARALLEL_ANGLE = F.NEAR_PARALLEL_ANGLE

    joint_choice = LINK_CHOICE

    def structure_for(self, chain):
        flags = F.near_parallel_pairs(chain, self.NEAR_PARALLEL_ANGLE)
        return self.make_structure(chain.structure,
                                   {i: "beta" for i, f in enumerate(flags, start=1) if f})

    def check_model_structure(self, structure):
        structure = super().check_model_structure(structure)
        if structure.choices[-1] == "beta":
            raise StructureError(f"structure {str(structure)!r}: the last joint has no next "
                                 "axis, so its link cannot be a beta link", model=self.name)
        return structure

    @staticmethod
    def _beta(structure) -> list[bool]:
        return [c == "beta" for c in structure.choices]

    def parameters(self, structure):
        beta = self._beta(self.check_model_structure(structure))

        def fields(i, kind):
            if beta[i - 1]:  # Hayati's link: beta in place of d
                rt, _ = F.theta_d_roles(kind)
                return [(f"theta{i}", "rad", rt), (f"a{i}", "m", "link"),
                        (f"alpha{i}", "rad", "link"), (f"beta{i}", "rad", "link")]
            return F.dh_fields(i, kind)
        return F.layout_parameters(self.joint_kinds(structure), fields)

    def link_constants(self, params, structure):
        beta = self._beta(self.check_model_structure(structure))

        def link(i, v):
            return F.hayati_transform(*v) if beta[i] else F.dh_transform(*v)
        return F.distal_constants(params, [4] * len(structure), link)

    def link_derivatives(self, params, structure):
        beta = self._beta(self.check_model_structure(structure))
        return F.distal_derivatives(params, [("rz", "tx", "rx", "ry") if b else
                                             ("rz", "tz", "tx", "rx") for b in beta])

    def _from_screw(self, chain, structure):
        beta = self._beta(self.check_model_structure(structure))

        def link(i, frame, point, axis, length):
            if beta[i]:
                v = F.hayati_link(frame, point, axis, length)
                return v, F.hayati_transform(*v)
            v = F.dh_link(frame, point, axis, length)
            return v, F.dh_transform(*v)
        base, links, tool = F.walk(chain, link)
        return F.pack(base, links + [np.zeros(4)], tool)


@hookimpl
def register_models(register):
    register(Hayati())
