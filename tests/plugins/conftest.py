"""The random cases every convention's tests share: chains of 1-8 joints for every relation of
:data:`kinmodels.kinematics.sampling.RELATIONS`, joint readings for them, the round trip through a model
and the bad-input checks.

Tests run with ``--import-mode=importlib``, so they cannot import a sibling module: everything
here reaches them as a fixture. ``chain_case`` parametrizes a test over the cases;
``random_cases`` gives the helpers (:class:`RandomCases`).
"""

import numpy as np
import pytest

from kinmodels.errors import ParameterError
from kinmodels.kinematics.chain import forward_kinematics, same_robot
from kinmodels.kinematics.sampling import RELATIONS, random_chain
from kinmodels.kinematics.screw import pose_error

#: ``(joints, relation, repeat)`` for 1-8 joints and every relation (one joint: generic only).
#: ``repeat`` 0 draws each joint R or P (R twice as likely); 1 makes all joints R but one P.
CHAIN_CASES = [(n, rel, rep) for n in range(1, 9) for rel in RELATIONS for rep in range(2)
               if n > 1 or rel == "generic"]


def _case_id(case) -> str:
    return "-".join(map(str, case))


@pytest.fixture(params=CHAIN_CASES, ids=_case_id)
def chain_case(request):
    """One ``(joints, relation, repeat)`` of :data:`CHAIN_CASES`."""
    return request.param


@pytest.fixture(params=[c for c in CHAIN_CASES if c[2] == 0], ids=_case_id)
def mixed_chain_case(request):
    """One ``(joints, relation, 0)`` of :data:`CHAIN_CASES`: joints drawn R or P."""
    return request.param


class RandomCases:
    """Random chains and readings, and the checks run on them."""

    @staticmethod
    def chain(n, rel, rep, seed=0, stride=1000):
        """``(rng, chain)``: the case's chain, from the generator seeded with
        ``seed + stride * n + 10 * RELATIONS.index(rel) + rep`` (which goes on to draw the
        readings)."""
        rng = np.random.default_rng(seed + stride * n + 10 * RELATIONS.index(rel) + rep)
        if rep == 0:
            structure = "".join(rng.choice(["R", "R", "P"], size=n))
        else:  # all revolute but one prismatic joint
            kinds = ["R"] * n
            kinds[int(rng.integers(n))] = "P"
            structure = "".join(kinds)
        return rng, random_chain(rng, structure, relation=rel)

    @staticmethod
    def readings(rng, chain, count=16):
        """``(count, n)`` joint readings: within +-pi (R) and +-L (P)."""
        length = chain.characteristic_length()
        scale = np.array([np.pi if k == "R" else length for k in chain.structure])
        return rng.uniform(-1, 1, size=(count, chain.n)) * scale

    def assert_round_trip(self, model, case, *, fk_tol, seed=0, stride=1000):
        """Extract the case's chain with ``model``: its forward kinematics must agree with the
        chain's within ``fk_tol`` (relative to L, and in rad) and ``to_screw`` must give the same
        robot. Returns ``(chain, structure, params)`` for further checks."""
        rng, chain = self.chain(*case, seed=seed, stride=stride)
        structure = model.structure_for(chain)
        params = model.from_screw(chain)
        q = self.readings(rng, chain)
        dp, dr = pose_error(model.forward(params, q, structure), forward_kinematics(chain, q))
        assert np.max(dp) <= fk_tol * chain.characteristic_length()
        assert np.max(dr) <= fk_tol
        assert same_robot(model.to_screw(params, structure), chain)
        return chain, structure, params

    def assert_bad_input_refused(self, model, structure):
        """A parameter vector one too long names the model; a NaN names the parameter."""
        k = model.parameter_count(structure)
        with pytest.raises(ParameterError, match=repr(model.name)):
            model.forward(np.zeros(k + 1), np.zeros(len(structure)), structure)
        rng, chain = self.chain(len(structure), "generic", 0, seed=7)
        chain = random_chain(rng, model.joint_kinds(structure))
        params = model.from_screw(chain)
        names = model.parameter_names(model.structure_for(chain))
        j = len(names) // 2
        params[j] = np.nan
        with pytest.raises(ParameterError, match=repr(names[j])):
            model.forward(params, np.zeros(chain.n), model.structure_for(chain))

    @staticmethod
    def assert_complex_step_matches_fd(model, structure, seed, tol=1e-7):
        """At random parameters and two random readings (all within +-1), complex-step
        derivatives of ``forward`` (step 1e-30) agree with central differences (step 1e-6),
        which are accurate to truncation ~1e-12 plus rounding ~1e-10: ``tol`` leaves margin."""
        rng = np.random.default_rng(seed)
        p = rng.uniform(-1, 1, model.parameter_count(structure))
        q = rng.uniform(-1, 1, (2, len(structure)))
        for k in range(p.size):
            e = np.zeros(p.size)
            e[k] = 1.0
            cs = model.forward(p + 1e-30j * e, q, structure).imag / 1e-30
            fd = (model.forward(p + 1e-6 * e, q, structure)
                  - model.forward(p - 1e-6 * e, q, structure)) / 2e-6
            assert np.max(np.abs(cs - fd)) <= tol


@pytest.fixture
def random_cases() -> RandomCases:
    """The shared random-case helpers (:class:`RandomCases`)."""
    return RandomCases()
