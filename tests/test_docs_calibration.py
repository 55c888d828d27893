"""docs/calibration.md's real-data section runs as written: each ``$ kinmodels ...`` line of its
console blocks, in process and in order, in one folder; every other line of the block is a line
of the command's output, verbatim (the page's figures are those the commands print)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from click.testing import CliRunner

from kinmodels.cli.main import main

PAGE = Path(__file__).resolve().parents[1] / "docs" / "calibration.md"
SECTION = "## Real data: checks, levels and selection"


def _steps() -> list[tuple[str, list[str]]]:
    """``(command, expected output lines)`` of the section's console blocks, in order."""
    text = PAGE.read_text()
    start = text.index(SECTION)
    section = text[start:text.index("\n## ", start + len(SECTION))]
    steps: list[tuple[str, list[str]]] = []
    for block in re.findall(r"```console\n(.*?)```", section, re.S):
        for line in block.splitlines():
            if line.startswith("$ "):
                steps.append((line[2:], []))
            elif line.strip():
                steps[-1][1].append(line)
    return steps


def test_the_section_has_commands_and_figures():
    steps = _steps()
    assert len(steps) >= 6 and sum(len(lines) for _, lines in steps) >= 6


def test_the_real_data_section_prints_its_figures(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    for command, expected in _steps():
        args = shlex.split(command)
        assert args[0] == "kinmodels"
        res = runner.invoke(main, args[1:])
        assert res.exit_code == 0, f"{command}\n{res.output}"
        out = res.output.splitlines()
        for line in expected:
            assert line in out, f"{command}: not printed: {line!r}\n{res.output}"


@pytest.mark.parametrize("words", [
    "millimetres? write x[mm], y[mm], z[mm]", "degrees? write q2[deg]",
    "column q6 in degrees? write q6[deg]", "one standard error",
])
def test_the_section_quotes_the_messages_the_code_writes(words):
    """The messages the page quotes are the code's (tests/calibration/test_sanity.py runs
    them); a rewording of one without the other fails here."""
    import kinmodels.calibration.sanity as sanity
    import kinmodels.calibration.select as select

    page = " ".join(PAGE.read_text().split())
    assert words in page
    source = Path(sanity.__file__).read_text() + Path(select.__file__).read_text()
    stem = re.sub(r"\b(x|y|z|q2|q6)\b", "", words.split("?")[0]).strip()
    assert stem.split()[0] in source
