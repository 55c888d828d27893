"""Cells measured in worker processes: a plugin's crash, exit or hang is charged to its own
cell, exactly, and never reaches the process that decides the gate; a bug of the harness is a
harness error, not the plugin's."""

import json
import textwrap

import pytest
from kinmodels.conformance import cells, pool
from kinmodels.conformance.conform import ConformRequest, conform, workers_for

#: A check limit short enough for a fast test and long enough for a POE check of a generic
#: chain: some 20 ms, its whole cell (fork included) under 0.1 s; 0.5 s is eight times such a
#: check made 3x slower on a loaded machine.
SHORT_TIMEOUT = 0.5

PLUGIN = textwrap.dedent('''
    import ctypes, os, signal, sys, time
    from kinmodels import hookimpl
    from kinmodels.plugins.poe import POE

    class Foo(POE):
        name = "foo"

    class FooBar(POE):  # named so that its crashes would have matched "foo" by test id
        name = "foo-bar"
        def _forward(self, params, q, structure):
            ctypes.CDLL(None)._exit(3)  # the C library's: past any guard in Python

    class OsExits(POE):
        name = "os-exits"
        def _forward(self, params, q, structure):
            os._exit(3)

    class Exits(POE):
        name = "exits"
        def _forward(self, params, q, structure):
            sys.exit(0)

    class Interrupts(POE):
        name = "interrupts"
        def _forward(self, params, q, structure):
            raise KeyboardInterrupt

    class Hangs(POE):
        name = "hangs"
        def _forward(self, params, q, structure):
            time.sleep(3600)

    class HangsDeaf(POE):  # blocks the alarm: only killing its worker stops it
        name = "hangs-deaf"
        def _forward(self, params, q, structure):
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
            time.sleep(3600)

    @hookimpl
    def register_models(register):
        for cls in (Foo, FooBar, OsExits, Exits, Interrupts, Hangs, HangsDeaf):
            register(cls())
''')


@pytest.fixture
def plugin(tmp_path):
    path = tmp_path / "crashing_models.py"
    path.write_text(PLUGIN)
    return str(path)


def _run(plugin, tmp_path, *models, **settings):
    request = ConformRequest(targets=list(models), plugins=[plugin], samples=2,
                             families=["generic"], properties=["completeness"],
                             json_path=str(tmp_path / "r.json"), **settings)
    from rich.console import Console

    with open(tmp_path / "out.txt", "w") as out:
        code = conform(request, Console(file=out, width=200))
    doc = json.loads((tmp_path / "r.json").read_text())
    return code, {m["model"]: m for m in doc["models"]}


#: The models whose checks crash, exit or interrupt, and one that passes: each fault is
#: charged to its own cell while the others are measured beside it in the same pool.
CRASHING = ("foo", "foo-bar", "exits", "os-exits", "interrupts")


@pytest.fixture(scope="module")
def crashed_run(tmp_path_factory):
    """One gated run (``--fail-under 0.5``) of :data:`CRASHING`: its exit code and models."""
    folder = tmp_path_factory.mktemp("crashed_run")
    path = folder / "crashing_models.py"
    path.write_text(PLUGIN)
    return _run(str(path), folder, *CRASHING, fail_under=0.5)


def test_crashes_are_charged_to_their_own_model_exactly(crashed_run):
    code, models = crashed_run
    assert code == 1  # the gate process survived the crash, and the gate holds
    (foo,), (foo_bar,) = models["foo"]["cells"], models["foo-bar"]["cells"]
    assert foo["status"] == "measured" and foo["passed"] == foo["total"] == 2
    assert models["foo"]["errors"] == [] and models["foo"]["overall"] == 1.0
    assert foo_bar["status"] == "crashed" and "exited with code 3" in foo_bar["error"]
    assert models["foo-bar"]["overall"] == 0.0
    assert models["foo-bar"]["errors"] == [{"model": "foo-bar", "property": "completeness",
                                            "family": "generic", "status": "crashed",
                                            "error": foo_bar["error"]}]


@pytest.mark.parametrize("model,text", [("exits", "SystemExit"), ("os-exits", "os._exit(3)"),
                                        ("interrupts", "KeyboardInterrupt")])
def test_exit_and_interrupt_in_a_check_fail_the_model_not_the_gate(crashed_run, model, text):
    code, models = crashed_run
    assert code == 1  # the gate's verdict (an interrupt that escaped would make it 130)
    (cell,) = models[model]["cells"]
    assert cell["passed"] == 0 and models[model]["overall"] == 0.0
    assert text in json.dumps(cell)
    assert [e["model"] for e in models[model]["errors"]] in ([], [model])  # its own, if any


def test_a_hung_check_times_out_charged_to_the_model(plugin, tmp_path):
    code, models = _run(plugin, tmp_path, "hangs", "foo", check_timeout=SHORT_TIMEOUT,
                        fail_under=0.5)
    assert code == 1
    (cell,) = models["hangs"]["cells"]
    assert cell["status"] == "crashed" and cell["error"].startswith("timed out")
    assert models["foo"]["overall"] == 1.0


def test_a_check_deaf_to_the_alarm_is_killed(plugin, tmp_path, monkeypatch):
    monkeypatch.setattr(pool, "KILL_GRACE", 0.1)  # its alarm is blocked: nothing to unwind
    code, models = _run(plugin, tmp_path, "hangs-deaf", check_timeout=SHORT_TIMEOUT)
    assert code == 0  # no gate: a verdict of 0, not an error
    (cell,) = models["hangs-deaf"]["cells"]
    assert cell["status"] == "crashed" and "worker was killed" in cell["error"]


def test_a_bug_of_the_harness_is_a_harness_error_not_the_plugins(plugin, tmp_path,
                                                                  monkeypatch):
    def broken(model, case, rng):
        raise TypeError("harness bug")

    monkeypatch.setattr(cells, "check_completeness", broken)  # inherited by the workers
    code, models = _run(plugin, tmp_path, "foo", fail_under=0.0)
    assert code == 2  # no verdict: neither 0 nor the gate's 1
    (cell,) = models["foo"]["cells"]
    assert cell["status"] == "harness-error" and "harness bug" in cell["error"]
    assert "not a verdict on the model" in cell["error"]
    assert models["foo"]["properties"]["completeness"] is None  # not charged to the model


def test_a_model_error_outside_the_checks_is_charged_to_the_model(registry):
    options = cells.Options(samples=2, families=("generic",))

    class Broken(type(registry.model("poe").convention)):
        name = "broken-applicability"

        def inapplicable_properties(self):
            raise RuntimeError("no idea")

    cell = cells.measure_cell(Broken(), "completeness", "generic", options, registry)
    assert cell.status == "crashed" and "inapplicable_properties: raised RuntimeError" in cell.error


def test_workers_are_bounded_by_the_machine():
    cores = pool.available_cores()
    assert workers_for(1000, 500) == cores
    assert workers_for(None, 500) == cores
    assert workers_for(None, 1) == 1  # never more workers than cells


def test_cells_start_longest_first(registry):
    options = cells.Options(others=cells.equivalence_partners(registry.models))
    tasks = pool.plan_cells(registry, ["poe", "mdh+poly2"], options)
    costs = [t.cost for t in tasks]
    assert costs == sorted(costs, reverse=True)
    assert (tasks[0].model, tasks[0].property, tasks[0].family) == ("mdh+poly2",
                                                                     "proportionality",
                                                                     "catalogue")
    # what does not apply is answered at once: last
    assert {(t.model, t.property) for t in tasks if t.cost == 0} == {
        ("mdh+poly2", "completeness"), ("mdh+poly2", "equivalence")}
    assert len(tasks) == 2 * 3 * len(options.families)


@pytest.mark.parametrize("signame,code", [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_signal_ends_a_run_with_its_code_and_leaves_no_shared_folder(tmp_path, signame, code):
    """SIGTERM's default action ended the process at once: its kinmodels-partners-* folder
    (3.6 MB for --all) stayed in the temporary directory. SIGINT is a terminal's Ctrl-C, sent
    to the whole process group, workers included (they ignore it: it is the parent's to
    handle, 130). A real process: a signal cannot be sent to a test run in process."""
    import os
    import signal
    import subprocess
    import sys
    import time

    env = dict(os.environ, TMPDIR=str(tmp_path))
    proc = subprocess.Popen([sys.executable, "-m", "kinmodels", "conform", "dh", "mdh", "poe",
                             "--samples", "20", "--workers", "1"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("kinmodels-partners-*")) and time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    assert list(tmp_path.glob("kinmodels-partners-*")), "the run never started its pool"
    os.killpg(proc.pid, getattr(signal, signame))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "interrupted; no report written" in err
    assert not list(tmp_path.glob("kinmodels-partners-*"))
