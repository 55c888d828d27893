"""Every registered convention against Pinocchio: for every catalogue robot and for 100 random
chains of 1-8 joints mixing R and P (generic and with each special consecutive-axis relation),
``forward(from_screw(chain))`` agrees with Pinocchio's forward kinematics and
``to_screw(from_screw(chain))`` is the same robot."""

import functools
import re

import numpy as np
import pytest

from kinmodels import same_robot
from kinmodels.errors import ExtractionError
from kinmodels.io.pinocchio_bridge import pinocchio_forward
from kinmodels.kinematics.chain import Chain, forward_kinematics
from kinmodels.kinematics.sampling import RELATIONS, random_chain, random_structure
from kinmodels.kinematics.screw import pose_error
from kinmodels.model.contract import EXTRACTION_TOL, extraction_check_readings
from kinmodels.model.inputs import neutral_inputs

#: Agreement asked of every convention: 1e-10 of the characteristic length L for positions and
#: 1e-10 rad for rotations. Chains of 8 joints multiply ~10 transforms per link, each adding
#: ~1e-16 relative round-off; DH's d grows like 1/misalignment for nearly parallel axes (here
#: 1e-4 rad), which costs up to ~4 more digits. 1e-10 leaves a margin of ~10 over the worst seen.
FK_TOL = 1e-10
#: Same-robot tolerance (relative to L, and rad) after the round trip through a convention.
SAME_TOL = 1e-9
#: 100 chains give each consecutive-axis relation a dozen draws of structure and geometry
#: (tests/plugins/test_contract.py adds the hand-made chain cases for every model)
N_RANDOM_CHAINS = 100
CONFIGS = 8


@functools.cache
def random_chains():
    rng = np.random.default_rng(20261213)
    chains = []
    for k in range(N_RANDOM_CHAINS):
        relation = RELATIONS[k % len(RELATIONS)]
        structure = random_structure(rng, min_joints=1 if relation == "generic" else 2)
        if relation not in ("generic", "parallel", "near_parallel", "perpendicular"):
            # line relations need two revolute axes (a prismatic axis has no line)
            i = int(rng.integers(0, len(structure) - 1))
            structure = structure[:i] + "RR" + structure[i + 2:]
            chains.append((f"random[{k}] {relation} at joints {i + 1},{i + 2} {structure}",
                           random_chain(rng, structure, relation=relation, pair=i)))
        else:
            chains.append((f"random[{k}] {relation} {structure}",
                           random_chain(rng, structure, relation=relation)))
    return chains


@functools.cache
def random_chains_with_reference():
    """:func:`random_chains`, each with its readings and Pinocchio's poses at them: the same
    for every model (drawn from one seed in chain order), so computed once."""
    rng = np.random.default_rng(2)
    cases = []
    for label, chain in random_chains():
        q = rng.uniform(-np.pi, np.pi, size=(CONFIGS, chain.n))
        q.setflags(write=False)
        ref = pinocchio_forward(chain, q)
        ref.setflags(write=False)
        cases.append((label, chain, q, ref))
    return cases


def check_model_on_chain(model, label, chain, q, ref):
    """``model`` on ``chain`` at readings ``q`` against Pinocchio's poses ``ref`` there."""
    structure = model.structure_for(chain)
    params = model.from_screw(chain)
    # a model of non-geometric errors is its geometry at neutral inputs ({} for the others)
    ours = model.forward(params, q, structure,
                         inputs=neutral_inputs(model, structure, len(q)))
    dp, dr = pose_error(ours, ref)
    length = chain.characteristic_length()
    assert np.max(dp) <= FK_TOL * length and np.max(dr) <= FK_TOL, (
        f"{model.name} on {label}: position error {np.max(dp):.3g} (L = {length:.3g}), "
        f"rotation error {np.max(dr):.3g} rad")
    back = model.to_screw(params, structure)
    assert same_robot(back, chain, SAME_TOL), f"{model.name} on {label}: to_screw differs"


_CATALOGUE_REFERENCES: dict = {}


def catalogue_with_reference(registry):
    """Each catalogue robot's chain, readings and Pinocchio's poses there: the same for every
    model (drawn from one seed in robot order), so computed once per registry."""
    key = id(registry)
    if key not in _CATALOGUE_REFERENCES:
        rng = np.random.default_rng(1)
        cases = []
        for robot_name, robot in sorted(registry.robots.items()):
            chain = robot.chain()
            q = rng.uniform(-np.pi, np.pi, size=(CONFIGS, chain.n))
            q.setflags(write=False)
            ref = pinocchio_forward(chain, q)
            ref.setflags(write=False)
            cases.append((f"robot {robot_name}", chain, q, ref))
        # the registry kept with them, so that no other object takes its id
        _CATALOGUE_REFERENCES[key] = (registry, cases)
    return _CATALOGUE_REFERENCES[key][1]


def test_catalogue_robots(registry, not_higher_pair_name):
    model = registry.model(not_higher_pair_name)
    for label, chain, q, ref in catalogue_with_reference(registry):
        check_model_on_chain(model, label, chain, q, ref)


def test_random_chains(registry, not_higher_pair_name):
    model = registry.model(not_higher_pair_name)
    cases = random_chains_with_reference()
    assert len(cases) == N_RANDOM_CHAINS
    for label, chain, q, ref in cases:
        check_model_on_chain(model, label, chain, q, ref)


# ----------------------------------------------------------------------------- from_screw checks
DH_FAMILY = ("dh", "mdh", "hsu_everett")


def near_parallel_pair(eps: float) -> Chain:
    """Axes 1 and 2 misaligned by ``eps`` (rad), 0.2 L apart: DH's offset d ~ 0.2 L / eps."""
    axes = [[0, 0, 1], [0, np.sin(eps), np.cos(eps)], [1, 0, 0]]
    return Chain.from_arrays("RRR", axes, [[0, 0, 0], [0.5, 0.2, 0.1], [0.3, 0.9, 0.4]])


@pytest.mark.parametrize("model_name", DH_FAMILY)
@pytest.mark.parametrize("eps", [1e-14, 1e-13, 2e-12, 1e-11, 1e-10, 1e-9])
def test_from_screw_is_exact_or_says_it_cannot_be(registry, model_name, eps):
    """Near parallel axes DH's d runs off like 1/eps: from_screw either reproduces the chain
    within EXTRACTION_TOL or raises ExtractionError giving the misfit (never returns parameters
    of 1e12 whose forward kinematics is off by 1e-6 L)."""
    model = registry.model(model_name)
    chain = near_parallel_pair(eps)
    length = chain.characteristic_length()
    q = extraction_check_readings(chain.structure, length)
    try:
        params = model.from_screw(chain)
    except ExtractionError as exc:
        misfit = float(re.search(r"reproduce the chain only to ([0-9.e+-]+) L", str(exc))[1])
        assert misfit > EXTRACTION_TOL and "ill-conditioned" in str(exc)
        return
    dp, dr = pose_error(model.forward(params, q, model.structure_for(chain)),
                        forward_kinematics(chain, q))
    assert max(np.max(dp) / length, np.max(dr)) <= EXTRACTION_TOL


@pytest.mark.parametrize("model_name", DH_FAMILY)
def test_from_screw_refuses_an_inexpressible_near_parallel_pair(registry, model_name):
    """At 2e-12 rad the common normal is still defined, d = 1e11 L and the extracted
    parameters miss the chain by ~1e-6 L: an ExtractionError naming model and misfit."""
    with pytest.raises(ExtractionError, match=f"model '{model_name}': cannot express"):
        registry.model(model_name).from_screw(near_parallel_pair(2e-12))


def test_hayati_expresses_the_same_pair_exactly(registry):
    model = registry.model("hayati")
    chain = near_parallel_pair(2e-12)
    params = model.from_screw(chain)
    q = extraction_check_readings(chain.structure, 1.0)
    dp, _ = pose_error(model.forward(params, q, model.structure_for(chain)),
                       forward_kinematics(chain, q))
    assert np.max(dp) <= FK_TOL * chain.characteristic_length()
