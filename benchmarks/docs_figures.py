"""Docs pages whose figures come out of their commands: run a page's commands and compare.

    python benchmarks/docs_figures.py [PAGE ...] [--fast]

A page's ``console`` block holds ``$ COMMAND`` lines, each followed by lines of what that
command prints (a selection, in any order). A block opened as ```` ```console slow ```` is
too slow for the test suite: this script runs it (every block of the pages named, by default
the PAGES below; ``--fast`` only the others, as tests/test_docs_pages.py does). ``kinmodels``
commands run in process, in order, in one temporary folder per page; ``python SCRIPT``
commands (a script of the repository) run in process too, from the repository's root.

A page line agrees with a printed line of the same words (numbers aside, spaces and table
rules collapsed) whose numbers agree: integers exactly, every other number to
ROUNDOFF_UNITS of the last digit the page shows, or to RELATIVE_FLOOR of its value where that
is larger. A figure written ``…`` on the page (a time) is any number. Exit 1 if any line
disagrees.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = ("non-geometric.md", "higher-pairs.md", "observability.md", "canonical-form.md",
         "cli.md")

#: A number as a command prints one, not part of a word (ur10, q1) nor a path; or ``…``.
NUMBER = re.compile(r"…|(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?!\w)(?!\.\d)")
#: Box drawing and table rules that rich draws: not part of a figure.
RULES = re.compile(r"[\u2500-\u257f|]+")
#: Same seed, same digits: a page's figure may differ from the printed one by the round-off
#: of its printed precision, and by a last digit that another platform's floating point flips.
ROUNDOFF_UNITS = 1
#: Fitted values printed to 9 or more digits are determined only to the solver's stopping
#: tolerance (scipy's least_squares stops on a relative step of 1e-8): a platform's other
#: round-off may stop it a few steps elsewhere. 1e-6 of the value is far inside every standard
#: deviation the pages show (the smallest is 1e-3 of its value).
RELATIVE_FLOOR = 1e-6
#: The width rich lays tables out at, so that no cell is cut short ("geometr…").
COLUMNS = "200"


def steps(page: Path, section: str | None = None) -> list[tuple[str, list[str], bool]]:
    """``[(command, [expected line, ...], slow), ...]`` of the ``console`` blocks of
    ``page`` (of the part from the heading ``section`` to the next of its level, if given)."""
    text = page.read_text()
    if section is not None:
        start = text.index(section)
        end = text.find(f"\n{section.split(' ')[0]} ", start + len(section))
        text = text[start:end if end >= 0 else len(text)]
    out: list[tuple[str, list[str], bool]] = []
    for slow, block in re.findall(r"```console( slow)?\n(.*?)```", text, re.S):
        for line in block.splitlines():
            if line.startswith("$ "):
                out.append((line[2:], [], bool(slow)))
            elif line.strip():
                out[-1][1].append(line)
    return out


def skeleton(line: str) -> tuple[str, list[str]]:
    """A line's words with its numbers taken out, and its numbers as printed."""
    flat = " ".join(RULES.sub(" ", line).split())
    return NUMBER.sub("#", flat), NUMBER.findall(flat)


def last_digit(figure: str) -> float:
    """The value of one unit of ``figure``'s last printed digit (0 for an integer)."""
    mantissa, _, exponent = figure.lower().partition("e")
    if "." not in mantissa and not exponent:
        return 0.0
    return 10.0 ** (int(exponent or 0) - len(mantissa.partition(".")[2]))


def close(expected: str, printed: str) -> bool:
    """One figure of a page against the printed one (module docstring)."""
    if expected == "…":
        return True
    if printed == "…":
        return False
    e, p = float(expected), float(printed)
    tol = max(ROUNDOFF_UNITS * last_digit(expected), RELATIVE_FLOOR * abs(e)
              if last_digit(expected) else 0.0)
    return abs(e - p) <= tol * (1 + 1e-9)


def agrees(expected: str, printed: str) -> bool:
    """Same words, and every number close (module docstring)."""
    (words_e, nums_e), (words_p, nums_p) = skeleton(expected), skeleton(printed)
    return (words_e == words_p and len(nums_e) == len(nums_p)
            and all(close(e, p) for e, p in zip(nums_e, nums_p)))


def missing(expected: list[str], output: str) -> list[str]:
    """The page's lines that no line of ``output`` agrees with."""
    printed = output.splitlines()
    return [line for line in expected if not any(agrees(line, p) for p in printed)]


def run(command: str, cwd: Path) -> tuple[int, str]:
    """Runs one page command: ``(exit code, output)`` (module docstring)."""
    args = shlex.split(command)
    env_before = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = COLUMNS
    try:
        if args[0] == "python":
            return _script(args[1:])
        if args[0] != "kinmodels":
            raise SystemExit(f"neither a kinmodels nor a python command: {command}")
        return _in_process(args[1:], cwd)
    finally:
        if env_before is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = env_before


def _script(args: list[str]) -> tuple[int, str]:
    """Runs a script of the repository in process from the root, as ``python SCRIPT ARGS``."""
    import contextlib
    import io
    import runpy
    import traceback

    buf, argv, here, code = io.StringIO(), sys.argv, Path.cwd(), 0
    sys.argv = list(args)
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
            runpy.run_path(str(ROOT / args[0]), run_name="__main__")
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    except Exception:  # noqa: BLE001 - reported as the command's failure, with its traceback
        buf.write(traceback.format_exc())
        code = 1
    finally:
        sys.argv = argv
        os.chdir(here)
    return code, buf.getvalue()


def _in_process(args: list[str], cwd: Path) -> tuple[int, str]:
    from click.testing import CliRunner

    from kinmodels.cli.main import main

    here = Path.cwd()
    os.chdir(cwd)
    try:
        res = CliRunner().invoke(main, args)
    finally:
        os.chdir(here)
    output = res.output
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        import traceback

        output += "".join(traceback.format_exception(res.exception))
    return res.exit_code, output


def run_steps(page_steps, cwd: Path) -> list[str]:
    """Runs the steps in order; one message per failed command or line the page misquotes."""
    problems = []
    for command, expected, _slow in page_steps:
        code, output = run(command, cwd)
        if code != 0:
            problems.append(f"{command}: exit {code}\n{output}")
            continue
        problems += [f"{command}:\n  the page says {line!r}; not printed" for line in
                     missing(expected, output)]
    return problems


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("pages", nargs="*", default=[str(DOCS / p) for p in PAGES])
    parser.add_argument("--fast", action="store_true", help="skip the slow blocks")
    args = parser.parse_args()
    problems = []
    for page in map(Path, args.pages):
        chosen = [s for s in steps(page) if not (args.fast and s[2])]
        print(f"{page}: {len(chosen)} commands", flush=True)
        with tempfile.TemporaryDirectory(prefix="docs-figures-") as tmp:
            problems += run_steps(chosen, Path(tmp))
    print("\n".join(problems) if problems else "every figure shown agrees")
    raise SystemExit(1 if problems else 0)


if __name__ == "__main__":
    main()
