"""A model whose forward kinematics drops the imaginary part of complex parameters gets the
same verdicts as the same model written complex-safe, and the checks say how they
differentiated it (before: "rank 0 ... incomplete", then an IndexError in the harness)."""

from __future__ import annotations

import numpy as np
import pytest
from kinmodels.conformance import strategies as ks
from kinmodels.conformance.completeness import check_completeness
from kinmodels.conformance.proportionality import check_proportionality
from kinmodels.conformance.results import Measurement
from kinmodels.conformance.sample import measure_family


@pytest.fixture(scope="module")
def dh_pair():
    """``(ComplexStepDH, RealOnlyDH)`` of complex_unsafe_models.py beside this file: DH
    written complex-safe, and the same dropping the imaginary part."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).with_name("complex_unsafe_models.py")
    spec = importlib.util.spec_from_file_location("complex_unsafe_models", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ComplexStepDH, module.RealOnlyDH


#: Geometries per family: enough to meet DH's failures (rank-deficient at parallel axes, not
#: proportional near them) as well as its passes. At seed 7 the first three already give
#: both verdicts of each check: completeness fails once on the near-parallel, special and
#: catalogue draws, proportionality on each family but the generic one.
PER_FAMILY = 3


_DRAWN: dict = {}


def drawn(family, registry):
    """Seeded geometries of ``family``, drawn through the harness's own sampling (once per
    family: both checks are measured on the same draws, which no check changes)."""
    key = (family, id(registry))  # the session's registry: alive, so its id stays its own
    if key not in _DRAWN:
        strategy = (ks.cases(family, registry=registry) if family == "catalogue"
                    else ks.cases(family))
        run = measure_family(lambda case, rng: Measurement(True, 0.0, 0.0, ""), strategy,
                             count=PER_FAMILY, seed=7)
        _DRAWN[key] = tuple(case for case, _ in run.measured)
    return _DRAWN[key]


@pytest.mark.parametrize("family", ks.FAMILIES)
@pytest.mark.parametrize("check", [check_completeness, check_proportionality])
def test_same_verdicts_as_the_complex_safe_model(registry, dh_pair, family, check):
    ComplexStepDH, RealOnlyDH = dh_pair  # noqa: N806  (classes)
    for case in drawn(family, registry):
        safe = check(ComplexStepDH(), case, np.random.default_rng(1))
        unsafe = check(RealOnlyDH(), case, np.random.default_rng(1))
        assert unsafe.passed == safe.passed, (case.description, safe.message, unsafe.message)
        assert unsafe.value == safe.value or (np.isinf(safe.value) and np.isinf(unsafe.value))
        if "rank" in safe.details:
            for key in ("rank_pose", "rank_position", "missing", "redundant"):
                assert unsafe.details["rank"][key] == safe.details["rank"][key]


def test_the_measurement_says_which_differentiation_was_used(registry, dh_pair):
    ComplexStepDH, RealOnlyDH = dh_pair  # noqa: N806  (classes)
    chain = registry.robot("puma560").chain()
    case = ks.Case(chain, "catalogue", "PUMA 560 nominal", {}, chain.characteristic_length())
    unsafe = check_completeness(RealOnlyDH(), case, np.random.default_rng(0))
    safe = check_completeness(ComplexStepDH(), case, np.random.default_rng(0))
    assert unsafe.details["jacobian"]["method"] == "central"
    assert "imaginary" in unsafe.details["jacobian"]["reason"]
    assert "central differences" in unsafe.message
    assert safe.details["jacobian"]["method"] == "complex-step"
    # the nominal PUMA's parallel axes 2, 3 cost DH one rank, with either differentiation
    assert unsafe.details["rank"]["rank_pose"] == safe.details["rank"]["rank_pose"] == 29
    generic = drawn("generic", registry)[0]
    p = check_proportionality(RealOnlyDH(), generic, np.random.default_rng(0))
    assert p.passed and p.details["jacobian"]["method"] == "central"
    assert "central differences" in p.message
