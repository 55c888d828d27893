"""Proportionality (the seed: a small change of geometry gives a small change of parameters).

For a nominal geometry ``g`` and deterministic perturbations ``delta`` of relative size
``eps`` from 1e-8 to 1e-3 (:func:`kinmodels.conformance.strategies.perturb_chain`, ``||delta||
= eps`` in units of L and rad), the amplification

    A = || p(g + delta) - p(g) ||_s / eps

of the model's parameters, where ``||.||_s`` scales lengths by 1/L and wraps angles to
(-pi, pi]. The model passes on ``g`` when the worst A stays at most ``AMPLIFICATION_BOUND`` and
every parameter is finite with lengths at most ``PARAMETER_BOUND`` L. The condition number of
the column-scaled identification Jacobian, restricted to the identifiable parameters (those a
pivoted QR keeps), is reported alongside.
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.identification import (
    condition_number,
    dependent_columns,
    identification_jacobian,
    numerical_rank,
    random_configurations,
)
from kinmodels.errors import KinmodelsError
from kinmodels.kinematics.screw import pose_error, pose_from_vector
from kinmodels.kinematics.structure import complete_parameter_count
from kinmodels.model.checked import checked

from . import partner_memo
from .describe import named_values, tool_orientation
from .results import Measurement

#: Relative perturbation sizes (units of L and rad).
PERTURBATION_SIZES = tuple(10.0 ** e for e in range(-8, -2))
#: Worst tolerated amplification. A parameterisation that is smooth at g changes its
#: parameters by O(1) times the geometry change, up to the geometry's own lever arms
#: (1/sin of the angle between consecutive axes, ratios of lengths): ~1-100 for the catalogue
#: robots. Above 1e3 a 1 urad geometry error moves a parameter by more than a mrad-equivalent,
#: which is the numerical difficulty the seed warns of.
AMPLIFICATION_BOUND = 1e3
#: Lengths must stay "of the order of L": at most this many L.
PARAMETER_BOUND = 1e2
#: Random perturbation directions per geometry.
DIRECTIONS = 2


def scaled_difference(p1, p0, info, length: float) -> np.ndarray:
    """``p1 - p0`` with lengths divided by ``length``, angle differences wrapped to (-pi, pi],
    and each rotation group (three rotation-vector components, see
    :class:`kinmodels.Parameter`) replaced by the angle between the two rotations it gives: a
    rotation vector flips sign at a half turn while the rotation moves continuously."""
    p1, p0 = np.asarray(p1, float), np.asarray(p0, float)
    d = p1 - p0
    groups: dict[str, list[int]] = {}
    for i, par in enumerate(info):
        if par.unit == "m":
            d[i] /= length
        elif par.unit == "rad":
            d[i] = (d[i] + np.pi) % (2 * np.pi) - np.pi
        if par.rotation:
            groups.setdefault(par.rotation, []).append(i)
    for idx in groups.values():
        if len(idx) == 3:
            _, angle = pose_error(pose_from_vector(np.r_[0, 0, 0, p1[idx]]),
                                  pose_from_vector(np.r_[0, 0, 0, p0[idx]]))
            d[idx] = (float(angle), 0.0, 0.0)
    return d


def largest_length(params, units, length: float) -> float:
    """The largest |length parameter| / L (0 if the model has none)."""
    vals = [abs(p) / length for p, u in zip(params, units) if u == "m"]
    return max(vals, default=0.0)


def check_proportionality(model, case, rng: np.random.Generator,
                          sizes=PERTURBATION_SIZES) -> Measurement:
    """The amplification of ``model``'s parameters at ``case``. A failing measurement's
    ``details`` carry the ``parameters`` at the geometry (name -> value), the case's
    ``tool_orientation`` and, for an amplification, the parameter that moved (``moved``)."""
    model = checked(model)
    chain, length = case.chain, case.length
    orientation = {"tool_orientation": tool_orientation(chain)}
    try:
        structure = model.structure_for(chain)
        p0 = model.from_screw(chain)
        info = model.parameter_info(structure)
    except KinmodelsError as exc:
        m = Measurement.from_error(exc, AMPLIFICATION_BOUND, case)
        m.details.update(orientation)
        return m
    names = [p.name for p in info]
    units = [p.unit for p in info]
    values = named_values(names, p0)
    failing = {"parameters": values, **orientation}
    big = largest_length(p0, units, length)
    if not big <= PARAMETER_BOUND:
        i = int(np.argmax([abs(p) if u == "m" else 0 for p, u in zip(p0, units)]))
        return Measurement(False, np.inf, AMPLIFICATION_BOUND,
                           f"parameter {names[i]} = {p0[i]:.3g} m is {big:.3g} L, beyond "
                           f"{PARAMETER_BOUND:g} L", case.description,
                           {"largest_length_over_L": big, "parameter": names[i], **failing})
    dim = complete_parameter_count(chain.structure)
    worst, worst_at = 0.0, None
    for _ in range(DIRECTIONS):
        direction = rng.normal(size=dim)
        direction /= np.linalg.norm(direction)
        for eps in sizes:
            moved = partner_memo.memo.perturbed(chain, direction, eps)
            try:
                moved_structure = model.structure_for(moved)
                if moved_structure != structure:
                    return Measurement(False, np.inf, AMPLIFICATION_BOUND,
                                       f"a perturbation of {eps:.0e} switches the "
                                       f"parameterisation ({structure} -> {moved_structure}): "
                                       "the parameters jump", case.description,
                                       {"at_size": eps, **failing})
                p1 = model.from_screw(moved)
            except KinmodelsError as exc:
                return Measurement(False, np.inf, AMPLIFICATION_BOUND,
                                   f"a perturbation of {eps:.0e} cannot be expressed: {exc}",
                                   case.description, {"at_size": eps, **failing})
            d = scaled_difference(p1, p0, info, length)
            amp = float(np.linalg.norm(d)) / eps
            if not np.isnan(worst) and (np.isnan(amp) or amp > worst):  # NaN: the worst
                i = int(np.argmax(np.abs(d)))
                worst, worst_at = amp, (eps, names[i], float(p0[i]), float(p1[i]))
    jacobian = None
    try:
        q = random_configurations(model.joint_kinds(structure), max(8, len(names) // 3 + 2),
                                  length, rng)
        jac, choice = identification_jacobian(model, p0, q, structure, length=length,
                                              return_method=True)
        jacobian = {"method": choice.method, "reason": choice.reason}
        rank, _ = numerical_rank(jac)
        # of the identifiable parameters: redundant ones make the full Jacobian singular
        independent = sorted(set(range(jac.shape[1])) - set(dependent_columns(jac, rank)))
        cond = condition_number(jac[:, independent]) if independent else float("inf")
    except KinmodelsError:
        cond = float("inf")
    details = {"amplification": worst, "condition_number": cond,
               "largest_length_over_L": big, "jacobian": jacobian}
    if worst_at:
        details.update(at_size=worst_at[0], parameter=worst_at[1])
    passed = worst <= AMPLIFICATION_BOUND
    how = "" if not jacobian or jacobian["method"] != "central" else \
        f" (Jacobian by central differences: {jacobian['reason']})"
    if passed:
        msg = f"amplification at most {worst:.3g}; condition number {cond:.3g}{how}"
    else:
        eps, pname, before, after = worst_at
        msg = (f"a geometry change of {eps:.0e} moves {pname} from {before:.4g} to {after:.4g}: "
               f"amplification {worst:.3g}, beyond the bound {AMPLIFICATION_BOUND:g}{how}")
        details.update(failing, moved={"parameter": pname, "before": before, "after": after,
                                       "at_size": eps})
    return Measurement(passed, worst, AMPLIFICATION_BOUND, msg, case.description, details)
