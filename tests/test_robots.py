"""The robot catalogue: every robot loads, has its documented joints, and its canonical FK
equals Pinocchio's FK of the URDF model itself (built here with buildModelFromUrdf)."""

from __future__ import annotations

import dataclasses
import importlib.metadata
import re

import numpy as np
import pinocchio as pin
import pluggy
import pytest

from kinmodels import hookspecs
from kinmodels import robots as robots_module
from kinmodels.errors import ModelContractError, RobotContractError
from kinmodels.io.robot_data import robots_directory
from kinmodels.kinematics.chain import Chain, forward_kinematics
from kinmodels.kinematics.dh_table import screw_from_dh
from kinmodels.kinematics.screw import pose_error
from kinmodels.robots import BUILTIN_ROBOTS, PUMA560_DH, Robot

#: Canonical FK vs Pinocchio FK of the URDF: both double precision over <= 7 joints of arms
#: under 1.3 m; rounding is ~1e-15 L, so 1e-10 L (and 1e-10 rad) has five orders of margin.
FK_TOL = 1e-10

#: name -> (URDF relative to robots_directory() or None, tip frame, joint names)
EXPECTED = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0",
            ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
             "wrist_2_joint", "wrist_3_joint")),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0",
             ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint")),
    "panda": ("panda_description/urdf/panda.urdf", "panda_link8",
              tuple(f"panda_joint{i}" for i in range(1, 8))),
    "z1": ("z1_description/urdf/z1.urdf", "link06", tuple(f"joint{i}" for i in range(1, 7))),
    "so100": ("so_arm_description/urdf/so100.urdf", "gripper",
              ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector",
               tuple(f"j2s6s200_joint_{i}" for i in range(1, 7))),
    "puma560": (None, None, tuple(f"j{i}" for i in range(1, 7))),
}
URDF_ROBOTS = [n for n, (f, _, _) in EXPECTED.items() if f is not None]
BY_NAME = {r.name: r for r in BUILTIN_ROBOTS}


def test_catalogue_is_the_expected_set():
    assert [r.name for r in BUILTIN_ROBOTS] == list(EXPECTED)
    assert len(BY_NAME) == len(BUILTIN_ROBOTS)  # unique names


def test_robots_directory_holds_the_urdfs():
    d = robots_directory()
    assert d.is_dir() and d.name == "robots"
    for name in URDF_ROBOTS:
        assert (d / EXPECTED[name][0]).is_file(), name


@pytest.mark.parametrize("name", list(EXPECTED))
def test_robot_loads_with_documented_joints(name):
    robot = BY_NAME[name]
    chain = robot.chain()
    assert isinstance(chain, Chain)
    _, tip, names = EXPECTED[name]
    assert chain.names == names
    assert chain.structure == "R" * len(names)
    # the summary documents joint count and tip frame
    assert f"{len(names)} revolute joints" in robot.summary
    if tip is not None:
        assert tip in robot.summary and tip in robot.source
    assert robot.chain() is chain  # cached


@pytest.mark.parametrize("name", URDF_ROBOTS)
def test_urdf_robot_fk_equals_pinocchio_of_urdf(name, reference):
    relpath, tip, names = EXPECTED[name]
    chain = BY_NAME[name].chain()
    model = pin.buildModelFromUrdf(str(robots_directory() / relpath))
    frame = model.getFrameId(tip, pin.BODY)
    assert frame < model.nframes and model.frames[frame].name == tip
    rng = np.random.default_rng(sum(map(ord, name)))
    q = rng.uniform(-np.pi, np.pi, size=(100, chain.n))
    data = model.createData()
    expected = []
    for qk in reference.pinocchio_configurations(model, names, q):
        pin.forwardKinematics(model, data, qk)
        pin.updateFramePlacements(model, data)
        expected.append(data.oMf[frame].homogeneous)
    dp, dr = pose_error(forward_kinematics(chain, q), np.array(expected))
    length = chain.characteristic_length()
    print(f"{name}: {chain.n} joints, L = {length:.3f} m, position {np.max(dp):.2e} m, "
          f"rotation {np.max(dr):.2e} rad")
    assert np.max(dp) <= FK_TOL * length
    assert np.max(dr) <= FK_TOL
    # the chain is not trivially the identity: the tool really moves with q
    assert np.max(np.linalg.norm(np.diff(np.array(expected)[:, :3, 3], axis=0), axis=-1)) > 0.01


def test_kinova_continuous_joints_are_handled():
    model = pin.buildModelFromUrdf(str(robots_directory() / EXPECTED["kinova"][0]))
    continuous = [model.names[i] for i in range(1, model.njoints) if model.joints[i].nq == 2]
    assert continuous == ["j2s6s200_joint_1", "j2s6s200_joint_4", "j2s6s200_joint_6"]
    assert set(continuous) <= set(BY_NAME["kinova"].chain().names)


def test_puma560_is_corke_dh_table():
    chain = BY_NAME["puma560"].chain()
    assert chain == screw_from_dh(PUMA560_DH)  # exact
    d = {k: v for k, v in zip(("theta", "d", "a", "alpha"), np.array(
        [r[:4] for r in PUMA560_DH], dtype=float).T)}
    np.testing.assert_array_equal(d["a"], [0, 0.4318, 0.0203, 0, 0, 0])
    np.testing.assert_array_equal(d["d"], [0.67183, 0, 0.15005, 0.4318, 0, 0])
    np.testing.assert_array_equal(d["alpha"], np.pi * np.array([0.5, 0, -0.5, 0.5, -0.5, 0]))
    np.testing.assert_array_equal(d["theta"], 0)
    assert "Corke" in BY_NAME["puma560"].source and "Armstrong" in BY_NAME["puma560"].source


def test_robot_is_frozen_and_loads_once():
    calls = []
    chain = BY_NAME["puma560"].chain()

    def loader():
        calls.append(1)
        return chain

    robot = Robot("counted", "a robot", "test", loader)
    assert robot.chain() is chain and robot.chain() is chain
    assert calls == [1]
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.name = "other"
    assert robot == Robot("counted", "a robot", "test", lambda: chain)  # loader not compared
    bad = Robot("bad", "returns no chain", "test", lambda: 42)
    with pytest.raises(ModelContractError, match="robot 'bad': chain: loader returned int"):
        bad.chain()


def test_register_robots_hook():
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    pm.register(robots_module)
    got: list = []
    pm.hook.register_robots(register=got.append)
    assert [r.name for r in got] == list(EXPECTED)
    assert all(isinstance(r, Robot) for r in got)


def test_entry_point_names_this_module():
    eps = {e.name: e.value for e in importlib.metadata.entry_points(group=hookspecs.PROJECT)}
    assert eps.get("robots") == "kinmodels.robots"


def test_catalogue_through_the_plugin_registry(registry):
    """End to end: the entry point loads this module and the registry holds every robot."""
    assert set(EXPECTED) <= set(registry.robots)
    assert registry.robot("ur5").chain().n == 6


def test_puma560_matches_robotics_toolbox():
    """The catalogue PUMA against an independent implementation: robotics-toolbox-python's
    DH.Puma560 (standard DH, Corke's values), at random joint angles."""
    rtb = pytest.importorskip("roboticstoolbox")
    reference = rtb.models.DH.Puma560()
    chain = BY_NAME["puma560"].chain()
    rng = np.random.default_rng(5600)
    q = rng.uniform(-np.pi, np.pi, size=(50, 6))
    ours = forward_kinematics(chain, q)
    theirs = np.array([reference.fkine(qk).A for qk in q])
    dp, dr = pose_error(ours, theirs)
    assert np.max(dp) < 1e-12 and np.max(dr) < 1e-12  # same table, round-off only


def test_every_robot_has_an_independent_reference():
    rng = np.random.default_rng(8)
    for robot in BUILTIN_ROBOTS:
        chain = robot.chain()
        q = rng.uniform(-np.pi, np.pi, size=(5, chain.n))
        dp, dr = pose_error(forward_kinematics(chain, q), robot.reference(q))
        assert np.max(dp) < 1e-12 and np.max(dr) < 1e-12, robot.name
        assert robot.reference_label in ("Pinocchio on the URDF",
                                         "the DH table's product of link transforms")


def test_joint_limits_of_the_catalogue():
    by_name = {r.name: r for r in BUILTIN_ROBOTS}
    puma = by_name["puma560"].joint_limits()
    # Corke's toolbox qlim of joints 2 and 6, in degrees
    np.testing.assert_allclose(np.degrees(puma[[1, 5]]), [[-45, 225], [-266, 266]])
    panda = by_name["panda"].joint_limits()
    assert panda.shape == (7, 2) and np.all(panda[:, 0] < panda[:, 1])
    assert panda[3, 1] < 0  # the elbow never straightens: the URDF's, not a default
    kinova = by_name["kinova"].joint_limits()
    assert np.isnan(kinova[0]).all() and np.isfinite(kinova[1]).all()  # joint 1 continuous
    kinova[:] = 0.0  # a copy: the cache is untouched
    assert np.isnan(by_name["kinova"].joint_limits()[0]).all()


def test_joint_limits_without_a_source_and_a_bad_loader():
    chain = screw_from_dh(PUMA560_DH)
    bare = Robot("bare", "no limits", "test", lambda: chain)
    assert bare.joint_limits().shape == (6, 2) and np.isnan(bare.joint_limits()).all()
    bad = Robot("bad", "reversed", "test", lambda: chain,
                limits_loader=lambda: np.tile([1.0, -1.0], (6, 1)))
    with pytest.raises(ModelContractError, match="lower <= upper"):
        bad.joint_limits()


@pytest.mark.parametrize("fields,words", [
    ({"loader": 3}, "loader must be callable, got 3"),
    ({"name": ""}, "name must be a non-empty string"),
    ({"summary": None}, "summary must be a string"),
    ({"reference": "pinocchio"}, "reference must be callable or None"),
    ({"urdf": 7, "tip": "tool0"}, "urdf must be a path or None"),
    ({"urdf": "arm.urdf"}, "urdf and tip go together"),
])
def test_a_robot_with_a_field_of_the_wrong_type_is_refused_when_built(fields, words):
    """A plugin's Robot(loader=3) registered, then broke the first command that used it."""
    args = {"name": "arm", "summary": "an arm", "source": "here", "loader": lambda: None,
            **fields}
    with pytest.raises(RobotContractError, match=re.escape(words)):
        Robot(**args)
