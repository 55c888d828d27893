"""A calibrated chain written into the robot's own URDF: the XML differs from the nominal only
in the calibrated joints' origins (and the added links), Pinocchio reads the same joints, and
its forward kinematics is the calibrated chain's."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from kinmodels.calibration.simulate import perturbed_chain
from kinmodels.errors import ArgumentTypeError, ChainError, URDFError
from kinmodels.io.urdf_into import calibrated_urdf, exact_rpy, path_to_tip
from kinmodels.io.urdf_out import rotation_from_rpy
from kinmodels.kinematics.chain import Chain, forward_kinematics
from kinmodels.kinematics.screw import rot_x, rot_y, rot_z

#: Requirement of the issue: the calibrated URDF reproduces the calibrated chain within 1e-9 m
#: (the catalogue arms are ~1 m long, so 1e-9 L) and 1e-9 rad.
FK_M = FK_RAD = 1e-9
#: Calibration-sized errors: 2 mm on every line and the tool, 5 mrad on every direction.
LENGTH_ERROR, ANGLE_ERROR = 2e-3, 5e-3
#: An rpy triple reproduces its rotation to round-off: a few units of 1e-16 in each entry.
RPY_ROUNDOFF = 1e-15

_UNCHANGED_FRAME = np.array([[0.0, -1, 0, 0.3], [1, 0, 0, -0.2], [0, 0, 1, 1.1], [0, 0, 0, 1]])


def urdf_robots(registry):
    return [name for name, robot in registry.robots.items()
            if getattr(robot, "urdf", None) is not None]


def _signature(el: ET.Element):
    return el.tag, dict(el.attrib), (el.text or "").strip()


def xml_differences(nominal: str, calibrated: str) -> tuple[set, list]:
    """The joints whose origins differ, and every other difference (as text), between two
    URDFs whose calibrated one may end with added elements."""
    a = ET.fromstring(nominal)
    b = ET.fromstring(calibrated)
    origins, other = set(), []

    def walk(x, y, where):
        if _signature(x) != _signature(y):
            other.append(f"{where}: {_signature(x)} != {_signature(y)}")
        kids_x, kids_y = list(x), list(y)
        if x.tag == "joint" and x.get("type"):  # a joint's origin, present or not, apart
            ox, oy = x.find("origin"), y.find("origin")
            if (ox.attrib if ox is not None else {}) != (oy.attrib if oy is not None else {}):
                origins.add(x.get("name"))
            kids_x = [k for k in kids_x if k.tag != "origin"]
            kids_y = [k for k in kids_y if k.tag != "origin"]
        if len(kids_x) != len(kids_y):
            other.append(f"{where}: {len(kids_x)} children != {len(kids_y)}")
        for cx, cy in zip(kids_x, kids_y):
            walk(cx, cy, f"{where}/{cx.tag}[{cx.get('name', '')}]")

    extra = list(b)[len(a):]
    trimmed = ET.Element(b.tag, b.attrib)  # the calibrated robot without what it added
    trimmed.text = b.text
    trimmed.extend(list(b)[:len(a)])
    walk(a, trimmed, "robot")
    return origins, other + [f"added {e.tag} {e.get('name')}" for e in extra]


def _limits_of(robot):
    lim = robot.joint_limits()
    return np.where(np.isnan(lim), [-math.pi, math.pi], lim)


def _pinocchio_poses(text, frame_name, names, q, reference):
    model = pin.buildModelFromXML(text)
    data = model.createData()
    fid = model.getFrameId(frame_name)
    out = []
    for cfg in reference.pinocchio_configurations(model, names, q):
        pin.framesForwardKinematics(model, data, cfg)
        out.append(data.oMf[fid].homogeneous)
    return model, np.array(out)


@pytest.mark.parametrize("seed", [0, 1])
def test_every_catalogue_urdf_takes_its_calibration(registry, reference, seed):
    names = urdf_robots(registry)
    assert len(names) >= 6  # ur5, ur10, panda, z1, so100, kinova
    for name in names:
        robot = registry.robot(name)
        nominal_text = robot.urdf_path().read_text(encoding="utf-8")
        nominal = robot.chain()
        rng = np.random.default_rng(seed)
        truth, _ = perturbed_chain(nominal, rng, length_error=LENGTH_ERROR,
                                   angle_error=ANGLE_ERROR)
        # a fit's chain is named j1..: the names come from the URDF, by position
        fitted = Chain.from_arrays(truth.structure, truth.axes, truth.points, truth.tool)
        frame = _UNCHANGED_FRAME if seed else None
        out = calibrated_urdf(nominal_text, fitted, robot.tip, source=name,
                              world_link="instrument" if seed else None, frame=frame)
        path, _ = path_to_tip(ET.fromstring(nominal_text), robot.tip)
        calibrated_joints = {el.get("name") for el in path}
        origins, other = xml_differences(nominal_text, out.text)
        assert origins <= calibrated_joints, name
        assert set(nominal.names) <= origins, name  # every moving joint took its geometry
        added = {f"added {tag} {n}" for n in out.added for tag in ("link", "joint")}
        assert set(other) <= added, (name, [d for d in other if d not in added])
        assert len(other) == len(out.added), name

        before = pin.buildModelFromXML(nominal_text)
        q = rng.uniform(*_limits_of(robot).T, (30, nominal.n))
        model, poses = _pinocchio_poses(out.text, out.tip, nominal.names, q, reference)
        assert (model.nq, list(model.names)) == (before.nq, list(before.names)), name
        expected = forward_kinematics(fitted, q)
        if seed:
            expected = _UNCHANGED_FRAME @ expected
        np.testing.assert_allclose(poses[:, :3, 3], expected[:, :3, 3], rtol=0, atol=FK_M,
                                   err_msg=name)
        np.testing.assert_allclose(poses[:, :3, :3], expected[:, :3, :3], rtol=0, atol=FK_RAD,
                                   err_msg=name)


def test_names_limits_tags_and_comments_stay(registry):
    robot = registry.robot("ur5")
    text = robot.urdf_path().read_text(encoding="utf-8")
    truth, _ = perturbed_chain(robot.chain(), np.random.default_rng(3),
                               length_error=LENGTH_ERROR, angle_error=ANGLE_ERROR)
    out = calibrated_urdf(text, truth, robot.tip)
    assert out.text.startswith(text[:text.index("<robot")])  # declaration and comments
    assert out.text.count("<!--") == text.count("<!--")
    for tag in ("<limit", "<visual", "<collision", "<inertial", "<mesh", "<gazebo",
                "<transmission", 'type="revolute"'):
        assert out.text.count(tag) == text.count(tag), tag
    assert out.text.count("continuous") == text.count("continuous")
    assert out.tip == "tool0" and out.added == ()


def test_the_nominal_chain_changes_nothing(registry):
    """Written into its own URDF, a robot's chain rewrites no origin: recovering one through
    the chain's frames rounds it by ~1e-16 (``0.09464999999999996`` for ``0.09465``), and
    such a change is no calibration (urdf_into.UNCHANGED_TOLERANCE)."""
    for name in urdf_robots(registry):
        robot = registry.robot(name)
        text = robot.urdf_path().read_text(encoding="utf-8")
        out = calibrated_urdf(text, robot.chain(), robot.tip)
        assert out.changed == () and out.added == () and out.tip == robot.tip, name
        assert xml_differences(text, out.text) == (set(), []), name


@pytest.mark.parametrize("pitch", [math.pi / 2, math.pi / 2 - 1e-8, -math.pi / 2 + 3e-9, 0.3])
def test_exact_rpy_reproduces_rotations_at_the_gimbal(pitch):
    rot = (rot_z(0.7) @ rot_y(pitch) @ rot_x(-1.2))[:3, :3]
    back = rotation_from_rpy(*exact_rpy(rot))
    assert np.max(np.abs(back - rot)) < RPY_ROUNDOFF


def test_wrong_inputs_are_typed_errors(registry):
    robot = registry.robot("ur5")
    text = robot.urdf_path().read_text(encoding="utf-8")
    chain = robot.chain()
    with pytest.raises(URDFError, match="no link or joint 'nope'"):
        calibrated_urdf(text, chain, "nope", source="ur5.urdf")
    short = Chain(chain.joints[:5], chain.tool)
    with pytest.raises(URDFError, match="ur5.urdf: the path to 'tool0'"):
        calibrated_urdf(text, short, "tool0", source="ur5.urdf")
    with pytest.raises(URDFError, match="already has one"):
        calibrated_urdf(text, chain, "tool0", world_link="base_link")
    with pytest.raises(URDFError, match="not well-formed"):
        calibrated_urdf("<robot><link></robot>", chain, "tool0")
    with pytest.raises(ChainError, match="frame"):
        calibrated_urdf(text, chain, "tool0", world_link="camera", frame=np.ones((4, 4)))
    with pytest.raises(ArgumentTypeError):
        calibrated_urdf(text, "chain", "tool0")


def test_the_comparison_sees_a_changed_limit_or_mesh(registry):
    robot = registry.robot("ur5")
    text = robot.urdf_path().read_text(encoding="utf-8")
    out = calibrated_urdf(text, robot.chain(), robot.tip).text
    assert xml_differences(text, out)[1] == []
    for old, new in (('velocity="3.15"', 'velocity="0"'), ("ur5/visual", "ur5/vis")):
        assert old in out
        _, other = xml_differences(text, out.replace(old, new, 1))
        assert len(other) == 1, (old, other)


_HAND_WRITTEN = """<?xml version="1.0"?>
<!-- before the root -->
<robot name="slider" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- inside -->
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <link name="base"/>
  <link name="carriage"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="arm"/>
  <link name="hand"/>
  <link name="finger"/>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="carriage"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="0.2"/>
  </joint>
  <joint name="turn" type="revolute">
    <origin xyz="0.1 0 0.3"/>
    <parent link="carriage"/><child link="arm"/>
    <limit lower="-2" upper="2" effort="5" velocity="1"/>
    <safety_controller soft_lower_limit="-1.9" soft_upper_limit="1.9" k_velocity="1"/>
  </joint>
  <joint name="wrist" type="continuous">
    <origin xyz="0 0 0.4" rpy="0 1.5707963267948966 0"/>
    <parent link="arm"/><child link="hand"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="grip" type="prismatic">
    <origin xyz="0 0.02 0.05"/><parent link="hand"/><child link="finger"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="0.1"/>
  </joint>
  <gazebo reference="arm"><material>Gazebo/Grey</material></gazebo>
</robot>
<!-- after the root -->
"""


def test_a_hand_written_urdf_with_prismatic_and_defaults(reference):
    """Prismatic joints, a missing <origin>, a missing <axis> (x by default), rpy at the
    gimbal, a joint off the path (the finger), a namespace and comments around the root."""
    import tempfile
    from pathlib import Path

    from kinmodels.io.pinocchio_bridge import chain_from_urdf

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "slider.urdf"
        path.write_text(_HAND_WRITTEN)
        nominal = chain_from_urdf(path, "hand")
    truth, _ = perturbed_chain(nominal, np.random.default_rng(5), length_error=LENGTH_ERROR,
                               angle_error=ANGLE_ERROR)
    out = calibrated_urdf(_HAND_WRITTEN, truth, "hand")
    assert out.text.startswith('<?xml version="1.0"?>\n<!-- before the root -->')
    assert out.text.endswith("<!-- after the root -->\n")
    assert "<!-- inside -->" in out.text and "xmlns:xacro" in out.text
    origins, other = xml_differences(_HAND_WRITTEN, out.text)
    assert origins == {"slide", "turn", "wrist"} and other == [
        "added link hand_calibrated", "added joint hand_calibrated_joint"]
    q = np.random.default_rng(6).uniform([-0.5, -2, -3], [0.5, 2, 3], (20, 3))
    _, poses = _pinocchio_poses(out.text, out.tip, nominal.names, q, reference)
    expected = forward_kinematics(truth, q)
    np.testing.assert_allclose(poses, expected, rtol=0, atol=FK_M)
