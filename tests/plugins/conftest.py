"""The random cases the convention tests share: chains of 1-8 joints for every relation of
:data:`kinmodels.kinematics.sampling.RELATIONS`, joint readings for them, and the round trip
through a model (tests/plugins/test_contract.py runs it for every model).

Tests run with ``--import-mode=importlib``, so they cannot import a sibling module: everything
here reaches them as a fixture, ``random_cases`` (:class:`RandomCases`).
"""

import numpy as np
import pytest

from kinmodels.kinematics.chain import forward_kinematics, same_robot
from kinmodels.kinematics.sampling import RELATIONS, random_chain
from kinmodels.kinematics.screw import pose_error

#: ``(joints, relation, repeat)`` for 1-8 joints and every relation (one joint: generic only).
#: ``repeat`` 0 draws each joint R or P (R twice as likely); 1 makes all joints R but one P.
CHAIN_CASES = [(n, rel, rep) for n in range(1, 9) for rel in RELATIONS for rep in range(2)
               if n > 1 or rel == "generic"]


class RandomCases:
    """Random chains and readings, and the checks run on them."""

    #: :data:`CHAIN_CASES`, for tests that loop over them.
    CASES = CHAIN_CASES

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

    def round_trip_failures(self, model, cases=CHAIN_CASES, *, fk_tol, seed=0, stride=1000):
        """Extract each case's chain with ``model``: its forward kinematics must agree with the
        chain's within ``fk_tol`` (relative to L, and in rad), ``to_screw`` must give the same
        robot and the parameter names must be as many as the parameters. Returns a message
        for each case that fails (so one run names every failing case); empty if none."""
        failures = []
        for case in cases:
            rng, chain = self.chain(*case, seed=seed, stride=stride)
            label = f"case {case} ({chain.structure})"
            try:
                structure = model.structure_for(chain)
                params = model.from_screw(chain)
                q = self.readings(rng, chain)
                dp, dr = pose_error(model.forward(params, q, structure),
                                    forward_kinematics(chain, q))
                length = chain.characteristic_length()
                if np.max(dp) > fk_tol * length or np.max(dr) > fk_tol:
                    failures.append(f"{label}: forward kinematics off by {np.max(dp):.3g} "
                                    f"(L = {length:.3g}), {np.max(dr):.3g} rad")
                if not same_robot(model.to_screw(params, structure), chain):
                    failures.append(f"{label}: to_screw(from_screw(chain)) is another robot")
                if len(model.parameter_names(structure)) != model.parameter_count(structure):
                    failures.append(f"{label}: parameter names and count differ")
            except Exception as exc:  # noqa: BLE001  (named with its case, then failed on)
                failures.append(f"{label}: {type(exc).__name__}: {exc}")
        return failures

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
