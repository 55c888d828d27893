"""measure_family: the seeded sample, and shrinking that starts from the failure the sample
already found (answered from the sample's measurements) within a budget counted in checks."""

from __future__ import annotations

import types

import numpy as np
from hypothesis import strategies as st
from kinmodels.conformance.results import Measurement
from kinmodels.conformance.sample import SHRINK_EVALUATIONS, measure_family

#: Integer "geometries" failing from this value up: the minimal failure is exactly it.
THRESHOLD = 1000


def as_case(x):
    """A stand-in for a drawn Case (measure_family keys cases by description and chain)."""
    chain = types.SimpleNamespace(structure="R", axes=np.array([[float(x), 0.0, 0.0]]),
                                  points=np.zeros((1, 3)), tool=np.eye(4))
    return types.SimpleNamespace(description=f"x = {x}", chain=chain, value=x)


STRATEGY = st.integers(0, 10**6).map(as_case)


class Counting:
    """A check failing at ``value >= THRESHOLD``, recording every case it is run on."""

    def __init__(self):
        self.seen = []

    def __call__(self, case, rng):
        self.seen.append(case.value)
        return Measurement(case.value < THRESHOLD, float(case.value), THRESHOLD, "", "")


def run(budget=SHRINK_EVALUATIONS, seed=3, count=20):
    check = Counting()
    return measure_family(check, STRATEGY, count=count, seed=seed,
                          shrink_evaluations=budget), check


def test_without_budget_the_counterexample_is_the_first_sampled_failure():
    """No check is allowed while shrinking, so the failure can only come from the sample's
    own measurements: the replayed generation reaches it from them."""
    result, check = run(budget=0)
    first = next(c for c, m in result.measured if not m.passed)
    assert result.shrunk and result.shrink_checks == 0
    assert result.counterexample[0].value == first.value
    assert len(check.seen) == 20  # the sample only


def test_shrinking_reaches_the_minimal_failure_within_the_budget():
    result, check = run()
    assert result.shrunk and result.counterexample[0].value == THRESHOLD
    assert not result.counterexample[1].passed
    assert 0 < result.shrink_checks <= SHRINK_EVALUATIONS
    assert len(check.seen) == 20 + result.shrink_checks  # a sampled case is never re-checked
    assert len(set(check.seen[20:])) == len(check.seen[20:])  # nor a shrunk one


def test_a_small_budget_is_respected_and_still_shrinks():
    result, check = run(budget=5)
    assert result.shrink_checks == 5 and len(check.seen) == 25
    first = next(c for c, m in result.measured if not m.passed)
    assert THRESHOLD <= result.counterexample[0].value <= first.value


def test_two_runs_give_the_same_measurements_and_counterexample():
    (a, check_a), (b, check_b) = run(), run()
    assert check_a.seen == check_b.seen
    assert [c.value for c, _ in a.measured] == [c.value for c, _ in b.measured]
    assert a.counterexample[0].value == b.counterexample[0].value
    assert a.shrink_checks == b.shrink_checks


def test_no_failure_no_counterexample_and_no_shrinking():
    check = Counting()
    result = measure_family(check, st.integers(0, THRESHOLD - 1).map(as_case), count=20,
                            seed=1)
    assert result.counterexample is None and not result.shrunk and len(check.seen) == 20


def test_a_cell_shrinks_to_the_same_counterexample_twice(registry):
    """The budget counts checks, not seconds: the same minimal geometry on any machine."""
    from kinmodels.conformance.cells import Options, measure_cell

    model = registry.model("dh")
    # budgets below what this shrink spends at the defaults (5 checks, 119 draws), so that
    # both run out: where it ends is the budgets' doing, which a bound in seconds would make
    # depend on the machine
    options = Options(samples=8, shrink_evaluations=2, shrink_draws=60)
    a, b = (measure_cell(model, "completeness", "special", options, registry)
            for _ in range(2))
    assert a.passed < a.total and a.counterexample.startswith("minimal failing geometry")
    assert a.counterexample == b.counterexample and a.geometry == b.geometry


def test_the_sample_does_not_depend_on_which_modules_are_loaded(tmp_path, monkeypatch):
    """Hypothesis harvests literal constants from loaded, non-installed modules (a plugin
    file, a script) into its draws: loading one used to change the seeded geometries."""
    import importlib.util
    import sys

    floats = st.floats(-1.0, 1.0).map(lambda x: as_case(int(x * 10**6)))

    def sample():
        check = Counting()
        measure_family(check, floats, count=30, seed=11, shrink_evaluations=0)
        return check.seen

    before = sample()
    source = tmp_path / "plugin_with_constants.py"
    source.write_text("VALUES = [" + ", ".join(f"{k / 997:.12f}" for k in range(-900, 900, 7))
                      + "]\n")
    spec = importlib.util.spec_from_file_location("plugin_with_constants", source)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setitem(sys.modules, "plugin_with_constants", module)
    assert sample() == before


class CountingDraws:
    """``STRATEGY``'s draws, counted."""

    def __init__(self):
        self.count = 0

    def strategy(self):
        def counted(x):
            self.count += 1
            return as_case(x)

        return st.integers(0, 10**6).map(counted)


def test_the_draws_of_shrinking_are_bounded_too():
    """Most of the shrinker's candidates are answered from the measurements, so a budget of
    checks alone left it drawing without bound; past ``shrink_draws`` draws it stops, with
    a failing geometry no larger than the sampled one."""
    sampled = CountingDraws()
    measure_family(Counting(), sampled.strategy(), count=20, seed=3, shrink_evaluations=0,
                   shrink_draws=0)
    unbounded, bounded = CountingDraws(), CountingDraws()
    free = measure_family(Counting(), unbounded.strategy(), count=20, seed=3,
                          shrink_draws=10**9)
    result = measure_family(Counting(), bounded.strategy(), count=20, seed=3, shrink_draws=5)
    assert free.shrink_draws > 5  # the bound below is binding
    assert result.shrink_draws <= 5 + 1  # the draw past the bound ends the run
    assert bounded.count < unbounded.count
    first = next(c for c, m in result.measured if not m.passed)
    assert result.shrunk and THRESHOLD <= result.counterexample[0].value <= first.value
    assert not result.counterexample[1].passed


def test_a_draw_bound_keeps_runs_deterministic():
    a, b = (measure_family(Counting(), STRATEGY, count=20, seed=3, shrink_draws=7)
            for _ in range(2))
    assert a.counterexample[0].value == b.counterexample[0].value
    assert (a.shrink_draws, a.shrink_checks) == (b.shrink_draws, b.shrink_checks)
