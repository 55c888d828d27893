"""``kinmodels conform`` end to end, in process (click's runner): scores, reports, the gate
and its exit codes, usage errors refused before the run (runs on given chain files are in
test_conform_chains.py, its subprocess smoke test in tests/cli/test_smoke.py)."""

import json
import re
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

FAST = ("--samples", "2", "--family", "generic")
#: DH on special geometries: proportionality fails (a counterexample, shrunk), equivalence holds
DH_SPECIAL = ("conform", "dh", "--samples", "2", "--family", "special", "--property",
              "proportionality", "--property", "equivalence")


def _invoke(*args):
    """The command in process as the ``cli`` fixture runs it, for the module's shared runs."""
    from click.testing import CliRunner

    from kinmodels.cli.main import main

    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False,
                              env={"COLUMNS": "250"})


def _junit_cases(path):
    suite = ET.parse(path).getroot().find("testsuite")
    return suite, {(c.find("properties/property[@name='model']").get("value"),
                    c.get("name")): c for c in suite.iter("testcase")}


@pytest.fixture(scope="module")
def two_models(tmp_path_factory):
    """Two models on two workers, every report: the result and its folder, read by the tests."""
    folder = tmp_path_factory.mktemp("two_models")
    md = folder / "conformance.md"
    md.write_text("# Notes kept by hand\n\nA paragraph that must survive.\n")
    out = _invoke("conform", "poe", "mdh", *FAST, "--workers", "2", "--json", folder / "r.json",
                  "--junitxml", folder / "j.xml", "--markdown", md, "--plot", folder / "p.png")
    return out, folder


def test_scores_and_reports(cli, two_models, tmp_path):
    out, folder = two_models
    assert out.exit_code == 0, out.output
    assert "conformance, side by side" in out.stdout
    doc = json.loads((folder / "r.json").read_text())
    assert doc["schema"] == "kinmodels.conformance.report" and doc["schema_version"] == 1
    scores = {m["model"]: m for m in doc["models"]}
    assert scores["poe"]["overall"] == 1.0
    assert set(scores["mdh"]["properties"]) == {"completeness", "equivalence", "proportionality"}
    suite, _ = _junit_cases(folder / "j.xml")
    assert int(suite.get("tests")) == 6 and int(suite.get("failures")) == 0
    text = (folder / "conformance.md").read_text()
    assert text.startswith("# Notes kept by hand") and "must survive" in text
    assert "| `poe` | 100% | 100% | 100% | 100% |" in text
    assert (folder / "p.png").read_bytes()[:4] == b"\x89PNG"
    # a second run updates its own copy of that file: its section once, the notes kept
    md = tmp_path / "conformance.md"
    md.write_text(text)
    again = cli("conform", "poe", *FAST, "--property", "completeness", "--markdown", md)
    assert again.exit_code == 0 and md.read_text().count("conform --all --markdown: start") == 1
    assert "must survive" in md.read_text()


#: The keys of a counterexample's geometry that say where its chain file is (or how to write
#: one): they differ between a run that saves counterexamples and one that does not.
REPLAY_KEYS = {"chain_file", "replay", "replay_argv", "replay_hint"}


@pytest.fixture(scope="module")
def dh_special(tmp_path_factory):
    """:data:`DH_SPECIAL` on one worker, saving its counterexamples in cx/, and on two under
    ``--fail-under 0.99`` (a gate decides the exit code and the JUnit's failures, never a
    measurement): both results and their folder (r1.json, k.xml; r2.json, j.xml), read by the
    tests."""
    folder = tmp_path_factory.mktemp("dh_special")
    ungated = _invoke(*DH_SPECIAL, "--workers", "1", "--json", folder / "r1.json",
                      "--junitxml", folder / "k.xml", "--save-counterexamples", folder / "cx")
    gated = _invoke(*DH_SPECIAL, "--workers", "2", "--fail-under", "0.99", "--json",
                    folder / "r2.json", "--junitxml", folder / "j.xml")
    return ungated, gated, folder


def test_fail_under_and_requirements_exit_1_and_junit_agrees(cli, dh_special):
    ungated, out, folder = dh_special
    assert out.exit_code == 1
    assert "below requirement" in out.stdout and "dh: overall score" in out.stdout
    suite, cases = _junit_cases(folder / "j.xml")
    failed = {name for (_, name), c in cases.items() if c.find("failure") is not None}
    # the cells short of a full score are the ones the gate fails, and only those
    short = {name for (_, name), c in cases.items()
             if float(c.find("properties/property[@name='score']").get("value")) < 1}
    assert failed == short and failed and int(suite.get("failures")) == len(failed)
    # no chain file was saved: the replay says how to get one, never a literal FILE
    case = next(c for c in cases.values() if "failing geometry" in c.find("system-out").text)
    text = case.find("system-out").text
    assert ("replay: add --save-counterexamples DIR to write this geometry to "
            "DIR/dh--proportionality--special.json, then run kinmodels conform dh --chain "
            "DIR/dh--proportionality--special.json --property proportionality") in text
    assert " FILE" not in text
    # without a gate the same run exits 0 and fails no testcase
    assert ungated.exit_code == 0
    suite, _ = _junit_cases(folder / "k.xml")
    assert int(suite.get("failures")) == 0
    req = cli("conform", "poe", *FAST, "--property", "completeness", "--require",
              "completeness=1")
    assert req.exit_code == 0


@pytest.mark.parametrize("args,message", [
    (("conform", "dhh"), "unknown model 'dhh'"),
    (("conform",), "name a model"),
    (("conform", "dh", "--require", "speed=1"), "expected PROPERTY=SCORE"),
    # the later option kept alone switched the earlier gate off (exit 0)
    (("conform", "dh", "--require", "proportionality=0.99", "--require", "proportionality=0"),
     "--require proportionality given twice (0.99 and 0)"),
    (("conform", "dh", "--robot", "ur6"), "unknown robot 'ur6'"),
    (("conform", "dh", "--fail-under", "2"), "Invalid value"),
    (("conform", "dh", "--fail-under", "nan"), "not a score between 0 and 1"),
    (("conform", "dh", "--fail-under", "inf"), "not a score between 0 and 1"),
    (("conform", "dh", "--require", "completeness=nan"), "not a score between 0 and 1"),
    (("conform", "dh", "--check-timeout", "nan"), "finite number of seconds"),
    (("conform", "dh", "--check-timeout", "0"), "finite number of seconds"),
    (("conform", "dh", "--structure", "RRX"), "'X' at position 3"),
    (("conform", "dh", "--family", "chain"), "--chain FILE"),
])
def test_usage_errors_exit_2(cli, args, message):
    out = cli(*args)
    assert out.exit_code == 2
    assert message in out.stderr


def test_broken_plugin_target_exits_2_naming_it(cli, fixtures_dir):
    out = cli("conform", fixtures_dir / "broken_import.py")
    assert out.exit_code == 2
    assert "broken_import" in out.stderr and "failed at import" in out.stderr
    other = cli("--plugin", fixtures_dir / "broken_import.py", "conform", "poe", *FAST)
    assert other.exit_code == 2 and "broken_import" in other.stderr


def test_a_plugin_exiting_at_import_exits_2_under_a_gate(cli, fixtures_dir):
    out = cli("conform", fixtures_dir / "exits_at_import.py", "--fail-under", "0.99")
    assert out.exit_code == 2, out.output
    assert "exits_at_import" in out.stderr


def test_an_interrupt_at_import_is_neither_a_pass_nor_a_failed_gate(cli, fixtures_dir):
    out = cli("conform", fixtures_dir / "interrupts_at_import.py", "--fail-under", "0.99")
    assert out.exit_code == 130 and "interrupted" in out.stderr, out.output


def test_a_file_named_like_a_model_does_not_shadow_it(cli, tmp_path, monkeypatch):
    (tmp_path / "poe").write_text("this is not a plugin\n")
    monkeypatch.chdir(tmp_path)
    out = cli("conform", "poe", *FAST, "--property", "completeness")
    assert out.exit_code == 0, out.output
    assert "poe (lower-pair): overall 100%" in out.stdout


def test_workers_measure_every_cell_once(two_models):
    out, folder = two_models
    assert out.exit_code == 0, out.output
    doc = json.loads((folder / "r.json").read_text())
    cells = [(m["model"], c["property"]) for m in doc["models"] for c in m["cells"]]
    assert sorted(cells) == sorted((m, p) for m in ("poe", "mdh")
                                   for p in ("completeness", "equivalence", "proportionality"))


def _without_replay(models):
    """The models' records with each geometry's :data:`REPLAY_KEYS` left out."""
    return [{**m, "cells": [{**c, "geometry": c["geometry"] and {
        k: v for k, v in c["geometry"].items() if k not in REPLAY_KEYS}} for c in m["cells"]]}
            for m in models]


def test_runs_are_deterministic_whatever_the_workers(dh_special):
    one, two, folder = dh_special  # one worker, then two (and a gate, which measures nothing)
    assert one.exit_code == 0, one.output
    assert two.exit_code == 1 and "below requirement" in two.stdout, two.output
    first, second = (json.loads((folder / f"r{k}.json").read_text()) for k in (1, 2))
    # the same measurements, counterexamples included (only the first run saved its chain
    # files, so only there the replay names one)
    assert _without_replay(first["models"]) == _without_replay(second["models"])
    assert any(c["counterexample"] for c in first["models"][0]["cells"])
    # and the hint of the second run, followed, is the replay of the first
    for saved, hinted in zip(first["models"][0]["cells"], second["models"][0]["cells"]):
        if saved["geometry"]:
            _, _, replay = hinted["geometry"]["replay_hint"].partition(", then run ")
            assert replay.replace("DIR", str(folder / "cx")) == saved["geometry"]["replay"]


def test_higher_pair_model_reports_its_category_and_dependence(cli, tmp_path):
    out = cli("conform", "mdh+poly2", "--samples", "2", "--family", "catalogue",
              "--robot", "puma560", "--json", tmp_path / "r.json")
    assert out.exit_code == 0, out.output
    assert "mdh+poly2 (higher-pair)" in out.stdout
    assert "completeness n/a" in out.stdout and "do not apply" in out.stdout
    (model,) = json.loads((tmp_path / "r.json").read_text())["models"]
    assert model["properties"]["completeness"] is None
    assert model["properties"]["equivalence"] is None
    cell = next(c for c in model["cells"] if c["property"] == "proportionality")
    assert cell["passed"] == cell["total"] == 2  # zero coefficients reduce to mdh exactly
    dependence = cell["extra"]["dependence"]
    assert dependence["deficiency"] > 0 and dependence["rank"] + dependence["deficiency"] == \
        dependence["parameters"]


def test_a_family_the_structure_cannot_draw_is_not_applicable(cli, tmp_path):
    out = cli("conform", "poe", "--structure", "R", "--samples", "2", "--family", "generic",
              "--family", "special", "--property", "completeness", "--json", tmp_path / "r.json")
    assert out.exit_code == 0, out.output
    (model,) = json.loads((tmp_path / "r.json").read_text())["models"]
    special = [c for c in model["cells"] if c["family"] == "special"]
    assert special and all(not c["applicable"] and "needs at least 2 joints" in c["note"]
                           for c in special)
    assert model["overall"] == 1.0  # judged on what could be drawn, not zeroed


def test_counterexamples_carry_their_geometry_and_replay(cli, dh_special, tmp_path):
    out, _, run = dh_special  # saved its counterexamples in cx/
    folder = run / "cx"
    assert out.exit_code == 0, out.output
    (cell,) = [c for c in json.loads((run / "r1.json").read_text())["models"][0]["cells"]
               if c["property"] == "proportionality"]
    geometry = cell["geometry"]
    assert geometry["chain"]["schema"] == "kinmodels.chain"
    assert len(geometry["tool_orientation"]["rotation"]) == 3
    assert geometry["measurement"]["message"] == cell["counterexample"].rsplit("]: ", 1)[1]
    saved = folder / "dh--proportionality--special.json"
    assert json.loads(saved.read_text()) == geometry["chain"]
    assert geometry["replay"] == f"kinmodels conform dh --chain {saved} --property proportionality"
    # the replay measures that geometry, and it fails again
    replay = cli(*geometry["replay"].split()[1:], "--json", tmp_path / "again.json")
    assert replay.exit_code == 0, replay.output
    (again,) = json.loads((tmp_path / "again.json").read_text())["models"][0]["cells"]
    assert again["family"] == "chain" and again["total"] >= 1 and again["passed"] == 0


def test_progress_knows_its_total_on_a_terminal():
    import io

    from kinmodels.conformance.conform import ConformRequest, conform
    from rich.console import Console

    buffer = io.StringIO()
    console = Console(file=buffer, force_terminal=True, width=150)
    code = conform(ConformRequest(targets=["poe"], samples=2, families=["generic", "special"],
                                  properties=["completeness"]), console)
    assert code == 0
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", buffer.getvalue())  # the terminal's colours
    # (the bar's count, named: the table's scores read "2/2" as well)
    assert "0/2 cells" in text and "2/2 cells" in text and "None" not in text and "left" in text


def test_conform_needs_neither_pytest_nor_xdist():
    """They are test tools (tests/cli/test_smoke.py runs conform with both unimportable)."""
    project = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())
    runtime = " ".join(project["project"]["dependencies"])
    assert "pytest" not in runtime and "xdist" not in runtime
    extras = project["project"]["optional-dependencies"]
    assert any("dask[distributed]" in d for d in extras["dask"])


COMPLEX_UNSAFE = '''
from kinmodels import hookimpl
from kinmodels.plugins.mdh import MDH

class RealOnly(MDH):  # drops the imaginary part: complex step cannot differentiate it
    name = "mdh_real_only"
    def pose_jacobian(self, params, q, structure):
        return None
    def _forward(self, params, q, structure):
        return super()._forward(params.real, q, structure)

@hookimpl
def register_models(register):
    register(RealOnly())
'''


def test_the_report_says_how_the_jacobian_was_differentiated(cli, tmp_path):
    plugin = tmp_path / "real_only.py"
    plugin.write_text(COMPLEX_UNSAFE)
    out = cli("conform", plugin, *FAST, "--property", "completeness", "--json",
              tmp_path / "r.json")
    assert out.exit_code == 0, out.output
    assert "Jacobian: central in 2 check(s) (central differences:" in out.stdout
    (model,) = json.loads((tmp_path / "r.json").read_text())["models"]
    assert model["cells"][0]["extra"]["jacobian_methods"] == {"central": 2}


def test_the_provenance_keeps_the_groups_plugin_option(cli, fixtures_dir, tmp_path):
    import hashlib

    plugin = fixtures_dir / "conformance_models.py"
    out = cli("--plugin", plugin, "conform", "dh_no_offsets", "--samples", "1", "--family",
              "generic", "--property", "equivalence", "--json", tmp_path / "r.json")
    assert out.exit_code == 0, out.output
    prov = json.loads((tmp_path / "r.json").read_text())["provenance"]
    assert prov["argv"][:5] == ["kinmodels", "--plugin", str(plugin), "conform", "dh_no_offsets"]
    assert prov["inputs"] == [{"option": "--plugin", "path": str(plugin),
                               "sha256": hashlib.sha256(plugin.read_bytes()).hexdigest(),
                               "size": plugin.stat().st_size}]
