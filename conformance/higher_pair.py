"""The higher-pair category (the seed's eqs. 9-11): joint-error models whose correction terms
are functions of the joint variable.

Completeness and equivalence do not apply to them: the number of parameters depends on the
function chosen for each term of the correction matrix, so two adequate models of the same
robot need not have the same number of parameters, nor be equivalent (the seed). The harness
checks instead, on each geometry:

(a) **Reduction.** With every correction coefficient zero the model equals its base convention
    exactly (largest pose difference at most ``REDUCTION_TOL`` L; measured: 0).
(b) **Proportionality of the coefficients.** A small deviation of the joint motions gives small
    coefficients: the amplification ``1 / sigma_min`` of the identification Jacobian's columns
    of the identifiable coefficients (base parameters fixed; a pivoted QR drops the
    coefficients that duplicate others, as constant terms commuting with their joint do; rows
    in L and rad, lengths of coefficients in L) is at most
    :data:`~kinmodels.conformance.proportionality.AMPLIFICATION_BOUND`.
(c) **Dependence.** With the nominal axis parameters and the constant terms both free, the
    Jacobian is rank-deficient; the dependent columns are named, with the advice of which to
    fix (reported, not scored).
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.identification import (
    dependent_columns,
    identification_jacobian,
    numerical_rank,
    random_configurations,
    single_threaded,
)
from kinmodels.errors import KinmodelsError
from kinmodels.kinematics.screw import pose_error
from kinmodels.model.checked import checked

from .describe import named_values, tool_orientation
from .proportionality import AMPLIFICATION_BOUND
from .results import Measurement

NOT_APPLICABLE = ("not applicable to higher-pair models: the number of parameters depends on "
                  "the function chosen for each term of the correction matrix, so completeness "
                  "and equivalence do not apply (Everett, Driels and Mooring)")
#: Zero coefficients must reproduce the base convention to round-off (the correction is then
#: the identity, exactly); 1e-14 L leaves room for a product reordered by an implementation.
REDUCTION_TOL = 1e-14


def check_higher_pair(model, case, rng: np.random.Generator) -> Measurement:
    """Checks (a) and (b) on one geometry (see :func:`dependence_finding` for (c)). A failing
    measurement's ``details`` carry the ``parameters`` (name -> value) and the case's
    ``tool_orientation``."""
    model = checked(model)
    chain, length = case.chain, case.length
    orientation = {"tool_orientation": tool_orientation(chain)}
    try:
        structure = model.structure_for(chain)
        params = model.from_screw(chain)
        nb = model.base_parameter_count(structure)
        coeffs = [int(c) for c in model.coefficient_indices(structure)]
        q = random_configurations(model.joint_kinds(structure), _configuration_count(params),
                                  length, rng)
        ours = model.forward(params, q, structure)
        base = model.base.forward(params[:nb], q, structure)
        dp, dr = pose_error(ours, base)
        reduction = max(float(np.max(dp)) / length, float(np.max(dr)))
        jac, choice = identification_jacobian(model, params, q, structure, length=length,
                                              return_method=True)
        values = named_values(model.parameter_names(structure), params)
    except KinmodelsError as exc:
        m = Measurement.from_error(exc, AMPLIFICATION_BOUND, case)
        m.details.update(orientation)
        return m
    failing = {"parameters": values, **orientation}
    jacobian = {"method": choice.method, "reason": choice.reason}
    if not reduction <= REDUCTION_TOL:
        return Measurement(False, np.inf, AMPLIFICATION_BOUND,
                           f"with zero coefficients the model differs from {model.base.name} by "
                           f"{reduction:.3g} L, beyond {REDUCTION_TOL:g} L", case.description,
                           {"reduction": reduction, **failing})
    if not coeffs:  # nothing is corrected on this structure: the model is its base
        return Measurement(True, 0.0, AMPLIFICATION_BOUND,
                           f"no joint of {structure} carries a correction: the model is "
                           f"{model.base.name} (difference {reduction:.1g} L)",
                           case.description, {"reduction": reduction, "coefficients": 0})
    # the identifiable coefficients: constant terms that commute with a joint duplicate the
    # next joint's, some harmonics a constant offset of the next link; pivoted QR keeps a basis
    block = jac[:, coeffs]
    rank, _ = numerical_rank(block)
    dependent = dependent_columns(block, rank)
    independent = [c for k, c in enumerate(coeffs) if k not in set(dependent)]
    with single_threaded():  # threaded BLAS on a few hundred rows costs 100x the work
        s = np.linalg.svd(jac[:, independent], compute_uv=False)
    amplification = float(1 / s[-1]) if s.size and s[-1] > 0 else float("inf")
    details = {"reduction": reduction, "coefficient_amplification": amplification,
               "identifiable_coefficients": len(independent), "coefficients": len(coeffs),
               "jacobian": jacobian}
    passed = amplification <= AMPLIFICATION_BOUND
    how = (f" (Jacobian by central differences: {choice.reason})"
           if choice.method == "central" else "")
    message = (f"zero coefficients reproduce {model.base.name} exactly "
               f"(difference {reduction:.1g} L); amplification of the {len(independent)} "
               f"identifiable of {len(coeffs)} coefficients {amplification:.3g}"
               + ("" if passed else f", beyond the bound {AMPLIFICATION_BOUND:g}: a pose error "
                  "of 1 (L or rad) can need coefficients this large") + how)
    if not passed:
        details.update(failing)
    return Measurement(passed, amplification, AMPLIFICATION_BOUND, message, case.description,
                       details)


def dependence_finding(model, case, rng: np.random.Generator) -> dict:
    """Check (c) on one geometry: with the nominal axis parameters and the constant terms all
    free, which columns are dependent and which to fix (JSON-ready)."""
    from kinmodels.calibration.dependence import dependent_corrections

    chain, length = case.chain, case.length
    model = checked(model)
    try:
        structure = model.structure_for(chain)
        params = model.from_screw(chain)
        q = random_configurations(model.joint_kinds(structure), _configuration_count(params),
                                  length, rng)
        return _json_ready(dependent_corrections(model, params, structure, q,
                                                 length))
    except KinmodelsError as exc:
        return {"error": str(exc)}


def _configuration_count(params) -> int:
    """Enough readings for 1.5 times as many pose rows as parameters (a correction model of a
    6R arm has ~150)."""
    return max(8, int(np.ceil(len(params) / 4)))


def _json_ready(value):
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value
