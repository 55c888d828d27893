"""Stone's S-model (Stone, Sanderson & Neuman 1986; Stone 1987).

Source: H. W. Stone, A. C. Sanderson, C. P. Neuman, "Arm signature identification", Proc. IEEE
ICRA 1986, pp. 41-48; H. W. Stone, *Kinematic Modeling, Identification, and Control of Robotic
Manipulators*, Kluwer 1987. As summarised by Everett, Driels & Mooring (the seed): the S-model
relates coordinate frames placed on consecutive joint axes with "five geometric parameters and
one joint variable"; the construction lets several of the six link parameters be specified, and
DH parameters can be extracted from S-model parameters.

Link transform (frame ``F_i`` on axis ``i`` to ``F_{i+1}`` on axis ``i + 1``)::

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) Rz(beta_i) Tz(b_i)

DH's four, then a rotation ``beta`` about and a translation ``b`` along the new z, so that the
new frame may sit anywhere on its axis with any x. ``Rz(beta)`` and ``Tz(b)`` commute, so the
order of the last two factors (not checked against Stone's text) does not matter.

Forward kinematics (a :class:`~kinmodels.SerialLinkModel`)::

    T(q) = B J_1(q_1) A_1 J_2(q_2) A_2 ... A_{n-1} J_n(q_n) E

``J_i`` = ``Rz(q_i)`` (R) or ``Tz(q_i)`` (P); ``B`` (world to ``F_1``) and ``E`` (``F_n`` after
joint n to the tool) are the six-parameter transforms of ``plugins/_frames.py`` (the S-model's
own base/tool form could not be checked; a six-parameter pose is what the seed requires).
``theta_i`` is the joint offset of a revolute joint ``i`` (``d_i`` for a prismatic one: its
``theta_i`` is then a constant link parameter). Parameters: ``6 + 6 (n - 1) + 6``. The model is
not minimal (``theta_{i+1}`` and ``beta_i``, ``d_{i+1}`` and ``b_i`` act about/along the same
axis): it is implemented as the source defines it and the harness judges it.

Extraction (:meth:`Stone._from_screw`, exact): frames on the axes by the placement rule of
``plugins/_link_frames.py`` (origin at the foot of the perpendicular from the previous origin,
x the projection of the previous x; a prismatic axis taken through the previous origin). Our
choice: the S-model leaves each frame's place on its axis free, and the summaries cited above
do not give the rule Stone used. Each ``F_i^-1 F_{i+1}`` is then split into DH's four and
``(beta, b)``:

* non-parallel axes: the common normal, along ``x = z_i x z_{i+1}`` (sign flipped if that
  makes ``a`` negative by more than :data:`INTERSECT_TOL` times the scale); ``a`` the lines'
  distance along it, ``d`` its foot on ``z_i``, ``theta`` the angle from ``x_i`` to it about
  ``z_i``, ``alpha`` from ``z_i`` to ``z_{i+1}`` about it. Intersecting axes give ``a = 0`` with
  that same ``x``;
* parallel or antiparallel axes (sine below ``kinmodels.kinematics.geometry.PARALLEL_SINE``): the
normal
  through the origin of ``F_i`` (``d = 0``, "specified" as the S-model allows), ``alpha`` = 0 or
  pi; coincident axes also take ``x = x_i`` (``theta = 0``, ``a = 0``);
* then ``beta`` = angle from the DH x to ``x_{i+1}`` about ``z_{i+1}``, ``b`` = offset of the
  origin of ``F_{i+1}`` along ``z_{i+1}`` from the DH foot.
First/last frames: ``B = F_1`` and ``E = F_n^-1 T0``.
"""

from __future__ import annotations

import numpy as np

from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import serial as S
from kinmodels.kinematics import twists as T
from kinmodels.kinematics.geometry import common_normal, signed_angle
from kinmodels.kinematics.screw import rot_x, rot_z, trans_x, trans_z
from kinmodels.model import Parameter, SerialLinkModel

from ._frames import params_from_pose, pose_parameters
from ._link_frames import place_frames, relative_constants

#: Common-normal length (relative to the chain's length scale) below which axes intersect.
INTERSECT_TOL = 1e-12

#: The S-model link ``Rz(theta) Tz(d) Tx(a) Rx(alpha) Rz(beta) Tz(b)``, factor by factor.
S_FACTORS = ("rz", "tz", "tx", "rx", "rz", "tz")

LINK_FIELDS = (("theta", "rad"), ("d", "m"), ("a", "m"), ("alpha", "rad"), ("beta", "rad"),
               ("b", "m"))


def s_link(p6) -> np.ndarray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha) Rz(beta) Tz(b)`` of ``(theta, d, a, alpha, beta, b)``;
    complex-step safe."""
    theta, d, a, alpha, beta, b = p6
    return rot_z(theta) @ trans_z(d) @ trans_x(a) @ rot_x(alpha) @ rot_z(beta) @ trans_z(b)


def s_decompose(t: np.ndarray, scale: float) -> np.ndarray:
    """Exact ``(theta, d, a, alpha, beta, b)`` with ``s_link(...) == t`` (``t``'s z axis being
    the next joint axis), by the rules of the module docstring."""
    ez = np.array([0.0, 0.0, 1.0])
    u, p = t[:3, 2], t[:3, 3]
    # the foot of the common normal on z_i is d ez (parallel lines: the origin, d = 0)
    d, _, parallel = common_normal(np.zeros(3), ez, p, u)
    if not parallel:
        # the common normal is along z_i x z_{i+1}; ``a`` is the lines' distance along it
        w = np.cross(ez, u)
        x = w / np.linalg.norm(w)
        a = float(np.dot(p, x))
        if a < -INTERSECT_TOL * scale:
            x, a = -x, -a
    else:
        normal = p - np.dot(p, u) * u
        a = float(np.linalg.norm(normal))
        if a > INTERSECT_TOL * scale:
            x = normal / a
        else:  # coincident
            x, a = np.array([1.0, 0.0, 0.0]), 0.0
    theta = float(np.arctan2(x[1], x[0]))
    alpha = signed_angle(ez, u, x)
    n = s_link([theta, d, a, alpha, 0.0, 0.0])
    beta = signed_angle(n[:3, 0], t[:3, 0], u)
    b = float(np.dot(p - n[:3, 3], u))
    return np.array([theta, d, a, alpha, beta, b])


class Stone(SerialLinkModel):
    """The S-model: DH's four link parameters plus a z rotation and a z translation."""

    name = "stone"
    summary = "Stone's S-model: DH's four per link, then beta about and b along the new z axis"
    reference = ("H. W. Stone, A. C. Sanderson, C. P. Neuman, 'Arm signature identification', "
                 "Proc. IEEE Int. Conf. Robotics and Automation, San Francisco, 1986, vol. 1, "
                 "pp. 41-48; H. W. Stone, Kinematic Modeling, Identification, and Control of "
                 "Robotic Manipulators, Kluwer Academic, Boston, 1987")

    def parameters(self, structure):
        out = list(pose_parameters("base"))
        for i, kind in enumerate(structure[:-1], start=1):
            offset = "theta" if kind == "R" else "d"
            for f, unit in LINK_FIELDS:
                out.append(Parameter(f"{f}{i}", unit, i, "offset" if f == offset else "link"))
        out += pose_parameters("tool")
        return tuple(out)

    def link_constants(self, params, structure):
        n = len(structure)
        poses = S.base_tool_poses(params, n - 1, 6)
        links = S.factor_chain(S_FACTORS, params[6:6 * n].reshape(n - 1, 6))
        return np.concatenate([poses[:1], links, poses[1:]])

    def link_derivatives(self, params, structure):
        n = len(structure)
        _, ptw = T.pose_with_twists(np.stack([params[:6], params[6 * n:]]))
        _, tw = S.factor_chain(S_FACTORS, params[6:6 * n].reshape(n - 1, 6), twists=True)
        return ([(np.arange(6), ptw[0])] + [(6 + 6 * i + np.arange(6), tw[i])
                                            for i in range(n - 1)]
                + [(6 * n + np.arange(6), ptw[1])])

    def _from_screw(self, chain, structure):
        frames = place_frames(chain)
        consts = relative_constants(frames, chain.tool)
        scale = chain.characteristic_length()
        out = [params_from_pose(consts[0])]
        out += [s_decompose(c, scale) for c in consts[1:-1]]
        out.append(params_from_pose(consts[-1]))
        return np.concatenate(out)


@hookimpl
def register_models(register):
    register(Stone())
