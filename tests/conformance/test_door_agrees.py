"""The pytest door and ``kinmodels conform`` give one verdict: on the same model, seed and
sample, with the same gate, the JUnit of each fails the same cells; the door warns nothing
about JUnit families; both reports state their provenance."""

import json
import re
import xml.etree.ElementTree as ET

# pytester forgets the modules an inner run imports (see test_harness.py): import them first
import kinmodels.conformance.cells  # noqa: F401
import kinmodels.conformance.suite  # noqa: F401
import pytest
import scipy.linalg  # noqa: F401
import scipy.optimize  # noqa: F401
from kinmodels.conformance.strategies import FAMILIES

SAMPLES, SEED, FAIL_UNDER = "2", "3", "0.9"
#: A family MDH passes and one where its d runs off (nearly parallel axes): both verdicts.
DOOR_FAMILIES = ("generic", "near-parallel")
#: Proportionality, failed on the nearly parallel axes, and equivalence, held on both: each
#: verdict from the door and from the command (completeness would add a second failing
#: cell, shrunk twice, with nothing new to compare).
DOOR_PROPERTIES = ("proportionality", "equivalence")
_DOOR_CASE = re.compile(r"test_(\w+)\[(.+)-(" + "|".join(map(re.escape, FAMILIES)) + r")\]$")


@pytest.fixture(scope="module", autouse=True)
def _plugins_loaded(registry):
    """Every plugin loaded before pytester's first snapshot of the modules."""


def _cli_verdicts(path):
    suite = ET.parse(path).getroot().find("testsuite")
    out = {}
    for case in suite.iter("testcase"):
        prop, family = re.fullmatch(r"(\w+)\[(.+)\]", case.get("name")).groups()
        model = case.find("properties/property[@name='model']").get("value")
        out[(model, prop, family)] = case.find("failure") is not None
    return suite, out


def _door_verdicts(path):
    suite = ET.parse(path).getroot().find("testsuite")
    out = {}
    for case in suite.iter("testcase"):
        prop, model, family = _DOOR_CASE.fullmatch(case.get("name")).groups()
        out[(model, prop, family)] = case.find("failure") is not None
    return suite, out


def test_the_door_fails_the_cells_the_cli_fails(cli, pytester, tmp_path):
    gate = ("--fail-under", FAIL_UNDER)
    families = [a for f in DOOR_FAMILIES for a in ("--family", f)]
    properties = [a for p in DOOR_PROPERTIES for a in ("--property", p)]
    out = cli("conform", "mdh", "--samples", SAMPLES, "--seed", SEED, *gate, *families,
              *properties, "--junitxml", tmp_path / "cli.xml", "--json", tmp_path / "cli.json")
    assert out.exit_code == 1, out.output  # below the gate
    cli_suite, cli_verdicts = _cli_verdicts(tmp_path / "cli.xml")

    door_xml, cells = pytester.path / "door.xml", pytester.path / "cells.json"
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "--kinmodels-model", "mdh",
                                "--kinmodels-samples", SAMPLES, "--kinmodels-seed", SEED,
                                "--kinmodels-fail-under", FAIL_UNDER, f"--junitxml={door_xml}",
                                *[a.replace("--family", "--kinmodels-family") for a in families],
                                "-k", " or ".join(DOOR_PROPERTIES),
                                "--kinmodels-report", str(cells), "-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    door_suite, door_verdicts = _door_verdicts(door_xml)

    # every cell, and the same verdict on each
    assert len(cli_verdicts) == len(DOOR_PROPERTIES) * len(DOOR_FAMILIES)
    assert door_verdicts == cli_verdicts
    failed = sum(cli_verdicts.values())
    assert failed > 0
    assert int(door_suite.get("failures")) == int(cli_suite.get("failures")) == failed
    result.assert_outcomes(failed=failed, passed=len(cli_verdicts) - failed,
                           deselected=(3 - len(DOOR_PROPERTIES)) * len(DOOR_FAMILIES))
    # the same scores behind them
    cli_cells = {(c["model"], c["property"], c["family"]): c["fraction"] for m in
                 json.loads((tmp_path / "cli.json").read_text())["models"] for c in m["cells"]}
    door_cells = {(c["model"], c["property"], c["family"]): c["fraction"]
                  for c in json.loads(cells.read_text())["cells"]}
    assert door_cells == cli_cells
    # no JUnit-family warnings (record_property under xunit2), no testcase properties
    assert "incompatible with junit_family" not in result.stdout.str()
    assert "warnings" not in result.parseoutcomes()
    assert all(case.find("properties") is None for case in door_suite.iter("testcase"))


def test_the_door_records_its_provenance(pytester, fixtures_dir):
    door_xml, cells = pytester.path / "door.xml", pytester.path / "cells.json"
    plugin = fixtures_dir / "conformance_models.py"
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "--kinmodels-model",
                                "dh_no_offsets", "--kinmodels-plugin", str(plugin),
                                "--kinmodels-samples", "1", "--kinmodels-family", "generic",
                                "-k", "completeness", f"--junitxml={door_xml}",
                                "--kinmodels-report", str(cells), "-p", "no:cacheprovider")
    assert result.ret in (pytest.ExitCode.OK, pytest.ExitCode.TESTS_FAILED)
    props = {p.get("name"): p.get("value") for p in
             ET.parse(door_xml).getroot().find("testsuite").find("properties")}
    import hashlib

    digest = hashlib.sha256(plugin.read_bytes()).hexdigest()
    assert props["provenance.command"].startswith("pytest --pyargs kinmodels.conformance")
    assert props["provenance.input.0.path"] == str(plugin)
    assert props["provenance.input.0.sha256"] == digest
    assert props["provenance.model"] == "dh_no_offsets"
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", props["provenance.date"])
    doc = json.loads(cells.read_text())
    assert doc["provenance"]["inputs"][0]["sha256"] == digest


def test_the_doors_replay_hint_runs_as_printed(cli, pytester, tmp_path):
    import shlex

    cells = pytester.path / "cells.json"
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "--kinmodels-model", "dh",
                                "--kinmodels-samples", "2", "--kinmodels-family", "special",
                                "-k", "proportionality", "--kinmodels-report", str(cells),
                                "-p", "no:cacheprovider")
    result.assert_outcomes(failed=1, deselected=2)
    (cell,) = json.loads(cells.read_text())["cells"]
    hint = cell["geometry"]["replay_hint"]
    assert cell["geometry"]["replay"] is None and "FILE" not in hint
    # "run <conform ... --save-counterexamples DIR> to write this geometry to DIR/<name>,
    # then run <replay>", with DIR a folder of ours
    save, _, rest = hint.removeprefix("run ").partition(" to write this geometry to ")
    name, _, replay = rest.partition(", then run ")
    folder = tmp_path / "cx"
    save, replay = (shlex.split(c.replace("DIR", str(folder))) for c in (save, replay))
    assert save[:3] == ["kinmodels", "conform", "dh"] and save[-1] == str(folder)
    assert cli(*save[1:]).exit_code == 0
    assert (folder / name.removeprefix("DIR/")).is_file()
    again = cli(*replay[1:], "--json", tmp_path / "again.json")
    assert again.exit_code == 0, again.output
    (replayed,) = json.loads((tmp_path / "again.json").read_text())["models"][0]["cells"]
    assert replayed["family"] == "chain" and replayed["total"] >= 1
    assert replayed["passed"] == 0  # the counterexample fails again
