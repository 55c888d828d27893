"""Tests of the ``dh5`` convention (five-parameter DH links, plugins/dh5.py)."""

import numpy as np
import pytest
from kinmodels.plugins.dh import DH
from kinmodels.plugins.dh5 import DH5
from kinmodels.plugins.hayati import Hayati

from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.sampling import random_chain
from kinmodels.kinematics.screw import pose_from_vector, rot_z

MODEL = DH5()

#: Worked example and reductions: a handful of O(1) matrix products, ulps only.
EXACT_TOL = 1e-13


def test_five_parameters_per_link_whatever_the_geometry(random_cases):
    """No geometry-dependent structure: every case's chain keeps its plain structure."""
    for case in random_cases.CASES:
        _, chain = random_cases.chain(*case, stride=5000)
        assert MODEL.structure_for(chain) == chain.structure, case
        assert MODEL.parameter_count(chain.structure) == 5 * chain.n + 12


def test_parameter_layout():
    params = MODEL.parameters("PR")
    assert [(p.name, p.unit, p.role) for p in params[6:11]] == [
        ("theta1", "rad", "link"), ("d1", "m", "offset"), ("a1", "m", "link"),
        ("alpha1", "rad", "link"), ("beta1", "rad", "link")]
    assert params[11].name == "theta2" and params[11].role == "offset"


def test_extraction_uses_beta_only_between_nearly_parallel_axes():
    # nearly parallel pair: d = 0 and the Hayati values; elsewhere beta = 0 and the DH values
    rng = np.random.default_rng(11)
    chain = random_chain(rng, "RRRR", relation="near_parallel", pair=1)
    p = MODEL.from_screw(chain)
    names = MODEL.parameter_names("RRRR")
    ph = Hayati().from_screw(chain)
    hnames = Hayati().parameter_names(Hayati().structure_for(chain))
    assert Hayati().structure_for(chain).choices[1] == "beta"
    assert p[names.index("d2")] == 0.0 and p[names.index("beta2")] != 0.0
    for name in ("theta2", "a2", "alpha2", "beta2"):
        assert p[names.index(name)] == pytest.approx(ph[hnames.index(name)], abs=1e-12)
    for i in range(1, 5):
        if Hayati().structure_for(chain).choices[i - 1] == "dh":
            assert p[names.index(f"beta{i}")] == 0.0


def test_worked_example_planar_two_link():
    """2R planar arm with parallel axes (l1, l2): the textbook closed form, with the beta link
    the extraction of such an arm uses (d1 = 0, beta1 = 0)."""
    l1, l2 = 0.7, 0.4
    chain = Chain.from_arrays("RR", [[0, 0, 1], [0, 0, 1]], [[0, 0, 0], [l1, 0, 0]],
                              pose_from_vector([l1 + l2, 0, 0, 0, 0, 0]))
    p = MODEL.from_screw(chain)
    names = MODEL.parameter_names("RR")
    assert p[names.index("a1")] == pytest.approx(l1, abs=EXACT_TOL)
    assert p[names.index("tool_x")] == pytest.approx(l2, abs=EXACT_TOL)
    assert np.max(np.abs(np.delete(p, [names.index("a1"), names.index("tool_x")]))) <= EXACT_TOL
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (10, 2))
    t = MODEL.forward(p, q, "RR")
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    expected = np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12),
                         np.zeros_like(q1)], axis=1)
    assert np.max(np.abs(t[:, :3, 3] - expected)) <= EXACT_TOL
    assert np.max(np.abs(t[:, :3, :3] - rot_z(q12)[:, :3, :3])) <= EXACT_TOL


def test_worked_example_tilted_second_axis():
    """beta1 tilts axis 2 about y: the tool l2 along frame 2's x is at
    Rz(q1) (l1 + l2 cos(beta) cos(q2), l2 sin(q2), d1 - l2 sin(beta) cos(q2))."""
    l1, l2, beta, d1 = 0.7, 0.4, 0.05, 0.2
    names = MODEL.parameter_names("RR")
    p = np.zeros(len(names))
    p[names.index("a1")], p[names.index("beta1")] = l1, beta
    p[names.index("d1")], p[names.index("a2")] = d1, l2
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, (10, 2))
    t = MODEL.forward(p, q, "RR")
    local = np.stack([l1 + l2 * np.cos(beta) * np.cos(q[:, 1]), l2 * np.sin(q[:, 1]),
                      d1 - l2 * np.sin(beta) * np.cos(q[:, 1])], axis=1)
    expected = np.einsum("nij,nj->ni", rot_z(q[:, 0])[:, :3, :3], local)
    assert np.max(np.abs(t[:, :3, 3] - expected)) <= EXACT_TOL


@pytest.mark.parametrize("seed", range(6))
def test_reduces_to_dh_and_hayati(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    structure = "".join(rng.choice(["R", "R", "P"], size=n))
    names = MODEL.parameter_names(structure)
    p = rng.uniform(-1, 1, len(names))
    q = rng.uniform(-np.pi, np.pi, (6, n))
    isbeta = np.array([name.startswith("beta") for name in names])
    pz = p.copy()
    pz[isbeta] = 0.0
    # beta = 0 on every link: exactly DH
    assert np.max(np.abs(MODEL.forward(pz, q, structure)
                         - DH().forward(pz[~isbeta], q, structure))) <= EXACT_TOL
    # d = 0 on a link: that link is Hayati's beta link
    if n > 1:
        marked = Hayati().make_structure(structure, {1: "beta"})
        hnames = Hayati().parameter_names(marked)
        pd = p.copy()
        pd[names.index("d1")] = 0.0
        pd[[names.index(f"beta{i}") for i in range(2, n + 1)]] = 0.0
        ph = np.array([pd[names.index(name)] for name in hnames])
        assert np.max(np.abs(MODEL.forward(pd, q, structure)
                             - Hayati().forward(ph, q, marked))) <= EXACT_TOL


def test_proportionality_like_hayati():
    """For nearly parallel axes misaligned by eps, dh5's parameters stay O(L) and move by O(eps)
    (Hayati's rule on that link), while DH's d grows like 1/eps."""
    def chain(eps):
        return Chain.from_arrays("RRR", [[0, 0, 1], [np.sin(eps), 0, np.cos(eps)], [1, 0, 0]],
                                 [[0, 0, 0], [1, 0.3, 0], [1.5, 0, 0.5]],
                                 pose_from_vector([2, 0, 0.5, 0, 0.3, 0]))
    p0 = MODEL.from_screw(chain(0.0))
    for eps in (1e-3, 1e-5):
        p = MODEL.from_screw(chain(eps))
        assert np.max(np.abs(p - p0)) <= 2 * eps
        d = DH().from_screw(chain(eps))[DH().parameter_names("RRR").index("d1")]
        assert abs(d) * eps >= 0.5
