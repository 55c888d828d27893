"""Which correction coefficients of a joint-error model duplicate its base's parameters (the
seed's warning on higher pairs), and what to fix: pure numpy on the identification Jacobian.

Works on any :class:`~kinmodels.model.JointErrorModel` through its documented methods
(``base_parameter_count``, ``coefficient_indices``, ``constant_term_indices``); the harness
and the higher-pair plugin both use it.
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.identification import (
    RANK_RTOL,
    dependent_columns,
    identification_jacobian,
    numerical_rank,
    unit_columns,
)
from kinmodels.errors import CorrectionError
from kinmodels.model import JointErrorModel
from kinmodels.model.checked import checked


def _greedy(unit: np.ndarray, order, tol: float) -> list[int]:
    """Columns of ``unit`` kept, in ``order``, when each must add a direction (Gram-Schmidt,
    twice) of norm above ``tol`` to the span of those kept before it."""
    basis = np.zeros((unit.shape[0], 0))
    kept = []
    for j in order:
        r = unit[:, j].copy()
        for _ in range(2):
            r -= basis @ (basis.T @ r)
        norm = np.linalg.norm(r)
        if norm > tol:
            kept.append(j)
            basis = np.column_stack([basis, r / norm])
    return kept


def dependent_corrections(model: JointErrorModel, params, structure, q, length: float = 1.0,
                          *, measurement: str = "pose") -> dict:
    """Rank of the identification Jacobian of ``model`` at ``params`` and readings ``q``
    ``(N, n)`` with every parameter free, the dependent columns (named by
    :func:`~kinmodels.calibration.identification.dependent_columns`), and what to fix.

    Two ways out, as the seed says: ``"recommended"`` fixes the constant terms (``c0``), which
    duplicate the base's link parameters, plus whatever else stays dependent when the base's
    (identifiable) parameters are kept first, e.g. a prismatic joint's ``dx_c1``/``dy_c1``,
    which tilt its axis, or the first harmonics that turn with a revolute joint;
    ``"alternative"`` keeps every coefficient it can and fixes the base (nominal axis)
    parameters they duplicate. Each gives ``fix`` (names), ``free`` (mask) and the ``rank``
    with that mask (equal to the number freed: no dependent column is left). ``"summary"`` is
    one line for a report.
    """
    model = checked(model)
    if not model.higher_pair:
        raise CorrectionError(f"dependent_corrections takes a joint-error model "
                              f"(kinmodels.model.JointErrorModel), got "
                              f"{type(model.convention).__name__}")
    names = model.parameter_names(structure)
    jac = identification_jacobian(model, params, q, structure, length=length,
                                  measurement=measurement)
    k = jac.shape[1]
    rank, sing = numerical_rank(jac)
    dependent = dependent_columns(jac, rank) if rank < k else []
    nb = model.base_parameter_count(structure)
    constants = [int(j) for j in model.constant_term_indices(structure)]
    varying = [int(j) for j in model.coefficient_indices(structure) if j not in set(constants)]
    unit = unit_columns(jac)
    tol = RANK_RTOL * (sing[0] if sing.size else 0.0)

    def option(order, advice):
        kept = set(_greedy(unit, order, tol))
        free = np.array([j in kept for j in range(k)])
        sub_rank = numerical_rank(jac[:, free])[0] if free.any() else 0
        fixed = [j for j in range(k) if not free[j]]
        return {"fix": [names[j] for j in fixed],
                "fix_base": [names[j] for j in fixed if j < nb],
                "fix_coefficients": [names[j] for j in fixed if j >= nb],
                "free": free.tolist(), "rank": int(sub_rank), "advice": advice}

    recommended = option(
        list(range(nb)) + varying + constants,
        "fix the constant terms (c0): a constant correction before a joint is a constant "
        "transform the base's link parameters already describe; also fix the other "
        "coefficients listed (they duplicate base parameters: e.g. a prismatic joint's "
        "dx_c1/dy_c1 tilt its axis) and the base's own redundant parameters")
    alternative = option(
        constants + varying + list(range(nb)),
        "or keep the coefficients and fix the nominal axis (base) parameters listed at their "
        "nominal values, as the seed suggests for a prismatic axis")
    const_dep = [names[j] for j in dependent if j in set(constants)]
    summary = (f"rank {rank} of {k} with every parameter free ({k - rank} dependent: "
               f"{len(const_dep)} of them constant terms); fix "
               f"{len(recommended['fix_coefficients'])} coefficients (the constant terms first) "
               f"and {len(recommended['fix_base'])} base parameters for full rank "
               f"{recommended['rank']}")
    return {"rank": int(rank), "parameters": int(k), "deficiency": int(k - rank),
            "dependent": [names[j] for j in dependent], "dependent_indices": dependent,
            "constant_terms": [names[j] for j in constants],
            "dependent_constant_terms": const_dep,
            "recommended": recommended, "alternative": alternative, "summary": summary}
