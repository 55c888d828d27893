"""Completeness (the seed: enough independent parameters to express any geometry).

Two measurements:

(a) **Rank.** The identification Jacobian of the model's pose with respect to its parameters
(:mod:`kinmodels.calibration.identification`: the model's analytic Jacobian, else a complex step
checked against central differences, else central differences; the report says which), stacked over
random configurations, must have numerical rank ``C = 4R + 2P + 6`` for full-pose measurement
and ``4R + 2P + 3`` for the position of a tool point off the joint axes. The parameters beyond
the rank are named by a pivoted QR; a rank above ``C`` means parameters beyond lower-pair
geometry (unconstrained POE twists carry a joint scale and a pitch).

The rank is a :func:`~kinmodels.calibration.rank.rank_decision`, its weak columns found by moving
the parameters a few ulps (so no choice of units moves it): where no gap in the singular values
separates the count from round-off (a factor of :data:`~kinmodels.calibration.rank.RANK_MARGIN`
either way of the tolerance), the decision is
*ambiguous*, and a cell whose verdict it would decide (the low count short of ``C``, the high
one not) fails, reported as ambiguous with both counts and the singular values near the
tolerance: completeness that floating point cannot show is not credited. A model whose every
nearby parameter vector is a lower-pair chain (its ``to_screw`` takes them all) cannot have
a rank above ``C`` in exact arithmetic: such a count is a *numerical failure* of its
Jacobian, and its cell fails saying so, never scored as a direction beyond lower pairs.

(b) **Expression.** ``from_screw`` then ``forward`` reproduces the chain, and ``to_screw`` gives
the same robot back: the model can express that robot.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from kinmodels.calibration.identification import (
    dependent_columns,
    identification_jacobian,
    length_scales,
    parallel_columns,
    random_configurations,
)
from kinmodels.calibration.rank import needs_moved_jacobian, perturbed_parameters, rank_decision
from kinmodels.errors import KinmodelsError, ModelContractError
from kinmodels.kinematics.chain import forward_kinematics, same_robot
from kinmodels.kinematics.screw import pose_error
from kinmodels.kinematics.structure import complete_parameter_count
from kinmodels.model.checked import checked

from .describe import named_values, tool_orientation
from .results import Measurement

#: A model expresses a geometry when its forward kinematics reproduces the chain's within this
#: fraction of L (and rad). Exact extraction leaves round-off, ~1e-15 for unit-scale chains;
#: near-singular geometries amplify it (DH's d ~ 1/misalignment), so 1e-9 allows 1e6 of it.
EXPRESS_TOL = 1e-9
#: The measured tool point for position-only rank, in the tool frame, in units of L.
TOOL_POINT = np.array([0.11, 0.23, 0.31])
#: Same-robot tolerance after ``to_screw(from_screw(chain))`` (relative to L, and rad).
SAME_TOL = 1e-9


@dataclass
class RankReport:
    """Rank analysis of a model's identification Jacobian at one geometry."""

    parameter_count: int
    required_pose: int
    rank_pose: int
    required_position: int
    rank_position: int
    redundant: list[str]  # parameters a pivoted QR leaves beyond the full-pose rank
    configurations: int
    duplicates: list = field(default_factory=list)  # groups of parameters with one column
    jacobian: dict = field(default_factory=dict)  # how it was differentiated (method, reason)
    #: the rank decisions, ``{"pose": ..., "position": ...}`` (RankDecision.to_dict)
    decisions: dict = field(default_factory=dict)
    #: why a count is impossible for this model (a rank above C of a lower-pair model)
    numerical_failure: str = ""

    @property
    def ambiguous(self) -> list[str]:
        """The measurements whose completeness verdict the ambiguous rank would decide."""
        out = []
        for what, need in (("pose", self.required_pose), ("position", self.required_position)):
            d = self.decisions.get(what)
            if d and d["ambiguous"] and d["low"] < need <= d["high"]:
                out.append(what)
        return out

    @property
    def missing(self) -> int:
        """Independent directions the model lacks for full-pose measurement."""
        return max(0, self.required_pose - self.rank_pose)

    @property
    def beyond(self) -> int:
        """Identifiable directions beyond lower-pair geometry (joint scale, pitch, ...)."""
        return max(0, self.rank_pose - self.required_pose)

    @property
    def minimal(self) -> bool:
        return self.parameter_count == self.rank_pose == self.required_pose

    @property
    def complete(self) -> bool:
        return self.rank_pose >= self.required_pose and self.rank_position >= self.required_position

    def to_dict(self) -> dict:
        return dict(asdict(self), missing=self.missing, beyond=self.beyond, minimal=self.minimal,
                    complete=self.complete, ambiguous=self.ambiguous, summary=self.summary())

    def summary(self) -> str:
        if self.rank_pose > self.required_pose:
            text = (f"{self.parameter_count} parameters, rank {self.rank_pose} "
                    f"({self.required_pose} needed for completeness; position only: rank "
                    f"{self.rank_position}, {self.required_position} needed)")
        else:
            text = (f"{self.parameter_count} parameters, rank {self.rank_pose} of the "
                    f"{self.required_pose} a complete model needs (position only: rank "
                    f"{self.rank_position} of {self.required_position})")
        if self.missing:
            text += f"; incomplete: {self.missing} independent parameter(s) missing"
        if self.beyond:
            text += f"; {self.beyond} identifiable direction(s) beyond lower-pair geometry"
        if self.redundant:
            text += f"; {len(self.redundant)} redundant: {', '.join(self.redundant)}"
        elif self.minimal:
            text += "; minimal"
        if self.duplicates:
            text += "; parameters moving the pose alike: " + ", ".join(
                "{" + ", ".join(group) + "}" for group in self.duplicates)
        if self.jacobian.get("method") == "central":  # not exact: say so, and why
            text += f"; Jacobian by central differences ({self.jacobian['reason']})"
        for what in self.ambiguous:
            d = self.decisions[what]
            near = ", ".join(f"{v:.2g}" for v in d["near_tolerance"]) or "none"
            text += (f"; {what} rank ambiguous: {d['low']} or {d['high']} (relative singular "
                     f"values near the tolerance: {near}")
            if d.get("columns_near_bound"):
                text += (f"; columns whose round-off is near its bound: "
                         f"{', '.join(d['columns_near_bound'])}")
            text += ")"
        if self.numerical_failure:
            text += f"; numerical failure: {self.numerical_failure}"
        return text


def rank_report(model, params, structure, length: float, rng: np.random.Generator,
                configurations: int | None = None) -> RankReport:
    """Rank analysis at ``params`` from ``configurations`` random joint readings (default:
    enough for twice as many pose rows as parameters, at least 8). How the Jacobian was
    differentiated is in the report's ``jacobian`` (see :func:`jacobian_choice`)."""
    model = checked(model)
    kinds = model.joint_kinds(structure)
    k = model.parameter_count(structure)
    n_conf = configurations or max(8, int(np.ceil(2 * k / 3)))
    q = random_configurations(kinds, n_conf, length, rng)
    jac, choice = identification_jacobian(model, params, q, structure, length=length,
                                          return_method=True)
    if not np.all(np.isfinite(jac)):
        raise ModelContractError(f"its identification Jacobian ({choice.method}) has "
                                 "non-finite entries", model=model.name,
                                 method="pose_jacobian" if choice.method == "analytic"
                                 else "forward")
    # the same Jacobian a few ulps away shows each column's round-off (kinmodels.calibration.rank),
    # where a column is small enough for it to matter
    moved = identification_jacobian(
        model, perturbed_parameters(params, length_scales(model, structure, length), rng), q,
        structure, length=length, method=choice.method) if needs_moved_jacobian(jac) else jac
    pose = rank_decision(jac, moved)
    rank = pose.rank
    # position of a tool point off the joint axes: the tool origin moved by TOOL_POINT * L
    # in the tool frame (a flange origin often lies on the wrist axes)
    rot = np.asarray(model.forward(params, q, structure))[:, :3, :3]
    arm = rot @ TOOL_POINT  # (N, 3), in units of L
    position = rank_decision(_tool_point_rows(jac, arm), _tool_point_rows(moved, arm))
    rank_pos = position.rank
    names = model.parameter_names(structure)
    weak = np.isin(np.arange(k), pose.weak)  # round-off: neither redundant nor a duplicate
    redundant = [names[i] for i in dependent_columns(jac, rank, weak=weak)]
    duplicates = [[names[i] for i in group]
                  for group in _groups(parallel_columns(jac, weak=weak))]
    need, need_pos = (complete_parameter_count(kinds),
                      complete_parameter_count(kinds, measurement="position"))
    failure = ""
    if (rank > need or rank_pos > need_pos) and _lower_pair_nearby(model, params, structure,
                                                                    length, rng):
        failure = (f"rank {rank} (position only {rank_pos}) exceeds the {need} ({need_pos}) a "
                   "model of lower-pair chains can have: its Jacobian's round-off, or an "
                   "inexact Jacobian, poses as directions")
    def named(decision):  # columns by their parameters' names
        out = decision.to_dict()
        for key in ("weak_columns", "columns_near_bound"):
            out[key] = [names[i] for i in out[key]]
        return out

    return RankReport(k, need, rank, need_pos, rank_pos, redundant, n_conf, duplicates,
                      jacobian_choice(choice), {"pose": named(pose),
                                                "position": named(position)}, failure)


def _tool_point_rows(jac, arm):
    """Position rows ``(N * 3, k)`` of a tool point at ``arm`` ``(N, 3)`` (tool frame offset
    in the base frame, units of L) from pose rows ``(N * 6, k)``."""
    j6 = jac.reshape(arm.shape[0], 6, -1)
    return (j6[:, :3] + np.cross(j6[:, 3:], arm[:, :, None], axisa=1, axisb=1, axisc=1)
            ).reshape(-1, jac.shape[1])


#: The parameter moves of :func:`_lower_pair_nearby`: of the size of manufacturing errors.
NEARBY_STEP = 1e-3


def _lower_pair_nearby(model, params, structure, length, rng, tries: int = 3) -> bool:
    """Whether ``model``'s parameters near ``params`` (moved by :data:`NEARBY_STEP`, of L for
    lengths) are all lower-pair chains: its ``to_screw`` takes them. Then a rank above
    ``C`` is impossible in exact arithmetic (unconstrained POE twists are not: they carry
    pitches and scales no lower pair has)."""
    scale = length_scales(model, structure, length)
    for _ in range(tries):
        try:
            model.to_screw(params + rng.normal(scale=NEARBY_STEP, size=params.size) * scale,
                           structure)
        except KinmodelsError:
            return False
    return True


def jacobian_choice(choice) -> dict:
    """How an identification Jacobian was differentiated, JSON-ready: ``method``
    (``"analytic"``, ``"complex-step"`` or ``"central"``) and the ``reason`` in words."""
    return {"method": choice.method, "reason": choice.reason}


def shortfall(report: RankReport) -> str:
    """Why a rank report is incomplete, in words ("position-only rank 10 is 1 short of 11")."""
    out = []
    for what, rank, need in (("full-pose", report.rank_pose, report.required_pose),
                             ("position-only", report.rank_position, report.required_position)):
        if rank < need:
            out.append(f"{what} rank {rank} is {need - rank} short of {need}")
    return " and ".join(out)


def _groups(pairs) -> list[list[int]]:
    """Connected groups of the index pairs, each sorted, in order of their first index."""
    parent: dict[int, int] = {}

    def root(i):
        while parent.setdefault(i, i) != i:
            i = parent[i]
        return i

    for i, j in pairs:
        parent[root(j)] = root(i)
    groups: dict[int, list[int]] = {}
    for i in sorted(parent):
        groups.setdefault(root(i), []).append(i)
    return sorted(groups.values())


def check_completeness(model, case, rng: np.random.Generator) -> Measurement:
    """Both completeness measurements on one geometry ``case`` (a strategies.Case). A failing
    measurement's ``details`` carry the model's ``parameters`` (name -> value, where it could
    express the geometry) and the case's ``tool_orientation``."""
    model = checked(model)
    chain, length = case.chain, case.length
    structure = None
    orientation = {"tool_orientation": tool_orientation(chain)}
    try:
        structure = model.structure_for(chain)
        params = model.from_screw(chain)
        q = random_configurations(chain.structure, 8, length, rng)
        dp, dr = pose_error(model.forward(params, q, structure), forward_kinematics(chain, q))
        back = model.to_screw(params, structure)
    except ModelContractError as exc:
        m = Measurement.from_error(exc, EXPRESS_TOL, case)
        m.details.update(orientation)
        return m
    except KinmodelsError as exc:
        # the rank at generic parameters still says how many directions the model lacks
        report = _generic_rank(model, structure, length, rng)
        text = f"cannot express this geometry: {exc}"
        if report is None:
            return Measurement(False, np.inf, EXPRESS_TOL, text, case.description, orientation)
        return Measurement(False, np.inf, EXPRESS_TOL,
                           f"{text}; at generic parameters: {report.summary()}",
                           case.description, {"rank": report.to_dict(), **orientation})
    values = named_values(model.parameter_names(structure), params)
    err = max(float(np.max(dp)) / length, float(np.max(dr)))
    if not err <= EXPRESS_TOL:
        return Measurement(False, err, EXPRESS_TOL,
                           f"from_screw then forward misses the chain by {err:.3g} L, beyond "
                           f"{EXPRESS_TOL:g} L", case.description,
                           {"expression_error": err, "parameters": values, **orientation})
    if not same_robot(back, chain, SAME_TOL):
        return Measurement(False, err, EXPRESS_TOL,
                           "to_screw of the extracted parameters is not the same robot "
                           f"(tolerance {SAME_TOL:g} L and rad)", case.description,
                           {"expression_error": err, "parameters": values, **orientation})
    report = rank_report(model, params, structure, length, rng)
    details = {"rank": report.to_dict(), "expression_error": err,
               "jacobian": report.jacobian}
    if report.numerical_failure or report.ambiguous:
        details.update(parameters=values, **orientation)
        why = ("numerical failure" if report.numerical_failure else
               f"ambiguous rank ({', '.join(report.ambiguous)}): not shown complete")
        return Measurement(False, float(max(report.missing, 1)), 0.0,
                           f"{why}: {report.summary()}", case.description, details)
    if not report.complete:
        details.update(parameters=values, **orientation)
        return Measurement(False, float(report.missing), 0.0,
                           f"{shortfall(report)}: {report.summary()}", case.description,
                           details)
    return Measurement(True, float(report.missing), 0.0, report.summary(), case.description,
                       details)


def random_parameters(model, structure: str, length: float, rng: np.random.Generator):
    """Generic parameters of ``model``: lengths uniform in [-L, L], angles in [-pi, pi],
    dimensionless entries in [-1, 1]."""
    bounds = {"m": length, "rad": np.pi, "1": 1.0}
    return np.array([rng.uniform(-bounds[u], bounds[u]) for u in model.parameter_units(structure)])


def _generic_rank(model, structure, length, rng) -> RankReport | None:
    """The rank report at random parameters, or None if even that cannot be computed."""
    if structure is None:
        return None
    try:
        return rank_report(model, random_parameters(model, structure, length, rng), structure,
                           length, rng)
    except KinmodelsError:
        return None
