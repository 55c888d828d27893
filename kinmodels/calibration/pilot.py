"""A proportional pilot fit, for conventions whose solution lies far from the nominal.

A convention that is not proportional (the seed's third property) can need parameters far
from the nominal ones for a robot whose geometry is close to it: DH and MDH on a UR arm's
parallel shoulder axes, tilted by 0.1 degrees in the true robot, put the common normal
hundreds of metres away. A local fit from the nominal walks a long curved valley there (MDH on
the UR10 pose job of seed 4 of ``benchmarks/calibration_figures.py``: 120 evaluations), and
one cut short, or one stopped at a singularity of its parameters (CPC's line frames at their
pole), stays tens of times the noise away.

The pilot fits the same readings with a model that is proportional by construction: the
nominal robot's link constants of unit joint lines
(:func:`kinmodels.kinematics.serial.line_constants`), each preceded by a small pose ``P(delta_i)``
(a translation and a rotation vector)::

    M_i' = P(delta_i) M_i,        i = 0 .. n

the nominal transform followed by a differential displacement, as in the models of Sheth and
Uicker and of Chen and Chao that the seed surveys. Six unknowns per link are redundant; the
calibration's pivoted QR keeps the identifiable ones. The fitted robot's chain, converted to
the convention by its ``from_screw`` (the seed's equivalence: complete models map into each
other), starts the convention's own fit next to its solution.
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.constraints import ExtraRows
from kinmodels.calibration.identification import RANK_RTOL
from kinmodels.calibration.problem import unknown_scales
from kinmodels.calibration.tall import RowBlocks, stacked_r
from kinmodels.calibration.trust_region import is_tall
from kinmodels.errors import KinmodelsError, ModelContractError
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.screw import vector_from_pose
from kinmodels.kinematics.serial import line_constants, small_poses
from kinmodels.kinematics.twists import pose_with_twists
from kinmodels.model import Parameter
from kinmodels.model.checked import checked
from kinmodels.model.serial_link import SerialLinkModel

_AXES = ("x", "y", "z", "rx", "ry", "rz")


def _unit_line_constants(chain: Chain, signs=None):
    return line_constants(np.array([j.axis for j in chain.joints]),
                          np.array([j.point for j in chain.joints]), chain.tool, signs)


class LinkDisplacements(SerialLinkModel):
    """The pilot model of a nominal chain: ``M_i' = P(delta_i) M_i`` (module docstring);
    parameters ``delta{i}_x .. delta{i}_rz`` for ``i = 0 .. n``, all zero at the nominal."""

    name = "link-displacements"
    summary = "pilot: the nominal unit-line links, each after a small pose"
    reference = ("J. Chen, L. M. Chao, 'Positioning error analysis for robot manipulator with "
                 "all rotary joints', Proc. 1986 IEEE ICRA, vol. 2, pp. 1011-1016 (the seed's "
                 "[2]: a nominal transform, then a differential displacement)")

    def __init__(self, nominal: Chain):
        self._consts, self._signs = _unit_line_constants(nominal)

    def parameters(self, structure):
        return tuple(Parameter(f"delta{i}_{a}", "m" if k < 3 else "rad",
                               rotation=f"delta{i}" if k >= 3 else None)
                     for i in range(len(structure) + 1) for k, a in enumerate(_AXES))

    def joint_signs(self, structure):
        return self._signs

    def link_constants(self, params, structure):
        return small_poses(np.asarray(params).reshape(-1, 6)) @ self._consts

    def link_derivatives(self, params, structure):
        # d(P M)/d delta = hat(twist of P) P M: the twists of P are those of M_i'
        _, tw = pose_with_twists(np.asarray(params, dtype=float).reshape(-1, 6))
        return [(np.arange(6 * i, 6 * i + 6), t) for i, t in enumerate(tw)]

    def _from_screw(self, chain, structure):
        consts, _ = _unit_line_constants(chain, self._signs)  # frames as the nominal's
        return np.concatenate([vector_from_pose(c @ np.linalg.inv(m))
                               for c, m in zip(consts, self._consts)])


def pilot_problem(problem, nominal: Chain):
    """The pilot model of ``nominal`` on ``problem``'s readings, with the same unknowns after
    the model's: ``(pilot, its problem)``."""
    pilot = LinkDisplacements(nominal)
    return pilot, problem.with_model(pilot, nominal.structure)


def stationarity_gain(model, structure, nominal: Chain, problem, x, candidates) -> float | None:
    """The drop of the chi-square that one Gauss-Newton step of the pilot would give from the
    robot of ``x`` (``problem``'s unknowns, the model's parameters first): the squared norm
    of the residuals projected on the pilot's columns and the ``candidates`` among the other
    unknowns (those the fit may move). Complete conventions describe the same robots, so at
    a minimum of ``model`` over them it is zero to the solver's tolerance; a significant gain
    says the fit stopped where its own parameters are singular or at a local minimum, and a
    complete convention would go on. ``None`` where the model's parameters describe no chain.
    """
    k = problem.k
    try:
        chain = model.to_screw(x[:k], structure)
    except ModelContractError:  # a broken model is no geometry to step around
        raise
    except KinmodelsError:
        return None
    if chain.structure != nominal.structure:
        return None
    pilot, pp = pilot_problem(problem, nominal)
    kp = pp.k
    xp = np.concatenate([pilot._from_screw(chain, nominal.structure), x[k:]])
    res = pp.residuals(xp)
    cols = list(range(kp)) + [kp + i - k for i in candidates if i >= k]
    from kinmodels.calibration.identification import unit_columns

    if is_tall(len(res), len(cols)):
        # the projection through the R factor of [J | res], block by block: the unit columns
        # of R are those of J times Q^T, and R's last column is Q^T res
        blocks = RowBlocks(len(cols), pp.block_equations(),
                           lambda i: pp.jacobian_block(i, xp, cols)[0][:, cols])
        r = stacked_r(blocks, res)
        jac, res = r[:-1, :-1], r[:-1, -1]
    else:
        jac = pp.jacobian(xp, cols)[0][:, cols]
    u, s, _ = np.linalg.svd(unit_columns(jac), full_matrices=False)
    basis = u[:, s > s[0] * RANK_RTOL] if s.size and s[0] > 0 else u[:, :0]
    return float(np.sum((basis.T @ res) ** 2))


def pilot_start(model, structure, nominal: Chain, problem, start, stages, fit):
    """A start for ``model``'s fit of ``problem`` from the pilot's: the unknowns ``start``
    ``(size,)`` with the model's ``k`` parameters replaced by ``from_screw`` of the pilot's
    fitted robot (except those in no stage, held by the user: they keep their values), and
    the other unknowns the pilot fitted; ``None`` where the model cannot take it (another
    per-joint structure for the fitted robot, a geometry it cannot express exactly).
    ``stages`` are the model fit's; the pilot fits the other unknowns of the same stages,
    from ``start``. ``fit(problem, start, stages, scales, extra)`` is the calibration's own.
    """
    kinds = nominal.structure
    pilot, pp = pilot_problem(problem, nominal)
    k, kp = problem.k, pp.k
    try:  # from the robot of ``start`` where it is one (a warm start), else the nominal
        chain = model.to_screw(start[:k], structure)
        first = pilot._from_screw(chain, kinds) if chain.structure == kinds else np.zeros(kp)
    except ModelContractError:  # a broken model is no geometry to step around
        raise
    except KinmodelsError:
        first = np.zeros(kp)
    xp = np.concatenate([first, start[k:]])
    rest = [[kp + i - k for i in stage if i >= k] for stage in stages]
    pstages = [[], list(range(kp))] + [r for r in rest if r]
    length = nominal.characteristic_length()
    result = fit(pp, xp, pstages, unknown_scales(pp.units(), length),
                 ExtraRows(pp.size, {}, [], length))
    fitted = pilot.to_screw(result.x[:kp], kinds)
    # a start is optional: a model that cannot take this robot keeps its own fit, whether its
    # extraction refuses it or its code fails (in the plugin boundary, ModelContractError)
    model = checked(model)
    try:
        if model.check_model_structure(model.structure_for(fitted)) != structure:
            return None
        params = model.from_screw(fitted)
    except KinmodelsError:
        return None
    held = np.ones(k, bool)
    held[[i for stage in stages for i in stage if i < k]] = False
    params = np.where(held, start[:k], params)  # the user's fixed parameters stay put
    return np.concatenate([params, result.x[kp:]])
