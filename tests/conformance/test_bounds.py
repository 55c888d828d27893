"""``conform``'s sizes and limits: each bounded, with a message that names the option and why,
before anything runs (never "a bug in kinmodels"); and a limit or a crash that strikes in a
partner model's code (equivalence runs the partners' code too) names that partner."""

from __future__ import annotations

import json
import signal
import textwrap

import pytest

from kinmodels.conformance.cells import MAX_CHECK_TIMEOUT, Options, _alarm
from kinmodels.conformance.conform import (
    MAX_SAMPLES,
    ConformRequest,
    check_samples,
    conform,
    check_timeout,
    validate,
)
from kinmodels.errors import UsageError


@pytest.mark.parametrize("seconds", ["1e12", "86401", "1e10"])
def test_a_check_timeout_beyond_a_day_is_refused_naming_the_option(cli, seconds):
    out = cli("conform", "dh", "--check-timeout", seconds, "--samples", 1, "--family",
              "generic", "--property", "completeness")
    assert out.exit_code == 2
    assert "--check-timeout" in out.stderr and "more than a day" in out.stderr
    assert "a bug in kinmodels" not in out.output + out.stderr


def test_a_day_is_a_limit_setitimer_takes():
    assert check_timeout(MAX_CHECK_TIMEOUT) == MAX_CHECK_TIMEOUT
    previous = signal.signal(signal.SIGALRM, lambda signum, frame: None)
    try:
        signal.setitimer(signal.ITIMER_REAL, MAX_CHECK_TIMEOUT)  # no OverflowError
        assert signal.getitimer(signal.ITIMER_REAL)[0] > MAX_CHECK_TIMEOUT - 60
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def test_a_longer_limit_from_python_is_not_armed_rather_than_overflowing():
    # the library's own callers may build Options by hand: the alarm then stays off (the
    # pool's kill bounds the check) instead of setitimer's OverflowError
    with _alarm(1e12) as armed:
        assert armed is False
    assert Options(check_timeout=1e12).check_timeout == 1e12


@pytest.mark.parametrize("samples", [10 ** 9, MAX_SAMPLES + 1])
def test_samples_beyond_the_bound_are_refused_with_the_reason(cli, samples):
    out = cli("conform", "dh", "--samples", samples, "--family", "generic")
    assert out.exit_code == 2
    assert f"--samples {samples}: at most {MAX_SAMPLES}" in out.stderr
    assert "would run for days" in out.stderr


def test_the_library_bounds_samples_too():
    assert check_samples(MAX_SAMPLES) == MAX_SAMPLES
    with pytest.raises(UsageError, match="at least 1"):
        check_samples(0)
    with pytest.raises(UsageError, match="at most"):
        validate(ConformRequest(targets=["dh"], samples=10 ** 9))


# ----------------------------------------------------------------- partners' code, named
#: The limit must strike in the partner's code, not in dh's own before it: a check of dh
#: reaches the partner's from_screw some 15 ms after its alarm is armed (measured on this
#: two-core machine), so 0.5 s leaves a factor of ten on a loaded machine (3x slower).
PARTNER_TIMEOUT = 0.5

PARTNER_PLUGIN = textwrap.dedent('''
    import ctypes, signal, time
    from kinmodels import hookimpl
    from kinmodels.plugins.poe import POE

    class Partner(POE):
        name = "foo-bar"
        def _from_screw(self, chain, structure):
            {body}

    @hookimpl
    def register_models(register):
        register(Partner())
''')
# the C library's _exit: past any guard in Python (the boundary turns os._exit into an error)
BODIES = {"hangs": "time.sleep(3600)", "exits": "ctypes.CDLL(None)._exit(3)",
          "deaf": "signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM}); time.sleep(3600)"}


def _judge_dh(tmp_path, body, **settings):
    from rich.console import Console

    plugin = tmp_path / "partner.py"
    plugin.write_text(PARTNER_PLUGIN.format(body=BODIES[body]))
    request = ConformRequest(targets=["dh"], plugins=[str(plugin)], samples=1,
                             families=["generic"], properties=["equivalence"],
                             check_timeout=PARTNER_TIMEOUT, json_path=str(tmp_path / "r.json"),
                             **settings)
    with open(tmp_path / "out.txt", "w") as out:
        code = conform(request, Console(file=out, width=200))
    (model,) = json.loads((tmp_path / "r.json").read_text())["models"]
    (cell,) = model["cells"]
    # the partner's fault is no verdict on dh: not scored, and the run cannot pass a gate
    assert cell["status"] == "partner-failed" and cell["fraction"] is None
    assert model["overall"] is None and code == 2
    assert "not measured: a partner model's code crashed or hung" in \
        (tmp_path / "out.txt").read_text()
    return cell


def test_a_partner_that_hangs_is_named_by_the_time_limit(tmp_path):
    cell = _judge_dh(tmp_path, "hangs")
    assert "partner model 'foo-bar''s code, in a check of dh, ran longer than 0.5 s" \
        in cell["error"]


def test_a_partner_deaf_to_the_alarm_is_named_when_its_worker_is_killed(tmp_path,
                                                                        monkeypatch):
    from kinmodels.conformance import pool

    monkeypatch.setattr(pool, "KILL_GRACE", 0.1)  # its alarm is blocked: nothing to unwind
    cell = _judge_dh(tmp_path, "deaf")
    assert "partner model 'foo-bar''s code, in a check of dh, ran longer" in cell["error"]
    assert "worker was killed" in cell["error"]


def test_a_partner_that_exits_is_named_by_the_crash(tmp_path):
    cell = _judge_dh(tmp_path, "exits")
    assert "crashed in partner model 'foo-bar''s code" in cell["error"]
    assert "exited with code 3" in cell["error"]


def test_whose_code_runs_is_the_model_s_outside_a_partner():
    from kinmodels.conformance import partner_memo
    from kinmodels.conformance.cells import running_code

    assert partner_memo.running is None
    with partner_memo.partner_running("foo-bar"):
        assert partner_memo.running == "foo-bar"
    assert partner_memo.running is None
    assert running_code("dh", None) == "a check of dh"
    assert running_code("dh", "dh") == "a check of dh"


def test_the_pytest_door_bounds_its_samples_as_the_cli_does(pytester):
    result = pytester.runpytest("--pyargs", "kinmodels.conformance", "--kinmodels-model", "dh",
                                "--kinmodels-samples", "1000000000")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*--kinmodels-samples 1000000000: at most 100000*"])
