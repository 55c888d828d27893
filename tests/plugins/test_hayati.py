"""Tests of the ``hayati`` convention (Hayati-Mirmirani, plugins/hayati.py)."""

import numpy as np
import pytest
from kinmodels.plugins.dh import DH
from kinmodels.plugins.hayati import Hayati

import kinmodels
from kinmodels.errors import StructureError
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.screw import pose_from_vector, rot_z

MODEL = Hayati()
#: Structures with beta links (Hayati's per-joint choice, a Structure).
S_RR = MODEL.make_structure("RR", {1: "beta"})
S_RRR = MODEL.make_structure("RRR", {1: "beta"})
S_RPR = MODEL.make_structure("RPR", {1: "beta", 2: "beta"})

#: Worked examples and reductions: a handful of O(1) matrix products, ulps only.
EXACT_TOL = 1e-13


def test_nearly_parallel_pairs_take_beta_links(random_cases):
    """Four parameters per link, and the case's imposed parallel, nearly parallel or coincident
    pair is given a beta link."""
    for case in random_cases.CASES:
        _, chain = random_cases.chain(*case, stride=3000)
        structure = MODEL.structure_for(chain)
        assert MODEL.parameter_count(structure) == 4 * chain.n + 12, case
        if case[1] in ("parallel", "near_parallel", "coincident"):
            assert "beta" in structure.choices, case


def test_structure_marks_pairs_by_threshold():
    t = MODEL.NEAR_PARALLEL_ANGLE
    assert 0 < t < np.pi / 2
    for angle, marked in ((t - 1e-6, True), (t + 1e-6, False), (np.pi - (t - 1e-6), True)):
        axes = [[0, 0, 1], [np.sin(angle), 0, np.cos(angle)], [0, 1, 0]]  # axis 3 _|_ both
        chain = Chain.from_arrays("RPR", axes, [[0, 0, 0], [0, 0, 0], [1, 0, 0]])
        assert MODEL.structure_for(chain) == MODEL.make_structure(
            "RPR", {1: "beta"} if marked else None)


def test_model_structure_validation():
    assert MODEL.check_model_structure(S_RPR) is S_RPR
    assert MODEL.joint_kinds(S_RPR) == "RPR"
    assert S_RPR.choices == ("beta", "beta", "dh") and S_RPR.joints_with("beta") == (1, 2)
    assert str(S_RPR) == "RPR (link 1: beta, link 2: beta)"
    # a plain string is DH links throughout
    assert MODEL.check_model_structure("RPR") == MODEL.make_structure("RPR")
    assert MODEL.check_model_structure("RPR").choices == ("dh", "dh", "dh")
    with pytest.raises(StructureError, match="last joint"):
        MODEL.make_structure("RR", {2: "beta"})
    with pytest.raises(StructureError, match="not one of"):
        MODEL.make_structure("RR", {1: "parallel"})
    with pytest.raises(StructureError, match="no joint 3"):
        MODEL.make_structure("RR", {3: "beta"})
    with pytest.raises(StructureError, match="'x'"):
        MODEL.check_model_structure("RxR")
    with pytest.raises(StructureError):
        MODEL.check_model_structure("")


def test_lower_case_letters_are_no_longer_structures():
    """Per-joint choices are a typed value: 'rPR' is refused, pointing to Structure."""
    with pytest.raises(StructureError, match="Structure"):
        MODEL.check_model_structure("rPR")
    with pytest.raises(StructureError, match="Structure"):
        MODEL.parameter_count("rPR")


def test_a_structure_of_another_model_is_refused():
    from kinmodels.plugins.cpc import CPC

    with pytest.raises(StructureError, match="link choices"):
        MODEL.parameter_count(CPC().make_structure("RR", {1: "reversed"}))
    with pytest.raises(StructureError, match="plain structure string"):
        DH().parameter_count(S_RR)


def test_parameter_layout():
    names = MODEL.parameter_names(S_RPR)
    assert names[6:18] == ("theta1", "a1", "alpha1", "beta1", "theta2", "a2", "alpha2", "beta2",
                           "theta3", "d3", "a3", "alpha3")
    roles = {p.name: p.role for p in MODEL.parameter_info(S_RPR)}
    assert roles["theta1"] == "offset" and roles["theta2"] == "link" and roles["beta2"] == "link"


def test_worked_example_planar_two_link():
    """2R planar arm, parallel axes, link lengths l1, l2: the textbook closed form."""
    l1, l2 = 0.7, 0.4
    p = np.zeros(MODEL.parameter_count(S_RR))
    names = MODEL.parameter_names(S_RR)
    p[names.index("a1")] = l1
    p[names.index("tool_x")] = l2
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (10, 2))
    t = MODEL.forward(p, q, S_RR)
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    expected = np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12),
                         np.zeros_like(q1)], axis=1)
    assert np.max(np.abs(t[:, :3, 3] - expected)) <= EXACT_TOL
    assert np.max(np.abs(t[:, :3, :3] - rot_z(q12)[:, :3, :3])) <= EXACT_TOL


def test_worked_example_tilted_second_axis():
    """Axis 2 tilted by beta about y: the tool at l2 along frame 2's x axis is at
    Rz(q1) (l1 + l2 cos(beta) cos(q2), l2 sin(q2), -l2 sin(beta) cos(q2))."""
    l1, l2, beta = 0.7, 0.4, 0.05
    names = MODEL.parameter_names(S_RR)
    p = np.zeros(len(names))
    p[names.index("a1")], p[names.index("beta1")], p[names.index("tool_x")] = l1, beta, l2
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, (10, 2))
    t = MODEL.forward(p, q, S_RR)
    local = np.stack([l1 + l2 * np.cos(beta) * np.cos(q[:, 1]), l2 * np.sin(q[:, 1]),
                      -l2 * np.sin(beta) * np.cos(q[:, 1])], axis=1)
    expected = np.einsum("nij,nj->ni", rot_z(q[:, 0])[:, :3, :3], local)
    assert np.max(np.abs(t[:, :3, 3] - expected)) <= EXACT_TOL
    # at zero readings axis 2 is z turned by beta about y, through (l1, 0, 0)
    chain = MODEL.to_screw(p, S_RR)
    assert np.allclose(chain.axes[1], [np.sin(beta), 0, np.cos(beta)], atol=EXACT_TOL, rtol=0)
    assert kinmodels.same_robot(chain, Chain.from_arrays(
        "RR", [[0, 0, 1], [np.sin(beta), 0, np.cos(beta)]], [[0, 0, 0], [l1, 0, 0]],
        pose_from_vector([l1 + l2 * np.cos(beta), 0, -l2 * np.sin(beta), 0, beta, 0])))


@pytest.mark.parametrize("seed", range(6))
def test_reduces_to_dh(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 8))
    kinds = rng.choice(["R", "P"], size=n, p=[0.7, 0.3])
    marks = rng.random(n) < 0.5
    marks[-1] = False
    plain = "".join(kinds)
    structure = MODEL.make_structure(plain, {i: "beta" for i, m in enumerate(marks, 1) if m})
    ph = rng.uniform(-1, 1, MODEL.parameter_count(structure))
    # unmarked structure: identical parameters, identical model
    pu = rng.uniform(-1, 1, MODEL.parameter_count(plain))
    q = rng.uniform(-np.pi, np.pi, (6, n))
    assert np.max(np.abs(MODEL.forward(pu, q, plain) - DH().forward(pu, q, plain))) <= EXACT_TOL
    # marked links with beta = 0 are DH links with d = 0
    names = MODEL.parameter_names(structure)
    pd = np.zeros(DH().parameter_count(plain))
    dnames = DH().parameter_names(plain)
    for k, name in enumerate(names):
        if name.startswith("beta"):
            ph[k] = 0.0
        else:
            pd[dnames.index(name)] = ph[k]
    assert np.max(np.abs(MODEL.forward(ph, q, structure) - DH().forward(pd, q, plain))) \
        <= EXACT_TOL


def near_parallel_chain(eps, h=0.3):
    """Axis 1 = z axis; axis 2 through (1, h, 0) tilted by eps about y (skew, distance h)."""
    axes = [[0, 0, 1], [np.sin(eps), 0, np.cos(eps)], [1, 0, 0]]
    points = [[0, 0, 0], [1, h, 0], [1.5, 0, 0.5]]
    return Chain.from_arrays("RRR", axes, points, pose_from_vector([2, 0, 0.5, 0, 0.3, 0]))


def test_proportionality_against_dh():
    """Seed: small misalignments must give small parameter changes. For misalignment eps of two
    nearly parallel axes DH's |d| grows like 1/eps; Hayati's parameters stay O(L) and move by
    O(eps) from their values for exactly parallel axes."""
    p0 = MODEL.from_screw(near_parallel_chain(0.0))
    dh = DH()
    for eps in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        chain = near_parallel_chain(eps)
        length = chain.characteristic_length()
        assert MODEL.structure_for(chain) == S_RRR
        p = MODEL.from_screw(chain)
        assert np.max(np.abs(p)) <= 2 * length
        # alpha1, beta1 tilt z onto axis 2 (cos(tilt) = cos(alpha) cos(beta)); every other
        # parameter moves by at most ~eps as well
        assert np.max(np.abs(p - p0)) <= 2 * eps
        names = MODEL.parameter_names(S_RRR)
        alpha, beta = p[names.index("alpha1")], p[names.index("beta1")]
        assert np.hypot(alpha, beta) == pytest.approx(eps, rel=1e-4)
        d_dh = dh.from_screw(chain)[[dh.parameter_names("RRR").index(f"d{i}") for i in (1, 2)]]
        assert np.max(np.abs(d_dh)) * eps >= 0.5  # |d| ~ 1/eps: not proportional


def test_complex_step_matches_finite_difference(random_cases):
    random_cases.assert_complex_step_matches_fd(MODEL, S_RPR, seed=5)


#: Analytic against complex-step Jacobian: both exact, so only rounding of O(1) products
#: (~1e-15 measured) separates them; a wrong twist is off by O(1).
JACOBIAN_TOL = 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_analytic_jacobian_equals_complex_step(seed, reference):
    rng = np.random.default_rng(seed)
    kinds = "".join(rng.choice(["R", "P"], size=5, p=[0.7, 0.3]))
    structure = MODEL.make_structure(kinds, {1: "beta", 3: "beta"})
    p = rng.uniform(-1, 1, MODEL.parameter_count(structure))
    q = rng.uniform(-np.pi, np.pi, (7, 5))
    analytic = MODEL.pose_jacobian(p, q, structure)
    assert analytic is not None
    assert np.max(np.abs(analytic - reference.complex_step_pose_jacobian(MODEL, p, q, structure))) \
        <= JACOBIAN_TOL
