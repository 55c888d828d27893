"""Completeness facts measured by ``conformance/completeness.py`` (rank of the identification
Jacobian against the seed's ``C = 4R + 2P + 6``, ``4R + 2P + 3`` for position only) for the
built-in models, and the harness's verdicts on two deliberately faulty fixture models
(``tests/fixtures/conformance_models.py``).

Measured (these tests hold the record):

* Every built-in model reaches ``C`` at generic geometries and at mixed R/P structures;
  ``poe`` exceeds it by ``2R + 4P`` (a joint scale and a pitch per revolute twist; a scale and a
  three-component rotation per prismatic twist): 42 of 48 parameters for 6R.
* At *exactly* parallel consecutive axes (PUMA 560 joints 2-3; UR5 2-3-4) ``dh``, ``mdh``,
  ``hsu_everett`` and ``stone`` lose one rank per parallel pair: their link transforms have no
  rotation that tilts axis ``i + 1`` within the plane of the two axes (DH needs ``d -> inf`` for
  it; Hayati's ``beta`` is that rotation). A 1e-3 rad misalignment restores the rank.
* Hsu-Everett's extra ``b_i`` are not independent: the column of ``b_i`` *equals* that of
  ``d_{i+1}`` (``Tz(b_i)`` commutes with the next joint's motion) and ``b_n`` is a tool
  translation; rank 30 of 42 for 6R, as DH's 30 of 36.
"""

from __future__ import annotations

import types

import numpy as np
import pytest
from kinmodels.conformance import completeness as comp
from kinmodels.conformance.completeness import check_completeness, rank_report

from kinmodels.calibration.identification import identification_jacobian, numerical_rank
from kinmodels.kinematics.geometry import PARALLEL_SINE
from kinmodels.kinematics.sampling import displace_chain, random_chain
from kinmodels.kinematics.structure import complete_parameter_count

try:
    from kinmodels.conformance.strategies import Case
except ImportError:  # pragma: no cover - before strategies.py lands
    def Case(chain, family, description, details=None, length=1.0):  # noqa: N802
        return types.SimpleNamespace(chain=chain, family=family, description=description,
                                     details=details or {}, length=length)

#: Parameter counts for 6R, as measured (the record: a change here changes the table).
PARAMS_6R = {"cpc": 43, "dh": 36, "dh5": 42, "hayati": 36, "hsu_everett": 42, "mdh": 36,
             "mooring": 42, "poe": 48, "sheth_uicker": 42, "stone": 42, "whitney": 48}
#: Models that lose one rank per pair of exactly parallel consecutive revolute axes.
PARALLEL_DEFECT = {"dh", "mdh", "hsu_everett", "stone"}
#: Column equality of exactly duplicated parameters: both are complex-step derivatives (exact
#: to round-off, entries O(1) after column scaling), so they agree to ~1e-15; 1e-12 margin.
SAME_COLUMN_TOL = 1e-12


@pytest.fixture
def reg(fixture_registry):
    """The installed plugins and the fixture models (tests/conftest.py)."""
    return fixture_registry


def beyond_pose(name: str, structure: str) -> int:
    """Identifiable directions beyond lower-pair geometry (measured; only poe has any)."""
    if name != "poe":
        return 0
    return 2 * structure.count("R") + 4 * structure.count("P")


def beyond_position(name: str, structure: str) -> int:
    """As :func:`beyond_pose` for a tool point: one fewer when the last joint is prismatic (a
    rotation of its twist about the tool point moves the point not at all; measured)."""
    b = beyond_pose(name, structure)
    return b - 1 if b and structure[-1] == "P" else b


def parallel_pairs(chain) -> int:
    axes = chain.axes
    return sum(float(np.linalg.norm(np.cross(axes[i], axes[i + 1]))) < PARALLEL_SINE
               for i in range(chain.n - 1)
               if chain.structure[i] == chain.structure[i + 1] == "R")


def report(model, chain, seed=0, params=None):
    structure = model.structure_for(chain)
    p = model.from_screw(chain) if params is None else params
    return rank_report(model, p, structure, chain.characteristic_length(),
                       np.random.default_rng(seed))


def _check_counts(rep, name, structure, defect=0):
    assert rep.required_pose == complete_parameter_count(structure)
    assert rep.required_position == complete_parameter_count(structure, measurement="position")
    assert rep.rank_pose == rep.required_pose + beyond_pose(name, structure) - defect
    assert rep.rank_position == rep.required_position + beyond_position(name, structure) - defect
    assert len(rep.redundant) == rep.parameter_count - rep.rank_pose
    assert rep.beyond == beyond_pose(name, structure)
    assert rep.missing == defect


# ----------------------------------------------------------------------------- built-in, 6R
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_6r_generic_rank(reg, lower_pair_name, seed):
    model = reg.model(lower_pair_name)
    chain = random_chain(np.random.default_rng(seed), "RRRRRR")
    rep = report(model, chain, seed)
    assert rep.parameter_count == PARAMS_6R[lower_pair_name]
    poe = lower_pair_name == "poe"
    assert (rep.rank_pose, rep.rank_position) == ((42, 39) if poe else (30, 27))
    _check_counts(rep, lower_pair_name, "RRRRRR")
    assert rep.complete and not rep.minimal  # every built-in carries redundant parameters


@pytest.mark.parametrize("robot", ["puma560", "ur5", "ur10", "kinova", "z1", "panda", "so100"])
def test_catalogue_rank(reg, lower_pair_name, robot):
    """Catalogue robots: C + beyond, minus one per exactly parallel pair for DH-like models."""
    model, chain = reg.model(lower_pair_name), reg.robot(robot).chain()
    n_par = parallel_pairs(chain)
    assert n_par == {"puma560": 1, "ur5": 2, "ur10": 2, "kinova": 1, "z1": 2, "panda": 0,
                     "so100": 2}[robot]
    rep = report(model, chain)
    defect = n_par if lower_pair_name in PARALLEL_DEFECT else 0
    _check_counts(rep, lower_pair_name, chain.structure, defect)
    if chain.structure == "RRRRRR":
        assert rep.parameter_count == PARAMS_6R[lower_pair_name]


@pytest.mark.parametrize("name", sorted(PARALLEL_DEFECT))
def test_parallel_defect_is_the_exact_parallel_singularity(reg, name):
    """Tilting every PUMA axis by ~1e-3 rad (manufacturing errors) restores rank 30."""
    chain = reg.robot("puma560").chain()
    rng = np.random.default_rng(0)
    length = chain.characteristic_length()
    moved = displace_chain(chain, rng.normal(0, 1e-3, (6, 2)),
                           rng.normal(0, 1e-3 * length, (6, 2)), np.zeros(3), np.zeros(3))
    assert parallel_pairs(moved) == 0
    assert report(reg.model(name), chain).rank_pose == 29
    rep = report(reg.model(name), moved)
    assert (rep.rank_pose, rep.rank_position) == (30, 27)


def test_hsu_everett_extra_parameters_are_dependent(reg):
    """The seed's open question: the b_i are not independent. Column of b_i == column of
    d_{i+1}; b_n moves the tool along its own z (a tool translation)."""
    model = reg.model("hsu_everett")
    chain = random_chain(np.random.default_rng(4), "RRPRRR")
    structure = model.structure_for(chain)
    p = model.from_screw(chain)
    q = np.random.default_rng(5).uniform(-np.pi, np.pi, (12, 6))
    jac = identification_jacobian(model, p, q, structure, length=chain.characteristic_length())
    names = list(model.parameter_names(structure))
    for i in range(1, 6):
        b, d = jac[:, names.index(f"b{i}")], jac[:, names.index(f"d{i + 1}")]
        assert np.max(np.abs(b - d)) <= SAME_COLUMN_TOL * max(1.0, np.max(np.abs(d)))
    tool = jac[:, [names.index(f"tool_{c}") for c in "xyz"]]
    b6 = jac[:, names.index("b6")]
    coef, *_ = np.linalg.lstsq(tool, b6, rcond=None)
    assert np.max(np.abs(tool @ coef - b6)) <= SAME_COLUMN_TOL
    rep = report(model, chain)
    assert (rep.parameter_count, rep.rank_pose) == (42, 28)  # 6 b's + DH's 8 surplus
    dh_rep = report(reg.model("dh"), chain)
    assert rep.rank_pose == dh_rep.rank_pose
    assert len(rep.redundant) == len(dh_rep.redundant) + 6


# ----------------------------------------------------------------------------- mixed R/P
@pytest.mark.parametrize("structure", ["RRPRRR", "PPP", "RP", "PRRRP", "RPR", "P"])
def test_mixed_structures_reach_c(reg, lower_pair_name, structure):
    model = reg.model(lower_pair_name)
    chain = random_chain(np.random.default_rng(len(structure)), structure)
    rep = report(model, chain, 3)
    _check_counts(rep, lower_pair_name, structure)
    assert rep.complete


# ----------------------------------------------------------------------------- faulty models
def interior_revolute(structure: str) -> int:
    """Joints whose offset neither the base (joint 1) nor the tool (joint n) absorbs; a
    prismatic joint's offset moves the downstream lines, which their own parameters hold."""
    return structure[1:-1].count("R")


@pytest.mark.parametrize("structure, missing", [("RRRRRR", 4), ("RRPRRR", 3), ("RRR", 1),
                                                ("RRRRRRR", 5), ("PRRP", 2), ("RPR", 0),
                                                ("RP", 0), ("PPP", 0), ("R", 0)])
def test_dh_without_offsets_is_incomplete(reg, structure, missing):
    """Missing = interior revolute joints (n - 2 for nR), not n: the six-parameter base and
    tool absorb the first and last offsets."""
    model = reg.model("dh_no_offsets")
    assert missing == interior_revolute(structure)
    p = np.random.default_rng(1).uniform(-1, 1, model.parameter_count(structure))
    chain = model.to_screw(p, structure)
    rep = report(model, chain, params=p)
    assert rep.parameter_count == 3 * len(structure) + 12
    assert rep.missing == missing
    assert rep.rank_pose == complete_parameter_count(structure) - missing
    assert rep.rank_position == complete_parameter_count(structure, measurement="position") \
        - missing
    assert rep.complete == (missing == 0)
    if missing:
        assert f"incomplete: {missing} independent parameter(s) missing" in rep.summary()


def test_dh_without_offsets_verdicts(reg):
    model = reg.model("dh_no_offsets")
    rng = np.random.default_rng(2)
    # a generic chain needs interior offsets: refused at expression
    chain = random_chain(rng, "RRRRRR")
    m = check_completeness(model, Case(chain, "generic", "random 6R", {},
                                       chain.characteristic_length()), rng)
    assert not m.passed and m.value == np.inf and "cannot express" in m.message
    # a chain of its own: expressed exactly, then failed on rank, by 4
    p = np.r_[rng.uniform(-1, 1, 6), np.tile([0.3, 0.5, 0.7], 6), rng.uniform(-1, 1, 6)]
    chain = model.to_screw(p, "RRRRRR")
    m = check_completeness(model, Case(chain, "generic", "its own 6R", {},
                                       chain.characteristic_length()), rng)
    assert not m.passed and m.value == 4.0 and m.limit == 0.0
    assert m.details["rank"]["missing"] == 4 and m.details["expression_error"] <= comp.EXPRESS_TOL


@pytest.mark.parametrize("structure", ["RRRRRR", "RRRRRRR", "PRRP", "PRRR", "RRPP", "PP", "R",
                                       "P"])
def test_dh_without_offsets_round_trip(reg, structure):
    """Without an interior prismatic joint followed by a revolute one, a chain of the model's
    own comes back: from_screw absorbs joint 1 into the base, pushes interior half turns
    (a < 0) to the next joint and turns the tool by the last joint's offset."""
    from kinmodels.kinematics.chain import forward_kinematics, same_robot

    model = reg.model("dh_no_offsets")
    rng = np.random.default_rng(3)
    for _ in range(5):
        p = rng.uniform(-1, 1, model.parameter_count(structure))  # a's of both signs
        chain = model.to_screw(p, structure)
        p2 = model.from_screw(chain)
        assert same_robot(model.to_screw(p2, structure), chain, comp.SAME_TOL)
        q = rng.uniform(-np.pi, np.pi, (5, len(structure)))
        assert np.max(np.abs(model.forward(p2, q, structure)
                             - forward_kinematics(chain, q))) <= comp.EXPRESS_TOL


def test_dh_without_offsets_refuses_interior_prismatic_offsets(reg):
    """The documented (conservative) rule: DH's placement of an interior prismatic line needs
    an offset, which is refused, naming the joint."""
    from kinmodels.errors import ExtractionError

    model = reg.model("dh_no_offsets")
    p = np.random.default_rng(4).uniform(-1, 1, model.parameter_count("RPR"))
    with pytest.raises(ExtractionError, match=r"joint 2 \(prismatic\) needs the offset d2"):
        model.from_screw(model.to_screw(p, "RPR"))


@pytest.mark.parametrize("spec", ["puma560", ("RRRRRR", 0), ("RRPRRR", 1), ("RP", 2)],
                         ids=["puma560", "RRRRRR", "RRPRRR", "RP"])
def test_redundant_mdh_reports_one_more_dependent_parameter(reg, spec):
    red, mdh = reg.model("mdh_redundant"), reg.model("mdh")
    chain = (reg.robot(spec).chain() if isinstance(spec, str)
             else random_chain(np.random.default_rng(spec[1]), spec[0]))
    structure = chain.structure
    rep, base = report(red, chain, 7), report(mdh, chain, 7)
    assert rep.parameter_count == base.parameter_count + 1
    assert (rep.rank_pose, rep.rank_position) == (base.rank_pose, base.rank_position)
    assert len(rep.redundant) == len(base.redundant) + 1
    # which member of a dependent group a pivoted QR names is the pivot order's choice; that
    # one of the tool translations and tool_dz is named is certain (4 columns, span 3)
    assert set(rep.redundant) & {"tool_x", "tool_y", "tool_z", "tool_dz"}
    # the dependence itself: tool_dz's column is a combination of tool_x, tool_y, tool_z
    p = red.from_screw(chain)
    q = np.random.default_rng(8).uniform(-np.pi, np.pi, (10, chain.n))
    jac = identification_jacobian(red, p, q, structure, length=chain.characteristic_length())
    names = list(red.parameter_names(structure))
    tool = jac[:, [names.index(f"tool_{c}") for c in "xyz"]]
    coef, *_ = np.linalg.lstsq(tool, jac[:, -1], rcond=None)
    assert np.max(np.abs(tool @ coef - jac[:, -1])) <= SAME_COLUMN_TOL
    assert np.max(np.abs(jac[:, -1])) > 0.1  # and it does move the tool
    jac_mdh = identification_jacobian(mdh, p[:-1], q, structure,
                                      length=chain.characteristic_length())
    np.testing.assert_allclose(jac[:, :-1], jac_mdh, rtol=0, atol=1e-14)
    assert numerical_rank(jac)[0] == numerical_rank(jac_mdh)[0]


def test_redundant_mdh_is_complete(reg):
    model = reg.model("mdh_redundant")
    rng = np.random.default_rng(9)
    chain = random_chain(rng, "RRRRRR")
    m = check_completeness(model, Case(chain, "generic", "random 6R", {},
                                       chain.characteristic_length()), rng)
    assert m.passed and m.value == 0.0
    assert "7 redundant" in m.message and m.details["rank"]["parameter_count"] == 37


# ----------------------------------------------------------------------------- check_completeness
@pytest.mark.parametrize("structure", ["RRRRRR", "RRPRRR", "PPP", "RP"])
def test_check_completeness_passes_on_generic_cases(reg, lower_pair_name, structure):
    model = reg.model(lower_pair_name)
    rng = np.random.default_rng(10)
    for length in (1.0, 1000.0):  # metres or millimetres: the same verdict
        chain = random_chain(np.random.default_rng(11), structure, length=length)
        case = Case(chain, "generic", f"random {structure}", {"structure": structure}, length)
        m = check_completeness(model, case, rng)
        assert m.passed, m.message
        assert m.value == 0.0 and m.case == case.description
        assert m.details["expression_error"] <= comp.EXPRESS_TOL
        rank = m.details["rank"]
        assert rank["rank_pose"] == complete_parameter_count(structure) \
            + beyond_pose(lower_pair_name, structure)
        assert rank["complete"] and rank["missing"] == 0


def test_check_completeness_at_the_nominal_puma(reg, lower_pair_name):
    """The nominal PUMA 560 (joints 2, 3 exactly parallel): DH-like models are reported one
    parameter short, the others pass."""
    chain = reg.robot("puma560").chain()
    case = Case(chain, "catalogue", "PUMA 560 nominal", {"robot": "puma560"},
                chain.characteristic_length())
    m = check_completeness(reg.model(lower_pair_name), case, np.random.default_rng(12))
    if lower_pair_name in PARALLEL_DEFECT:
        assert not m.passed and m.value == 1.0
        assert "1 independent parameter(s) missing" in m.message
    else:
        assert m.passed and m.value == 0.0


# ----------------------------------------------------------------------------- rank above C
class _InexactJacobianMDH:
    """MDH whose pose Jacobian carries a fixed error of 1e-6 of its columns (as a wrong
    derivative would): deterministic, so a few-ulp move of the parameters does not show it
    as round-off, and its directions count."""

    ERROR = 1e-6

    def __new__(cls, reg):
        base = type(reg.model("mdh").convention)

        class Inexact(base):
            name = "mdh_inexact"

            def pose_jacobian(self, params, q, structure):
                exact = np.asarray(super().pose_jacobian(params, q, structure))
                error = np.random.default_rng(0).standard_normal(exact.shape)
                scale = np.linalg.norm(exact, axis=(0, 1))
                return exact + cls.ERROR * error * scale / np.sqrt(exact.shape[0] * 6)

        return Inexact()


def test_a_lower_pair_rank_above_c_is_a_numerical_failure(reg):
    """A lower-pair model (every nearby parameter vector is a chain its to_screw takes) whose
    count exceeds C fails as a numerical failure, not as directions beyond lower pairs."""
    model = _InexactJacobianMDH(reg)
    chain = random_chain(np.random.default_rng(3), "RRRRRR")
    case = Case(chain, "generic", "random 6R", {}, chain.characteristic_length())
    m = check_completeness(model, case, np.random.default_rng(0))
    rank = m.details["rank"]
    assert rank["rank_pose"] > rank["required_pose"] == 30
    assert not m.passed and m.message.startswith("numerical failure")
    assert "exceeds the 30 (27) a model of lower-pair chains can have" in m.message
    # POE's count above C is its twists' pitches and scales: reported, not a failure
    poe = rank_report(reg.model("poe"), reg.model("poe").from_screw(chain), "RRRRRR",
                      chain.characteristic_length(), np.random.default_rng(0))
    assert poe.rank_pose == 42 and not poe.numerical_failure
