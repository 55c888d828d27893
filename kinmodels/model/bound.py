"""A model with the per-reading inputs of one set of readings fixed (:func:`bind_inputs`).

Code written for ``forward(params, q, structure)`` (identification's Jacobians, the complex
step) then evaluates a model of joint torques, approach directions or temperature on those
readings. The bound model is the model's checked facade with ``forward`` and ``pose_jacobian``
given the inputs, so every other method is the model's own, through the same boundary.
"""

from __future__ import annotations

import numpy as np

from kinmodels.model.checked import CheckedModel, checked


class InputBoundModel(CheckedModel):
    """``model`` with ``inputs`` (name -> one row per reading) fixed: see :func:`bind_inputs`.
    It requires no further inputs (:meth:`required_inputs` is empty)."""

    __slots__ = ("inputs",)

    def __init__(self, model, inputs: dict):
        super().__init__(checked(model).convention)
        self.inputs = inputs

    def forward(self, params, q, structure, inputs=None) -> np.ndarray:
        return super().forward(params, q, structure, self.inputs)

    def pose_jacobian(self, params, q, structure, inputs=None) -> np.ndarray | None:
        return super().pose_jacobian(params, q, structure, self.inputs)

    def required_inputs(self, structure) -> tuple[str, ...]:
        return ()


def bind_inputs(model, structure, inputs: dict):
    """``model`` with the per-reading ``inputs`` of one set of readings fixed: a model whose
    ``forward(params, q, structure)`` and ``pose_jacobian(params, q, structure)`` evaluate
    ``model`` with ``inputs`` on readings ``q`` of exactly those rows. ``model`` itself if it
    requires no inputs for ``structure``."""
    if not checked(model).required_inputs(structure):
        return model
    return InputBoundModel(model, inputs)
