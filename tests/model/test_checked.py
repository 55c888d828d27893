"""kinmodels/model/checked.py: the facade the registry wraps around every model runs each
public method in the plugin boundary, checks the hooks' output, and refuses a convention that
replaces a method kinmodels checks. kinmodels/model/contract.py declares the hooks."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from kinmodels.plugins.dh import DH
from kinmodels.plugins.poe import POE

from kinmodels.errors import ModelContractError, PluginError
from kinmodels.model import JointErrorModel, Model, SerialLinkModel
from kinmodels.model.bound import InputBoundModel, bind_inputs
from kinmodels.model.checked import CheckedModel, checked, checked_model
from kinmodels.model.contract import FINAL, HOOKS


def _public_and_hooks(cls) -> set[str]:
    return {name for name, value in vars(cls).items()
            if callable(value) and not name.startswith("__")}


def test_every_method_of_the_contract_is_a_hook_or_final():
    """A method added to Model, JointErrorModel or SerialLinkModel must be declared: either a
    hook (HOOKS) or a method kinmodels checks (FINAL). The rest are private helpers of the
    final methods, and the facade offers every public method."""
    helpers = {"_check_extraction", "_parameters", "_parameter_table", "checked_link_derivatives",
               "_checked_constants", "joint_frames"}
    declared = set(HOOKS) | set(FINAL) | helpers
    for cls in (Model, JointErrorModel, SerialLinkModel):
        assert _public_and_hooks(cls) <= declared, cls
    public = {n for n in set(HOOKS) | set(FINAL) if not n.startswith("_")}
    offered = {n for n, _ in inspect.getmembers(CheckedModel)}
    not_offered = {"parameters", "parameter_jacobian", "pose_jacobian_with_inputs",
                   "link_constants", "joint_signs", "link_derivatives"}  # reached inside
    assert public - not_offered <= offered


class ShortJacobian(POE):
    name = "short_jacobian"

    def pose_jacobian(self, params, q, structure):
        return np.zeros((len(q), 6, 1))


class NaNJacobian(POE):
    name = "nan_jacobian"

    def pose_jacobian(self, params, q, structure):
        return np.full((len(q), 6, len(params)), np.nan)


class ComplexJacobian(POE):
    name = "complex_jacobian"

    def pose_jacobian(self, params, q, structure):
        return np.zeros((len(q), 6, len(params)), complex)


@pytest.mark.parametrize("model, match", [(ShortJacobian(), r"shape \(2, 6, 1\)"),
                                          (NaNJacobian(), "non-finite"),
                                          (ComplexJacobian(), "complex values")])
def test_a_malformed_pose_jacobian_is_the_model_s_broken_contract(model, match):
    facade = checked(model)
    p = np.zeros(facade.parameter_count("RR"))
    with pytest.raises(ModelContractError, match=match) as info:
        facade.pose_jacobian(p, np.zeros((2, 2)), "RR")
    assert info.value.model == model.name and info.value.method == "pose_jacobian"


def test_identification_gets_the_check_wherever_the_model_comes_from():
    from kinmodels.calibration.identification import identification_jacobian

    with pytest.raises(ModelContractError, match="pose_jacobian"):
        identification_jacobian(ShortJacobian(), np.zeros(ShortJacobian().parameter_count("RR")),
                                np.zeros((2, 2)), "RR")


def test_a_convention_may_not_replace_a_checked_method():
    class Unchecked(DH):
        name = "unchecked"

        def forward(self, params, q, structure, inputs=None):
            return np.eye(4)

    with pytest.raises(PluginError, match="overrides forward"):
        checked_model(Unchecked)
    assert isinstance(checked_model(DH), CheckedModel)
    with pytest.raises(PluginError, match="not a kinmodels.Model"):
        checked_model(object())


def test_declarations_are_checked():
    class Inputs(DH):
        name = "bad_inputs"

        def required_inputs(self, structure):
            return ("torque", 3)

    class Inapplicable(DH):
        name = "bad_properties"

        def inapplicable_properties(self):
            return {"completeness": 1}

    with pytest.raises(ModelContractError, match="required_inputs"):
        checked(Inputs()).required_inputs("RR")
    with pytest.raises(ModelContractError, match="inapplicable_properties"):
        checked(Inapplicable()).inapplicable_properties()


def test_the_facade_does_not_mutate_or_keep_the_caller_s_arrays():
    facade = checked(DH())
    p = np.zeros(facade.parameter_count("RR"))
    q = np.zeros((3, 2))
    before = p.copy(), q.copy()
    facade.forward(p, q, "RR")
    facade.pose_jacobian(p, q, "RR")
    assert np.array_equal(p, before[0]) and np.array_equal(q, before[1])


def test_binding_inputs_keeps_every_method_of_the_model(registry):
    model = registry.model("mdh+compliance")
    structure = "RRRRRR"
    chain = registry.robot("ur5").chain()
    params = model.from_screw(chain)
    q = np.random.default_rng(0).uniform(-1, 1, (4, 6))
    inputs = {"torque": np.random.default_rng(1).normal(size=(4, 6))}
    bound = bind_inputs(model, structure, inputs)
    assert isinstance(bound, InputBoundModel) and bound.required_inputs(structure) == ()
    assert bound.parameter_names(structure) == model.parameter_names(structure)
    np.testing.assert_array_equal(bound.forward(params, q, structure),
                                  model.forward(params, q, structure, inputs))
    assert bind_inputs(registry.model("mdh"), structure, inputs) is registry.model("mdh")


def test_a_third_party_reading_kind_runs_in_the_boundary_and_is_checked():
    from types import SimpleNamespace

    from kinmodels.model.checked_kind import CheckedKind, checked_kind
    from kinmodels.model.kinds import BUILTIN_KINDS, ReadingKind

    class Broken(ReadingKind):
        name = "broken"
        rows = ("d",)
        row_units = ("m",)
        columns = {"d": "length"}

        def errors(self, meas, p, rot, own):
            raise SystemExit(0)

        def jacobian(self, meas, p, rot, dp, w, own, errors):
            return np.zeros((meas.count, 1, 2)), np.zeros((meas.count, 1, 0))

        def mask(self, meas):
            return np.ones((meas.count, 2), bool)

    meas = SimpleNamespace(count=3)
    kind = checked_kind(Broken())
    assert isinstance(kind, CheckedKind) and checked_kind(BUILTIN_KINDS[0]) is BUILTIN_KINDS[0]
    p, rot, dp = np.zeros((3, 3)), np.tile(np.eye(3), (3, 1, 1)), np.zeros((3, 3, 5))
    with pytest.raises(ModelContractError, match="reading kind 'broken': errors: raised "
                                                 "SystemExit"):
        kind.errors(meas, p, rot, np.zeros(0))
    with pytest.raises(ModelContractError, match=r"jacobian: returned shape \(3, 1, 2\)"):
        kind.jacobian(meas, p, rot, dp, dp, np.zeros(0), np.zeros((3, 1)))
    with pytest.raises(ModelContractError, match=r"mask: returned shape \(3, 2\)"):
        kind.mask(meas)
