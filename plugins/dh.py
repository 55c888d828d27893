"""Denavit-Hartenberg parameters as Paul uses them for serial manipulators.

Source: R. P. Paul, *Robot Manipulators: Mathematics, Programming, and Control*, MIT Press,
1981, ch. 2 (after J. Denavit and R. S. Hartenberg, "A kinematic notation for lower-pair
mechanisms based on matrices", ASME J. Applied Mechanics 22, 1955, pp. 215-221).

Frame ``i - 1`` has its z axis on joint ``i``'s axis; frame ``i`` has its origin where the common
normal of axes ``i`` and ``i + 1`` meets axis ``i + 1`` and its x axis along that normal. The link
transform from frame ``i - 1`` to frame ``i`` is::

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

    revolute:  theta_i = q_i + theta_i(offset),  d_i fixed
    prismatic: d_i     = q_i + d_i(offset),      theta_i fixed

and the tool pose is ``T(q) = B A_1 A_2 ... A_n E`` with six-parameter base ``B`` and tool ``E``
transforms (``plugins/_frames.py``): DH's own frame 0 must lie on axis 1, so it depends on the
robot's geometry, which a calibration reference frame must not (Everett, Driels and Mooring,
the seed); the joint offsets give every robot the same zero position (seed).

Parameters: ``base_x ... base_rz``, then per joint ``theta{i}, d{i}, a{i}, alpha{i}``, then
``tool_x ... tool_rz``: ``4n + 12`` in all, more than the ``4R + 2P + 6`` a complete model needs
(the seed, eq. 8). The surplus is not removed: ``B`` and ``theta_1, d_1`` overlap, the last
link's ``a_n, alpha_n, d_n, theta_n`` overlap ``E``, and a prismatic joint's ``a``/``d`` fix a
line the joint does not have.

Extraction (``from_screw``) follows the DH rules (see ``plugins/_dh_frames.py``):

* frame 0 on axis 1 at the point nearest the base origin, x from the base x axis; ``B`` is it;
* skew axes: the unique common normal; intersecting axes: ``x_i = z_{i-1} x z_i``, ``a_i = 0``;
  parallel axes: the normal through the previous frame origin (``d_i = 0``); coincident axes:
  also ``theta_i = 0``, ``a_i = 0``;
* a prismatic joint's line passes through the origin of the previous DH frame (the base
  origin for joint 1), so ``a`` and ``d`` of the link before it vanish;
* last link: ``theta_n = d_n = a_n = alpha_n = 0`` (frame n is frame n - 1 turned by q_n); the
  tool transform is the rest.

DH lacks proportionality (seed): for nearly parallel axes misaligned by ``eps`` the common normal
runs off to a distance ``~ L/eps`` and ``d`` follows; for exactly parallel axes ``d`` jumps back
to 0. That is the convention, implemented as defined.
"""

from __future__ import annotations

import numpy as np

from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import serial as S
from kinmodels.kinematics import twists as T
from kinmodels.model import SerialLinkModel

from . import _dh_frames as F

#: The link transform Rz(theta) Tz(d) Tx(a) Rx(alpha), factor by factor.
LINK_FACTORS = ("rz", "tz", "tx", "rx")


class DH(SerialLinkModel):
    """Standard (distal) Denavit-Hartenberg, Paul 1981, with base and tool transforms."""

    name = "dh"
    summary = "Denavit-Hartenberg (Paul): Rz(theta) Tz(d) Tx(a) Rx(alpha) per link, base and tool"
    reference = ("R. P. Paul, Robot Manipulators: Mathematics, Programming, and Control, "
                 "MIT Press, Cambridge MA, 1981; J. Denavit and R. S. Hartenberg, A kinematic "
                 "notation for lower-pair mechanisms based on matrices, ASME J. Applied "
                 "Mechanics 22 (1955) 215-221")

    def parameters(self, structure):
        return F.layout_parameters(self.joint_kinds(structure), F.dh_fields)

    def link_constants(self, params, structure):
        return S.distal_constants(params, len(structure), LINK_FACTORS)

    def link_derivatives(self, params, structure):
        return T.distal_derivatives(params, len(structure), LINK_FACTORS)

    def _from_screw(self, chain, structure):
        base, links, tool = F.dh_walk(chain)
        return F.pack(base, links + [np.zeros(4)], tool)


@hookimpl
def register_models(register):
    register(DH())
