"""Tests of the ``hsu_everett`` convention (DH with free frame location, plugins/hsu_everett.py)."""

import numpy as np
import pytest
from kinmodels.plugins.dh import DH
from kinmodels.plugins.hsu_everett import HsuEverett

from kinmodels.kinematics.screw import rot_z

MODEL = HsuEverett()

#: Worked example and reduction: a handful of O(1) matrix products, ulps only.
EXACT_TOL = 1e-13


@pytest.mark.parametrize("structure", ["R", "P", "RRPRRR", "PRRPRRPR"])
def test_five_parameters_per_link(structure):
    # four geometric parameters and the joint variable's offset per link, none dropped
    assert MODEL.parameter_count(structure) == 5 * len(structure) + 12


def test_parameter_layout():
    params = MODEL.parameters("RP")
    assert [(p.name, p.unit, p.joint) for p in params[6:16]] == [
        ("theta1", "rad", 1), ("d1", "m", 1), ("a1", "m", 1), ("alpha1", "rad", 1),
        ("b1", "m", 1), ("theta2", "rad", 2), ("d2", "m", 2), ("a2", "m", 2),
        ("alpha2", "rad", 2), ("b2", "m", 2)]
    assert params[6].role == "offset" and params[12].role == "offset"  # theta1, d2


def test_extraction_places_frames_at_the_dh_location(random_cases):
    _, chain = random_cases.chain(6, "generic", 1, stride=4000)
    p = MODEL.from_screw(chain)
    names = MODEL.parameter_names(chain.structure)
    assert all(p[names.index(f"b{i}")] == 0.0 for i in range(1, 7))
    pd = DH().from_screw(chain)
    keep = [k for k, name in enumerate(names) if not (name[0] == "b" and name[1:].isdigit())]
    assert np.array_equal(p[keep], pd)


def test_worked_example_planar_two_link_with_frame_offset():
    """2R planar arm (link lengths l1, l2) whose second frame is lifted by b1 along axis 2:
    the tool is at (l1 c1 + l2 c12, l1 s1 + l2 s12, b1), turned by q1 + q2 about z."""
    l1, l2, b1 = 0.7, 0.4, 0.25
    names = MODEL.parameter_names("RR")
    p = np.zeros(len(names))
    p[names.index("a1")], p[names.index("b1")], p[names.index("a2")] = l1, b1, l2
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (10, 2))
    t = MODEL.forward(p, q, "RR")
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    expected = np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12),
                         np.full_like(q1, b1)], axis=1)
    assert np.max(np.abs(t[:, :3, 3] - expected)) <= EXACT_TOL
    assert np.max(np.abs(t[:, :3, :3] - rot_z(q12)[:, :3, :3])) <= EXACT_TOL


@pytest.mark.parametrize("seed", range(6))
def test_reduces_to_dh_when_b_is_zero(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    structure = "".join(rng.choice(["R", "R", "P"], size=n))
    names = MODEL.parameter_names(structure)
    p = rng.uniform(-1, 1, len(names))
    isb = np.array([name.startswith("b") and name[1:].isdigit() for name in names])
    p[isb] = 0.0
    q = rng.uniform(-np.pi, np.pi, (6, n))
    ours = MODEL.forward(p, q, structure)
    assert np.max(np.abs(ours - DH().forward(p[~isb], q, structure))) <= EXACT_TOL
    # and b does act: a nonzero b changes the pose (it is a parameter, not a dummy)
    p[np.flatnonzero(isb)[0]] = 0.1
    assert np.max(np.abs(MODEL.forward(p, q, structure) - ours)) >= 0.05
