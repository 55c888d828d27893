"""The exact pose Jacobian of higher-pair models (plugins/higher_pair.py ``pose_jacobian``)
against complex step, for every correction family on the bases with exact link derivatives,
and its fallbacks (complex step, checked) when a subclass changes what it differentiates."""

import numpy as np
import pytest
from kinmodels.plugins.higher_pair import CorrectedModel, JointCorrection
from kinmodels.plugins.mdh import MDH

from kinmodels.calibration.identification import (
    ZERO_COLUMN_RTOL,
    identification_jacobian,
    length_scales,
)
from kinmodels.kinematics.sampling import random_chain

#: Analytic against complex step, relative to each column's norm: both are exact to round-off
#: (~1e-16 per operation on columns of O(1) in L and rad, a few hundred operations).
ANALYTIC_RTOL = 1e-12
#: Complex step against central differences (step 1e-3 relative, fourth order: ~1e-12
#: truncation and round-off), relative to max(1, max |J|); a wrong derivative misses by O(1).
CENTRAL_RTOL = 1e-7
BASES = ("dh", "mdh", "hayati", "cpc")
#: Every built-in lower-pair SerialLinkModel a correction may sit on.
SERIAL_BASES = BASES + ("hsu_everett", "dh5", "stone", "sheth_uicker")
#: Breakpoints in rad for revolute and in L for prismatic joints (within both default ranges).
BREAKPOINTS = (-0.5, 0.4)
FAMILIES = {
    "polynomial": JointCorrection("polynomial", degree=2),
    "harmonic": JointCorrection("harmonic", order=2),
    "piecewise": JointCorrection("piecewise", degree=1, breakpoints=BREAKPOINTS),
}


@pytest.fixture
def reg(registry):
    """The session's registry of the installed plugins (tests/conftest.py)."""
    return registry


def _readings(rng, kinds, length, count=6):
    """Random readings plus readings on every breakpoint and just below it (either side of a
    piecewise correction's jump)."""
    q = rng.uniform(-np.pi, np.pi, (count, len(kinds)))
    prismatic = [i for i, k in enumerate(kinds) if k == "P"]
    q[:, prismatic] *= length / np.pi
    for b in BREAKPOINTS:
        q = np.concatenate([q, np.full((1, len(kinds)), b), np.full((1, len(kinds)), b - 1e-9)])
    return q


def assert_exact_jacobian(model, params, q, structure, length):
    """The model's Jacobian is the analytic one and equals complex step within ANALYTIC_RTOL
    of each column's norm."""
    # the method "auto" chooses, and the Jacobian it computes with that method
    an, choice = identification_jacobian(model, params, q, structure, length=length,
                                         return_method=True)
    assert choice.method == "analytic", choice
    cs = identification_jacobian(model, params, q, structure, length=length,
                                 method="complex-step")
    norms = np.linalg.norm(cs, axis=0)
    floor = ZERO_COLUMN_RTOL * np.max(norms)  # columns below it are zero to round-off
    err = np.linalg.norm(an - cs, axis=0) / np.maximum(norms, floor)
    assert np.max(err) <= ANALYTIC_RTOL, model.parameter_names(structure)[int(np.argmax(err))]


def _case(model, structure, seed, length=0.8):
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, structure, length=length)
    s = model.structure_for(chain)
    p = model.from_screw(chain)
    # away from the extraction's special values, coefficients large enough to matter
    p = p + 1e-2 * rng.standard_normal(p.size) * length_scales(model, s, length)
    return s, p, _readings(rng, structure, length), chain.characteristic_length()


@pytest.mark.parametrize("family", sorted(FAMILIES))
@pytest.mark.parametrize("base", BASES)
def test_exact_jacobian_equals_complex_step(reg, base, family):
    model = CorrectedModel(reg.model(base).convention, {"*": FAMILIES[family]})
    s, p, q, length = _case(model, "RPRP", 3)
    assert_exact_jacobian(model, p, q, s, length)


@pytest.mark.parametrize("base", SERIAL_BASES)
def test_exact_jacobian_with_some_terms_on_some_joints(reg, base):
    # joint 3 uncorrected; joints 1 and 2 free different terms and families
    model = CorrectedModel(reg.model(base).convention, {
        1: JointCorrection("harmonic", terms=("dy", "rx", "rz"), order=1),
        2: JointCorrection("piecewise", terms=("dx", "dz"), degree=2, breakpoints=BREAKPOINTS),
        4: JointCorrection("polynomial", terms="ry", degree=3)})
    s, p, q, length = _case(model, "RPRR", 4)
    assert_exact_jacobian(model, p, q, s, length)


@pytest.mark.parametrize("name", ["mdh+poly2", "mdh+harmonic1", "dh+poly2"])
def test_registered_models_have_the_exact_jacobian(reg, name):
    model = reg.model(name)
    chain = reg.robot("ur5").chain()
    rng = np.random.default_rng(5)
    s = model.structure_for(chain)
    p = model.from_screw(chain)
    coeffs = model.coefficient_indices(s)
    p[coeffs] = rng.normal(0, 1e-2, coeffs.size)
    length = chain.characteristic_length()
    assert_exact_jacobian(model, p, _readings(rng, chain.structure, length), s, length)


class _ReversedMDH(MDH):
    """MDH whose every joint moves by rot_z(-q) (``joint_signs``): its link derivatives are
    MDH's, written for signs +1, so it offers no exact Jacobian."""

    name = "reversed_mdh"

    def joint_signs(self, structure):
        return -np.ones(len(self.joint_kinds(structure)))


class _ScaledCorrection(CorrectedModel):
    """A subclass changing the forward kinematics (twice the correction): the exact Jacobian
    written for CorrectedModel no longer describes it."""

    def _twists(self, params, q, plan, bases=None):
        return 2 * super()._twists(params, q, plan, bases)


def assert_checked_complex_step(model, s, p, q, length):
    """The model offers no exact Jacobian, the identification falls back to complex step, and
    that equals central differences within CENTRAL_RTOL."""
    assert model.pose_jacobian(p, q, s) is None
    cs, choice = identification_jacobian(model, p, q, s, length=length, return_method=True)
    assert choice.method == "complex-step", choice
    fd = identification_jacobian(model, p, q, s, length=length, method="central")
    assert np.max(np.abs(fd - cs)) <= CENTRAL_RTOL * max(1.0, float(np.max(np.abs(cs))))


def test_a_base_with_joint_signs_moves_its_joints_by_them():
    # zero coefficients are exactly the base, whose joints move by rot_z(s q)
    base = _ReversedMDH()
    model = CorrectedModel(base, {"*": FAMILIES["polynomial"]})
    # MDH's parameters of a chain (the reversed joints' from_screw would not reproduce it)
    s, p, q, length = _case(CorrectedModel(MDH(), {"*": FAMILIES["polynomial"]}), "RRPR", 6)
    nb = model.base_parameter_count(s)
    p[nb:] = 0
    assert np.array_equal(model.forward(p, q, s), base.forward(p[:nb], q, s))
    assert not np.allclose(model.forward(p, q, s), MDH().forward(p[:nb], q, s))
    p[nb:] = 1e-2 * np.random.default_rng(0).standard_normal(p.size - nb)
    assert_checked_complex_step(model, s, p, q, length)


def test_a_subclass_changing_the_product_falls_back_to_complex_step(reg):
    model = _ScaledCorrection(reg.model("mdh").convention, {"*": FAMILIES["harmonic"]})
    s, p, q, length = _case(model, "RPR", 7)
    assert_checked_complex_step(model, s, p, q, length)


def test_complex_step_jacobian_equals_central_differences(reg):
    rng = np.random.default_rng(2)
    chain = random_chain(rng, "RPR")
    model2 = CorrectedModel(MDH(), {2: JointCorrection("polynomial", degree=2),
                                    3: JointCorrection("piecewise", degree=1, breakpoints=(0.3,))})
    q = rng.uniform(-np.pi, np.pi, (12, 3))
    for m in (reg.model("mdh+harmonic:1"), model2):
        s = m.structure_for(chain)
        pm = m.from_screw(chain)
        pm[m.coefficient_indices(s)] = np.random.default_rng(0).normal(
            0, 0.01, len(m.coefficient_indices(s)))
        cs = identification_jacobian(m, pm, q, s, method="complex-step")
        central = identification_jacobian(m, pm, q, s, method="central")
        assert np.max(np.abs(cs - central)) <= CENTRAL_RTOL * max(1.0, np.max(np.abs(cs)))
