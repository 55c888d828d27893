"""Values of the wrong kind or size, and `-` where a file is needed, each refused with exit 2
before anything runs, naming the option (found by trying the commands as a new user would)."""

import json


def test_a_table_unit_of_the_wrong_kind_is_refused_by_convert(cli, tmp_path):
    """`d1[deg]` was read as an angle and used as metres (d1 = 0.0117 from 0.67183)."""
    table = tmp_path / "p.json"
    assert cli("convert", "--robot", "puma560", "--to", "mdh", "-o", table).exit_code == 0
    values = json.loads(table.read_text())
    values["d1[deg]"] = values.pop("d1")
    table.write_text(json.dumps(values))
    res = cli("convert", "--from", "mdh", "--params", table, "--to", "mdh", "-o", "-")
    assert res.exit_code == 2 and "d1 is a length" in res.output, res.output


def test_a_marker_turn_in_bare_degrees_is_refused(cli):
    res = cli("simulate", "--robot", "puma560", "--count", "3", "--marker", "1=0,0,0,0,0,90",
              "-o", "-")
    assert res.exit_code == 2, res.output
    assert "90 rad is more than two turns: angles in degrees need a unit" in res.output


def test_a_world_link_no_urdf_can_hold_is_refused_before_the_fit(cli, tmp_path):
    for name, words in (("", "a link name must be a non-empty string"),
                        ("a\x01b", "control character U+0001")):
        res = cli("calibrate", "mdh", "--robot", "puma560", "--measurements",
                  tmp_path / "never-read.csv", "--urdf-out", tmp_path / "w.urdf",
                  "--world-link", name)
        assert res.exit_code == 2 and words in res.output, res.output
        assert not (tmp_path / "w.urdf").exists()


def test_a_dash_for_a_report_file_is_refused_before_the_run(cli):
    for option in ("--markdown", "--plot", "--junitxml"):
        res = cli("conform", "dh", "--samples", "1", option, "-")
        assert res.exit_code == 2 and f"{option} -: write to a file" in res.output, res.output


def test_export_dash_writes_the_chain_to_standard_output(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = cli("export", "ur5", "-o", "-")
    assert res.exit_code == 0 and json.loads(res.stdout)["schema"] == "kinmodels.chain"
    assert not (tmp_path / "-").exists()


def test_a_configuration_beyond_any_joint_reading_is_refused(cli, tmp_path):
    configurations = tmp_path / "c.csv"
    configurations.write_text("q1,q2,q3,q4,q5,q6\n1e308,0,0,0,0,0\n")
    res = cli("simulate", "--robot", "puma560", "--configurations", configurations, "-o", "-")
    assert res.exit_code == 2 and "beyond any joint reading" in res.output, res.output


def test_plan_refuses_a_noise_larger_than_the_robot(cli):
    res = cli("plan", "dh", "--robot", "puma560", "-k", "8", "--position-noise", "100m",
              "-o", "-")
    assert res.exit_code == 2 and "a noise beyond the robot's size" in res.output, res.output


def test_a_prior_in_the_wrong_kind_or_given_twice_is_refused(cli, tmp_path):
    """`--prior theta2=500mm,1mm` was read as 500 rad; a second prior of d2 replaced the
    first without a word."""
    job = tmp_path / "job.csv"
    assert cli("simulate", "--robot", "puma560", "--count", "30", "-o", job).exit_code == 0
    wrong = cli("calibrate", "mdh", "--robot", "puma560", "--measurements", job,
                "--prior", "theta2=500mm,1mm")
    assert wrong.exit_code == 2, wrong.output
    assert "theta2 is an angle, the prior is given as a length" in wrong.output
    twice = cli("calibrate", "mdh", "--robot", "puma560", "--measurements", job,
                "--prior", "d2=0,1mm", "--prior", "d2=0,2mm")
    assert twice.exit_code == 2 and "--prior d2 given twice" in twice.output


def test_a_marker_given_twice_is_refused(cli):
    res = cli("simulate", "--robot", "puma560", "--count", "3", "--marker", "1=0,0,0",
              "--marker", "1=0,0,1", "-o", "-")
    assert res.exit_code == 2 and "--marker 1 given twice" in res.output, res.output


def test_a_fifo_as_urdf_is_named_for_what_it_is(cli, tmp_path):
    import os

    pipe = tmp_path / "robot.urdf"
    os.mkfifo(pipe)  # never opened: reading it would block
    res = cli("convert", "--urdf", pipe, "--tip", "tool0", "--to", "dh")
    assert res.exit_code == 2 and "is a FIFO (named pipe), not a regular file" in res.output


def test_quiet_silences_convert_and_verbose_compare_states_its_noise(cli, tmp_path):
    out = tmp_path / "p.json"
    res = cli("--quiet", "convert", "--robot", "puma560", "--to", "mdh", "-o", out)
    assert res.exit_code == 0 and res.stdout == "" and out.exists()
    job = tmp_path / "job.csv"
    assert cli("simulate", "--robot", "puma560", "--count", "20", "-o", job).exit_code == 0
    res = cli("--verbose", "compare", "dh", "--robot", "puma560", "--measurements", job,
              "--kfold", "2")
    assert res.exit_code == 0, res.output
    assert "noise assumed: 5e-05 m per coordinate" in res.stderr
