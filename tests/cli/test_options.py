"""The shared options of kinmodels/cli/options.py and the global ones of cli/main.py: units,
``-`` for standard input and output, ``--json`` alone, ``--quiet``/``--verbose``/``--version``,
shell completion, and defaults that agree between ``simulate`` and the fits."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

#: Conversions from mm, µm and mrad are one multiplication: exact to a few ulps of the value.
UNIT_RTOL = 1e-15


@pytest.mark.parametrize("text, units, si", [
    ("5µm", "length", 5e-6), ("5um", "length", 5e-6), ("0.05 mm", "length", 5e-5),
    ("2mrad", "angle", 2e-3), ("3µrad", "angle", 3e-6), ("3urad", "angle", 3e-6),
    ("90deg", "angle", math.pi / 2), ("0.4", "length", 0.4),
    # micro as the Greek letter mu (U+03BC), which looks like the micro sign (U+00B5)
    ("5μm", "length", 5e-6), ("3μrad", "angle", 3e-6),
])
def test_lengths_and_angles_take_their_units(text, units, si):
    from kinmodels.cli.inputs import parse_quantity
    from kinmodels.io.measurements import ANGLE_UNITS, LENGTH_UNITS

    table = LENGTH_UNITS if units == "length" else ANGLE_UNITS
    assert parse_quantity(text, table, "--x") == pytest.approx(si, rel=UNIT_RTOL)


def test_a_unit_typo_names_the_option_and_the_units(cli, tmp_path):
    result = cli("simulate", "--robot", "puma560", "-o", tmp_path / "j.csv",
                 "--position-noise", "0.05nm")
    assert result.exit_code == 2
    assert "--position-noise: unknown unit 'nm' in '0.05nm': a length takes m, cm, mm" \
        in result.output
    assert not list(tmp_path.iterdir())
    result = cli("plan", "dh", "--robot", "puma560", "-k", "3", "-o", tmp_path / "p.csv",
                 "--orientation-noise", "1mm")
    assert result.exit_code == 2
    assert "--orientation-noise: unknown unit 'mm'" in result.output and "an angle takes" \
        in result.output


def test_one_unit_after_a_group_holds_for_the_group():
    from kinmodels.cli.inputs import parse_markers, parse_pose

    np.testing.assert_allclose(parse_markers(["1=50,0,100mm"])["1"], [0.05, 0, 0.1],
                               rtol=UNIT_RTOL)
    np.testing.assert_allclose(parse_markers(["c=0,60,50mm,0,0,90deg"])["c"],
                               [0, 0.06, 0.05, 0, 0, math.pi / 2], rtol=UNIT_RTOL)
    np.testing.assert_allclose(parse_pose("1200,0,400mm,0,0,0", "--frame")[:3, 3],
                               [1.2, 0, 0.4], rtol=UNIT_RTOL)


def test_a_unit_on_a_value_that_is_not_last_is_still_ambiguous():
    from kinmodels.cli.common import KinmodelsCLIError
    from kinmodels.cli.inputs import parse_pose

    with pytest.raises(KinmodelsCLIError, match="have no unit while 400mm has one"):
        parse_pose("400mm,1.5,-0.8,0,0,0", "--frame")


def test_fk_json_alone_dash_and_file(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    alone = cli("fk", "dh", "--robot", "puma560", "--json")
    dash = cli("fk", "dh", "--robot", "puma560", "--json", "-")
    assert alone.exit_code == dash.exit_code == 0
    assert json.loads(alone.stdout) == json.loads(dash.stdout)
    assert json.loads(dash.stdout)["within_tolerance"] is True
    assert not (tmp_path / "-").exists()
    to_file = cli("fk", "dh", "--robot", "puma560", "--json", "fk.json")
    assert to_file.exit_code == 0
    assert json.loads((tmp_path / "fk.json").read_text()) == json.loads(dash.stdout)


def test_quiet_drops_the_tables_and_keeps_errors(cli):
    loud = cli("fk", "dh", "--robot", "puma560")
    quiet = cli("--quiet", "fk", "dh", "--robot", "puma560")
    assert loud.exit_code == quiet.exit_code == 0
    assert "tool pose" in loud.stdout and quiet.stdout == ""
    assert "puma560" in cli("-q", "robots").stdout  # a listing is the result, not a table
    failed = cli("-q", "fk", "dh", "--robot", "no-such-robot")
    assert failed.exit_code == 2 and "no-such-robot" in failed.output


def test_verbose_adds_details_on_stderr(cli, tmp_path):
    result = cli("-v", "simulate", "--robot", "puma560", "--count", "5", "-o",
                 tmp_path / "j.csv")
    assert result.exit_code == 0, result.output
    assert "noise drawn: 5e-05 m per coordinate" in result.stderr
    assert "noise drawn" not in result.stdout
    assert cli("-q", "-v", "robots").exit_code == 2


def test_version_and_completion(cli):
    from kinmodels import __version__

    for flag in ("--version", "-V"):
        result = cli(flag)
        assert result.exit_code == 0 and result.stdout.strip() == f"kinmodels, version " \
                                                                  f"{__version__}"
    from click.testing import CliRunner

    from kinmodels.cli.main import main

    result = CliRunner().invoke(main, [], prog_name="kinmodels",
                                env={"_KINMODELS_COMPLETE": "bash_source"})
    assert result.exit_code == 0 and "_kinmodels_completion()" in result.stdout


def test_simulate_draws_the_noise_the_fits_assume(cli, tmp_path, registry):
    from kinmodels.cli.options import DEFAULT_POSITION_NOISE, LENGTH

    result = cli("simulate", "--robot", "puma560", "--count", "5", "-o", tmp_path / "j.csv")
    assert result.exit_code == 0, result.output
    sizes = json.loads((tmp_path / "j.truth-params.json").read_text())["sizes_si"]
    length = registry.robot("puma560").chain().characteristic_length()
    default = LENGTH.convert(DEFAULT_POSITION_NOISE, None, None)
    assert sizes["position_noise"] == default
    # the orientation default every fit assumes: position noise over L
    assert sizes["orientation_noise"] == pytest.approx(default / length, rel=UNIT_RTOL)
    import click

    from kinmodels.cli.main import command, main

    for name, args in (("compare", ["dh", "--measurements", "m.csv"]),
                       ("plan", ["dh", "-k", "3", "-o", "p.csv"])):
        ctx = command(name).make_context(name, args, parent=click.Context(main, obj={}))
        assert ctx.params["position_noise"] == default
        assert ctx.params["orientation_noise"] is None  # position noise / L, resolved later


def test_readings_from_standard_input_and_json_to_standard_output(cli, tmp_path,
                                                                 monkeypatch):
    monkeypatch.chdir(tmp_path)
    job = cli("simulate", "--robot", "puma560", "--count", "12", "--test-count", "0", "-o",
              "-")
    assert job.exit_code == 0, job.output
    assert job.stdout.startswith("q1,q2,q3,q4,q5,q6,")
    assert "no truth written" in job.stderr and sorted(p.name for p in tmp_path.iterdir()) == []
    result = cli("compare", "dh", "--robot", "puma560", "--measurements", "-", "--kfold",
                 "3", "--json", "-", input=job.stdout)
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)  # the tables went to standard error
    assert data["folds"] == 3
    assert not (tmp_path / "-").exists()


def test_two_outputs_on_standard_output_are_refused():
    from kinmodels.cli.common import KinmodelsCLIError
    from kinmodels.cli.files import checked_outputs

    with pytest.raises(KinmodelsCLIError, match="-o and --json are all '-'"):
        checked_outputs({}, {"-o": "-", "--json": "-"})
    with pytest.raises(KinmodelsCLIError, match="standard input"):
        checked_outputs({"--measurements": "-", "--validate": "-"}, {})


def test_plan_former_spellings_give_the_same_plan(cli, tmp_path):
    old = cli("plan", "dh", "--robot", "puma560", "-k", "8", "--candidates", "40",
              "--measurement", "position", "--marker", "0,0,0.1", "--rotation-noise", "1mrad",
              "-o", tmp_path / "old.csv")
    new = cli("plan", "dh", "--robot", "puma560", "--count", "8", "--candidates", "40",
              "--kind", "point", "--marker", "1=0,0,100mm", "--orientation-noise", "1mrad",
              "-o", tmp_path / "new.csv")
    assert old.exit_code == new.exit_code == 0, old.output + new.output
    assert (tmp_path / "old.csv").read_text() == (tmp_path / "new.csv").read_text()
    for words in ("--measurement is deprecated", "use --kind point",
                  "--rotation-noise is deprecated", "use --orientation-noise",
                  "use --marker 1=0,0,0.1"):
        assert words in old.stderr
    assert "deprecated" not in new.stderr
    both = cli("plan", "dh", "--robot", "puma560", "-k", "8", "--rotation-noise", "1mrad",
               "--orientation-noise", "1mrad", "-o", tmp_path / "b.csv")
    assert both.exit_code == 2 and "--rotation-noise is --orientation-noise" in both.output


def test_priors_take_units():
    from kinmodels.cli.common import KinmodelsCLIError
    from kinmodels.cli.inputs import parse_priors

    got = parse_priors(["d1=400mm,0.5mm", "a2=400,0.5mm", "alpha1=0,0.1deg", "t=0.1,0.01"])
    np.testing.assert_allclose([got["d1"], got["a2"], got["alpha1"], got["t"]],
                               [[0.4, 5e-4], [0.4, 5e-4], [0, math.radians(0.1)],
                                [0.1, 0.01]], rtol=UNIT_RTOL)
    for bad, words in (("d1=400mm,0.5deg", "both lengths or both angles"),
                       ("x=1nm,1", "unknown unit 'nm'"), ("d1=1,0", "STD must be > 0")):
        with pytest.raises(KinmodelsCLIError, match=words):
            parse_priors([bad])


#: Bounds on the residual and held-out scales of a 20-pose job (120 rows, about 30 unknowns):
#: a chi scale of ~90 degrees of freedom spreads by 1 / sqrt(2 * 90) = 7.5%, so 0.7..1.3 is
#: four of those; the former defaults (noise drawn 0.05 mm, assumed 0.1 mm, orientation drawn
#: 0) gave 0.354.
SCALE_BOUNDS = (0.7, 1.3)


def test_calibrate_speaks_the_grammar(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    job = cli("simulate", "--robot", "puma560", "--count", "20", "--test-count", "20", "-o",
              "job.csv")
    assert job.exit_code == 0, job.output
    result = cli("calibrate", "dh", "--robot", "puma560", "--measurements", "-", "--json",
                 "--marker", "1=0,0,0mm", "--prior", "d1=0,1m",
                 input=(tmp_path / "job.csv").read_text())
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)  # the tables went to standard error
    low, high = SCALE_BOUNDS
    # simulate's default noise is calibrate's assumed one
    assert low < data["residual_scale"] < high
    assert low < data["validation"]["after"]["scale"] < high
    assert not (tmp_path / "-").exists()
    old = cli("calibrate", "dh", "--robot", "puma560", "--measurements", "job.csv",
              "--sigma-position", "0.05mm")
    assert old.exit_code == 0 and "--sigma-position is deprecated" in old.stderr


def test_joint_readings_take_units_of_their_joints_kind(cli):
    degrees = cli("fk", "dh", "--robot", "puma560", "--q", "0,90deg,0,0,0,0", "--json")
    radians = cli("fk", "dh", "--robot", "puma560", "--q", f"0,{math.pi / 2!r},0,0,0,0",
                  "--json")
    assert degrees.exit_code == radians.exit_code == 0
    assert json.loads(degrees.stdout)["q"] == pytest.approx(json.loads(radians.stdout)["q"],
                                                             rel=UNIT_RTOL)
    wrong = cli("fk", "dh", "--robot", "puma560", "--q", "0,90mm,0,0,0,0")
    assert wrong.exit_code == 2 and "unknown unit 'mm' on joint 2 (revolute" in wrong.stderr


def test_plan_to_simulate_through_a_pipe_and_verbose_calibrate(cli, tmp_path):
    plan = cli("plan", "dh", "--robot", "puma560", "-k", "12", "--candidates", "40", "-o", "-")
    assert plan.exit_code == 0, plan.output
    assert plan.stdout.startswith("q1,q2,q3,q4,q5,q6\n") and "observability" in plan.stderr
    job = tmp_path / "job.csv"
    sim = cli("simulate", "--robot", "puma560", "--configurations", "-", "-o", job,
              input=plan.stdout)
    assert sim.exit_code == 0, sim.output
    assert "wrote 12 readings" in sim.stdout and "(configurations of standard input)" \
        in sim.stdout
    cal = cli("-v", "calibrate", "dh", "--robot", "puma560", "--measurements", job)
    assert cal.exit_code == 0, cal.output
    assert "stated noise: " in cal.stderr and "stated noise: " not in cal.stdout
    quiet = cli("-q", "calibrate", "dh", "--robot", "puma560", "--measurements", job)
    assert quiet.exit_code == 0 and quiet.stdout == ""


@pytest.fixture(scope="module")
def point_job(tmp_path_factory):
    from click.testing import CliRunner

    from kinmodels.cli.main import main

    path = tmp_path_factory.mktemp("bounds") / "m.csv"
    res = CliRunner().invoke(main, ["simulate", "--robot", "puma560", "--kind", "point",
                                    "--count", "12", "-o", str(path)])
    assert res.exit_code == 0, res.output
    return path


@pytest.mark.parametrize("command", ["simulate", "plan", "calibrate"])
@pytest.mark.parametrize("option,value,words", [
    # accepted before by simulate and plan (a noise of 1e-300 m is none; 1e300 m no reading)
    ("--position-noise", "1e-300", "--position-noise: 1e-300 m is outside [1e-12 m, 1000 m]"),
    ("--position-noise", "1e300", "--position-noise: 1e+300 m is outside [1e-12 m, 1000 m]"),
    ("--orientation-noise", "1e-300",
     "--orientation-noise: 1e-300 rad is outside [1e-12 rad, 3.14159 rad]"),
])
def test_a_noise_beyond_its_bounds_names_the_option(cli, tmp_path, point_job, command,
                                                    option, value, words):
    args = {"simulate": ["simulate", "--robot", "puma560", "-o", tmp_path / "s.csv"],
            "plan": ["plan", "dh", "--robot", "puma560", "-k", "3", "-o", tmp_path / "p.csv"],
            "calibrate": ["calibrate", "dh", "--robot", "puma560", "--measurements",
                          point_job]}[command]
    res = cli(*args, option, value)
    assert res.exit_code == 2 and words in res.output, res.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option,value,words", [
    # a ValueError traceback before (residuals not finite)
    ("--prior", "d2=1e300,1e-300", "--prior 'd2=1e300,1e-300': 1e+300 is beyond 10000 m"),
    # a prior of 1e-300 m made the residuals infinite
    ("--prior", "d2=0.1,1e-300", "--prior 'd2=0.1,1e-300': STD 1e-300 is below 1e-12"),
    ("--marker", "1=1e308,0,0", "--marker '1=1e308,0,0': 1e+308 is beyond 10000 m"),
    # a ZeroDivisionError traceback before
    ("--frame", "1e308,0,0,0,0,0", "--frame: 1e+308 is beyond 10000 m"),
])
def test_a_huge_or_tiny_value_names_the_option(cli, point_job, option, value, words):
    res = cli("calibrate", "dh", "--robot", "puma560", "--measurements", point_job, option,
              value)
    assert res.exit_code == 2 and words in res.output, res.output


def test_the_bounds_hold_for_units_and_leave_unitless_numbers_alone():
    from kinmodels.cli.common import KinmodelsCLIError
    from kinmodels.cli.inputs import parse_quantity
    from kinmodels.io.measurements import ANGLE_UNITS, LENGTH_UNITS

    assert parse_quantity("10km" if "km" in LENGTH_UNITS else "10000", LENGTH_UNITS, "--x") \
        == pytest.approx(1e4)
    with pytest.raises(KinmodelsCLIError, match=r"--x: 1\.0001e\+07 is beyond 10000 m"):
        parse_quantity("10001000000mm", LENGTH_UNITS, "--x")
    with pytest.raises(KinmodelsCLIError, match=r"--a: 100000 is beyond 10000 rad"):
        parse_quantity("1e5", ANGLE_UNITS, "--a")
    assert parse_quantity("1e20", {}, "--expansion") == 1e20  # no unit, no physical bound


def test_a_column_in_greek_micrometres_reads_as_in_micrometres():
    from kinmodels.io.measurements import measurements_from_csv

    text = "q1,q2,x[{u}m],y[{u}m],z[{u}m]\n0.1,0.2,1500,-20,3\n0.3,0.4,7,8,9\n"
    greek = measurements_from_csv(text.format(u="\u03bc"))
    sign = measurements_from_csv(text.format(u="\u00b5"))
    np.testing.assert_array_equal(greek.positions, sign.positions)
    np.testing.assert_allclose(greek.positions[0], [1.5e-3, -2e-5, 3e-6], rtol=UNIT_RTOL)


@pytest.mark.parametrize("bracketed, plain", [
    ("1000,0,500[mm],0,0,90[deg]", "1000,0,500mm,0,0,90deg"),  # a unit after each group
    ("1[m],0,0.5[m],0,0,1.5[rad]", "1m,0,0.5m,0,0,1.5rad"),     # on every nonzero value
])
def test_a_unit_in_brackets_is_the_unit_written_after_the_number(bracketed, plain):
    """As column names and --marker ID=x,y,z[mm] write it; --frame once refused it."""
    from kinmodels.cli.common import KinmodelsCLIError
    from kinmodels.cli.inputs import parse_pose

    np.testing.assert_array_equal(parse_pose(bracketed, "--frame"), parse_pose(plain, "--frame"))
    for broken in ("1,0,0.5[],0,0,0", "1,0,0.5[mm,0,0,0", "1,0,0.5mm],0,0,0"):
        with pytest.raises(KinmodelsCLIError, match="expected a finite number"):
            parse_pose(broken, "--frame")
