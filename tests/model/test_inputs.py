"""Per-reading inputs (kinmodels/model/inputs.py): the contract's validation, binding, the
directions of a sequence, and joint torques from a URDF checked against the potential energy."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration.inputs import complete_inputs
from kinmodels.errors import MeasurementFileError, ReadingInputError
from kinmodels.io.measurements import measurements_from_csv
from kinmodels.io.pinocchio_bridge import GRAVITY
from kinmodels.kinematics.chain import forward_kinematics
from kinmodels.model.bound import bind_inputs
from kinmodels.model.inputs import check_inputs, directions_from_sequence, neutral_inputs

#: Central differences of the potential energy (step 1e-6 rad) against the torques: truncation
#: ~h^2 V''' ~ 1e-12 and cancellation ~eps V / h ~ 1e-8 N m for V ~ 100 J.
TORQUE_TOL = 1e-6



@pytest.fixture(scope="module")
def ur10(registry):
    robot = registry.robot("ur10")
    return robot, robot.chain(), robot.torque_function()


def test_a_lower_pair_model_ignores_inputs(registry, ur10):
    _, chain, _ = ur10
    model = registry.model("mdh")
    s = model.structure_for(chain)
    q = np.random.default_rng(0).uniform(-3, 3, size=(4, 6))
    p = model.from_screw(chain)
    assert model.required_inputs(s) == ()
    assert check_inputs(model, s, {"torque": "anything"}, 4) == {}
    np.testing.assert_array_equal(model.forward(p, q, s, inputs={"torque": np.ones((4, 6))}),
                                  model.forward(p, q, s))
    assert bind_inputs(model, s, {}) is model


def test_bad_inputs_are_typed_errors_naming_model_and_input(registry):
    model = registry.model("mdh+compliance+backlash")
    good = {"torque": np.zeros((2, 3)), "direction": np.ones((2, 3))}
    with pytest.raises(ReadingInputError, match=r"'mdh\+compliance\+backlash'.*'torque'.*miss"):
        check_inputs(model, "RRR", {"direction": good["direction"]}, 2)
    with pytest.raises(ReadingInputError, match="'direction'.*-1, 0 or \\+1, got 0.5"):
        check_inputs(model, "RRR", good | {"direction": np.full((2, 3), 0.5)}, 2)
    with pytest.raises(ReadingInputError, match="'torque'.*shape \\(2, 3\\)"):
        check_inputs(model, "RRR", good | {"torque": np.zeros((2, 4))}, 2)
    with pytest.raises(ReadingInputError, match="'torque'.*non-finite"):
        check_inputs(model, "RRR", good | {"torque": np.full((2, 3), np.nan)}, 2)
    with pytest.raises(ReadingInputError, match="mapping"):
        check_inputs(model, "RRR", [1, 2], 2)
    # one reading (n,) takes inputs without the reading axis
    one = check_inputs(model, "RRR", {"torque": np.zeros(3), "direction": np.ones(3)}, 1,
                       single=True)
    assert one["torque"].shape == (1, 3)


def test_neutral_inputs(registry):
    model = registry.model("mdh+thermal")
    assert set(neutral_inputs(model, "RR", 3)) == {"temperature"}
    assert np.all(neutral_inputs(model, "RR", 3)["temperature"] == 20.0)


def test_directions_of_a_sequence():
    q = np.array([[0.0, 1.0], [0.5, 1.0], [0.2, 2.0], [0.2, 1.5]])
    expected = np.array([[1, 1], [1, 1], [-1, 1], [-1, -1]], dtype=float)
    np.testing.assert_array_equal(directions_from_sequence(q), expected)
    # taken in the reverse order of the rows
    order = np.arange(4)[::-1]
    np.testing.assert_array_equal(directions_from_sequence(q, order)[::-1],
                                  directions_from_sequence(q[::-1]))


def test_torques_are_the_gradient_of_the_potential_energy(ur10):
    """Holding torques = dV/dq; the payload's V = m g z of its centre of mass through the
    chain's own kinematics, the arm's = M g z of Pinocchio's centre of mass (another path
    than computeGeneralizedGravity)."""
    import pinocchio as pin

    from kinmodels.io.pinocchio_bridge import _build_urdf_model
    from kinmodels.io.urdf_xml import scan_urdf_xml
    from kinmodels.io.robot_data import robots_directory

    robot, chain, torques = ur10
    path = robots_directory() / "ur_description/urdf/ur10_robot.urdf"
    model = _build_urdf_model(path, scan_urdf_xml(path))
    data = model.createData()
    mass, com = 5.0, np.array([0.05, -0.02, 0.1])
    q = np.array([0.3, -1.1, 1.4, -0.6, 0.9, 0.2])

    def potential(qq):
        pose = forward_kinematics(chain, qq)
        arm = pin.centerOfMass(model, data, qq)[2] * pin.computeTotalMass(model)
        return GRAVITY * (mass * (pose[2, 3] + pose[2, :3] @ com) + arm)

    h = 1e-6
    grad = np.array([(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(6)])
    got = torques(q[None], np.array([mass]), com[None])[0]
    assert np.max(np.abs(got - grad)) < TORQUE_TOL


def test_complete_inputs(registry, ur10):
    _, chain, torques = ur10
    model = registry.model("mdh+compliance+backlash")
    text = ("# sequence: true\n# payload_mass[kg]: 2\n# payload_x: 0\n# payload_y: 0\n"
            "# payload_z[mm]: 100\nq1,q2,q3,q4,q5,q6,x,y,z\n" +
            "0,-1,1,0,0,0,1,0,0\n0.1,-1.2,1,0,0,0,1,0,0\n")
    meas = complete_inputs(measurements_from_csv(text, "seq.csv"), model, "RRRRRR", torques)
    np.testing.assert_array_equal(meas.inputs["direction"][1], [1, -1, 1, 1, 1, 1])
    expected = torques(meas.q, np.full(2, 2.0), np.tile([0, 0, 0.1], (2, 1)))
    np.testing.assert_allclose(meas.inputs["torque"], expected)
    plain = measurements_from_csv("q1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,0,0\n", "plain.csv")
    with pytest.raises(MeasurementFileError, match=r"plain\.csv, line 1.*dir1\.\.dir6"):
        complete_inputs(plain, model, "RRRRRR", torques)
    with pytest.raises(ReadingInputError, match="'torque'.*tau1..tau6"):
        complete_inputs(plain, registry.model("mdh+compliance"), "RRRRRR", None)
    with pytest.raises(MeasurementFileError, match="temperature"):
        complete_inputs(plain, registry.model("mdh+thermal"), "RRRRRR")
    # a payload for the whole file when it states none
    given = complete_inputs(plain, registry.model("mdh+compliance"), "RRRRRR", torques,
                            payload=(3.0, np.array([0, 0, 0.05])))
    assert given.inputs["payload_mass"].tolist() == [3.0]
