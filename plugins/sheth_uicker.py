"""Sheth-Uicker nominal-plus-displacement links, as used for calibration by Chen & Chao (1986).

Source: P. N. Sheth and J. J. Uicker, "A generalized symbolic notation for mechanisms", *ASME J.
Engineering for Industry* 93(1), 1971, pp. 102-112; J. Chen and L. M. Chao, "Positioning error
analysis for robot manipulators with all rotary joints", Proc. IEEE ICRA 1986, vol. 2,
pp. 1011-1016. As the seed (Everett, Driels & Mooring) describes Chen & Chao's model: "the
nominal relationship between axes is represented in a transformation which may be obtained with
any modeling technique. The geometric errors are then included in a differential displacement
after the nominal transformation. The joint displacement is then expressed in a third matrix."

Forward kinematics (a :class:`~kinmodels.SerialLinkModel`)::

    T(q) = (N_1 D_1) J_1(q_1) (N_2 D_2) J_2(q_2) ... (N_n D_n) J_n(q_n) (N_{n+1} D_{n+1})

``N_k`` are constant nominal transforms (identity by default; :meth:`ShethUicker.with_nominal`
takes them from a nominal chain by the frame rule below), ``J_i`` = ``Rz(q_i)`` or ``Tz(q_i)``
and ``D_k`` is the displacement of six numbers ``(dx, dy, dz, dtx, dty, dtz)``. The seed's
correction matrix (eq. 10) is first order; so that :meth:`from_screw` can be exact, ``D`` here
is the *exact* rigid displacement of those numbers: translation ``(dx, dy, dz)`` and rotation
``rotation_from_vector(dtx, dty, dtz)`` (axis times angle), i.e. ``pose_from_vector`` of
:mod:`kinmodels.kinematics.screw`. To first order it equals ``I + [[hat(dt), d], [0, 0]]``.

Parameters ``6 (n + 1)``: ``base_*`` (``D_1``), ``d{i}_*`` (``D_i``, joint ``i``) and ``tool_*``
(``D_{n+1}``). The rotation ``dtz`` about the joint axis is where a joint offset lives; there is
no separate offset. The model is not minimal (a displacement along/about each joint axis is
redundant with the next one): the seed's description, implemented as it stands.

Extraction (exact): frames ``F_i`` on the axes by the placement rule of
``plugins/_link_frames.py`` (origin at the foot of the perpendicular from the previous origin,
x the projection of the previous x, a prismatic axis through the previous origin); the actual
constants ``C_1 = F_1, C_{i+1} = F_i^-1 F_{i+1}, C_{n+1} = F_n^-1 T0`` and ``D_k = N_k^-1 C_k``.
The rule holds for parallel, intersecting and coincident consecutive axes alike. Applied to the
nominal chain it gives the ``N_k``, so a chain near its nominal has small displacements.
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ParameterError
from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import twists as T
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.screw import inverse_transform, pose_from_vector
from kinmodels.model import SerialLinkModel

from ._frames import params_from_pose, pose_parameters
from ._link_frames import place_frames, relative_constants

FIELDS = (("dx", "m"), ("dy", "m"), ("dz", "m"), ("dtx", "rad"), ("dty", "rad"), ("dtz", "rad"))


class ShethUicker(SerialLinkModel):
    """Each link a nominal transform, an exact six-number displacement, then the joint."""

    name = "sheth_uicker"
    summary = "Sheth-Uicker/Chen-Chao: nominal link transform, six-number displacement, joint"
    reference = ("P. N. Sheth, J. J. Uicker, 'A generalized symbolic notation for mechanisms', "
                 "ASME Journal of Engineering for Industry 93(1), 1971, pp. 102-112; J. Chen, "
                 "L. M. Chao, 'Positioning error analysis for robot manipulators with all "
                 "rotary joints', Proc. IEEE Int. Conf. Robotics and Automation, San Francisco, "
                 "1986, vol. 2, pp. 1011-1016")

    def __init__(self, nominal: list | None = None):
        #: ``None`` (identities) or the ``n + 1`` nominal transforms ``N_1 ... N_{n+1}``.
        self.nominal = None if nominal is None else [np.asarray(t, dtype=float)
                                                     for t in nominal]

    @classmethod
    def with_nominal(cls, chain: Chain) -> "ShethUicker":
        """The model whose nominal transforms are those of ``chain`` (by the frame rule)."""
        return cls(relative_constants(place_frames(chain), chain.tool))

    def nominal_constants(self, n: int) -> list[np.ndarray]:
        if self.nominal is None:
            return [np.eye(4)] * (n + 1)
        if len(self.nominal) != n + 1:
            raise ParameterError(f"the nominal chain has {len(self.nominal) - 1} joints, the "
                                 f"structure {n}", model=self.name)
        return self.nominal

    def parameters(self, structure):
        out = list(pose_parameters("base", fields=FIELDS))
        for i in range(2, len(structure) + 1):
            out += pose_parameters(f"d{i}", i, "link", FIELDS)
        return tuple(out) + pose_parameters("tool", fields=FIELDS)

    def link_constants(self, params, structure):
        nom = np.asarray(self.nominal_constants(len(structure)))
        return nom @ pose_from_vector(params.reshape(-1, 6))

    def link_derivatives(self, params, structure):
        nom = self.nominal_constants(len(structure))
        _, tw = T.pose_with_twists(params.reshape(-1, 6))
        return [(6 * k + np.arange(6), T.transport(nk, tw[k])) for k, nk in enumerate(nom)]

    def _from_screw(self, chain, structure):
        nom = self.nominal_constants(chain.n)
        consts = relative_constants(place_frames(chain), chain.tool)
        return np.concatenate([params_from_pose(inverse_transform(nk) @ ck)
                               for nk, ck in zip(nom, consts)])


@hookimpl
def register_models(register):
    register(ShethUicker())
