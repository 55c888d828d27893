"""Equivalence (the seed: any two complete models can be mapped into each other).

For a geometry and every other registered model, the parameters of one are mapped through the
canonical form into the other, both ways, and must give the same forward kinematics at random
configurations; and the model's forward kinematics must agree with Pinocchio's for the same
chain. A model that cannot express the geometry fails there with the reason, never a crash.
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.identification import random_configurations
from kinmodels.errors import KinmodelsError
from kinmodels.io.pinocchio_bridge import pinocchio_forward
from kinmodels.kinematics.screw import pose_error
from kinmodels.model.checked import checked

from . import partner_memo
from .describe import named_values, tool_orientation
from .results import Measurement

#: Forward kinematics of two models mapped into each other, and of a model against Pinocchio,
#: agree within this fraction of L (and rad). Exact mappings leave round-off (~1e-15 L);
#: 1e-9 allows the amplification near-singular parameterisations bring (see completeness).
EQUIVALENCE_TOL = 1e-9
CONFIGURATIONS = 8


def _error(a, b, length):
    dp, dr = pose_error(a, b)
    return max(float(np.max(dp)) / length, float(np.max(dr)))


def _own_error(side, ref, length) -> float:
    """How far a partner's own parameters of the chain (its :class:`PartnerSide`) miss the
    reference poses (inf if it cannot express the chain)."""
    if side.error is not None or side.forward_error is not None:
        return np.inf
    return _error(side.forward, ref, length)


def check_equivalence(model, others: dict, case, rng: np.random.Generator) -> Measurement:
    """Map ``model`` into each of ``others`` (name -> Model) and back on ``case``; compare
    with Pinocchio.

    A mapping that fails because the *other* model cannot express the geometry by itself (its
    own parameters miss Pinocchio's poses) is that model's failure, recorded in
    ``details["not_counted"]``, not this one's: a model's equivalence score says whether *it*
    maps faithfully. A failing measurement's ``details`` carry the model's ``parameters``
    (name -> value) and the case's ``tool_orientation``.
    """
    model = checked(model)
    others = {name: checked(other) for name, other in others.items()}
    chain, length = case.chain, case.length
    orientation = {"tool_orientation": tool_orientation(chain)}
    q = random_configurations(chain.structure, CONFIGURATIONS, length, rng)
    ref = pinocchio_forward(chain, q)
    try:
        p_self = model.from_screw(chain)
        s_self = model.structure_for(chain)
        ours = model.forward(p_self, q, s_self)
        canonical = model.to_screw(p_self, s_self)
        values = named_values(model.parameter_names(s_self), p_self)
    except KinmodelsError as exc:
        m = Measurement.from_error(exc, EQUIVALENCE_TOL, case, model.name)
        m.details.update(orientation)
        return m
    failures, not_counted, pairs, own_errors = [], [], {}, {}
    worst = _error(ours, ref, length)
    if not worst <= EQUIVALENCE_TOL:
        failures.append(f"{model.name}'s forward kinematics differ from Pinocchio's by "
                        f"{worst:.3g} L, beyond {EQUIVALENCE_TOL:g} L")
    # the other models' own side of the mapping is the same in every model's cell
    sides = {name: partner_memo.memo.side(name, other, chain, q)
             for name, other in sorted(others.items())}
    for name, other in sorted(others.items()):
        for label, direction in ((f"{model.name} -> {name}", "into"),
                                 (f"{name} -> {model.name}", "from")):
            try:
                if direction == "into":  # this model's parameters, mapped into the other
                    with partner_memo.partner_running(name):
                        s_o = other.structure_for(canonical)
                        theirs = other.forward(other.from_screw(canonical), q, s_o)
                    err = _error(ours, theirs, length)
                    reason = (f"{name}'s parameters mapped from {model.name}'s give poses "
                              f"{{:.3g}} L from {model.name}'s own, beyond {EQUIVALENCE_TOL:g} L")
                else:  # the other's parameters, mapped into this model
                    side = sides[name]
                    for failed in (side.error, side.canonical_error, side.forward_error):
                        if failed is not None:
                            raise KinmodelsError(failed)
                    back = side.canonical
                    err = _error(side.forward,
                                 model.forward(model.from_screw(back), q,
                                               model.structure_for(back)), length)
                    reason = (f"{model.name}'s parameters mapped from {name}'s give poses "
                              f"{{:.3g}} L from {name}'s own, beyond {EQUIVALENCE_TOL:g} L")
            except KinmodelsError as exc:
                err, reason = np.inf, f"the mapping fails: {exc}"
            else:
                reason = reason.format(err)
            pairs[label] = None if not np.isfinite(err) else err
            if err <= EQUIVALENCE_TOL:
                worst = max(worst, err)
                continue
            if name not in own_errors:  # once per other model, whichever direction failed
                own_errors[name] = _own_error(sides[name], ref, length)
            own = own_errors[name]
            if not own <= EQUIVALENCE_TOL:  # the other model alone misses this robot
                not_counted.append(f"{label}: {name} by itself misses the robot by {own:.3g} L")
                continue
            worst = err if np.isnan(err) else max(worst, err)
            failures.append(f"{label}: {reason}")
    details = {"pairs": pairs, "not_counted": not_counted}
    if failures:
        message = "; ".join(failures[:4]) + (f"; and {len(failures) - 4} more"
                                             if len(failures) > 4 else "")
        details.update(parameters=values, **orientation)
    else:
        message = ("mapped into and from every other model with the same forward kinematics "
                   f"(worst {worst:.2g} L)")
        if not_counted:
            message += f"; not counted, the other model's own failure: {not_counted[0]}"
    return Measurement(not failures, worst, EQUIVALENCE_TOL, message, case.description, details)
