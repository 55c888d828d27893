"""The conformance suite run through pytest itself (pytester), on good and broken models."""

import json

# pytester runs pytest in this process and afterwards forgets the modules the inner run
# imported; extension modules (numpy.fft, ...) cannot be imported twice. Import everything the
# suite uses up front, so the inner runs find it loaded.
import kinmodels.conformance.cells  # noqa: F401
import kinmodels.conformance.suite  # noqa: F401
import pytest
import scipy.linalg  # noqa: F401
import scipy.optimize  # noqa: F401

FAST = ["--kinmodels-samples", "2", "--kinmodels-family", "generic", "-p", "no:cacheprovider"]


@pytest.fixture(scope="module", autouse=True)
def _plugins_loaded(registry):
    """The registry loads every plugin before pytester's first snapshot of the modules (a
    module fixture is set up before the function-scoped pytester), so no inner run imports
    one that pytester would then forget."""


def run_suite(pytester, *args):
    report = pytester.path / "cells.json"
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "--kinmodels-report",
                                str(report), *FAST, *args)
    doc = json.loads(report.read_text()) if report.exists() else None
    return result, doc


def test_suite_runs_on_a_registered_model(pytester):
    result, doc = run_suite(pytester, "--kinmodels-model", "poe")
    result.assert_outcomes(passed=3)
    assert doc["schema"] == "kinmodels.conformance.cells" and doc["schema_version"] == 1
    cells = {(c["model"], c["property"], c["family"]): c for c in doc["cells"]}
    assert set(cells) == {("poe", p, "generic")
                          for p in ("completeness", "equivalence", "proportionality")}
    assert all(c["passed"] == c["total"] == 2 for c in cells.values())


def test_failing_property_fails_the_test_with_a_counterexample(pytester):
    result, doc = run_suite(pytester, "--kinmodels-model", "dh", "--kinmodels-family", "special",
                            "-k", "proportionality and special")
    result.assert_outcomes(failed=1, deselected=5)
    result.stdout.fnmatch_lines(["*dh: proportionality holds on * of 2 special geometries*"])
    (cell,) = [c for c in doc["cells"] if c["family"] == "special"]
    assert cell["passed"] < cell["total"] and "failing geometry" in cell["counterexample"]


BROKEN = {"faulty_raises": "raised RuntimeError", "faulty_nan": "non-finite",
          "faulty_shapes": "shape"}


@pytest.fixture(scope="module")
def _broken_runs():
    return {}


@pytest.fixture
def broken_run(_broken_runs, request, fixtures_dir):
    """The suite on every :data:`BROKEN` model in one run (each model's cells are measured
    on their own, as in a run of that model alone): made through the first test's pytester,
    then read by the others."""
    if not _broken_runs:
        models = [a for m in BROKEN for a in ("--kinmodels-model", m)]
        _broken_runs["run"] = run_suite(request.getfixturevalue("pytester"), *models,
                                        "--kinmodels-plugin",
                                        str(fixtures_dir / "faulty_models.py"))
    return _broken_runs["run"]


def _outcomes_of(result, model):
    """``{"passed": n, "failed": m}`` of the tests of ``model`` in an in-process run."""
    counts = {"passed": 0, "failed": 0}
    for report in result.reprec.getreports("pytest_runtest_logreport"):
        if f"[{model}-" in report.nodeid and report.when == "call":
            counts[report.outcome] += 1
    return counts


@pytest.mark.parametrize("model,text", BROKEN.items())
def test_broken_models_fail_with_the_reason_and_do_not_crash(broken_run, model, text):
    result, doc = broken_run
    assert not doc["errors"]  # measured, none crashed
    cells = [c for c in doc["cells"] if c["model"] == model]
    assert len(cells) == 3 and all(c["status"] == "measured" for c in cells)
    failing = [c for c in cells if c["passed"] < c["total"]]
    assert _outcomes_of(result, model) == {"failed": len(failing), "passed": 3 - len(failing)}
    outcomes = result.parseoutcomes()  # and nothing else: no errors, no other tests
    assert outcomes.get("failed", 0) + outcomes.get("passed", 0) == 3 * len(BROKEN)
    assert set(outcomes) <= {"failed", "passed"}
    for cell in cells:
        if cell["property"] != "proportionality":  # it may judge the (intact) extraction
            assert cell["passed"] == 0
            assert "broken model" in cell["worst"]["message"]
            assert text in cell["worst"]["message"]


def test_incomplete_and_redundant_models_through_pytest(pytester, fixtures_dir):
    result, doc = run_suite(pytester, "--kinmodels-model", "dh_no_offsets", "--kinmodels-model",
                            "mdh_redundant", "--kinmodels-plugin",
                            str(fixtures_dir / "conformance_models.py"), "--kinmodels-structure",
                            "RRRRRR", "-k", "completeness")
    cells = {c["model"]: c for c in doc["cells"]}
    # the incomplete model fails completeness, stating how many parameters it lacks
    assert cells["dh_no_offsets"]["passed"] == 0
    assert cells["dh_no_offsets"]["extra"]["rank"]["missing"] == 4
    result.stdout.fnmatch_lines(["*dh_no_offsets: completeness holds on 0 of 2*4 independent "
                                 "parameter(s) missing*"])
    # the redundant one is complete; its dependent parameters are named
    rank = cells["mdh_redundant"]["extra"]["rank"]
    # (MDH itself leaves 6 of its 36 beyond rank 30 on a generic 6R arm; the extra tool_dz
    # adds one; which member of a dependent group pivoted QR names depends on the geometry)
    assert cells["mdh_redundant"]["passed"] == 2 and len(rank["redundant"]) == 7
    result.assert_outcomes(passed=1, failed=1, deselected=4)


def test_missing_model_option_is_a_usage_error(pytester):
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.INTERRUPTED  # a collection error, with the reason
    result.stdout.fnmatch_lines(["*needs --kinmodels-model NAME*"])


def test_broken_plugin_option_is_a_usage_error(pytester, fixtures_dir):
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "--kinmodels-model", "dh",
                                "--kinmodels-plugin", str(fixtures_dir / "broken_import.py"))
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*broken_import*failed at import*"])


def test_unknown_model_is_a_usage_error_naming_close_matches(pytester):
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "--kinmodels-model", "mdhh",
                                "-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*unknown model 'mdhh'*did you mean*"])


def test_researchers_subclass_the_suite_in_their_own_tests(pytester, fixtures_dir):
    pytester.makepyfile(test_mine="""
        from kinmodels.conformance.suite import ConformanceSuite
        from kinmodels.plugins.cpc import CPC

        class TestMine(ConformanceSuite):
            model = CPC()
    """)
    result = pytester.runpytest(*FAST)
    result.assert_outcomes(passed=3)


CRASHING = """
import sys
from kinmodels import hookimpl
from kinmodels.plugins.poe import POE

class Foo(POE):
    name = "foo"

class FooBar(POE):  # crashes its test: the harness's measure_cell lets SystemExit through
    name = "foo-bar"
    def inapplicable_properties(self):
        raise SystemExit(3)

@hookimpl
def register_models(register):
    register(Foo())
    register(FooBar())
"""


def test_crashes_are_charged_to_their_own_model_through_pytest(pytester):
    plugin = pytester.path / "crashing.py"
    plugin.write_text(CRASHING)
    result, doc = run_suite(pytester, "--kinmodels-model", "foo", "--kinmodels-model",
                            "foo-bar", "--kinmodels-plugin", str(plugin), "-k", "completeness")
    by_model = {}
    for cell in doc["cells"]:
        by_model.setdefault(cell["model"], []).append(cell)
    assert [c["status"] for c in by_model["foo"]] == ["measured"]
    assert by_model["foo"][0]["passed"] == 2
    (crash,) = doc["errors"]
    assert (crash["model"], crash["property"], crash["family"]) == ("foo-bar", "completeness",
                                                                    "generic")


def test_the_pytest_door_gates(pytester):
    args = ("--kinmodels-model", "dh", "--kinmodels-family", "special", "-k",
            "proportionality")
    result, doc = run_suite(pytester, *args, "--kinmodels-fail-under", "0.99")
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    # the gate fails the cell short of a full score, with the requirement it misses
    result.assert_outcomes(passed=1, failed=1, deselected=4)
    result.stdout.fnmatch_lines(["*AssertionError: below requirement: dh: overall score*< 0.99;"
                                 " dh: proportionality holds on 0 of 2 special geometries*",
                                 "*kinmodels: below requirement: dh: overall score*< 0.99*"])
    assert doc["gate_failures"]
    result, _ = run_suite(pytester, *args, "--kinmodels-fail-under", "0")
    assert result.ret == pytest.ExitCode.OK
    result, _ = run_suite(pytester, *args, "--kinmodels-fail-under", "nan")
    assert result.ret == pytest.ExitCode.USAGE_ERROR


def test_a_file_given_as_a_model_points_to_the_plugin_option(pytester):
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "--kinmodels-model",
                                "my_model.py", "-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*--kinmodels-model my_model.py*--kinmodels-plugin my_model.py*"])
