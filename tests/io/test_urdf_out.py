"""The calibrated URDF: written from a chain, loaded back by Pinocchio's own URDF parser, its
forward kinematics compared with the chain's.

The joint-reading -> Pinocchio-configuration mapping is written out in tests/_reference.py (a
continuous joint takes (cos q, sin q)), not taken from the module under test.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinmodels.errors import ChainError, URDFError
from kinmodels.io.pinocchio_bridge import chain_from_urdf
from kinmodels.io.urdf_out import (
    rotation_from_rpy,
    rpy_from_rotation,
    urdf_from_chain,
    urdf_joint_limits,
    write_urdf,
)
from kinmodels.kinematics.chain import Chain, forward_kinematics, same_robot
from kinmodels.kinematics.sampling import displace_chain, random_chain
from kinmodels.kinematics.screw import pose_error, rot_x, rot_y, rot_z
from kinmodels.io.robot_data import robots_directory

#: Requirement: the URDF reproduces the chain's forward kinematics within 1e-9 m.
#: The catalogue robots are about 1 m long (L ~ 1), so this is 1e-9 L; a write that lost
#: digits (printing 9 significant figures would lose ~1e-9) or a wrong frame fails it.
ROUND_TRIP_M = 1e-9
#: Rotation agreement (rad) of the same products of at most 8 rigid transforms: rounding is
#: ~1e-15; 1e-9 rad at 1 m is the same 1e-9 m.
ROUND_TRIP_RAD = 1e-9
#: Manufacturing-style errors: about 1 mm on every axis line and the tool, 0.1 deg on every
#: axis direction and the tool rotation.
MM, DEG01 = 1e-3, math.radians(0.1)
CATALOGUE = ("ur5", "ur10", "panda", "z1", "so100", "kinova", "puma560")


def urdf_poses(path, names, readings, reference, frame="tool"):
    """Pinocchio's model of the URDF at ``path`` and the ``(N, 4, 4)`` poses of ``frame`` at
    ``readings`` of the joints ``names`` (configurations by ``reference``, tests/_reference.py)."""
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    fid = model.getFrameId(frame)
    out = []
    for q in reference.pinocchio_configurations(model, names, readings):
        pin.framesForwardKinematics(model, data, q)
        out.append(data.oMf[fid].homogeneous)
    return model, np.array(out)


def assert_round_trip(chain, path, rng, reference, count=40):
    q = rng.uniform(-np.pi, np.pi, size=(count, chain.n))
    _, poses = urdf_poses(path, chain.names, q, reference)
    dp, dr = pose_error(poses, forward_kinematics(chain, q))
    assert np.max(dp) <= ROUND_TRIP_M, f"position error {np.max(dp):.3g} m"
    assert np.max(dr) <= ROUND_TRIP_RAD, f"rotation error {np.max(dr):.3g} rad"


def manufactured(chain, rng):
    n = chain.n
    return displace_chain(chain, rng.normal(0, DEG01, (n, 2)), rng.normal(0, MM, (n, 2)),
                          rng.normal(0, MM, 3), rng.normal(0, DEG01, 3))


@pytest.mark.parametrize("robot", CATALOGUE)
def test_catalogue_robot_round_trips_through_pinocchio(registry, reference, robot, tmp_path):
    rng = np.random.default_rng(zlib.crc32(robot.encode()))
    nominal = registry.robot(robot).chain()
    for k, chain in enumerate((nominal, manufactured(nominal, rng))):
        path = tmp_path / f"{robot}{k}.urdf"
        write_urdf(chain, path)
        assert_round_trip(chain, path, rng, reference)
        # the same robot read back by the project's own URDF import, at rounding level
        assert same_robot(chain, chain_from_urdf(path, "tool"), tol=1e-12)


def test_joint_limits_are_written_and_make_one_dof_joints(registry, reference, tmp_path):
    robot = registry.robot("panda")
    chain = robot.chain()
    rel = robot.source.split(": ", 1)[1].split(" (tip")[0]
    limits = urdf_joint_limits(robots_directory() / rel, chain.names)
    assert np.all(np.isfinite(limits)) and np.all(limits[:, 0] < limits[:, 1])
    path = tmp_path / "panda.urdf"
    write_urdf(chain, path, limits=limits)
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == chain.n  # revolute, not continuous: one configuration entry each
    np.testing.assert_array_equal(model.lowerPositionLimit, limits[:, 0])
    np.testing.assert_array_equal(model.upperPositionLimit, limits[:, 1])
    assert_round_trip(chain, path, np.random.default_rng(1), reference)
    # a mapping by name, for some joints only: the others stay continuous
    text = urdf_from_chain(chain, name="p", limits={chain.names[0]: (-1.0, 1.0)})
    assert text.count('type="continuous"') == chain.n - 1 and 'lower="-1.0"' in text
    # the effort and velocity no source stated are written 0, and the file says so
    assert "<!-- effort and velocity of 1 of the 7 joints: not stated by the source" in text


def test_stated_ratings_leave_no_note(registry):
    from kinmodels.io.joint_limits import with_names_and_limits

    chain = registry.robot("puma560").chain()
    rated = with_names_and_limits(chain, None, np.tile([-1.0, 1.0], (chain.n, 1)),
                                  [{"effort": 10.0, "velocity": 2.0}] * chain.n)
    text = urdf_from_chain(rated, name="p")
    assert "<!--" not in text and text.count('effort="10.0" velocity="2.0"') == chain.n


@pytest.mark.parametrize("seed", range(6))
def test_random_chains_with_prismatic_joints_round_trip(seed, reference, tmp_path):
    rng = np.random.default_rng(seed)
    structure = ["RPR", "PRRP", "RRPRRR", "PPP", "PR", "RRRRRRRR"][seed]
    chain = random_chain(rng, structure, relation="generic")
    limits = np.array([[-2.0, 2.0]] * chain.n)
    path = tmp_path / "r.urdf"
    write_urdf(chain, path, limits=limits, name="random")
    assert_round_trip(chain, path, rng, reference)
    assert same_robot(chain, chain_from_urdf(path, "tool"), tol=1e-12)


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2, math.pi / 2 - 1e-9,
                                   math.pi / 2 - 2e-3])
def test_tool_rotation_at_the_rpy_singularity_round_trips(pitch, reference, tmp_path):
    tool = rot_z(0.3) @ rot_y(pitch) @ rot_x(-1.1)  # URDF rpy (-1.1, pitch, 0.3)
    tool[:3, 3] = (0.1, -0.2, 0.3)
    chain = Chain.from_arrays("RR", [[0, 0, 1], [1, 0, 0]], [[0, 0, 0], [0, 0.4, 0]], tool)
    path = tmp_path / "g.urdf"
    write_urdf(chain, path)
    assert_round_trip(chain, path, np.random.default_rng(2), reference)


def test_joint_axes_are_z_in_their_own_frames(registry):
    text = urdf_from_chain(registry.robot("ur5").chain(), name="ur5")
    assert text.count('<axis xyz="0 0 1"') == 6
    assert text.startswith('<?xml version="1.0"?>\n<robot name="ur5">')


def test_bad_names_and_limits_are_typed_errors(registry):
    chain = registry.robot("ur5").chain()
    with pytest.raises(ChainError, match="unknown joint"):
        urdf_from_chain(chain, name="x", limits={"elbow": (-1, 1)})
    with pytest.raises(ChainError, match="lower <= upper"):
        urdf_from_chain(chain, name="x", limits=[[1.0, -1.0]] * 6)
    with pytest.raises(ChainError, match=r"shape \(6, 2\)"):
        urdf_from_chain(chain, name="x", limits=[[1.0, 2.0]])
    with pytest.raises(ChainError, match="6 distinct names"):
        urdf_from_chain(chain, name="x", joint_names=["a"] * 6)
    with pytest.raises(ChainError, match="clash"):
        urdf_from_chain(chain, name="x", joint_names=["link1", "b", "c", "d", "e", "f"])
    with pytest.raises(ChainError, match=r"clash: \['tool_joint'\]"):
        urdf_from_chain(chain, name="x", joint_names=["a", "b", "c", "d", "e", "tool_joint"])
    with pytest.raises(URDFError, match="no joint 'nope'"):
        urdf_joint_limits(robots_directory() / "ur_description/urdf/ur5_robot.urdf", ["nope"])


def test_write_urdf_is_atomic_and_leaves_no_temporary(registry, tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text("old")
    write_urdf(registry.robot("puma560").chain(), path)
    assert '<robot name="arm">' in path.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["arm.urdf"]


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-math.pi / 2, math.pi / 2),
       st.floats(-math.pi, math.pi))
def test_rpy_round_trips_the_rotation(roll, pitch, yaw):
    rot = rotation_from_rpy(roll, pitch, yaw)
    back = rotation_from_rpy(*rpy_from_rotation(rot))
    # near pitch = +-pi/2 the angles lose eps / cos(pitch); the rotation itself much less
    assert np.max(np.abs(back - rot)) <= 1e-9
