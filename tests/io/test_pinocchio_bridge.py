"""The Pinocchio bridge: chain -> Pinocchio model agreement, and URDF import.

Agreement is judged against Pinocchio's own algorithms on models it builds itself
(``buildModelFromUrdf``), with the joint-reading -> configuration mapping written out in
tests/_reference.py, not taken from the module under test.
"""

from __future__ import annotations

import re
import zlib

import numpy as np
import pinocchio as pin
import pytest

from kinmodels.errors import URDFError
from kinmodels.io.pinocchio_bridge import (
    TOOL_FRAME,
    chain_from_urdf,
    model_from_chain,
    pinocchio_forward,
    readings_to_configuration,
)
from kinmodels.kinematics.chain import Chain, Joint, forward_kinematics
from kinmodels.kinematics.sampling import RELATIONS, random_chain, random_structure
from kinmodels.kinematics.screw import pose_error

#: Agreement of two double-precision FK computations, relative to the chain's characteristic
#: length L for positions and in radians for rotations. Both are products of at most 8 rigid
#: transforms of angles <= pi, whose rounding error is ~1e-15 L; 1e-10 leaves five orders of
#: margin and still catches any modelling error (a 1e-6 rad axis tilt, see below).
FK_TOL = 1e-10


def assert_poses_close(a, b, length, tol=FK_TOL):
    dp, dr = pose_error(a, b)
    assert np.max(dp) <= tol * length, f"position error {np.max(dp):.3g} > {tol * length:.3g}"
    assert np.max(dr) <= tol, f"rotation error {np.max(dr):.3g} rad > {tol:.3g}"
    return float(np.max(dp)) / length, float(np.max(dr))


def pin_frame_poses(model, frame, configurations):
    """Placements (N, 4, 4) of a frame by forwardKinematics + updateFramePlacements."""
    data = model.createData()
    out = []
    for q in configurations:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        out.append(data.oMf[frame].homogeneous)
    return np.array(out)


# ------------------------------------------------------------------ chain -> Pinocchio model
def test_random_chains_agree_with_pinocchio():
    rng = np.random.default_rng(20240601)
    worst_p = worst_r = 0.0
    structures = []
    for _ in range(150):
        structure = random_structure(rng, 1, 8)
        structures.append(structure)
        chain = random_chain(rng, structure, length=rng.uniform(0.1, 3.0))
        q = rng.uniform(-np.pi, np.pi, size=(8, chain.n))
        q[:, [k for k, c in enumerate(structure) if c == "P"]] *= chain.characteristic_length()
        p, r = assert_poses_close(pinocchio_forward(chain, q), forward_kinematics(chain, q),
                                  chain.characteristic_length())
        worst_p, worst_r = max(worst_p, p), max(worst_r, r)
    # the sample really mixes kinds and covers 1..8 joints
    assert any("P" in s for s in structures) and any("R" in s for s in structures)
    assert {len(s) for s in structures} == set(range(1, 9))
    print(f"random chains: worst position {worst_p:.2e} L, rotation {worst_r:.2e} rad")


@pytest.mark.parametrize("relation", [r for r in RELATIONS if r != "generic"])
def test_special_axis_relations_agree_with_pinocchio(relation):
    rng = np.random.default_rng(zlib.crc32(relation.encode()))
    for _ in range(10):
        chain = random_chain(rng, "RRRRRR", relation=relation)
        q = rng.uniform(-np.pi, np.pi, size=(5, 6))
        assert_poses_close(pinocchio_forward(chain, q), forward_kinematics(chain, q),
                           chain.characteristic_length())


def test_comparison_detects_a_small_geometric_error():
    """The agreement check is sensitive: a 1e-6 rad tilt of one axis is far beyond FK_TOL."""
    rng = np.random.default_rng(7)
    chain = random_chain(rng, "RRPRRR")
    j = chain.joints[1]
    tilted = j.axis + 1e-6 * np.cross(j.axis, [0.0, 0.0, 1.0])
    other = Chain(chain.joints[:1] + (Joint("R", tilted / np.linalg.norm(tilted), j.point,
                                            j.name),) + chain.joints[2:], chain.tool)
    q = rng.uniform(-np.pi, np.pi, size=(5, 6))
    dp, dr = pose_error(pinocchio_forward(other, q), forward_kinematics(chain, q))
    assert np.max(dp) > 100 * FK_TOL * chain.characteristic_length() or np.max(dr) > 100 * FK_TOL


def test_model_structure():
    rng = np.random.default_rng(3)
    chain = random_chain(rng, "RPRRP")
    model, frame_id = model_from_chain(chain)
    assert model.njoints == chain.n + 1 and model.nq == chain.n and model.nv == chain.n
    assert list(model.names)[1:] == list(chain.names)
    shortnames = [model.joints[i].shortname() for i in range(1, model.njoints)]
    assert shortnames == ["JointModelRevoluteUnaligned" if k == "R"
                          else "JointModelPrismaticUnaligned" for k in chain.structure]
    frame = model.frames[frame_id]
    assert frame.name == TOOL_FRAME and frame.type == pin.FrameType.OP_FRAME
    assert frame.parentJoint == chain.n
    # at zero readings the tool frame is T0 exactly (up to rounding)
    np.testing.assert_allclose(pinocchio_forward(chain, np.zeros(chain.n)), chain.tool,
                               atol=1e-14, rtol=0)


def test_pinocchio_forward_shapes_and_model_pair():
    rng = np.random.default_rng(4)
    chain = random_chain(rng, "RRP")
    model, frame_id = model_from_chain(chain)
    q = rng.uniform(-1, 1, size=(4, 3))
    batch = pinocchio_forward((model, frame_id), q)
    assert batch.shape == (4, 4, 4)
    single = pinocchio_forward(chain, q[2])
    assert single.shape == (4, 4)
    np.testing.assert_allclose(single, batch[2], atol=1e-15, rtol=0)
    with pytest.raises(ValueError):
        pinocchio_forward(chain, np.zeros(4))
    with pytest.raises(ValueError):
        pinocchio_forward((model, model.nframes), q)


# ------------------------------------------------------------------ URDF files
_LIMIT = '<limit lower="-3" upper="3" effort="1" velocity="1"/>'


def _joint(name, jtype, parent, child, xyz="0 0 0", rpy="0 0 0", axis="0 0 1", extra=""):
    axis_el = f'<axis xyz="{axis}"/>' if jtype not in ("fixed", "floating") else ""
    limit = _LIMIT if jtype in ("revolute", "prismatic") else ""
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>{axis_el}{limit}{extra}'
            "</joint>")


def _urdf(tmp_path, joints, name="robot.urdf"):
    links = {name for j in joints for name in re.findall(r'link="([^"]+)"', j)}
    body = "\n".join(f'<link name="{n}"/>' for n in sorted(links)) + "\n" + "\n".join(joints)
    path = tmp_path / name
    path.write_text(f'<?xml version="1.0"?>\n<robot name="t">\n{body}\n</robot>\n')
    return path


def _mixed_joints():
    """Every supported kind once, with fixed joints and odd rotations in between."""
    return [
        _joint("fix0", "fixed", "world", "base", xyz="0.1 -0.2 0.05", rpy="0.3 -0.2 0.1"),
        _joint("rx", "revolute", "base", "l1", xyz="0 0 0.2", rpy="0.1 0.2 0.3", axis="1 0 0"),
        _joint("ry", "revolute", "l1", "l2", xyz="0.3 0 0", axis="0 1 0"),
        _joint("rz", "revolute", "l2", "l3", xyz="0 0.1 0.25", rpy="1.2 0 0", axis="0 0 1"),
        _joint("ru", "revolute", "l3", "l4", xyz="0.05 0.05 0", axis="0.3 -0.5 0.8"),
        _joint("fix1", "fixed", "l4", "l4b", xyz="0 0 0.1", rpy="0 1.5 0"),
        _joint("cx", "continuous", "l4b", "l5", xyz="0.1 0 0", axis="1 0 0"),
        _joint("cy", "continuous", "l5", "l6", xyz="0 0.1 0", axis="0 1 0"),
        _joint("cz", "continuous", "l6", "l7", xyz="0 0 0.1", axis="0 0 1"),
        _joint("cu", "continuous", "l7", "l8", xyz="0.02 0 0.1", axis="1 1 0"),
        _joint("px", "prismatic", "l8", "l9", xyz="0.1 0 0", rpy="0.4 0 0", axis="1 0 0"),
        _joint("py", "prismatic", "l9", "l10", axis="0 1 0"),
        _joint("pz", "prismatic", "l10", "l11", axis="0 0 1"),
        _joint("pu", "prismatic", "l11", "l12", xyz="0 0.2 0", axis="0 -0.6 0.8"),
        _joint("fix2", "fixed", "l12", "tip", xyz="0.03 0.02 0.01", rpy="0.5 0.6 0.7"),
    ]


def test_urdf_every_supported_joint_kind(tmp_path, reference):
    path = _urdf(tmp_path, _mixed_joints())
    chain = chain_from_urdf(path, "tip")
    names = ("rx", "ry", "rz", "ru", "cx", "cy", "cz", "cu", "px", "py", "pz", "pu")
    assert chain.names == names
    assert chain.structure == "RRRRRRRRPPPP"
    model = pin.buildModelFromUrdf(str(path))
    kinds = {model.names[i]: model.joints[i].shortname() for i in range(1, model.njoints)}
    # the file really exercises the aligned, unaligned and continuous models
    assert {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
            "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
            "JointModelRevoluteUnboundedUnaligned", "JointModelPX", "JointModelPY",
            "JointModelPZ", "JointModelPrismaticUnaligned"} == set(kinds.values())
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, size=(30, chain.n))
    expected = pin_frame_poses(model, model.getFrameId("tip", pin.BODY),
                               reference.pinocchio_configurations(model, names, q))
    assert_poses_close(forward_kinematics(chain, q), expected, chain.characteristic_length())
    # the module's own mapping agrees with the one written here
    np.testing.assert_array_equal(readings_to_configuration(model, names, q),
                                  reference.pinocchio_configurations(model, names, q))


@pytest.mark.parametrize("jtype,structure", [("revolute", "R"), ("continuous", "R"),
                                             ("prismatic", "P")])
def test_urdf_of_one_joint(tmp_path, jtype, structure):
    path = _urdf(tmp_path, [
        _joint("only", jtype, "base", "l1", xyz="0.1 0 0.2", axis="0 1 0"),
        _joint("t", "fixed", "l1", "tool", xyz="0 0 0.05"),
    ])
    chain = chain_from_urdf(path, "tool")
    assert chain.names == ("only",) and chain.structure == structure
    np.testing.assert_allclose(chain.axes, [[0, 1, 0]], atol=1e-15)
    np.testing.assert_allclose(chain.tool[:3, 3], [0.1, 0, 0.25], atol=1e-15)
    q = np.linspace(-1, 1, 5)[:, None]
    assert_poses_close(forward_kinematics(chain, q), pinocchio_forward(chain, q),
                       chain.characteristic_length())


def test_urdf_simple_geometry_by_hand(tmp_path):
    """Axes and points in the base frame at zero, checked against values worked out by hand."""
    path = _urdf(tmp_path, [
        _joint("a", "revolute", "base", "l1", xyz="0.5 0 0.2", axis="0 0 1"),
        _joint("b", "revolute", "l1", "l2", xyz="0 0 0.3", rpy="1.5707963267948966 0 0",
               axis="0 0 1"),  # z of l2 is -y of the base
        _joint("c", "prismatic", "l2", "l3", xyz="0.1 0 0", axis="1 0 0"),
        _joint("t", "fixed", "l3", "tool", xyz="0 0 0.05"),
    ])
    chain = chain_from_urdf(path, "tool")
    np.testing.assert_allclose(chain.axes, [[0, 0, 1], [0, -1, 0], [1, 0, 0]], atol=1e-15)
    # a: vertical line through (0.5, 0, .); b: line along y through (0.5, ., 0.5)
    np.testing.assert_allclose(chain.points, [[0.5, 0, 0], [0.5, 0, 0.5], [0, 0, 0]],
                               atol=1e-15)
    # tool: l2 at (0.5, 0, 0.5) rotated +90 deg about x, then 0.1 along x, 0.05 along its z (-y)
    np.testing.assert_allclose(chain.tool[:3, 3], [0.6, -0.05, 0.5], atol=1e-15)
    np.testing.assert_allclose(chain.tool[:3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]],
                               atol=1e-15)


def test_urdf_off_path_joints_are_ignored(tmp_path, reference):
    joints = [
        _joint("j1", "revolute", "base", "l1", xyz="0 0 0.1"),
        _joint("j2", "revolute", "l1", "l2", xyz="0.3 0 0", axis="0 1 0"),
        _joint("float_branch", "floating", "l1", "b1"),
        _joint("planar_branch", "planar", "l2", "b2"),
        _joint("mimic_branch", "revolute", "l2", "b3", extra='<mimic joint="j2"/>'),
        _joint("tipfix", "fixed", "l2", "tip", xyz="0.2 0 0"),
    ]
    path = _urdf(tmp_path, joints)
    chain = chain_from_urdf(path, "tip")
    assert chain.names == ("j1", "j2")
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq > 2  # the branches really are in the model
    q = np.random.default_rng(1).uniform(-3, 3, size=(10, 2))
    expected = pin_frame_poses(model, model.getFrameId("tip"),
                               reference.pinocchio_configurations(model, chain.names, q))
    assert_poses_close(forward_kinematics(chain, q), expected, chain.characteristic_length())


@pytest.mark.parametrize("jtype, extra", [
    ("floating", ""), ("planar", ""), ("revolute", '<mimic joint="j1" multiplier="2"/>'),
])
def test_urdf_unsupported_joint_on_path(tmp_path, jtype, extra):
    path = _urdf(tmp_path, [
        _joint("j1", "revolute", "base", "l1", xyz="0 0 0.1"),
        _joint("bad_joint", jtype, "l1", "l2", xyz="0.2 0 0", axis="0 0 1", extra=extra),
        _joint("j3", "revolute", "l2", "tip", xyz="0.2 0 0", axis="1 0 0"),
    ])
    with pytest.raises(URDFError) as info:
        chain_from_urdf(path, "tip")
    msg = str(info.value)
    assert "'bad_joint'" in msg and str(path) in msg
    assert ("mimic" if extra else jtype) in msg
    # the joints before it still make a chain
    assert chain_from_urdf(path, "l1").names == ("j1",)


@pytest.mark.parametrize("jtype", ["spherical", "helical"])
def test_urdf_joint_type_the_parser_rejects(tmp_path, jtype):
    path = _urdf(tmp_path, [
        _joint("j1", "revolute", "base", "l1", xyz="0 0 0.1"),
        _joint("ball", jtype, "l1", "tip", xyz="0.2 0 0"),
    ])
    with pytest.raises(URDFError) as info:
        chain_from_urdf(path, "tip")
    assert "'ball'" in str(info.value) and jtype in str(info.value)
    assert str(path) in str(info.value)


def test_urdf_unknown_tip_frame_lists_close_names(tmp_path):
    path = _urdf(tmp_path, _mixed_joints())
    with pytest.raises(URDFError) as info:
        chain_from_urdf(path, "tipp")
    msg = str(info.value)
    assert "'tipp'" in msg and "'tip'" in msg and str(path) in msg


def test_urdf_malformed_files(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="x"><link name="a"></robot>')
    with pytest.raises(URDFError, match="broken.urdf.*line 1"):
        chain_from_urdf(broken, "a")
    # well-formed XML that the URDF parser rejects (a revolute joint without limits)
    invalid = tmp_path / "invalid.urdf"
    invalid.write_text('<robot name="x"><link name="a"/><link name="b"/><joint name="j" '
                       'type="revolute"><parent link="a"/><child link="b"/></joint></robot>')
    with pytest.raises(URDFError) as info:
        chain_from_urdf(invalid, "b")
    assert "invalid.urdf" in str(info.value) and "limits" in str(info.value)
    not_urdf = tmp_path / "other.urdf"
    not_urdf.write_text("<sdf/>")
    with pytest.raises(URDFError, match="other.urdf"):
        chain_from_urdf(not_urdf, "a")
    with pytest.raises(URDFError, match="missing.urdf"):
        chain_from_urdf(tmp_path / "missing.urdf", "a")


def test_urdf_base_frame(tmp_path, reference):
    path = _urdf(tmp_path, _mixed_joints())
    full = chain_from_urdf(path, "tip")
    sub = chain_from_urdf(path, "tip", base_frame="l4b")
    assert sub.names == full.names[4:]
    model = pin.buildModelFromUrdf(str(path))
    base_id, tip_id = model.getFrameId("l4b", pin.BODY), model.getFrameId("tip", pin.BODY)
    rng = np.random.default_rng(5)
    q = rng.uniform(-np.pi, np.pi, size=(10, full.n))  # all joints move, base frame too
    data = model.createData()
    expected = []
    for qk in reference.pinocchio_configurations(model, full.names, q):
        pin.framesForwardKinematics(model, data, qk)
        expected.append((data.oMf[base_id].inverse() * data.oMf[tip_id]).homogeneous)
    assert_poses_close(forward_kinematics(sub, q[:, 4:]), np.array(expected),
                       sub.characteristic_length())
    # the base beyond the tip: the joints between them walked against their direction
    back = chain_from_urdf(path, "l4b", base_frame="tip")
    assert back.names == tuple(reversed(full.names[4:]))
    reverse = []
    for qk in reference.pinocchio_configurations(model, full.names, q):
        pin.framesForwardKinematics(model, data, qk)
        reverse.append((data.oMf[tip_id].inverse() * data.oMf[base_id]).homogeneous)
    assert_poses_close(forward_kinematics(back, q[:, 4:][:, ::-1]), np.array(reverse),
                       back.characteristic_length())


def test_a_base_off_the_tips_path_walks_the_joints_between_them_backwards(reference):
    """TIAGo's head camera seeing its hand: up the neck against its joints' direction, then
    down the arm; checked against Pinocchio's own frames on the whole tree."""
    from kinmodels.io.robot_data import robots_directory

    path = robots_directory() / "tiago_description" / "robots" / "tiago.urdf"
    chain = chain_from_urdf(path, "arm_tool_link", base_frame="xtion_rgb_optical_frame")
    assert chain.names == ("head_2_joint", "head_1_joint") + tuple(
        f"arm_{i}_joint" for i in range(1, 8))
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    base_id = model.getFrameId("xtion_rgb_optical_frame")
    tip_id = model.getFrameId("arm_tool_link")
    q = np.random.default_rng(3).uniform(-1.5, 1.5, size=(12, chain.n))
    expected = []
    for qk in reference.pinocchio_configurations(model, chain.names, q):
        pin.framesForwardKinematics(model, data, qk)
        expected.append((data.oMf[base_id].inverse() * data.oMf[tip_id]).homogeneous)
    assert_poses_close(forward_kinematics(chain, q), np.array(expected),
                       chain.characteristic_length())


def test_urdf_no_moving_joint(tmp_path):
    path = _urdf(tmp_path, _mixed_joints())
    with pytest.raises(URDFError, match="no moving joint"):
        chain_from_urdf(path, "base")


def test_link_preferred_over_joint_of_same_name(tmp_path):
    """A link and a joint may share a name (the SO-100's 'gripper'); the link is the tip."""
    path = _urdf(tmp_path, [
        _joint("j1", "revolute", "base", "hand", xyz="0 0 0.1"),
        _joint("hand", "revolute", "hand", "jaw", xyz="0.1 0 0", axis="0 1 0"),
    ])
    assert chain_from_urdf(path, "hand").names == ("j1",)
    assert chain_from_urdf(path, "jaw").names == ("j1", "hand")
