"""A model with the per-reading inputs of one set of readings fixed (:func:`bind_inputs`)."""

from __future__ import annotations

import numpy as np

from kinmodels.model.contract import Model
from kinmodels.model.inputs import check_inputs


def bind_inputs(model, structure, inputs):
    """``model`` with the per-reading ``inputs`` of one set of readings fixed: a model whose
    ``forward(params, q, structure)`` (and ``_forward``) evaluates ``model`` with ``inputs``
    on readings ``q`` of exactly those rows. ``model`` itself if it requires no inputs for
    ``structure``."""
    class InputBoundModel(Model):
        """A model with the inputs of one set of readings fixed (see :func:`bind_inputs`)."""

        name = model.name
        summary = model.summary
        reference = model.reference
        category = model.category
        joint_choice = model.joint_choice

        def parameters(self, structure):
            return model.parameters(structure)

        def parameter_info(self, structure):
            return model.parameter_info(structure)

        def check_model_structure(self, structure):
            return model.check_model_structure(structure)

        def joint_kinds(self, structure):
            return model.joint_kinds(structure)

        def structure_for(self, chain):
            return model.structure_for(chain)

        def inapplicable_properties(self):
            return model.inapplicable_properties()

        def _forward(self, params, q, structure):
            checked = check_inputs(model, structure, inputs, q.shape[0])
            return model._forward_with_inputs(params, q, structure, checked)

        def pose_jacobian(self, params, q, structure):
            # a model's exact Jacobian given inputs: the optional method
            # pose_jacobian_with_inputs(params, q, structure, inputs) -> (N, 6, k) | None
            exact = getattr(model, "pose_jacobian_with_inputs", None)
            if exact is None:
                return None
            checked = check_inputs(model, structure, inputs, np.shape(q)[0])
            return exact(params, np.asarray(q, dtype=float), structure, checked)

        def _to_screw(self, params, structure):
            return model._to_screw(params, structure)

        def _from_screw(self, chain, structure):
            return model._from_screw(chain, structure)

    return InputBoundModel() if model.required_inputs(structure) else model
