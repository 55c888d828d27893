"""Tests of the ``dh`` convention (Paul's Denavit-Hartenberg, plugins/dh.py)."""

import numpy as np
import pytest
from kinmodels.plugins.dh import DH

from kinmodels.kinematics.chain import Chain, forward_kinematics
from kinmodels.kinematics.screw import pose_error, pose_from_vector

rtb = pytest.importorskip("roboticstoolbox")
from spatialmath import SE3  # noqa: E402  (installed with roboticstoolbox)

MODEL = DH()

#: Forward-kinematics agreement with the canonical chain, relative to L (and in rad). Exact
#: extraction leaves only rounding: ~1e-16 per operation, amplified by DH's offsets, which reach
#: L/eps ~ 1e4 L for the near_parallel pair (eps = 1e-4); the worst case seen is ~1e-11. Any
#: wrong rule or sign gives errors of order L, so 1e-10 separates the two by ten decades.
FK_TOL = 1e-10
#: Agreement with robotics-toolbox: the same products of 4x4 matrices of O(1) entries, so only
#: a few ulps of rounding (~1e-15) separate them; 1e-12 leaves margin.
RTB_TOL = 1e-12


@pytest.mark.parametrize("structure", ["R", "P", "RRPRRR", "PRRPRRPR"])
def test_four_parameters_per_link(structure):
    assert MODEL.parameter_count(structure) == 4 * len(structure) + 12


def test_parameter_layout_and_roles():
    params = MODEL.parameters("RP")
    assert [p.name for p in params[6:14]] == ["theta1", "d1", "a1", "alpha1",
                                              "theta2", "d2", "a2", "alpha2"]
    roles = {p.name: p.role for p in params}
    assert roles["theta1"] == "offset" and roles["d1"] == "link"  # revolute: theta moves
    assert roles["d2"] == "offset" and roles["theta2"] == "link"  # prismatic: d moves
    units = {p.name: p.unit for p in params}
    assert units["d1"] == units["a2"] == units["base_x"] == units["tool_z"] == "m"
    assert units["theta1"] == units["alpha2"] == units["base_rx"] == "rad"
    assert [p.joint for p in params[6:14]] == [1] * 4 + [2] * 4
    assert params[0].role == "base" and params[-1].role == "tool"


def _rtb_robot(params, structure):
    base = SE3(pose_from_vector(params[:6]), check=False)
    tool = SE3(pose_from_vector(params[-6:]), check=False)
    links = []
    for i, kind in enumerate(structure):
        theta, d, a, alpha = params[6 + 4 * i: 10 + 4 * i]
        if kind == "R":
            links.append(rtb.RevoluteDH(d=d, a=a, alpha=alpha, offset=theta))
        else:
            links.append(rtb.PrismaticDH(theta=theta, a=a, alpha=alpha, offset=d))
    return rtb.DHRobot(links, base=base, tool=tool)


@pytest.mark.parametrize("seed", range(8))
def test_forward_matches_robotics_toolbox(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    structure = "".join(rng.choice(["R", "R", "P"], size=n))
    params = rng.uniform(-1, 1, MODEL.parameter_count(structure))
    params[3:6] *= 2  # rotation vectors up to ~3.5 rad
    params[-3:] *= 2
    q = rng.uniform(-np.pi, np.pi, size=(5, n))
    ours = MODEL.forward(params, q, structure)
    robot = _rtb_robot(params, structure)
    theirs = np.array([robot.fkine(qi).A for qi in q])
    assert np.max(np.abs(ours - theirs)) <= RTB_TOL


def _puma_params():
    puma = rtb.models.DH.Puma560()
    rows = [(link.offset, link.d, link.a, link.alpha) for link in puma.links]
    return puma, np.concatenate([np.zeros(6), np.ravel(rows), np.zeros(6)])


def test_puma560_table_matches_robotics_toolbox():
    puma, params = _puma_params()
    assert np.allclose(puma.base.A, np.eye(4)) and np.allclose(puma.tool.A, np.eye(4))
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, size=(10, 6))
    ours = MODEL.forward(params, q, "RRRRRR")
    theirs = np.array([puma.fkine(qi).A for qi in q])
    assert np.max(np.abs(ours - theirs)) <= RTB_TOL
    # round trip through the canonical chain: extraction reproduces rtb's poses too
    chain = MODEL.to_screw(params, "RRRRRR")
    again = MODEL.forward(MODEL.from_screw(chain), q, "RRRRRR")
    assert np.max(np.abs(again - theirs)) <= FK_TOL * chain.characteristic_length()


def test_puma560_extraction_recovers_table_geometry():
    # the PUMA's consecutive axes are perpendicular or parallel, never skew at a slant: the
    # extracted |a| and |alpha| must be the table's (signs may differ where DH allows a choice)
    _, params = _puma_params()
    got = MODEL.from_screw(MODEL.to_screw(params, "RRRRRR"))
    table = params[6:30].reshape(6, 4)
    ext = got[6:30].reshape(6, 4)
    assert np.allclose(np.abs(ext[:5, 2]), np.abs(table[:5, 2]), atol=1e-12)  # a1..a5
    assert np.allclose(np.abs(ext[:5, 3]), np.abs(table[:5, 3]), atol=1e-12)  # alpha1..alpha5


def near_parallel_chain(eps, h=0.3):
    """Axis 1 = z axis; axis 2 through (1, h, 0) tilted by eps about y: skew lines, common
    normal along y of length h, meeting axis 1 at z = -cot(eps) (closed form)."""
    axes = [[0, 0, 1], [np.sin(eps), 0, np.cos(eps)], [1, 0, 0]]
    points = [[0, 0, 0], [1, h, 0], [1.5, 0, 0.5]]
    return Chain.from_arrays("RRR", axes, points, pose_from_vector([2, 0, 0.5, 0, 0.3, 0]))


def test_dh_offset_grows_like_inverse_misalignment():
    """Proportionality (seed): DH's d for nearly parallel axes is -cot(eps), so |d| eps -> 1,
    and it jumps back to 0 for exactly parallel axes (the parallel-axes rule)."""
    for eps in (1e-2, 1e-3, 1e-4, 1e-5):
        chain = near_parallel_chain(eps)
        p = MODEL.from_screw(chain)
        names = MODEL.parameter_names("RRR")
        d1, a1 = p[names.index("d1")], p[names.index("a1")]
        assert d1 == pytest.approx(-1 / np.tan(eps), rel=1e-9)
        assert a1 == pytest.approx(0.3, abs=1e-9)
        # still exact: the blow-up is the convention's, not an error of the extraction
        q = np.random.default_rng(1).uniform(-3, 3, (8, 3))
        dp, _ = pose_error(MODEL.forward(p, q, "RRR"), forward_kinematics(chain, q))
        assert np.max(dp) <= FK_TOL * chain.characteristic_length()
    p0 = MODEL.from_screw(near_parallel_chain(0.0))
    assert p0[MODEL.parameter_names("RRR").index("d1")] == 0.0
