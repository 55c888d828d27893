"""Who the harness charges: a model's exceptions reach the checks as ModelContractError naming
model and method (the plugin boundary of its checked facade), so they fail the geometry; the
harness's own exceptions stay what they are (a harness error, never the model's)."""

from __future__ import annotations

import numpy as np
import pytest
from kinmodels.conformance.completeness import check_completeness
from kinmodels.conformance.equivalence import check_equivalence
from kinmodels.conformance.proportionality import check_proportionality
from kinmodels.conformance.strategies import Case
from kinmodels.plugins.dh import DH
from kinmodels.plugins.mdh import MDH

from kinmodels.errors import ExtractionError, ModelContractError
from kinmodels.kinematics.sampling import random_chain
from kinmodels.model.checked import checked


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
    with pytest.raises(ModelContractError, match=r"model 'dh_indexing': from_screw: raised "
                                                 r"IndexError") as info:
        checked(IndexingDH()).from_screw(generic_case().chain)
    assert isinstance(info.value.__cause__, IndexError)


def test_kinmodels_errors_pass_unchanged():
    class Refusing(DH):
        name = "dh_refusing"

        def _from_screw(self, chain, structure):
            raise ExtractionError("not this one")

    with pytest.raises(ExtractionError, match="not this one"):
        checked(Refusing()).from_screw(generic_case().chain)


def test_a_plugin_exit_is_a_broken_contract_and_an_interrupt_is_not():
    model = ExitingDH()
    p = np.zeros(model.parameter_count("RR"))
    with pytest.raises(ModelContractError, match="forward: raised SystemExit"):
        checked(model).forward(p, np.zeros(2), "RR")

    class Interrupted(DH):
        def _forward(self, params, q, structure):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        checked(Interrupted()).forward(p, np.zeros(2), "RR")


def test_checked_models_keep_attributes_and_check_a_base():
    from kinmodels.plugins.higher_pair import CorrectedModel, JointCorrection

    corrected = CorrectedModel(IndexingDH(), {"*": JointCorrection("polynomial", degree=1)},
                               name="holder")
    guarded = checked(corrected)
    assert guarded.name == "holder" and guarded.convention.name == "holder"
    assert checked(guarded) is guarded and guarded.higher_pair
    with pytest.raises(ModelContractError, match="'dh_indexing': from_screw") as info:
        guarded.base.from_screw(generic_case().chain)
    assert info.value.model == "dh_indexing" and info.value.method == "from_screw"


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
