"""Joint-error (higher-pair) models: a lower-pair convention whose joints carry corrections
that are functions of the joint variable (the seed's eqs. 9-11)."""

from __future__ import annotations

import abc

import numpy as np

from kinmodels.model.contract import Model

#: Why completeness and equivalence do not apply to a joint-error model (the seed, "Joints
#: Comprised of Higher Pairs").
JOINT_ERROR_NOT_APPLICABLE = (
    "not applicable to higher-pair models: the number of parameters depends on the function "
    "chosen for each term of the correction matrix, so completeness and equivalence do not "
    "apply (Everett, Driels and Mooring)")


class JointErrorModel(Model):
    """Base class of higher-pair (joint-error) models: a lower-pair :attr:`base` convention
    whose joints carry correction motions that are functions of the joint variable (the seed's
    eqs. 9-11).

    The parameter vector is the base's parameters followed by the correction coefficients;
    zero coefficients must give exactly the base's forward kinematics, and ``from_screw`` of a
    lower-pair chain is the base's extraction with zero coefficients. The harness runs its
    higher-pair checks (reduction to the base, proportionality of the coefficients, dependence
    of the coefficients on the base parameters) on every instance, and skips the properties of
    :meth:`inapplicable_properties`. Subclasses set ``base`` (a :class:`Model`) and implement
    :meth:`base_parameter_count` and :meth:`coefficient_indices` besides the Model methods.
    """

    category = "higher-pair"
    #: The lower-pair model the corrections act on.
    base: Model

    @abc.abstractmethod
    def base_parameter_count(self, structure) -> int:
        """Number of leading entries of the parameter vector that are the base's parameters."""

    @abc.abstractmethod
    def coefficient_indices(self, structure) -> np.ndarray:
        """Indices ``(m,)`` (int) of the correction coefficients in the parameter vector."""

    def constant_term_indices(self, structure) -> np.ndarray:
        """Indices of the coefficients constant in the joint variable (they duplicate base link
        parameters; :func:`kinmodels.calibration.dependence.dependent_corrections` fixes them
        first); none by default."""
        return np.zeros(0, dtype=int)

    def inapplicable_properties(self) -> dict[str, str]:
        return {"completeness": JOINT_ERROR_NOT_APPLICABLE,
                "equivalence": JOINT_ERROR_NOT_APPLICABLE}

