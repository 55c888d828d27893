"""Serial-link conventions: forward kinematics as a product of constant link transforms and
joint motions about or along a local z axis, ``M_0 J_1(q_1) M_1 ... J_n(q_n) M_n``.

:class:`SerialLinkModel` gives ``forward``, ``to_screw`` and (from optional link derivatives)
an exact pose Jacobian from a subclass's link constants. Both names are re-exported by
:mod:`kinmodels.model.contract`.
"""

from __future__ import annotations

import abc

import numpy as np

from kinmodels.errors import ModelContractError
from kinmodels.kinematics import serial as _serial
from kinmodels.kinematics import twists as _twists
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.kinematics.structure import StructureLike
from kinmodels.model.contract import Model


class SerialLinkModel(Model):
    """A convention whose forward kinematics is ``M_0 J_1(q_1) M_1 ... J_n(q_n) M_n``.

    ``J_i`` is ``rot_z(q_i)`` for a revolute joint and ``trans_z(q_i)`` for a prismatic one:
    each joint moves about or along the z axis of the frame ``F_i = M_0 M_1 ... M_{i-1}``.
    Subclasses implement :meth:`link_constants`; joint offsets and the convention's link
    parameters live in the ``M_i``.
    """

    @abc.abstractmethod
    def link_constants(self, params: np.ndarray, structure: StructureLike) -> list[np.ndarray]:
        """The ``n + 1`` constant transforms ``M_0 ... M_n`` (each ``(4, 4)``).

        Must be complex-step safe: only analytic numpy operations on ``params``."""

    def joint_signs(self, structure) -> np.ndarray | None:
        """``(n,)`` of +-1: joint ``i`` moves by ``rot_z(s_i q_i)``/``trans_z(s_i q_i)``;
        ``None`` (the default) for all +1."""
        return None

    def link_derivatives(self, params, structure) -> list | None:
        """Optional exact derivatives of the link constants: for each ``M_i`` (same order as
        :meth:`link_constants`) a pair ``(indices (m_i,) int, twists (m_i, 6))`` with
        ``dM_i / d params[indices[e]] == hat(twists[e]) @ M_i`` (a left twist ``(v, w)`` in the
        frame where ``M_i`` starts; indices unique within a link). ``None`` (the default): no
        analytic Jacobian. Helpers: :mod:`kinmodels.kinematics.twists` (``factor_product``)."""
        return None

    def pose_jacobian(self, params, q, structure) -> np.ndarray | None:
        """``(N, 6, k)`` from :meth:`link_derivatives` carried to the tool (see
        :meth:`Model.pose_jacobian`), or the generic fallback when it gives ``None``."""
        params = np.array(params, dtype=float)  # a copy: link code never gets the caller's
        own = super().pose_jacobian(params, q, structure)  # a model's own parameter_jacobian
        if own is not None:
            return own
        derivs = self.checked_link_derivatives(params, structure)
        if derivs is None:
            return None
        consts = self._checked_constants(params, structure)
        try:
            return _twists.link_pose_jacobian(consts, self.joint_kinds(structure), q, derivs,
                                              params.size, self.joint_signs(structure))
        except ModelContractError as e:
            raise ModelContractError(str(e), model=self.name,
                                     method="link_derivatives") from None

    def checked_link_derivatives(self, params, structure) -> list | None:
        """:meth:`link_derivatives` where they still describe this model's link product, one
        entry per link constant (:class:`ModelContractError` otherwise); ``None`` if there
        are none or a subclass changed the product below the class that wrote them."""
        if not defined_below(type(self), "link_derivatives", "link_constants", "parameters",
                             "joint_signs"):
            return None
        derivs = self.link_derivatives(params, structure)
        expected = len(self.joint_kinds(structure)) + 1
        if derivs is not None and len(derivs) != expected:
            raise ModelContractError(f"returned {len(derivs)} entries, expected {expected}",
                                     model=self.name, method="link_derivatives")
        return derivs

    def _checked_constants(self, params, structure):
        """:meth:`link_constants` as an ``(n + 1, 4, 4)`` array, or ModelContractError."""
        consts = self.link_constants(params, structure)
        n = len(self.joint_kinds(structure))
        try:
            arr = np.asarray(consts)
        except ValueError:
            arr = None
        if arr is None or arr.shape != (n + 1, 4, 4) or arr.dtype.kind not in "fiuc":
            shapes = ([np.shape(c) for c in consts] if isinstance(consts, (list, tuple))
                      else type(consts).__name__)
            raise ModelContractError(f"returned {shapes}, expected {n + 1} transforms (4, 4) "
                                     f"for {n} joints", model=self.name,
                                     method="link_constants")
        return arr

    def _forward(self, params, q, structure):
        return _serial.link_product(self._checked_constants(params, structure),
                                    self.joint_kinds(structure), q, None,
                                    self.joint_signs(structure))

    def joint_frames(self, params, structure: StructureLike) -> np.ndarray:
        """Frames ``F_1 ... F_n`` ``(n, 4, 4)`` at zero readings; then the tool pose ``(4, 4)``."""
        consts = self._checked_constants(np.asarray(params, dtype=float), structure)
        frames, acc = [], consts[0]
        for m in consts[1:]:
            frames.append(acc)
            acc = acc @ m
        return np.array(frames), acc

    def _to_screw(self, params, structure):
        frames, tool = self.joint_frames(params, structure)
        kinds = self.joint_kinds(structure)
        signs = self.joint_signs(structure)
        signs = np.ones(len(kinds)) if signs is None else np.asarray(signs, dtype=float)
        # joint i moves about (along) s_i z of its frame
        joints = tuple(Joint(k, s * f[:3, 2], f[:3, 3], f"j{i + 1}")
                       for i, (k, f, s) in enumerate(zip(kinds, frames, signs)))
        return Chain(joints, tool)


def defined_below(cls, method: str, *others: str) -> bool:
    """Whether the class defining ``method`` is (a subclass of) every class defining one of
    ``others``: an exact derivative written for a product stays valid only if no subclass
    changed the product below it."""
    def owner(name):
        return next(k for k in cls.__mro__ if name in k.__dict__)
    mine = owner(method)
    return all(issubclass(mine, owner(name)) for name in others)


def link_product(consts, kinds: str, q: np.ndarray, corrections: dict | None = None,
                 signs=None):
    """``M_0 J_1(q_1) M_1 ... J_n(q_n) M_n`` for readings ``q`` ``(N, n)``: ``(N, 4, 4)``.

    ``J_i`` is ``rot_z(s_i q_i)`` (``"R"``) or ``trans_z(s_i q_i)`` (``"P"``), ``signs`` the
    ``s_i`` (default +1); ``corrections`` maps a 0-based joint to transforms ``(N, 4, 4)``
    applied on the left of its motion (a higher-pair joint, the seed's eq. 9). Complex-step
    safe. See :func:`kinmodels.kinematics.serial.link_product`.
    """
    return _serial.link_product(consts, kinds, q, corrections, signs)
