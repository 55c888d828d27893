"""The Model base class: validation of input and of a plugin's output."""

import numpy as np
import pytest

from kinmodels import Chain, Parameter, SerialLinkModel, forward_kinematics, same_robot
from kinmodels.errors import ExtractionError, ModelContractError, ParameterError, ShapeError
from kinmodels.kinematics.screw import rot_x, trans_x


class PlanarLinks(SerialLinkModel):
    """Each link: Tx(a_i) then Rx(alpha_i); joints about z. Only what these tests need."""

    name = "planar_links"
    summary = "test model"
    reference = "none"

    def parameters(self, structure):
        out = []
        for i in range(1, len(structure) + 1):
            out += [Parameter(f"a{i}", "m", i), Parameter(f"alpha{i}", "rad", i)]
        return tuple(out)

    def link_constants(self, params, structure):
        consts = [np.eye(4)]
        for i in range(len(structure)):
            consts.append(trans_x(params[2 * i]) @ rot_x(params[2 * i + 1]))
        return consts

    def _from_screw(self, chain, structure):
        raise NotImplementedError


def test_forward_and_to_screw_of_a_serial_link_model():
    m = PlanarLinks()
    p = np.array([0.5, 0.0, 0.3, 0.0])
    q = np.array([0.2, -0.4])
    t = m.forward(p, q, "RR")
    # planar 2R: tool at (a1 cos q1 + a2 cos(q1+q2), a1 sin q1 + a2 sin(q1 + q2))
    assert t[:3, 3] == pytest.approx([0.5 * np.cos(0.2) + 0.3 * np.cos(-0.2),
                                      0.5 * np.sin(0.2) + 0.3 * np.sin(-0.2), 0], abs=1e-15)
    chain = m.to_screw(p, "RR")
    assert isinstance(chain, Chain) and chain.structure == "RR"
    assert np.allclose(forward_kinematics(chain, q), t, atol=1e-15)
    assert m.forward(p, np.zeros((7, 2)), "RR").shape == (7, 4, 4)


def test_parameter_errors_name_model_and_parameter():
    m = PlanarLinks()
    with pytest.raises(ParameterError, match=r"planar_links.*takes 4 parameters"):
        m.forward(np.zeros(3), np.zeros(2), "RR")
    with pytest.raises(ParameterError, match=r"planar_links.*parameter 'alpha2'.*nan"):
        m.forward(np.array([1, 0, 1, np.nan]), np.zeros(2), "RR")
    with pytest.raises(ParameterError, match="dtype"):
        m.forward(np.array(["a"] * 4), np.zeros(2), "RR")
    with pytest.raises(ShapeError, match=r"planar_links.*\(2,\) or \(N, 2\)"):
        m.forward(np.zeros(4), np.zeros(3), "RR")


def test_complex_parameters_pass_through_for_complex_step():
    m = PlanarLinks()
    p = np.array([0.5, 0.0, 0.3, 0.0], dtype=complex)
    p[0] += 1e-30j
    t = m.forward(p, np.array([0.2, 0.1]), "RR")
    # d(x)/d(a1) = cos(q1)
    assert np.imag(t[0, 3]) / 1e-30 == pytest.approx(np.cos(0.2), rel=1e-14)


class Broken(PlanarLinks):
    name = "broken"
    mode = "shape"

    def _forward(self, params, q, structure):
        return np.zeros((2, 2)) if self.mode == "shape" else np.full((q.shape[0], 4, 4), np.nan)

    def _from_screw(self, chain, structure):
        return np.zeros(3) if self.mode == "shape" else np.full(4, np.nan)


@pytest.mark.parametrize("mode,error", [("shape", ModelContractError), ("nan", ExtractionError)])
def test_contract_violations_are_typed(mode, error):
    m = Broken()
    m.mode = mode
    chain = PlanarLinks().to_screw(np.array([0.5, 0, 0.3, 0]), "RR")
    with pytest.raises(ModelContractError, match="broken"):
        m.forward(np.zeros(4), np.zeros(2), "RR")
    with pytest.raises(error, match="broken"):
        m.from_screw(chain)


def test_bad_units_are_a_contract_error():
    class BadUnits(PlanarLinks):
        def parameters(self, structure):
            return (Parameter("a", "mm"),)

    with pytest.raises(ModelContractError, match="unit 'mm'"):
        BadUnits().parameter_names("R")


def test_same_robot_after_to_screw_from_parameters():
    m = PlanarLinks()
    a = m.to_screw(np.array([0.5, 0.1, 0.3, 0.2]), "RR")
    b = m.to_screw(np.array([0.5, 0.1, 0.3, 0.2 + 1e-6]), "RR")
    assert same_robot(a, a) and not same_robot(a, b)


#: float16 holds a reading to 2^-11 relative (~5e-4 rad at 1 rad): computing in float16
#: errs by that much; computing in float64 from the same (exactly representable) values
#: agrees with the float64 reference to round-off (~1e-16 on O(1) entries).
SMALL_DTYPE_TOL = 1e-14


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.int8, np.uint8, np.int64])
def test_small_dtype_readings_are_computed_in_float64(dtype):
    m = PlanarLinks()
    p = np.array([0.5, 0.1, 0.3, -0.2])
    q = np.array([[1, 2], [3, -1]] if dtype != np.uint8 else [[1, 2], [3, 1]]).astype(dtype)
    t = m.forward(p, q, "RR")
    assert t.dtype == np.float64
    reference = m.forward(p, q.astype(np.float64), "RR")
    assert np.max(np.abs(t - reference)) <= SMALL_DTYPE_TOL
    q16 = np.array([0.7, -1.3], dtype=np.float16)
    assert np.max(np.abs(m.forward(p, q16, "RR") - m.forward(p, q16.astype(float), "RR"))) \
        <= SMALL_DTYPE_TOL


class Mutating(PlanarLinks):
    """A plugin that writes into the arrays it is given."""

    name = "mutating"

    def _forward(self, params, q, structure):
        out = super()._forward(params, q, structure)
        params[:] = 99.0
        q[:] = 99.0
        return out


def test_forward_never_hands_the_callers_arrays_to_the_plugin():
    m = Mutating()
    p = np.array([0.5, 0.1, 0.3, -0.2])
    q = np.array([[0.2, 0.4], [0.1, -0.3]])
    p_before, q_before = p.copy(), q.copy()
    m.forward(p, q, "RR")
    m.forward(p.astype(complex), q, "RR")
    assert np.array_equal(p, p_before) and np.array_equal(q, q_before)


class WrongConstants(PlanarLinks):
    name = "wrong_constants"
    how = "count"

    def link_constants(self, params, structure):
        consts = super().link_constants(params, structure)
        if self.how == "count":
            return consts[:-1]
        if self.how == "shape":
            return [c[:3] for c in consts]
        return "not transforms"


@pytest.mark.parametrize("how", ["count", "shape", "type"])
def test_wrong_link_constants_are_a_contract_error_naming_model_and_method(how):
    m = WrongConstants()
    m.how = how
    with pytest.raises(ModelContractError, match=r"'wrong_constants'.*link_constants"):
        m.forward(np.zeros(4), np.zeros((3, 2)), "RR")
    with pytest.raises(ModelContractError, match=r"'wrong_constants'.*link_constants"):
        m.to_screw(np.zeros(4), "RR")


def test_exact_jacobian_is_not_inherited_by_a_subclass_that_changes_the_product(registry):
    """A subclass overriding ``link_constants`` (a reduced or extended model) would make the
    parent's ``link_derivatives`` wrong: the core then offers no exact Jacobian."""
    dh = registry.model("dh")

    class Extended(type(dh.convention)):
        def link_constants(self, params, structure):
            consts = super().link_constants(params, structure)
            consts[-1] = consts[-1] @ trans_x(0.1)
            return consts

    p = np.zeros(dh.parameter_count("RR"))
    q = np.zeros((2, 2))
    assert dh.pose_jacobian(p, q, "RR") is not None
    assert Extended().pose_jacobian(p, q, "RR") is None


class NamesNotParameters(PlanarLinks):
    name = "names_not_parameters"

    def parameters(self, structure):
        return tuple(p.name for p in super().parameters(structure))


def test_parameters_that_are_not_parameter_entries_are_a_contract_error():
    with pytest.raises(ModelContractError, match=r"'names_not_parameters'.*parameters: returned 'a1'"):
        NamesNotParameters().forward(np.zeros(4), np.zeros(2), "RR")
