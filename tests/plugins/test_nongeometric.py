"""Non-geometric error models (plugins/nongeometric.py): names, the joint-variable formula of
each effect against an independent computation, reduction to the base, the exact Jacobian
against complex step, and the higher-pair harmonic rz term as gear eccentricity."""

from __future__ import annotations

import numpy as np
import pytest
from kinmodels.plugins.higher_pair import CorrectedModel, JointCorrection
from kinmodels.plugins.nongeometric import EFFECTS, MICRO, NonGeometricModel

from kinmodels.calibration.identification import identification_jacobian
from kinmodels.errors import ParameterError, ReadingInputError
from kinmodels.kinematics.chain import forward_kinematics
from kinmodels.kinematics.sampling import random_chain
from kinmodels.model.bound import bind_inputs
from kinmodels.model.inputs import REFERENCE_TEMPERATURE, neutral_inputs

#: Pose agreement of two evaluations of the same product (round-off of ~20 4x4 products on a
#: unit-scale chain is ~1e-15 L; 1e-12 L leaves three orders of margin).
POSE_TOL = 1e-12
#: Exact Jacobian against complex step: both exact to round-off (~1e-15 per unit column).
JACOBIAN_TOL = 1e-11
COUNT = 12



def _inputs(rng, n, count=COUNT):
    return {"torque": rng.normal(scale=80.0, size=(count, n)),
            "direction": rng.choice([-1.0, 0.0, 1.0], size=(count, n)),
            "temperature": rng.uniform(10.0, 40.0, size=count)}


def _case(registry, base, effects, structure="RRPRRR", seed=0):
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, structure)
    model = NonGeometricModel(registry.model(base).convention, effects)
    s = model.structure_for(chain)
    p = model.from_screw(chain)
    nb = model.base_parameter_count(s)
    p[nb:] = rng.normal(scale=0.5, size=p.size - nb)
    q = rng.uniform(-np.pi, np.pi, size=(COUNT, chain.n))
    return model, chain, s, p, q, _inputs(rng, chain.n)


def test_names_build_models_over_any_lower_pair_base(registry):
    model = registry.model("cpc+compliance+backlash").convention
    assert model.effects == ("backlash", "compliance")
    assert model.required_inputs("RRR") == ("direction", "torque")
    names = model.parameter_names("RRR")
    assert names[-6:] == ("backlash1", "backlash2", "backlash3", "compliance1", "compliance2",
                          "compliance3")
    assert {"mdh+compliance", "mdh+backlash", "mdh+compliance+backlash", "dh+transducer",
            "mdh+thermal"} <= set(registry.models)
    # the higher-pair grammar is left to its plugin
    assert type(registry.model("mdh+poly1").convention).__name__ == "CorrectedModel"


def test_a_base_without_link_frames_is_refused(registry):
    with pytest.raises(ParameterError, match="not a lower-pair serial-link"):
        NonGeometricModel(registry.model("poe").convention, ("compliance",))
    with pytest.raises(ParameterError, match="effects are distinct"):
        NonGeometricModel(registry.model("mdh").convention, ("compliance", "compliance"))


def test_missing_inputs_name_the_model_and_the_input(registry):
    model, chain, s, p, q, inputs = _case(registry, "mdh", ("backlash", "thermal"))
    with pytest.raises(ReadingInputError, match=r"'mdh\+backlash\+thermal'.*'direction'"):
        model.forward(p, q, s)
    with pytest.raises(ReadingInputError, match="'temperature'.*shape"):
        model.forward(p, q, s, inputs={"direction": inputs["direction"],
                                       "temperature": np.zeros(3)})


@pytest.mark.parametrize("base", ["dh", "mdh", "hayati", "cpc"])
def test_neutral_inputs_and_zero_errors_give_the_base(registry, base):
    model, chain, s, p, q, _ = _case(registry, base, EFFECTS)
    nb = model.base_parameter_count(s)
    zero = p.copy()
    zero[nb:] = 0.0
    got = model.forward(zero, q, s, inputs=neutral_inputs(model, s, COUNT))
    assert np.max(np.abs(got - forward_kinematics(chain, q))) < POSE_TOL


def test_each_effect_moves_the_joints_as_documented(registry):
    """q' = q (1 + s) + e_c cos q + e_s sin q - b d / 2 - 1e-6 c tau, positions grown by
    1 + 1e-6 alpha (T - 20): evaluated here on the chain itself."""
    model, chain, s, p, q, inputs = _case(registry, "mdh", EFFECTS, structure="RRRRRR")
    nb = model.base_parameter_count(s)
    extra = p[nb:]
    scale, ecc_c, ecc_s = extra[0:18:3], extra[1:18:3], extra[2:18:3]
    backlash, compliance, alpha = extra[18:24], extra[24:30], extra[30]
    q_true = (q * (1 + scale) + ecc_c * np.cos(q) + ecc_s * np.sin(q)
              - 0.5 * backlash * inputs["direction"] - MICRO * compliance * inputs["torque"])
    expected = forward_kinematics(chain, q_true)
    grow = 1 + MICRO * alpha * (inputs["temperature"] - REFERENCE_TEMPERATURE)
    expected[:, :3, 3] *= grow[:, None]
    got = model.forward(p, q, s, inputs=inputs)
    assert np.max(np.abs(got - expected)) < POSE_TOL


@pytest.mark.parametrize("base,effects", [("mdh", EFFECTS), ("dh", ("compliance",)),
                                          ("cpc", ("backlash", "thermal")),
                                          ("hayati", ("transducer",))])
def test_exact_jacobian_matches_complex_step(registry, base, effects):
    model, chain, s, p, q, inputs = _case(registry, base, effects, seed=3)
    bound = bind_inputs(model, s, inputs)
    exact, choice = identification_jacobian(bound, p, q, s, return_method=True)
    assert choice.method == "analytic"
    cs = identification_jacobian(bound, p, q, s, method="complex-step")
    assert np.max(np.abs(exact - cs)) < JACOBIAN_TOL


def test_completeness_and_equivalence_do_not_apply(registry):
    reasons = registry.model("mdh+compliance").inapplicable_properties()
    assert set(reasons) == {"completeness", "equivalence"}
    assert "per-reading inputs" in reasons["completeness"]


def test_higher_pair_harmonic_rz_term_is_gear_eccentricity(registry):
    """The docstring's claim: a first-harmonic rz correction on a revolute joint is exactly an
    eccentricity error of its reading (constant term zero)."""
    rng = np.random.default_rng(5)
    chain = random_chain(rng, "RRR")
    transducer = NonGeometricModel(registry.model("mdh").convention, ("transducer",))
    corrected = CorrectedModel(registry.model("mdh").convention,
                               {"R": JointCorrection("harmonic", order=1, terms=("rz",))})
    s = transducer.structure_for(chain)
    pt, pc = transducer.from_screw(chain), corrected.from_screw(chain)
    nb = transducer.base_parameter_count(s)
    ecc = rng.normal(scale=0.01, size=(3, 2))
    for i in range(3):  # transducer: scale, cos, sin; harmonic: c0, cos1, sin1
        pt[nb + 3 * i + 1:nb + 3 * i + 3] = ecc[i]
        pc[nb + 3 * i + 1:nb + 3 * i + 3] = ecc[i]
    q = rng.uniform(-np.pi, np.pi, size=(COUNT, 3))
    assert corrected.parameter_names(s)[nb + 1] == "j1_rz_cos1"
    diff = transducer.forward(pt, q, s) - corrected.forward(pc, q, s)
    assert np.max(np.abs(diff)) < POSE_TOL
