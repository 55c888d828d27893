"""conformance/calls.py: a model's exceptions become ModelContractError naming model and
method; the harness's own exceptions stay what they are (a harness error, never the model's)."""

from __future__ import annotations

import numpy as np
import pytest
from kinmodels.conformance import calls
from kinmodels.conformance.completeness import check_completeness
from kinmodels.conformance.equivalence import check_equivalence
from kinmodels.conformance.proportionality import check_proportionality
from kinmodels.conformance.strategies import Case
from kinmodels.plugins.dh import DH
from kinmodels.plugins.mdh import MDH

from kinmodels.errors import ExtractionError, ModelContractError
from kinmodels.kinematics.sampling import random_chain


class IndexingDH(DH):
    """DH whose extraction indexes past the end of a list (a plugin bug)."""

    name = "dh_indexing"

    def _from_screw(self, chain, structure):
        return [0.0][3]


class ExitingDH(DH):
    name = "dh_exiting"

    def _forward(self, params, q, structure):
        raise SystemExit(3)


def generic_case(seed=0, structure="RRR"):
    chain = random_chain(np.random.default_rng(seed), structure)
    return Case(chain, "generic", f"random {structure}", {}, chain.characteristic_length())


def test_call_names_model_and_method_and_chains_the_cause():
    with pytest.raises(ModelContractError, match=r"model 'dh_indexing': from_screw raised "
                                                 r"IndexError") as info:
        calls.call(IndexingDH(), "from_screw", generic_case().chain)
    assert isinstance(info.value.__cause__, IndexError)


def test_kinmodels_errors_pass_unchanged():
    class Refusing(DH):
        name = "dh_refusing"

        def _from_screw(self, chain, structure):
            raise ExtractionError("not this one")

    with pytest.raises(ExtractionError, match="not this one"):
        calls.call(Refusing(), "from_screw", generic_case().chain)


def test_a_plugin_exit_is_a_broken_contract_and_an_interrupt_is_not():
    model = ExitingDH()
    p = np.zeros(model.parameter_count("RR"))
    with pytest.raises(ModelContractError, match="forward raised SystemExit"):
        calls.guarded(model).forward(p, np.zeros(2), "RR")

    class Interrupted(DH):
        def _forward(self, params, q, structure):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        calls.guarded(Interrupted()).forward(p, np.zeros(2), "RR")


def test_guarded_models_keep_attributes_and_guard_held_models():
    class Holder(DH):
        name = "holder"
        base = IndexingDH()

    guarded = calls.guarded(Holder())
    assert guarded.name == "holder" and calls.unguarded(guarded).name == "holder"
    assert calls.guarded(guarded) is guarded
    with pytest.raises(ModelContractError, match="'dh_indexing': from_screw"):
        guarded.base.from_screw(generic_case().chain)


@pytest.mark.parametrize("check", [
    check_completeness, check_proportionality,
    lambda model, case, rng: check_equivalence(model, {"mdh": MDH()}, case, rng)])
def test_a_plugin_bug_fails_the_geometry_charged_to_the_model(check):
    """Before, the IndexError escaped the check and the harness could not tell it from its
    own bugs."""
    m = check(IndexingDH(), generic_case(), np.random.default_rng(0))
    assert not m.passed and "broken model" in m.message and "IndexError" in m.message
    assert "dh_indexing" in m.message and "from_screw" in m.message


def test_an_other_models_bug_in_equivalence_is_not_charged_to_this_model():
    m = check_equivalence(MDH(), {"dh_indexing": IndexingDH()}, generic_case(),
                          np.random.default_rng(0))
    assert m.passed and m.details["not_counted"]


def test_a_bug_of_the_harness_is_not_converted(monkeypatch):
    """An exception from kinmodels' own code keeps its type, so the cell reports a harness
    error instead of a verdict on the model."""
    from kinmodels.conformance import completeness

    def broken(*args, **kwargs):
        raise IndexError("harness bug")

    monkeypatch.setattr(completeness, "rank_decision", broken)
    with pytest.raises(IndexError, match="harness bug"):
        check_completeness(DH(), generic_case(), np.random.default_rng(0))
