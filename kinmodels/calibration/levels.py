"""Calibration levels: how much of the robot a fit may change.

* ``frames``: nothing of the robot. The nominal robot stays as it is; only the instrument
  frame, the markers' poses and the reading kind's own unknowns (touched planes) are fitted.
  Every calibration reports this fit as its baseline: what the readings show without
  calibrating the robot at all.
* ``offsets``: the joint offsets (the readings' zeros, the seed's Level 1) besides the
  frames: ``T(q + o)`` of the nominal robot (:class:`JointOffsets`).
* ``geometric``: the model's own parameters (a complete convention: every geometry of the
  robot; or a non-geometric or higher-pair model, which adds its own effects).

With few readings a lower level often predicts held-out readings better: fewer unknowns,
less of the noise fitted (:mod:`.select` chooses the level from the data).
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ExtractionError
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.serial import line_constants
from kinmodels.model import Parameter
from kinmodels.model.serial_link import SerialLinkModel

LEVELS = ("frames", "offsets", "geometric")


class JointOffsets(SerialLinkModel):
    """The nominal chain with joint offsets: ``T(q + o)``, parameters ``offset1 .. offsetn``
    (rad, or m for a prismatic joint), all zero at the nominal.

    As a product of link constants (the nominal's unit-line links,
    :func:`kinmodels.kinematics.serial.line_constants`), joint ``i`` moving by ``J_i(s_i q_i)``:
    ``J_i(s_i (q_i + o_i)) = J_i(s_i o_i) J_i(s_i q_i)``, so the offset enters the constant
    ``M_{i-1}' = M_{i-1} J_i(s_i o_i)``, whose derivative is the left twist
    ``s_i Ad(M_{i-1}') e_z`` (``e_z`` the unit rotation, or translation, along z)."""

    name = "joint-offsets"
    #: a calibration level, not a convention (:func:`~.restart.complete_convention`)
    category = "calibration level"
    summary = "the nominal robot with joint offsets T(q + o)"
    reference = ("the seed (Everett, Driels and Mooring): Level 1 calibration, the joint "
                 "transducer's zero")

    def __init__(self, nominal: Chain):
        self.nominal = nominal
        self._consts, self._signs = line_constants(nominal.axes, nominal.points, nominal.tool)

    def parameters(self, structure):
        return tuple(Parameter(f"offset{i}", "rad" if k == "R" else "m", i, "offset")
                     for i, k in enumerate(structure, start=1))

    def joint_signs(self, structure):
        return self._signs

    def _motions(self, params, structure):
        """``J_i(s_i o_i)`` ``(n, 4, 4)`` of the offsets."""
        o = np.asarray(params) * self._signs
        out = np.zeros((len(structure), 4, 4), dtype=np.result_type(o, float))
        out[:, 3, 3] = 1
        rev = np.array([k == "R" for k in structure])
        c, s = np.cos(o), np.sin(o)
        out[:, 0, 0] = np.where(rev, c, 1)
        out[:, 1, 1] = np.where(rev, c, 1)
        out[:, 0, 1] = np.where(rev, -s, 0)
        out[:, 1, 0] = np.where(rev, s, 0)
        out[:, 2, 2] = 1
        out[:, 2, 3] = np.where(rev, 0, o)
        return out

    def link_constants(self, params, structure):
        consts = self._consts.astype(np.result_type(params, float))
        consts[:-1] = consts[:-1] @ self._motions(params, structure)
        return consts

    def link_derivatives(self, params, structure):
        consts = self.link_constants(np.asarray(params, dtype=float), structure)
        out = []
        for i, kind in enumerate(structure):
            rot, pos = consts[i][:3, :3], consts[i][:3, 3]
            z = rot[:, 2] * self._signs[i]
            twist = np.concatenate([np.cross(pos, z), z]) if kind == "R" else \
                np.concatenate([z, np.zeros(3)])
            out.append((np.array([i]), twist[None, :]))
        out.append((np.zeros(0, dtype=int), np.zeros((0, 6))))
        return out

    def _to_screw(self, params, structure):
        from kinmodels.calibration.simulate import chain_with_offsets

        return chain_with_offsets(self.nominal, np.asarray(params, dtype=float))

    def _from_screw(self, chain, structure):
        raise ExtractionError("the joint-offset level expresses the nominal robot with joint "
                              "offsets only, not another geometry")


def level_label(level: str, model_name: str) -> str:
    """How a level is named in tables: ``frames only``, ``joint offsets``, the model's name."""
    return {"frames": "frames only", "offsets": "joint offsets"}.get(level, model_name)
