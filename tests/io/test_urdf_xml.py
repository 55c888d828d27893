"""A URDF whose links are not a tree is refused, naming the links and joints, before Pinocchio's
parser (which walks the cycle and crashes the process with a segmentation fault) sees it."""

import pytest
from click.testing import CliRunner

from kinmodels.cli.main import main
from kinmodels.errors import URDFError
from kinmodels.io.urdf_xml import check_urdf_tree, scan_urdf_xml

ARM = """<robot name="arm">
  <link name="world"/><link name="base_link"/><link name="l1"/><link name="ee_link"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/></joint>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="ee_link"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1"
    velocity="1"/></joint>
  <transmission name="t1"><joint name="j1"/></transmission>
{extra}</robot>
"""


def urdf(tmp_path, extra=""):
    path = tmp_path / "arm.urdf"
    path.write_text(ARM.format(extra=extra))
    return path


def test_a_tree_is_read_and_a_transmission_joint_is_not_a_joint(tmp_path):
    joints = scan_urdf_xml(urdf(tmp_path))
    assert set(joints) == {"world_joint", "j1", "j2"}
    assert joints["j1"] == {"type": "revolute", "mimic": False}


@pytest.mark.parametrize("extra,words", [
    ('<joint name="loop" type="fixed"><parent link="ee_link"/><child link="base_link"/>'
     '</joint>', "link 'base_link' is the child of two joints, 'world_joint' and 'loop'"),
    ('<link name="stray"/>', "links 'stray', 'world' have no parent joint"),
    ('<joint name="j3" type="fixed"><parent link="l1"/><child link="tool"/></joint>',
     "joint 'j3' names child link 'tool', which the file does not declare"),
    ('<joint name="j3" type="fixed"><parent link="l1"/></joint>',
     "joint 'j3' has no <child link=...>"),
    ('<link name="l1"/>', "link names used twice: 'l1'"),
    ('<link name="l2"/><joint name="j2" type="fixed"><parent link="l1"/><child link="l2"/>'
     '</joint>', "joint names used twice: 'j2'"),
])
def test_links_that_are_not_a_tree_are_named(tmp_path, extra, words):
    with pytest.raises(URDFError, match="arm.urdf") as err:
        scan_urdf_xml(urdf(tmp_path, extra))
    assert words in str(err.value)


def test_a_loop_with_no_root_and_a_loop_beside_the_tree():
    with pytest.raises(URDFError, match="every link has a parent joint"):
        check_urdf_tree(["a", "b"], [("ab", "a", "b"), ("ba", "b", "a")], "f.urdf")
    with pytest.raises(URDFError, match="links 'c', 'd' are not reached from the root 'a'"):
        check_urdf_tree(["a", "b", "c", "d"],
                        [("ab", "a", "b"), ("cd", "c", "d"), ("dc", "d", "c")], "f.urdf")
    with pytest.raises(URDFError, match="declares no <link>"):
        check_urdf_tree([], [], "f.urdf")


@pytest.mark.parametrize("args", [
    ["convert", "--urdf", "{u}", "--tip", "ee_link", "--to", "dh"],
    ["simulate", "--urdf", "{u}", "--tip", "ee_link", "--count", "5", "-o", "{d}/m.csv"],
    ["plan", "dh", "--urdf", "{u}", "--tip", "ee_link", "-k", "3", "--candidates", "20",
     "-o", "{d}/plan.csv"],
])
def test_commands_refuse_a_looped_urdf_with_exit_2(tmp_path, args):
    path = urdf(tmp_path, '<joint name="loop" type="fixed"><parent link="ee_link"/>'
                          '<child link="base_link"/></joint>')
    res = CliRunner().invoke(main, [a.format(u=path, d=tmp_path) for a in args])
    assert res.exit_code == 2, res.output
    assert "is the child of two joints" in res.output
