"""Tests of the ``mdh`` convention (Craig's modified Denavit-Hartenberg, plugins/mdh.py)."""

import numpy as np
import pytest
from kinmodels.plugins.dh import DH
from kinmodels.plugins.mdh import MDH

from kinmodels.kinematics.screw import pose_from_vector

rtb = pytest.importorskip("roboticstoolbox")
from spatialmath import SE3  # noqa: E402  (installed with roboticstoolbox)

MODEL = MDH()

#: Forward-kinematics agreement with the canonical chain, relative to L (and in rad): rounding
#: amplified by the offsets of nearly parallel axes (up to ~1e4 L for eps = 1e-4) stays near
#: 1e-11; a wrong rule gives O(L) errors. See test_dh.py.
FK_TOL = 1e-10
#: Agreement with robotics-toolbox: the same products of O(1) 4x4 matrices; ulps only.
RTB_TOL = 1e-12


@pytest.mark.parametrize("structure", ["R", "P", "RRPRRR", "PRRPRRPR"])
def test_four_parameters_per_link(structure):
    assert MODEL.parameter_count(structure) == 4 * len(structure) + 12


def test_parameter_names_follow_craig_rows():
    params = MODEL.parameters("RP")
    assert [(p.name, p.joint, p.role) for p in params[6:14]] == [
        ("alpha0", 1, "link"), ("a0", 1, "link"), ("theta1", 1, "offset"), ("d1", 1, "link"),
        ("alpha1", 2, "link"), ("a1", 2, "link"), ("theta2", 2, "link"), ("d2", 2, "offset")]
    assert [p.unit for p in params[6:10]] == ["rad", "m", "rad", "m"]


def test_extraction_sets_first_row_and_last_joint_to_zero(random_cases):
    _, chain = random_cases.chain(5, "generic", 0, stride=2000)
    p = MODEL.from_screw(chain)
    names = MODEL.parameter_names(chain.structure)
    for name in ("alpha0", "a0", "theta5", "d5"):
        assert p[names.index(name)] == 0.0


def test_same_link_geometry_as_dh(random_cases):
    # between axes i and i+1 both conventions measure the same common normal
    _, chain = random_cases.chain(6, "generic", 0, stride=2000)
    s = chain.structure
    pm, pd = MODEL.from_screw(chain), DH().from_screw(chain)
    nm, nd = MODEL.parameter_names(s), DH().parameter_names(s)
    for i in range(1, 6):
        for f in ("a", "alpha", "theta", "d"):
            assert pm[nm.index(f"{f}{i}")] == pytest.approx(pd[nd.index(f"{f}{i}")], abs=1e-12)


def _rtb_robot(params, structure):
    base = SE3(pose_from_vector(params[:6]), check=False)
    tool = SE3(pose_from_vector(params[-6:]), check=False)
    links = []
    for i, kind in enumerate(structure):
        alpha, a, theta, d = params[6 + 4 * i: 10 + 4 * i]
        if kind == "R":
            links.append(rtb.RevoluteMDH(d=d, a=a, alpha=alpha, offset=theta))
        else:
            links.append(rtb.PrismaticMDH(theta=theta, a=a, alpha=alpha, offset=d))
    return rtb.DHRobot(links, base=base, tool=tool)


@pytest.mark.parametrize("seed", range(8))
def test_forward_matches_robotics_toolbox(seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 8))
    structure = "".join(rng.choice(["R", "R", "P"], size=n))
    params = rng.uniform(-1, 1, MODEL.parameter_count(structure))
    params[3:6] *= 2
    params[-3:] *= 2
    q = rng.uniform(-np.pi, np.pi, size=(5, n))
    robot = _rtb_robot(params, structure)
    assert robot.mdh
    theirs = np.array([robot.fkine(qi).A for qi in q])
    assert np.max(np.abs(MODEL.forward(params, q, structure) - theirs)) <= RTB_TOL


def test_puma560_chain_round_trip():
    # Corke's standard-DH PUMA 560, through the canonical chain into Craig's form
    puma = rtb.models.DH.Puma560()
    rows = [(link.offset, link.d, link.a, link.alpha) for link in puma.links]
    chain = DH().to_screw(np.concatenate([np.zeros(6), np.ravel(rows), np.zeros(6)]), "R" * 6)
    p = MODEL.from_screw(chain)
    q = np.random.default_rng(5).uniform(-np.pi, np.pi, size=(10, 6))
    theirs = np.array([puma.fkine(qi).A for qi in q])
    assert np.max(np.abs(MODEL.forward(p, q, "R" * 6) - theirs)) <= FK_TOL
    # Craig's PUMA (his table 3.4) has a2 = 0.4318 m and a3 = 0.0203 m as link lengths
    names = MODEL.parameter_names("R" * 6)
    assert abs(p[names.index("a2")]) == pytest.approx(0.4318, abs=1e-12)
    assert abs(p[names.index("a3")]) == pytest.approx(0.0203, abs=1e-12)
