"""Higher-pair joint-error models (plugins/higher_pair.py): the correction families as written,
the correction motion dS(q) J(q), the Pinocchio reference, bad input, dependence, and the
documented identification example (names and the harness's interface:
test_higher_pair_names.py)."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from kinmodels.plugins._corrections import MAX_BREAKPOINTS, MAX_DEGREE, MAX_ORDER
from kinmodels.plugins.higher_pair import CorrectedModel, JointCorrection
from kinmodels.plugins.mdh import MDH

from kinmodels.calibration.dependence import dependent_corrections
from kinmodels.calibration.identification import identification_jacobian, numerical_rank
from kinmodels.errors import CorrectionError, ParameterError
from kinmodels.kinematics.sampling import random_chain
from kinmodels.kinematics.screw import exp_twist, hat, rot_z, trans_z

EXAMPLE = (Path(__file__).resolve().parents[2] / "docs" / "examples"
           / "higher_pair_identification.py")
SERIAL_BASES = ("dh", "mdh", "hayati", "hsu_everett", "dh5", "stone", "sheth_uicker", "cpc")


#: The example's two facts: the higher-pair model's held-out RMS (per axis) falls to the noise
#: level, the best lower-pair fit's does not (the systematic error of the bent bar and the
#: eccentric gear remains). Measured (seeds 0-7, 60/40 poses): 8-11 um against 64-74 um.
CORRECTED_MAX_NOISE_RATIO = 2.0
LOWER_PAIR_MIN_NOISE_RATIO = 5.0
#: The Pinocchio reference and the model agree to round-off (measured ~1e-15 L).
REFERENCE_TOL = 1e-12


@pytest.fixture
def reg(registry):
    """The session's registry of the installed plugins (tests/conftest.py)."""
    return registry


def _one_joint(kind, corr, base=None):
    """A one-joint model with base and tool at identity (mdh: base, alpha0, a0, theta1, d1,
    tool), so that forward = dS(q) J(q)."""
    return CorrectedModel(base or MDH(), {1: corr})


def _zero_base(model, structure):
    nb = model.base_parameter_count(structure)
    return np.zeros(model.parameter_count(structure)), nb


def _random_case(reg, name, structure, seed):
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, structure)
    model = reg.model(name)
    s = model.structure_for(chain)
    p = model.from_screw(chain)
    nb = model.base_parameter_count(s)
    p[nb:] = rng.normal(0, 0.02, p.size - nb)
    kinds = model.joint_kinds(s)
    q = rng.uniform(-np.pi, np.pi, (12, len(kinds)))
    return model, chain, s, p, q


# ----------------------------------------------------------------------------- families
def test_polynomial_evaluates_as_eq_11():
    # dx = K1 s^2 + K2 s + K3 on a prismatic joint: coefficients c0 = K3, c1 = K2, c2 = K1
    model = _one_joint("P", JointCorrection("polynomial", terms="dx", degree=2))
    p, nb = _zero_base(model, "P")
    assert model.parameter_names("P")[nb:] == ("j1_dx_c0", "j1_dx_c1", "j1_dx_c2")
    p[nb:] = [3.0, 2.0, 0.5]
    s = np.array([[0.0], [0.4], [-1.5]])
    tw = model.correction_twists(p, s, "P")
    np.testing.assert_allclose(tw[:, 0, 0], [3.0, 0.5 * 0.16 + 0.8 + 3.0, 0.5 * 2.25 - 3.0 + 3.0],
                               rtol=0, atol=1e-15)
    assert np.all(tw[:, 0, 1:] == 0)


def test_harmonic_evaluates_as_written():
    model = _one_joint("R", JointCorrection("harmonic", terms=("rz", "dy"), order=2))
    p, nb = _zero_base(model, "R")
    names = model.parameter_names("R")[nb:]
    assert names[:5] == ("j1_dy_c0", "j1_dy_cos1", "j1_dy_sin1", "j1_dy_cos2", "j1_dy_sin2")
    assert names[5:] == ("j1_rz_c0", "j1_rz_cos1", "j1_rz_sin1", "j1_rz_cos2", "j1_rz_sin2")
    c = [0.1, 0.2, -0.3, 0.05, 0.07]
    p[nb + 5:] = c
    q = np.array([0.0, 1.0, -2.5])
    expected = (c[0] + c[1] * np.cos(q) + c[2] * np.sin(q) + c[3] * np.cos(2 * q)
                + c[4] * np.sin(2 * q))
    tw = model.correction_twists(p, q[:, None], "R")
    np.testing.assert_allclose(tw[:, 0, 5], expected, rtol=0, atol=1e-15)
    assert np.all(tw[:, 0, :5] == 0)


def test_harmonic_on_a_prismatic_joint_has_the_range_as_period():
    model = _one_joint("P", JointCorrection("harmonic", terms="dx", order=1,
                                            joint_range=(0.0, 0.5)))
    p, nb = _zero_base(model, "P")
    p[nb:] = [0.0, 1.0, 2.0]
    s = np.array([[0.1], [0.35]])
    t = 2 * np.pi * s[:, 0] / 0.5
    np.testing.assert_allclose(model.correction_twists(p, s, "P")[:, 0, 0],
                               np.cos(t) + 2 * np.sin(t), atol=1e-15)


def test_piecewise_evaluates_per_piece_and_jumps_at_a_breakpoint():
    corr = JointCorrection("piecewise", terms="ry", degree=1, breakpoints=(0.0, 1.0))
    model = _one_joint("R", corr)
    p, nb = _zero_base(model, "R")
    assert model.parameter_names("R")[nb:] == ("j1_ry_p0_c0", "j1_ry_p0_c1", "j1_ry_p1_c0",
                                               "j1_ry_p1_c1", "j1_ry_p2_c0", "j1_ry_p2_c1")
    p[nb:] = [1.0, 0.5, -2.0, 3.0, 4.0, -1.0]
    q = np.array([-np.pi, -0.5, -1e-12, 0.0, 0.25, 1.0, 2.0])
    # piece p about its left end a_p: a_0 = -pi (the joint range), a_1 = 0, a_2 = 1
    expected = [1.0, 1.0 + 0.5 * (np.pi - 0.5), 1.0 + 0.5 * (np.pi - 1e-12), -2.0,
                -2.0 + 0.75, 4.0, 4.0 - 1.0]
    tw = model.correction_twists(p, q[:, None], "R")[:, 0, 4]
    np.testing.assert_allclose(tw, expected, atol=1e-14)
    jump = tw[3] - tw[2]  # at the breakpoint 0 the right piece holds: a discontinuity
    assert abs(jump - (-2.0 - (1.0 + 0.5 * np.pi))) < 1e-9
    # the example's "two bars not joined evenly": the pose jumps too
    poses = model.forward(p, np.array([[-1e-12], [0.0]]), "R")
    assert np.max(np.abs(poses[1] - poses[0])) > 0.1


def test_constant_and_coefficient_indices():
    model = CorrectedModel(MDH(), {2: JointCorrection("polynomial", terms=("dx", "rz"), degree=1),
                                   3: JointCorrection("piecewise", terms="dz", degree=1,
                                                      breakpoints=(0.5,))})
    s = "RPR"
    names = model.parameter_names(s)
    nb = model.base_parameter_count(s)
    assert nb == MDH().parameter_count(s) and names[:nb] == MDH().parameter_names(s)
    assert [names[i] for i in model.coefficient_indices(s)] == [
        "j2_dx_c0", "j2_dx_c1", "j2_rz_c0", "j2_rz_c1",
        "j3_dz_p0_c0", "j3_dz_p0_c1", "j3_dz_p1_c0", "j3_dz_p1_c1"]
    assert [names[i] for i in model.constant_term_indices(s)] == [
        "j2_dx_c0", "j2_rz_c0", "j3_dz_p0_c0", "j3_dz_p1_c0"]
    info = model.parameter_info(s)[nb:]
    assert {p.role for p in info} == {"correction"}
    assert [p.joint for p in info] == [2] * 4 + [3] * 4
    assert [p.unit for p in info] == ["m", "m", "rad", "rad", "m", "m", "m", "m"]
    assert model.corrected_joints(s) == [2, 3]


# ----------------------------------------------------------------------------- the motion
def test_correction_is_the_exponential_on_the_left_of_the_joint_motion():
    corr = JointCorrection("polynomial", degree=1)
    model = _one_joint("R", corr)
    p, nb = _zero_base(model, "R")
    rng = np.random.default_rng(3)
    p[nb:] = rng.normal(0, 0.1, p.size - nb)
    q = rng.uniform(-3, 3, (5, 1))
    xi = np.stack([p[nb + 2 * t] + p[nb + 2 * t + 1] * q[:, 0] for t in range(6)], axis=-1)
    expected = exp_twist(xi, np.ones(5)) @ rot_z(q[:, 0])
    np.testing.assert_allclose(model.forward(p, q, "R"), expected, atol=1e-15)
    # to first order dS is I + [xi] (the seed's eq. 10, corrected): error O(|xi|^2)
    small = 1e-6 * xi[0]
    ds = exp_twist(small, np.array(1.0))
    twist_matrix = np.zeros((4, 4))
    twist_matrix[:3, :3], twist_matrix[:3, 3] = hat(small[3:]), small[:3]
    assert np.max(np.abs(ds - np.eye(4) - twist_matrix)) < 1e-12


def test_constant_rz_and_dz_are_the_joint_offset_and_slide():
    model = _one_joint("R", JointCorrection("polynomial", terms=("dz", "rz"), degree=0))
    p, nb = _zero_base(model, "R")
    p[nb:] = [0.3, 0.2]
    q = np.array([[0.5], [-1.0]])
    np.testing.assert_allclose(model.forward(p, q, "R"), trans_z(0.3) @ rot_z(q[:, 0] + 0.2),
                               atol=1e-15)


@pytest.mark.parametrize("name", ["mdh+poly2", "mdh+harmonic1", "dh+poly2"]
                         + [f"{b}+piecewise:1:-0.5,0.5" for b in SERIAL_BASES])
def test_zero_coefficients_give_exactly_the_base(reg, name):
    model, chain, s, p, q = _random_case(reg, name, "RPRRPR", 11)
    nb = model.base_parameter_count(s)
    p[nb:] = 0
    assert np.array_equal(model.forward(p, q, s), model.base.forward(p[:nb], q, s))
    assert np.array_equal(model.from_screw(chain), np.concatenate([p[:nb], np.zeros(p.size - nb)]))
    ours, theirs = model.to_screw(p, s), model.base.to_screw(p[:nb], s)
    assert np.array_equal(ours.tool, theirs.tool) and ours.structure == theirs.structure


@pytest.mark.parametrize("base", SERIAL_BASES)
@pytest.mark.parametrize("family", ["poly:2", "harmonic:2", "piecewise:2:-0.6,0.2"])
def test_pinocchio_reference_equals_forward(reg, reference, base, family):
    model, chain, s, p, q = _random_case(reg, f"{base}+{family}", "RRPRPR", 5)
    length = chain.characteristic_length()
    ours = model.forward(p, q, s)
    ref = reference.corrected_forward_reference(model, p, q, s)
    assert np.max(np.abs(ours[:, :3, 3] - ref[:, :3, 3])) <= REFERENCE_TOL * length
    assert np.max(np.abs(ours[:, :3, :3] - ref[:, :3, :3])) <= REFERENCE_TOL
    # and the corrections matter: the base alone is far off
    nb = model.base_parameter_count(s)
    assert np.max(np.abs(model.base.forward(p[:nb], q, s) - ref)) > 1e-3


def test_reference_on_a_catalogue_robot(reg, reference):
    chain = reg.robot("ur5").chain()
    model = reg.model("hayati+harmonic:1")  # UR5's parallel axes: a model-specific structure
    s = model.structure_for(chain)
    assert s != chain.structure
    p = model.from_screw(chain)
    rng = np.random.default_rng(1)
    p[model.coefficient_indices(s)] = rng.normal(0, 1e-3, len(model.coefficient_indices(s)))
    q = rng.uniform(-np.pi, np.pi, (8, 6))
    expected = reference.corrected_forward_reference(model, p, q, s)
    err = np.max(np.abs(model.forward(p, q, s) - expected))
    assert err <= REFERENCE_TOL


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs,match", [
    (dict(family="polynomial", degree=-1), "degree must be from 0 to"),
    (dict(family="polynomial", degree=MAX_DEGREE + 1), f"degree must be from 0 to {MAX_DEGREE}"),
    (dict(family="harmonic", order=0), "order 0 is a constant"),
    (dict(family="harmonic", order=MAX_ORDER + 1), f"order must be from 1 to {MAX_ORDER}"),
    (dict(family="piecewise", breakpoints=tuple(np.linspace(-1, 1, MAX_BREAKPOINTS + 1))),
     f"at most {MAX_BREAKPOINTS}"),
    (dict(family="polynomial", degree=1.5), "degree must be an integer"),
    (dict(family="harmonic", order=-2), "order must be from 1 to"),
    (dict(family="harmonic", degree=2), "takes an order, not a degree"),
    (dict(family="polynomial", order=2), "takes a degree, not an order"),
    (dict(family="piecewise", breakpoints=(0.5, 0.2)), "not strictly increasing"),
    (dict(family="piecewise", breakpoints=(0.2, 0.2)), "not strictly increasing"),
    (dict(family="piecewise", breakpoints=(0.2, np.nan)), "must be finite"),
    (dict(family="piecewise", breakpoints=(np.inf,)), "must be finite"),
    (dict(family="piecewise", breakpoints=()), "at least one breakpoint"),
    (dict(family="piecewise", breakpoints=(0.7,), joint_range=(0.0, 0.5)),
     "outside the joint range"),
    (dict(family="polynomial", joint_range=(1.0, -1.0)), "low end must be below"),
    (dict(family="polynomial", breakpoints=(0.1,)), "breakpoints apply to piecewise"),
    (dict(family="harmonic", period=0.0), "period must be > 0"),
    (dict(family="polynomial", terms=("dx", "tz")), "unknown term 'tz'"),
    (dict(family="polynomial", terms=("dx", "dx")), "repeated term"),
    (dict(family="polynomial", terms=()), "no terms"),
    (dict(family="spline"), "unknown correction family 'spline'"),
])
def test_bad_corrections_raise_typed_errors(kwargs, match):
    with pytest.raises(CorrectionError, match=match):
        JointCorrection(**kwargs)
    assert issubclass(CorrectionError, ParameterError)


def test_structure_dependent_errors_surface_in_parameters_and_forward():
    # a breakpoint inside the revolute default range (-pi, pi) but outside the prismatic one
    model = CorrectedModel(MDH(), {"*": JointCorrection("piecewise", breakpoints=(2.0,))})
    assert model.parameter_count("RR") > 0
    with pytest.raises(CorrectionError, match=r"joint 2 \(P\).*outside the joint range"):
        model.parameter_count("RP")
    beyond = CorrectedModel(MDH(), {4: JointCorrection("polynomial")})
    with pytest.raises(CorrectionError, match="joint 4, but structure 'RPR' has 3 joints"):
        beyond.parameters("RPR")
    with pytest.raises(CorrectionError, match="joint 4"):
        beyond.forward(np.zeros(24), np.zeros(3), "RPR")
    assert beyond.parameter_count("RPRR") == MDH().parameter_count("RPRR") + 18


def test_bad_models_raise(reg):
    for name in ("poe", "mooring"):
        with pytest.raises(CorrectionError, match="no link frames"):
            CorrectedModel(reg.model(name).convention, {"*": JointCorrection("polynomial")})
    with pytest.raises(CorrectionError, match="no link frames"):
        CorrectedModel(reg.model("mdh+poly2").convention, {"*": JointCorrection("polynomial")})
    with pytest.raises(CorrectionError, match="numbered from 1"):
        CorrectedModel(MDH(), {0: JointCorrection("polynomial")})
    with pytest.raises(CorrectionError, match="a joint number"):
        CorrectedModel(MDH(), {"X": JointCorrection("polynomial")})
    with pytest.raises(CorrectionError, match="is a JointCorrection"):
        CorrectedModel(MDH(), {1: "poly"})
    with pytest.raises(CorrectionError, match="non-empty mapping"):
        CorrectedModel(MDH(), {})


# ----------------------------------------------------------------------------- dependence
def test_dependent_corrections_names_the_constant_terms_and_the_axis_tilt():
    model = CorrectedModel(MDH(), {1: JointCorrection("harmonic", order=1),
                                   2: JointCorrection("polynomial", degree=2)})
    s = "RPR"
    ex = _load_example()
    params = np.concatenate([MDH().from_screw(ex.nominal_chain()),
                             np.zeros(len(model.coefficient_indices(s)))])
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (40, 3))
    dep = dependent_corrections(model, params, s, q, 0.5)
    k = model.parameter_count(s)
    assert dep["parameters"] == k and dep["deficiency"] == k - dep["rank"] > 0
    assert len(dep["dependent"]) == dep["deficiency"]
    names = model.parameter_names(s)
    constants = {names[i] for i in model.constant_term_indices(s)}
    rec = dep["recommended"]
    assert constants <= set(rec["fix_coefficients"])  # the constant terms are fixed first
    # a prismatic joint's linear lateral terms tilt its axis; the first harmonics that turn
    # with the revolute joint are the next link's constant transform
    assert set(rec["fix_coefficients"]) - constants == {
        "j2_dx_c1", "j2_dy_c1", "j1_dy_cos1", "j1_dy_sin1", "j1_ry_cos1", "j1_ry_sin1"}
    assert "rank" in dep["summary"]
    jac = identification_jacobian(model, params, q, s, length=0.5)
    for option in (rec, dep["alternative"]):
        free = np.array(option["free"])
        assert option["rank"] == free.sum() == dep["rank"]
        assert numerical_rank(jac[:, free])[0] == free.sum()
    # the alternative keeps the coefficients and fixes base (nominal axis) parameters instead
    assert len(dep["alternative"]["fix_base"]) > len(rec["fix_base"])
    with pytest.raises(CorrectionError):
        dependent_corrections(MDH(), params[:24], s, q, 0.5)


# ----------------------------------------------------------------------------- the example
def _load_example():
    spec = importlib.util.spec_from_file_location("higher_pair_identification", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_identifies_the_higher_pairs():
    figures = _load_example().run_example(seed=1, train=40, test=30)
    noise = figures["noise_position_m"]
    assert figures["higher_pair_rms_position_m"] < CORRECTED_MAX_NOISE_RATIO * noise
    assert figures["lower_pair_rms_position_m"] > LOWER_PAIR_MIN_NOISE_RATIO * noise
    assert (figures["higher_pair_rms_rotation_rad"]
            < CORRECTED_MAX_NOISE_RATIO * figures["noise_rotation_rad"])
    # against the noise-free truth the identified higher-pair model is better than the noise
    assert figures["higher_pair_rms_position_vs_truth_m"] < noise


def test_example_plot(tmp_path):
    out = tmp_path / "hp.png"
    _load_example().run_example(seed=0, train=30, test=10, plot_path=out)
    assert out.stat().st_size > 10_000


# ----------------------------------------------------------------------------- bases
def test_cpc_carries_corrections(reg, reference):
    """CPC is a serial-link model: corrections on it, with a reversed link frame, agree with
    the Pinocchio reference."""
    chain = reg.robot("ur5").chain()
    model = reg.model("cpc+poly:1")
    s = model.structure_for(chain)
    rng = np.random.default_rng(4)
    p = model.from_screw(chain)
    p[model.coefficient_indices(s)] = rng.normal(0, 1e-3, len(model.coefficient_indices(s)))
    q = rng.uniform(-np.pi, np.pi, (6, 6))
    expected = reference.corrected_forward_reference(model, p, q, s)
    err = np.max(np.abs(model.forward(p, q, s) - expected))
    assert err <= REFERENCE_TOL
