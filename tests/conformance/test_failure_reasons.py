"""Each failing measurement says why in words and carries, in ``details``, the model's
parameter values (name -> value) and the tool orientation of the geometry, for reusable
counterexamples."""

from __future__ import annotations

import re
import types

import numpy as np
import pytest
from kinmodels.conformance import strategies as ks
from kinmodels.conformance.completeness import check_completeness
from kinmodels.conformance.equivalence import EQUIVALENCE_TOL, check_equivalence
from kinmodels.conformance.proportionality import check_proportionality
from kinmodels.conformance.results import Measurement
from kinmodels.conformance.sample import measure_family


@pytest.fixture
def dh(registry):
    return registry.model("dh")


def first_failing(strategy, check, seed=0, tries=30):
    """The first drawn geometry that ``check`` fails, with its measurement (drawn through the
    harness's own sampling, so the same geometries whatever modules are loaded)."""
    found = []

    def until_found(case, rng):  # the draws after the first failure need no check
        if found:
            return Measurement(True, 0.0, 0.0, "")
        m = check(case)
        if not m.passed:
            found.append((case, m))
        return m

    measure_family(until_found, strategy, count=tries, seed=seed, shrink_evaluations=0)
    assert found, "no failing geometry drawn"
    return found[0]


def check_failing_details(model, case, m):
    structure = model.structure_for(case.chain)
    params = m.details["parameters"]
    assert list(params) == list(model.parameter_names(structure))
    np.testing.assert_array_equal(list(params.values()), model.from_screw(case.chain))
    rotation = np.array(m.details["tool_orientation"]["rotation"])
    np.testing.assert_array_equal(rotation, case.chain.tool[:3, :3])
    assert len(m.details["tool_orientation"]["rpy_rad"]) == 3


def test_completeness_says_which_rank_is_short_by_how_much(dh):
    """Two intersecting axes 1e-12 rad from parallel: DH's singular values for the tilt are
    ~1e-13, clear of the tolerance; both ranks are short and the message says by how much."""
    case, m = first_failing(
        ks.near_parallel_cases(min_angle=1e-12, max_angle=1e-12, offset=False, structure="RR"),
        lambda c: check_completeness(dh, c, np.random.default_rng(0)))
    rank = m.details["rank"]
    need, got = rank["required_pose"], rank["rank_pose"]
    need_pos, got_pos = rank["required_position"], rank["rank_position"]
    assert got < need and got_pos < need_pos and not rank["ambiguous"]
    assert m.message.startswith(f"full-pose rank {got} is {need - got} short of {need} and "
                                f"position-only rank {got_pos} is {need_pos - got_pos} short")
    check_failing_details(dh, case, m)


def test_completeness_reports_an_ambiguous_rank_with_both_counts(dh):
    """1e-8 rad from parallel: DH's tilt direction has singular values ~4e-9 relative, within
    RANK_MARGIN of the tolerance. The cell fails as ambiguous, naming both counts and the
    singular values, and the counts bracket the required one."""
    case, m = first_failing(
        ks.near_parallel_cases(min_angle=1e-8, max_angle=1e-8, offset=False, structure="RR"),
        lambda c: check_completeness(dh, c, np.random.default_rng(0)))
    rank = m.details["rank"]
    assert rank["ambiguous"]
    assert m.message.startswith(f"ambiguous rank ({', '.join(rank['ambiguous'])})")
    for what in rank["ambiguous"]:
        d = rank["decisions"][what]
        assert d["low"] < rank[f"required_{what}"] <= d["high"]
        assert d["near_tolerance"] and all(1e-11 < v <= 1e-7 for v in d["near_tolerance"])
        assert f"{what} rank ambiguous: {d['low']} or {d['high']}" in m.message
    check_failing_details(dh, case, m)


def test_equivalence_says_which_mapping_differs_and_by_how_much(dh, registry):
    def mapped(case):  # a failure of the mappings, not of DH's own extraction
        m = check_equivalence(dh, {"cpc": registry.model("cpc")}, case, np.random.default_rng(0))
        return m if "cannot express" not in m.message else types.SimpleNamespace(passed=True)

    case, m = first_failing(
        ks.near_parallel_cases(min_angle=1e-7, max_angle=1e-7, structure="PR"), mapped)
    pattern = rf"[0-9.e+-]+ L( from \w+'s own)?, beyond {EQUIVALENCE_TOL:g} L"
    assert re.search(pattern, m.message), m.message
    assert "Pinocchio" in m.message or "mapped from" in m.message
    check_failing_details(dh, case, m)


def test_proportionality_says_which_parameter_moved_from_what_to_what(dh):
    case, m = first_failing(
        ks.near_parallel_cases(min_angle=1e-2, max_angle=1e-2, offset=False, structure="RR"),
        lambda c: check_proportionality(dh, c, np.random.default_rng(0)))
    moved = m.details["moved"]
    assert m.message.startswith(f"a geometry change of {moved['at_size']:.0e} moves "
                                f"{moved['parameter']} from {moved['before']:.4g} to "
                                f"{moved['after']:.4g}: amplification")
    assert "beyond the bound 1000" in m.message
    assert abs(moved["after"] - moved["before"]) > 1000 * moved["at_size"]
    check_failing_details(dh, case, m)


@pytest.mark.parametrize("check", [check_completeness, check_proportionality])
def test_passing_measurements_say_how_the_jacobian_was_made(registry, check):
    chain = registry.robot("ur5").chain()
    case = ks.Case(chain, "catalogue", "UR5", {}, chain.characteristic_length())
    m = check(registry.model("mooring"), case, np.random.default_rng(0))
    assert m.passed and m.details["jacobian"]["method"] in ("analytic", "complex-step")
