"""The contract every registered lower-pair model keeps, checked once for all of them: the
round trip ``to_screw(from_screw(chain))``, refusal of bad input (wrong parameter count, NaN)
with the model and parameter named, and its exact Jacobian (when it offers one) equal to the
complex step."""

import numpy as np
import pytest

from kinmodels.calibration.identification import (
    identification_jacobian,
    jacobian_method,
    length_scales,
)
from kinmodels.errors import ParameterError
from kinmodels.kinematics.chain import same_robot
from kinmodels.kinematics.sampling import random_chain
from kinmodels.model.registry import load_registry

#: Analytic against complex-step Jacobian, relative to max(1, max |J|): both are exact to
#: round-off (~1e-15 per operation on O(1) entries, a few hundred operations).
ANALYTIC_RTOL = 1e-12
#: Central differences (step 1e-6 relative) against the complex step: truncation ~1e-12 plus
#: rounding ~eps/h = 2e-10, relative to max(1, max |J|); 1e-7 leaves margin for the lever
#: arms of random chains and is far below any wrong derivative (O(1)).
CENTRAL_RTOL = 1e-7
#: Models whose exact Jacobian this suite requires (the built-in conventions).
EXACT = {"dh", "mdh", "dh5", "hsu_everett", "stone", "sheth_uicker", "mooring", "poe"}

REGISTRY = load_registry()
LOWER_PAIR = sorted(name for name, m in REGISTRY.models.items()
                    if not m.inapplicable_properties())
#: Chains the models are checked on: a 6R arm, a mixed chain and one with prismatic joints.
CHAINS = [("RRRRRR", "generic", 1), ("RRPRRR", "generic", 2), ("RPR", "parallel", 3),
          ("PRP", "generic", 4)]


def _case(name, spec):
    model = REGISTRY.model(name)
    structure, relation, seed = spec
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, structure, relation=relation)
    return model, chain, rng


@pytest.mark.parametrize("spec", CHAINS, ids=lambda s: f"{s[0]}-{s[1]}")
@pytest.mark.parametrize("name", LOWER_PAIR)
def test_round_trip(name, spec):
    model, chain, _ = _case(name, spec)
    params = model.from_screw(chain)
    assert same_robot(model.to_screw(params, model.structure_for(chain)), chain)


@pytest.mark.parametrize("name", LOWER_PAIR)
def test_bad_input_is_refused_naming_model_and_parameter(name):
    model, chain, _ = _case(name, CHAINS[1])
    structure = model.structure_for(chain)
    params = model.from_screw(chain)
    with pytest.raises(ParameterError, match=repr(model.name)):
        model.forward(np.r_[params, 0.0], np.zeros(chain.n), structure)
    names = model.parameter_names(structure)
    j = len(names) // 2
    params[j] = np.nan
    with pytest.raises(ParameterError, match=repr(names[j])):
        model.forward(params, np.zeros(chain.n), structure)


@pytest.mark.parametrize("spec", CHAINS, ids=lambda s: f"{s[0]}-{s[1]}")
@pytest.mark.parametrize("name", LOWER_PAIR)
def test_exact_jacobian_equals_complex_step(name, spec):
    model, chain, rng = _case(name, spec)
    structure = model.structure_for(chain)
    length = chain.characteristic_length()
    # away from the extraction's special values (zeros), where a wrong term could vanish
    p = model.from_screw(chain)
    p = p + 1e-2 * rng.standard_normal(p.size) * length_scales(model, structure, length)
    kinds = model.joint_kinds(structure)
    q = rng.uniform(-np.pi, np.pi, (5, chain.n))
    q[:, [i for i, k in enumerate(kinds) if k == "P"]] *= length / np.pi
    choice = jacobian_method(model, p, q, structure)
    if name in EXACT:
        assert choice.method == "analytic", choice
    cs = identification_jacobian(model, p, q, structure, length=length, method="complex-step")
    scale = max(1.0, float(np.max(np.abs(cs))))
    if choice.method == "analytic":
        an = identification_jacobian(model, p, q, structure, length=length, method="analytic")
        assert np.max(np.abs(an - cs)) <= ANALYTIC_RTOL * scale
    else:  # no exact Jacobian: the complex step itself must be right
        fd = identification_jacobian(model, p, q, structure, length=length, method="central")
        assert np.max(np.abs(fd - cs)) <= CENTRAL_RTOL * scale
