"""The contract every registered lower-pair model keeps, checked once for all of them (the
models are named in tests/conftest.py): ``from_screw`` reproduces every random chain case of
tests/plugins/conftest.py, ``to_screw(from_screw(chain))`` is the same robot, bad input (wrong
parameter count, NaN) is refused with the model and parameter named, and the exact Jacobian
(when the model offers one) equals the complex step.

The tests of one convention (test_dh.py, ...) check only what is that convention's own: its
parameter layout, worked examples from its paper, cross-checks against other
implementations, its documented singularities."""

import zlib

import numpy as np
import pytest

from kinmodels.calibration.identification import (
    identification_jacobian,
    length_scales,
)
from kinmodels.errors import ParameterError
from kinmodels.kinematics.chain import same_robot
from kinmodels.kinematics.sampling import random_chain

#: Forward-kinematics agreement of ``forward(from_screw(chain))`` with the chain, relative to
#: the characteristic length L (and in rad). Exact extraction leaves only rounding: ~1e-16 per
#: operation, amplified by offsets that reach L/eps ~ 1e4 L where a convention divides by the
#: 1e-4 misalignment of a near_parallel pair (DH's d); the worst seen is ~1e-11. A wrong rule,
#: sign or frame gives errors of order L, so 1e-10 separates the two by ten decades.
FK_TOL = 1e-10
#: Analytic against complex-step Jacobian, relative to max(1, max |J|): both are exact to
#: round-off (~1e-15 per operation on O(1) entries, a few hundred operations).
ANALYTIC_RTOL = 1e-12
#: Central differences (step 1e-6 relative) against the complex step: truncation ~1e-12 plus
#: rounding ~eps/h = 2e-10, relative to max(1, max |J|); 1e-7 leaves margin for the lever
#: arms of random chains and is far below any wrong derivative (O(1)).
CENTRAL_RTOL = 1e-7
#: Models whose exact Jacobian this suite requires (the built-in conventions).
EXACT = {"dh", "mdh", "dh5", "hsu_everett", "stone", "sheth_uicker", "mooring", "poe"}
#: Chains the Jacobians are checked on: a 6R arm, a mixed chain and ones with prismatic joints
#: and a parallel pair; ``(structure, relation, seed)``.
CHAINS = [("RRRRRR", "generic", 1), ("RRPRRR", "generic", 2), ("RPR", "parallel", 3),
          ("PRP", "generic", 4)]


def _case(registry, name, spec):
    model = registry.model(name)
    structure, relation, seed = spec
    rng = np.random.default_rng(seed)
    chain = random_chain(rng, structure, relation=relation)
    return model, chain, rng


def test_from_screw_reproduces_every_chain_case(registry, random_cases, lower_pair_name):
    """All of tests/plugins/conftest.py's CHAIN_CASES (1-8 joints, every relation, R and P),
    drawn afresh for each model from a seed of its name."""
    model = registry.model(lower_pair_name)
    failures = random_cases.round_trip_failures(
        model, fk_tol=FK_TOL, seed=zlib.crc32(lower_pair_name.encode()))
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("spec", CHAINS, ids=lambda s: f"{s[0]}-{s[1]}")
def test_round_trip(registry, lower_pair_name, spec):
    model, chain, _ = _case(registry, lower_pair_name, spec)
    params = model.from_screw(chain)
    assert same_robot(model.to_screw(params, model.structure_for(chain)), chain)


def test_bad_input_is_refused_naming_model_and_parameter(registry, lower_pair_name):
    model, chain, _ = _case(registry, lower_pair_name, CHAINS[1])
    structure = model.structure_for(chain)
    params = model.from_screw(chain)
    with pytest.raises(ParameterError, match=repr(model.name)) as err:
        model.forward(np.r_[params, 0.0], np.zeros(chain.n), structure)
    assert err.value.model == lower_pair_name
    names = model.parameter_names(structure)
    j = len(names) // 2
    params[j] = np.nan
    with pytest.raises(ParameterError, match=repr(names[j])) as err:
        model.forward(params, np.zeros(chain.n), structure)
    assert err.value.parameter == names[j]


@pytest.mark.parametrize("spec", CHAINS, ids=lambda s: f"{s[0]}-{s[1]}")
def test_exact_jacobian_equals_complex_step(registry, lower_pair_name, spec):
    model, chain, rng = _case(registry, lower_pair_name, spec)
    structure = model.structure_for(chain)
    length = chain.characteristic_length()
    # away from the extraction's special values (zeros), where a wrong term could vanish
    p = model.from_screw(chain)
    p = p + 1e-2 * rng.standard_normal(p.size) * length_scales(model, structure, length)
    kinds = model.joint_kinds(structure)
    q = rng.uniform(-np.pi, np.pi, (5, chain.n))
    q[:, [i for i, k in enumerate(kinds) if k == "P"]] *= length / np.pi
    # the method "auto" chooses, and the Jacobian it computes with that method
    auto, choice = identification_jacobian(model, p, q, structure, length=length,
                                           return_method=True)
    if lower_pair_name in EXACT:
        assert choice.method == "analytic", choice
    cs = identification_jacobian(model, p, q, structure, length=length, method="complex-step")
    scale = max(1.0, float(np.max(np.abs(cs))))
    if choice.method == "analytic":
        assert np.max(np.abs(auto - cs)) <= ANALYTIC_RTOL * scale
    else:  # no exact Jacobian: the complex step itself must be right
        fd = identification_jacobian(model, p, q, structure, length=length, method="central")
        assert np.max(np.abs(fd - cs)) <= CENTRAL_RTOL * scale
