"""Tests of the ``cpc`` convention (Zhuang, Roth & Hamano's CPC model, plugins/cpc.py)."""

import numpy as np
import pytest
from kinmodels.plugins.cpc import CPC, cpc_rotation

from kinmodels.errors import ExtractionError, ParameterError
from kinmodels.kinematics.chain import Chain, forward_kinematics, same_robot
from kinmodels.kinematics.sampling import random_chain, random_unit
from kinmodels.kinematics.screw import rotation_about_axis

#: Forward-kinematics agreement with the canonical chain, relative to L = characteristic length
#: (and in rad). Extraction is exact, so only rounding remains (~1e-16 per operation, amplified
#: by at most ~1e4 where a construction divides by the 1e-4 misalignment of near_parallel); any
#: wrong rule, sign or frame gives errors of order L. 1e-10 separates the two by decades.
FK_TOL = 1e-10

MODEL = CPC()
#: Closed forms of O(1) quantities away from b_z = -1: a few ulps; 1e-12 leaves margin.
CLOSED_FORM_TOL = 1e-12


@pytest.mark.parametrize("seed", range(30))
def test_rotation_formula_properties(seed):
    """R(b) e_z = b, R orthonormal with det 1, and R(b) = rot(k, alpha) with k = e x b / |e x b|
    and alpha the angle between e = (0, 0, 1) and b (the form the 1993 restatement gives)."""
    rng = np.random.default_rng(seed)
    b = random_unit(rng)
    if b[2] < -0.99:
        b = -b
    r = cpc_rotation(b)
    assert np.max(np.abs(r @ [0, 0, 1] - b)) <= CLOSED_FORM_TOL
    assert np.max(np.abs(r.T @ r - np.eye(3))) <= CLOSED_FORM_TOL
    assert abs(np.linalg.det(r) - 1) <= CLOSED_FORM_TOL
    k = np.cross([0, 0, 1], b)
    alpha = np.arctan2(np.linalg.norm(k), b[2])
    assert np.max(np.abs(rotation_about_axis(k / np.linalg.norm(k), alpha) - r)) <= 1e-10


def test_rotation_of_z_is_identity():
    assert np.array_equal(cpc_rotation(np.array([0.0, 0.0, 1.0])), np.eye(3))


def test_planar_2r_closed_form():
    """b = e_z everywhere, l1 = (L1, 0, 0), tool l2 = (L2, 0, 0): the planar 2R arm."""
    l1, l2 = 0.8, 0.35
    params = np.zeros(MODEL.parameter_count("RR"))
    for i in range(3):
        params[6 * i + 2] = 1.0
    params[9], params[15] = l1, l2
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (10, 2))
    t = MODEL.forward(params, q, "RR")
    c12 = q[:, 0] + q[:, 1]
    assert np.max(np.abs(t[:, 0, 3] - (l1 * np.cos(q[:, 0]) + l2 * np.cos(c12)))) <= 1e-12
    assert np.max(np.abs(t[:, 1, 3] - (l1 * np.sin(q[:, 0]) + l2 * np.sin(c12)))) <= 1e-12


@pytest.mark.parametrize("seed", range(10))
def test_extracted_parameters_satisfy_the_constraints(seed):
    """|b_i| = 1, b_i . l_i = 0 for revolute axes, l_i = 0 for prismatic ones."""
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, "RRPRPR")
    p = MODEL.from_screw(chain)
    for i, kind in enumerate(chain.structure):
        b, l = p[6 * i: 6 * i + 3], p[6 * i + 3: 6 * i + 6]
        assert abs(np.linalg.norm(b) - 1) <= 1e-12
        if kind == "R":
            assert abs(np.dot(b, l)) <= 1e-12 * chain.characteristic_length()
        else:
            assert np.all(l == 0)
    assert abs(np.linalg.norm(p[-7:-4]) - 1) <= 1e-12


def antiparallel_chain(tool_along_last):
    axes = [[0, 0, 1], [1, 0, 0], [-1, 0, 0]]
    points = [[0, 0, 0], [0, 0, 0.5], [0, 0.3, 0.5]]
    tool = np.eye(4)
    tool[:3, 3] = [0.2, 0.3, 0.7]
    if tool_along_last:  # tool z along axis 3 = -x
        tool[:3, :3] = [[0, 0, -1], [0, 1, 0], [1, 0, 0]]
    return Chain.from_arrays("RRR", axes, points, tool)


def test_antiparallel_axes_reverse_the_link_frame():
    """b_z = -1 is handled by reversing the frame (lower-case letter); the chain is exact."""
    chain = antiparallel_chain(False)
    structure = MODEL.structure_for(chain)
    assert structure == MODEL.make_structure("RRR", {3: "reversed"})
    assert str(structure) == "RRR (link frame 3: reversed)"
    p = MODEL.from_screw(chain)
    q = np.random.default_rng(0).uniform(-3, 3, (8, 3))
    assert np.max(np.abs(MODEL.forward(p, q, structure) - forward_kinematics(chain, q))) <= 1e-12
    assert same_robot(MODEL.to_screw(p, structure), chain)


def test_unavoidable_singularity_is_an_extraction_error():
    """Last two axes antiparallel and the tool z along the last: no frame direction avoids
    b_z = -1, and extraction says so."""
    with pytest.raises(ExtractionError, match="CPC singularity"):
        MODEL.from_screw(antiparallel_chain(True))


def test_forward_at_the_singularity_is_a_parameter_error():
    params = np.zeros(MODEL.parameter_count("R"))
    params[2], params[8] = -1.0, 1.0
    with pytest.raises(ParameterError, match="'b0_z'"):
        MODEL.forward(params, [0.0], "R")


def test_cpc_is_a_serial_link_model():
    """The product M_0 J_1 M_1 ... J_n M_n of its link constants is its forward kinematics,
    reversed frames included (Rz(-q) = X Rz(q) X)."""
    from kinmodels.kinematics.screw import rot_z, trans_z
    from kinmodels.model import SerialLinkModel

    assert isinstance(MODEL, SerialLinkModel)
    rng = np.random.default_rng(7)
    chain = random_chain(rng, "RPRR")
    chain = Chain.from_arrays("RPRR", [-chain.axes[0], chain.axes[1], -chain.axes[2],
                                       chain.axes[3]], chain.points, chain.tool)
    s = MODEL.make_structure("RPRR", {1: "reversed", 2: "reversed", 3: "reversed"})
    p = MODEL._from_screw(chain, s)  # extraction with frames reversed by hand
    q = rng.uniform(-2, 2, (5, 4))
    consts = MODEL.link_constants(p, s)
    for k in range(5):
        t = consts[0]
        for i, kind in enumerate("RPRR"):
            t = t @ (rot_z(q[k, i]) if kind == "R" else trans_z(q[k, i])) @ consts[i + 1]
        assert np.max(np.abs(t - forward_kinematics(chain, q[k]))) <= FK_TOL
    assert same_robot(MODEL.to_screw(p, s), chain)


def test_lower_case_structures_are_refused():
    from kinmodels.errors import StructureError

    with pytest.raises(StructureError, match="Structure"):
        MODEL.parameter_count("RRr")


#: Analytic against complex-step Jacobian: both exact, only rounding (~1e-15 measured) apart.
JACOBIAN_TOL = 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_analytic_jacobian_equals_complex_step(seed, reference):
    rng = np.random.default_rng(seed)
    structure = MODEL.make_structure("RPRRP", {2: "reversed", 4: "reversed"})
    p = rng.uniform(-1, 1, MODEL.parameter_count(structure))
    for i in range(6):  # keep b_z away from -1 and b non-zero
        p[6 * i + 2] = abs(p[6 * i + 2]) + 0.5
    q = rng.uniform(-np.pi, np.pi, (7, 5))
    analytic = MODEL.pose_jacobian(p, q, structure)
    assert analytic is not None
    expected = reference.complex_step_pose_jacobian(MODEL, p, q, structure)
    assert np.max(np.abs(analytic - expected)) <= JACOBIAN_TOL
