"""The partner models' own side of equivalence, computed once per run: the same
measurements as computing it in every model's cell, shared between processes through a
directory, reused only for the very same chain and configurations."""

from __future__ import annotations

import numpy as np
import pytest
from kinmodels.conformance import partner_memo
from kinmodels.conformance import strategies as ks
from kinmodels.conformance.cells import equivalence_partners
from kinmodels.conformance.equivalence import check_equivalence
from kinmodels.conformance.sample import measure_family

from kinmodels.calibration.identification import random_configurations


class CountingModel:
    """``model`` with its calls of ``from_screw`` counted."""

    def __init__(self, model):
        self.model, self.from_screw_calls = model, 0

    def from_screw(self, chain):
        self.from_screw_calls += 1
        return self.model.from_screw(chain)

    def __getattr__(self, name):
        return getattr(self.model, name)


def near_parallel_cases(count=6):
    run = measure_family(lambda case, rng: _passing(), ks.near_parallel_cases(), count=count,
                         seed=5, shrink_evaluations=0)
    return [case for case, _ in run.measured]


def _passing():
    from kinmodels.conformance.results import Measurement

    return Measurement(True, 0.0, 1.0, "", "")


def measurements(registry, model, cases):
    others = {n: m for n, m in equivalence_partners(registry.models).items() if n != model.name}
    return [check_equivalence(model, others, case, np.random.default_rng([0, k]))
            for k, case in enumerate(cases)]


def as_record(m):
    return (m.passed, m.value, m.message, repr(m.details))


@pytest.fixture
def fresh_memo(monkeypatch):
    monkeypatch.setattr(partner_memo, "memo", partner_memo.PartnerMemo())
    return partner_memo


def test_remembered_sides_give_the_same_measurements(registry, fresh_memo):
    """dh measured with a memo filled by mdh's cell equals dh measured alone (near-parallel
    geometries, where some mappings fail and some partners miss the robot by themselves)."""
    cases = near_parallel_cases()
    alone = [as_record(m) for m in measurements(registry, registry.model("dh"), cases)]
    fresh_memo.share_through(None)
    measurements(registry, registry.model("mdh"), cases)
    hits = fresh_memo.memo.hits
    after = [as_record(m) for m in measurements(registry, registry.model("dh"), cases)]
    assert fresh_memo.memo.hits > hits  # answered from the memo
    assert after == alone


def test_a_partner_is_asked_once_per_chain_across_models(registry, fresh_memo):
    case = near_parallel_cases(1)[0]
    poe = CountingModel(registry.model("poe"))
    for name in ("dh", "mdh", "hayati"):
        check_equivalence(registry.model(name), {"poe": poe}, case, np.random.default_rng(0))
    assert poe.from_screw_calls == 3 + 1  # each model's "into" mapping, its own side once


def test_a_directory_shares_the_sides_between_memos(registry, tmp_path):
    chain = near_parallel_cases(1)[0].chain
    q = random_configurations(chain.structure, 8, 1.0, np.random.default_rng(0))
    first, second = (partner_memo.PartnerMemo(str(tmp_path)) for _ in range(2))
    poe = CountingModel(registry.model("poe"))
    a = first.side("poe", poe, chain, q)
    b = second.side("poe", poe, chain, q)  # another process's memo, in effect
    assert poe.from_screw_calls == 1 and second.hits == 1
    np.testing.assert_array_equal(a.forward, b.forward)
    np.testing.assert_array_equal(a.params, b.params)


def test_entries_are_for_the_exact_chain_and_configurations(registry, fresh_memo):
    chain = near_parallel_cases(1)[0].chain
    q = random_configurations(chain.structure, 8, 1.0, np.random.default_rng(0))
    poe = CountingModel(registry.model("poe"))
    memo = fresh_memo.memo
    memo.side("poe", poe, chain, q)
    memo.side("poe", poe, chain.with_tool(np.array(chain.tool)), q)  # equal bytes: a hit
    assert memo.hits == 1
    tool = np.array(chain.tool)
    tool[0, 3] = np.nextafter(tool[0, 3], np.inf)
    memo.side("poe", poe, chain.with_tool(tool), q)  # one ulp off: computed again
    memo.side("poe", poe, chain, np.nextafter(q, np.inf))
    memo.side("dh", poe, chain, q)  # another partner's name
    assert poe.from_screw_calls == 4 and memo.hits == 1


def test_a_partner_that_cannot_express_the_chain_is_remembered_so(registry, fresh_memo):
    from kinmodels.errors import ExtractionError

    class Refuses(CountingModel):
        def from_screw(self, chain):
            self.from_screw_calls += 1
            raise ExtractionError("cannot express this chain")

    chain = near_parallel_cases(1)[0].chain
    q = random_configurations(chain.structure, 8, 1.0, np.random.default_rng(0))
    refuses = Refuses(registry.model("poe"))
    sides = [fresh_memo.memo.side("refuses", refuses, chain, q) for _ in range(2)]
    assert refuses.from_screw_calls == 1
    assert sides[0].error == sides[1].error == "cannot express this chain"
    assert sides[0].forward is None


def test_the_pool_shares_a_folder_between_models_and_leaves_nothing_behind(registry, tmp_path,
                                                                            monkeypatch):
    import tempfile

    from kinmodels.conformance import cells, pool

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    folders = []
    share = partner_memo.share_through
    monkeypatch.setattr(partner_memo, "share_through",
                        lambda folder, **kw: (folders.append(folder), share(folder, **kw)))
    before = partner_memo.memo
    options = cells.Options(samples=2, others={n: registry.model(n) for n in ("dh", "mdh")})
    one = [pool.CellTask("dh", "equivalence", "generic")]
    two = one + [pool.CellTask("mdh", "equivalence", "generic")]
    for tasks in (one, two):
        records = pool.run_local(tasks, registry, options, workers=1)
        assert [r.total for r in records] == [2] * len(tasks)
    assert folders[0] is None  # one model: nothing to share
    assert folders[1] and str(tmp_path) in folders[1]
    assert partner_memo.memo is before and list(tmp_path.iterdir()) == []


def test_perturbed_chains_are_remembered_exactly(fresh_memo):
    from kinmodels.kinematics.sampling import perturb_chain, perturbation_dimension

    chain = near_parallel_cases(1)[0].chain
    direction = np.random.default_rng(0).normal(size=perturbation_dimension(chain.structure))
    direction /= np.linalg.norm(direction)
    first = fresh_memo.memo.perturbed(chain, direction, 1e-6)
    again = fresh_memo.memo.perturbed(chain, direction, 1e-6)
    other = fresh_memo.memo.perturbed(chain, direction, 1e-5)
    assert fresh_memo.memo.hits == 1 and again is first
    expected = perturb_chain(chain, direction, 1e-6)
    np.testing.assert_array_equal(first.axes, expected.axes)
    np.testing.assert_array_equal(first.tool, expected.tool)
    assert not np.array_equal(other.tool, first.tool)


def test_a_disabled_memo_always_computes():
    memo = partner_memo.PartnerMemo(enabled=False)
    calls = []
    for _ in range(2):
        memo.remembered("x", (b"key",), lambda: calls.append(1) or len(calls))
    assert calls == [1, 1] and memo.hits == 0
