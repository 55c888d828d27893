"""Catalogue copies are manufactured (every designed relation between consecutive axes broken
by a tenth of its bound), and generic tools stay away from roll-pitch-yaw gimbal lock."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import seed as hypothesis_seed
from kinmodels.conformance import strategies as ks
from kinmodels.conformance.cases import BROKEN_FRACTION, designed_relations, relation_breaks

from kinmodels.kinematics.chain import Chain

#: Angles between unit vectors of O(1) entries are good to a few eps (~1e-15 rad); 1e-14 rad
#: leaves a margin of ~45 eps, far below the tenth of the angle bound checked (1.7e-4 rad).
ANGLE_TOL = 1e-14
#: Line distances in units of L from coordinates of a few L: ~50 eps ~ 1e-14; 1e-13 leaves a
#: factor of ten, far below the tenth of the length bound checked (1e-4 L).
LENGTH_TOL = 1e-13


def test_designed_relations_of_the_puma(registry):
    chain = registry.robot("puma560").chain()
    assert designed_relations(chain) == [
        (0, "perpendicular"), (0, "intersecting"), (1, "parallel"), (2, "perpendicular"),
        (3, "perpendicular"), (3, "intersecting"), (4, "perpendicular"), (4, "intersecting")]


@pytest.mark.parametrize("robot", ["puma560", "ur5"])
@pytest.mark.parametrize("seed", range(12))
def test_manufactured_copies_break_every_designed_relation(registry, robot, seed):
    """Equal drawn tilts (the simple values Hypothesis favours, and shrinks toward) used to
    keep two parallel axes exactly parallel: PUMA and UR5 axes 2 and 3 in 2 of 20 copies."""
    cases = []

    # 12 seeds of 10 copies: 120 copies of each robot, all of which a regression to the rate
    # once seen (a copy in ten keeping a relation) would pass with probability 0.9**120 < 1e-5
    @settings(max_examples=10, database=None, deadline=None)
    @hypothesis_seed(seed)
    @given(ks.catalogue_cases(robots=robot, registry=registry))
    def draw(case):
        cases.append(case)

    draw()
    nominal = registry.robot(robot).chain()
    need = {"rad": BROKEN_FRACTION * ks.DEFAULT_ANGLE_ERROR,
            "L": BROKEN_FRACTION * ks.DEFAULT_LENGTH_ERROR}
    tol = {"rad": ANGLE_TOL, "L": LENGTH_TOL}
    designed = len(designed_relations(nominal))  # of the nominal robot: the same for each copy
    for case in cases:
        breaks = relation_breaks(nominal, case.chain.axes, case.chain.points)
        assert len(breaks) == designed
        for joint, relation, broken_by, unit in breaks:
            assert broken_by >= need[unit] - tol[unit], (joint, relation, broken_by)


def test_equal_errors_are_repaired_to_break_the_designed_relations(registry):
    """The smallest errors, all alike (what shrinking ends at: every size at its minimum,
    every direction 0), kept PUMA axes 2 and 3 exactly parallel; repaired, every designed
    relation is broken by a tenth of its bound."""
    from kinmodels.conformance.cases import break_designed_relations

    from kinmodels.kinematics.sampling import displace_chain

    nominal = registry.robot("puma560").chain()
    L = nominal.characteristic_length()
    b_angle, b_length = ks.DEFAULT_ANGLE_ERROR, ks.DEFAULT_LENGTH_ERROR * L
    tilts = np.tile([BROKEN_FRACTION * b_angle, 0.0], (6, 1))
    shifts = np.tile([BROKEN_FRACTION * b_length, 0.0], (6, 1))
    alike = displace_chain(nominal, tilts, shifts, np.zeros(3), np.zeros(3))
    kept = {(j, r): by for j, r, by, _ in relation_breaks(nominal, alike.axes, alike.points)}
    assert kept[(1, "parallel")] <= ANGLE_TOL  # the defect: still exactly parallel
    tilts2, shifts2 = break_designed_relations(nominal, tilts, shifts, b_angle, b_length)
    moved = displace_chain(nominal, tilts2, shifts2, np.zeros(3), np.zeros(3))
    for joint, relation, by, unit in relation_breaks(nominal, moved.axes, moved.points):
        need = BROKEN_FRACTION * (b_angle if unit == "rad" else ks.DEFAULT_LENGTH_ERROR)
        assert by >= need - (ANGLE_TOL if unit == "rad" else LENGTH_TOL), (joint, relation)
    # each repaired error stays within its bound
    assert np.all(np.linalg.norm(tilts2, axis=1) <= b_angle * (1 + 1e-12))
    assert np.all(np.linalg.norm(shifts2, axis=1) <= b_length * (1 + 1e-12))


# ----------------------------------------------------------------------------- tool orientation
def rpy_pitch_relative_to(axis, tool):
    """URDF pitch of the tool rotation relative to any frame whose z axis is ``axis``:
    ``asin(-(F^T R)[2, 0]) = asin(-axis . x_tool)``, whatever the frame's x."""
    return math.asin(max(-1.0, min(1.0, -float(np.dot(axis, tool[:3, 0])))))


def test_generic_tools_stay_away_from_roll_pitch_yaw_gimbal_lock():
    """12-14 of 100 generic draws used to put the tool x axis exactly along the last joint
    axis (the simplest draws: both along the same turned x axis), where a URDF-style link
    model's tool pitch is pi/2."""
    cases = []
    for seed in range(5):
        @settings(max_examples=20, database=None, deadline=None)
        @hypothesis_seed(seed)
        @given(ks.generic_cases())
        def draw(case):
            cases.append(case)

        draw()
    assert len(cases) == 100
    limit = math.pi / 2 - ks.TOOL_GIMBAL_MARGIN + ANGLE_TOL
    for case in cases:
        tool = case.chain.tool
        assert abs(rpy_pitch_relative_to(case.chain.joints[-1].axis, tool)) <= limit
        assert abs(rpy_pitch_relative_to(np.array([0.0, 0.0, 1.0]), tool)) <= limit
    assert any("tool_turned_rad" in case.details for case in cases)  # the turn was needed


def test_tool_gimbal_clearance_measures_the_angle_to_the_axis_lines():
    from kinmodels.conformance.describe import tool_gimbal_clearance

    from kinmodels.kinematics.screw import rot_y

    chain = Chain.from_arrays("R", np.array([[1.0, 0.0, 0.0]]))  # tool x along the axis
    assert tool_gimbal_clearance(chain) == 0.0
    tilted = rot_y(0.3)  # x turned 0.3 rad from the axis and 1.27 rad from base z
    assert abs(tool_gimbal_clearance(chain.with_tool(tilted)) - 0.3) <= ANGLE_TOL
