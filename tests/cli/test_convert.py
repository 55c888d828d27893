"""Tests of ``kinmodels convert`` (kinmodels/cli/convert.py)."""

import json
import re

import numpy as np
import pytest
from click.testing import CliRunner

from kinmodels.cli.main import main
from kinmodels.io.chain_io import load_chain, save_chain
from kinmodels.io.param_tables import read_parameter_table, write_parameter_table
from kinmodels.kinematics.chain import Chain, Joint, forward_kinematics
from kinmodels.kinematics.screw import rot_x, rot_z

#: The command's own tolerance (1e-9 L); the figures it prints are ~1e-15 L.
TOL = 1e-9
DEVIATION = re.compile(r"forward-kinematics difference (\S+) L, (\S+) rad")


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def printed_deviation(output: str) -> tuple[float, float]:
    m = DEVIATION.search(output)
    assert m, output
    return float(m.group(1)), float(m.group(2))


def test_dh_table_to_cpc_to_urdf_and_back(tmp_path, registry):
    res = invoke("convert", "--robot", "ur10", "--to", "dh", "-o", tmp_path / "dh.json")
    assert res.exit_code == 0, res.output
    res = invoke("convert", "--from", "dh", "--params", tmp_path / "dh.json", "--structure",
                 "RRRRRR", "--to", "cpc", "-o", tmp_path / "cpc.csv")
    assert res.exit_code == 0, res.output
    assert max(printed_deviation(res.output)) <= TOL
    cpc = registry.model("cpc")
    chain = registry.robot("ur10").chain()
    values = read_parameter_table(tmp_path / "cpc.csv", cpc.parameter_names("RRRRRR"))
    assert np.allclose(values, cpc.from_screw(chain), atol=1e-12)
    res = invoke("convert", "--from", "cpc", "--params", tmp_path / "cpc.csv", "--structure",
                 "RRRRRR", "--to", "urdf", "-o", tmp_path / "ur10.urdf")
    assert res.exit_code == 0, res.output
    res = invoke("convert", "--urdf", tmp_path / "ur10.urdf", "--tip", "tool", "--to",
                 "chain", "-o", tmp_path / "ur10.json")
    assert res.exit_code == 0, res.output
    back = load_chain(tmp_path / "ur10.json")
    q = np.linspace(-2, 2, 12).reshape(2, 6)
    assert np.allclose(forward_kinematics(back, q), forward_kinematics(chain, q), atol=1e-12)


def test_chain_file_with_choices_to_stdout(tmp_path, registry):
    save_chain(registry.robot("ur10").chain(), tmp_path / "c.json")
    res = CliRunner().invoke(main, ["convert", "--chain", str(tmp_path / "c.json"), "--to",
                                    "hayati"])
    assert res.exit_code == 0, res.output
    table = json.loads(res.stdout)
    assert "beta2" in table and "beta3" in table
    assert "structure RRRRRR:2=beta,3=beta" in res.stderr
    # the printed structure reads the table back
    (tmp_path / "h.json").write_text(res.stdout)
    res = invoke("convert", "--from", "hayati", "--params", tmp_path / "h.json", "--structure",
                 "RRRRRR:2=beta,3=beta", "--to", "whitney", "-o", tmp_path / "w.json")
    assert res.exit_code == 0, res.output


def test_factory_calibrated_ur10_dh_table_converts_to_cpc(tmp_path, registry):
    """A DH table whose d values run to hundreds of metres (axes 2 and 3 tilted by
    1e-4..1e-3 rad) becomes CPC parameters within millimetres of the nominal ones."""
    dh, cpc = registry.model("dh"), registry.model("cpc")
    nominal = registry.robot("ur10").chain()
    joints = list(nominal.joints)
    for i, rot in {1: rot_z(2e-4) @ rot_x(1e-4), 2: rot_z(-1e-3) @ rot_x(-5e-5)}.items():
        joints[i] = Joint("R", rot[:3, :3] @ joints[i].axis, joints[i].point, joints[i].name)
    p_dh = dh.from_screw(Chain(tuple(joints), nominal.tool))
    names = dh.parameter_names("RRRRRR")
    assert max(abs(p_dh[names.index(f"d{i}")]) for i in (2, 3, 4)) > 100.0
    write_parameter_table(tmp_path / "factory_dh.csv", names, p_dh)
    res = invoke("convert", "--from", "dh", "--params", tmp_path / "factory_dh.csv",
                 "--structure", "RRRRRR", "--to", "cpc", "-o", tmp_path / "cpc.json")
    assert res.exit_code == 0, res.output
    got = read_parameter_table(tmp_path / "cpc.json", cpc.parameter_names("RRRRRR"))
    units = np.array(cpc.parameter_units("RRRRRR"))
    change = np.abs(got - cpc.from_screw(nominal))[units == "m"]
    assert 1e-5 < change.max() <= 2e-3  # millimetre scale (see tests/model/test_convert.py)


def test_refusal_exits_1_and_writes_nothing(tmp_path, registry):
    nominal = registry.robot("ur10").chain()
    joints = list(nominal.joints)
    joints[2] = Joint("R", rot_z(1e-10)[:3, :3] @ joints[2].axis, joints[2].point, "j3")
    save_chain(Chain(tuple(joints), nominal.tool), tmp_path / "c.json")
    res = invoke("convert", "--chain", tmp_path / "c.json", "--to", "dh", "-o",
                 tmp_path / "out.json")
    assert res.exit_code == 1, res.output
    assert "cannot convert to 'dh'" in res.output and "nothing written" in res.output
    assert not (tmp_path / "out.json").exists()


def test_deviation_beyond_tolerance_exits_1(tmp_path, monkeypatch, registry):
    import dataclasses

    import kinmodels.model.convert as conv

    real = conv.convert

    def off(*args, **kwargs):
        return dataclasses.replace(real(*args, **kwargs), position_deviation=2e-9)
    monkeypatch.setattr(conv, "convert", off)
    res = invoke("convert", "--robot", "puma560", "--to", "mdh", "-o", tmp_path / "o.json")
    assert res.exit_code == 1 and "beyond the tolerance" in res.output
    assert not (tmp_path / "o.json").exists()


@pytest.mark.parametrize("table, args, message", [
    ("theta1,0\nbogus,1\n", ["--structure", "R"], "line 2, column 1: parameter 'bogus': "
                                                  "unknown parameter name"),
    ('{"theta1": 0}', ["--structure", "R"], "missing"),
    ("theta1,nan\n", ["--structure", "R"], "finite"),
    ("theta1,0\n", [], "give --structure"),
    ("theta1,0\n", ["--structure", "RQ"], "'Q'"),
])
def test_bad_tables_exit_2_and_write_nothing(tmp_path, table, args, message):
    path = tmp_path / ("t.json" if table.startswith("{") else "t.csv")
    path.write_text(table)
    res = invoke("convert", "--from", "dh", "--params", path, *args, "--to", "cpc", "-o",
                 tmp_path / "out.json")
    assert res.exit_code == 2, res.output
    assert message in res.output
    assert not (tmp_path / "out.json").exists()


@pytest.mark.parametrize("args, message", [
    (["--to", "cpc"], "exactly one source"),
    (["--robot", "ur10", "--chain", "x.json", "--to", "cpc"], "exactly one source"),
    (["--params", "t.csv", "--to", "cpc"], "go together"),
    (["--robot", "ur10", "--structure", "RRRRRR", "--to", "cpc"], "--structure describes"),
    (["--robot", "ur10", "--to", "nosuch"], "unknown model 'nosuch'"),
    (["--robot", "ur10", "--to", "chain", "--format", "csv"], "--format csv"),
    (["--urdf", "absent.urdf", "--tip", "tool", "--to", "dh"], "no such URDF"),
    (["--urdf", "absent.urdf", "--to", "dh"], "--tip"),
    (["--robot", "ur10", "--tip", "tool", "--to", "dh"], "--tip goes with"),
    (["--chain", "absent.json", "--to", "dh"], "absent.json"),
])
def test_bad_usage_exits_2_and_writes_nothing(tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.csv").write_text("theta1,0\n")
    res = invoke("convert", *args, "-o", "out.json")
    assert res.exit_code == 2, res.output
    assert message in res.output
    assert not (tmp_path / "out.json").exists()


def test_higher_pair_source_with_corrections_is_refused(tmp_path):
    res = invoke("convert", "--robot", "puma560", "--to", "mdh+poly2", "-o", tmp_path / "hp.json")
    assert res.exit_code == 0, res.output
    table = json.loads((tmp_path / "hp.json").read_text())
    table["j2_rx_c1"] = 1e-3  # a joint correction: no lower-pair chain has it
    (tmp_path / "hp.json").write_text(json.dumps(table))
    res = invoke("convert", "--from", "mdh+poly2", "--params", tmp_path / "hp.json",
                 "--structure", "RRRRRR", "--to", "dh", "-o", tmp_path / "dh.json")
    assert res.exit_code == 1 and "not a lower-pair convention" in res.output, res.output
    assert printed_deviation(res.output)[0] > 1e-4
    assert not (tmp_path / "dh.json").exists()


def test_missing_output_folder_exits_2(tmp_path):
    res = invoke("convert", "--robot", "ur5", "--to", "dh", "-o", tmp_path / "no" / "x.json")
    assert res.exit_code == 2 and "does not exist" in res.output and "Traceback" not in res.output


def test_a_written_table_converts_on_without_its_structure(tmp_path):
    # what convert writes carries no structure: the names decide it, hayati's beta included
    hay = tmp_path / "hay.csv"
    res = invoke("convert", "--robot", "puma560", "--to", "hayati", "-o", hay)
    assert res.exit_code == 0 and "RRRRRR:" in res.output, res.output
    res = invoke("convert", "--from", "hayati", "--params", hay, "--to", "dh", "-o",
                 tmp_path / "dh.json")
    assert res.exit_code == 0, res.output
    assert max(printed_deviation(res.output)) < TOL


def test_urdf_of_a_catalogue_robot_carries_its_joint_limits(tmp_path):
    from kinmodels.io.urdf_out import urdf_joint_limits
    from kinmodels.robots import BY_NAME

    out = tmp_path / "panda.urdf"
    res = invoke("convert", "--robot", "panda", "--to", "urdf", "-o", out)
    assert res.exit_code == 0, res.output
    assert "continuous" not in out.read_text()
    names = [f"j{i}" for i in range(1, 8)] if 'name="j1"' in out.read_text() else \
        list(BY_NAME["panda"].chain().names)
    np.testing.assert_allclose(urdf_joint_limits(out, names), BY_NAME["panda"].joint_limits())


def test_a_table_converts_to_a_urdf_of_one_dof_revolute_joints(tmp_path):
    import pinocchio as pin

    table, urdf = tmp_path / "p.json", tmp_path / "p.urdf"
    assert invoke("convert", "--robot", "puma560", "--to", "dh", "-o", table).exit_code == 0
    res = invoke("convert", "--from", "dh", "--params", table, "--to", "urdf", "-o", urdf)
    assert res.exit_code == 0, res.output
    assert "no limits stated" in res.output and "continuous" not in urdf.read_text()
    model = pin.buildModelFromUrdf(str(urdf))
    assert (model.nq, model.nv) == (6, 6)  # not 12: no continuous (cos, sin) joints


@pytest.mark.parametrize("source", [("--robot", "ur5"), ("--urdf", None)])
def test_a_urdf_source_is_written_back_into_its_own_urdf(tmp_path, source):
    import xml.etree.ElementTree as ET

    from kinmodels.robots import BY_NAME

    nominal = BY_NAME["ur5"].urdf_path()
    args = source if source[1] else ("--urdf", nominal, "--tip", "tool0")
    out = tmp_path / "u.urdf"
    res = invoke("convert", *args, "--to", "urdf", "-o", out)
    assert res.exit_code == 0, res.output
    before, after = ET.parse(nominal).getroot(), ET.parse(out).getroot()
    assert [(e.tag, e.get("name")) for e in after] == [(e.tag, e.get("name")) for e in before]
    assert len(list(after.iter("visual"))) == len(list(before.iter("visual"))) > 0
    for a, b in zip(before.iter("limit"), after.iter("limit")):
        assert a.attrib == b.attrib
