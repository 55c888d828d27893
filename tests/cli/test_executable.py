"""The executable's start (kinmodels.cli.run): the command's modules imported with the garbage
collector off, the command run with it on."""

from __future__ import annotations

import gc
import sys

import pytest

import kinmodels.cli
import kinmodels.cli.main as cli_main


def test_the_executable_imports_with_the_collector_off_and_runs_the_command_with_it_on(
        monkeypatch, capsys):
    seen = {}
    real = cli_main.command

    def command(name):
        seen["importing"] = gc.isenabled()
        found = real(name)
        seen["running"] = gc.isenabled()
        return found

    monkeypatch.setattr(cli_main, "command", command)
    monkeypatch.setattr(cli_main, "_EXECUTABLE", False)  # run() sets it; restored after
    monkeypatch.setattr(sys, "argv", ["kinmodels", "robots"])
    try:
        with pytest.raises(SystemExit) as done:
            kinmodels.cli.run()
    finally:  # this process is pytest's: as it was
        gc.enable()
        gc.unfreeze()
    assert done.value.code == 0 and "puma560" in capsys.readouterr().out
    assert seen == {"importing": False, "running": True}
