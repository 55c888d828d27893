"""One command-line grammar: every option of every command of ``kinmodels`` maps to one
concept, and each concept has one spelling across commands (docs/cli.md is the table).

A former spelling is a hidden alias that warns on standard error naming the new one.
"""

from __future__ import annotations

from pathlib import Path

import click
import pytest

from kinmodels.cli.main import COMMANDS, command, main

#: concept -> its one spelling (short forms after the long one). A new option enters here and
#: in docs/cli.md, or reuses a concept's spelling.
CONCEPTS = {
    "catalogue robot": ("--robot",), "chain file": ("--chain",), "URDF input": ("--urdf",),
    "URDF tip frame": ("--tip",), "URDF base frame": ("--base",),
    "parameter table": ("--params",), "joint structure": ("--structure",),
    "readings": ("--measurements",), "held-out readings": ("--validate",),
    "cross-validation folds": ("--kfold",), "position noise": ("--position-noise",),
    "orientation noise": ("--orientation-noise",), "instrument frame": ("--frame",),
    "marker": ("--marker",), "hold an unknown": ("--fix",), "choose an unknown": ("--free",),
    "prior": ("--prior",), "solver loss": ("--loss",), "lower pairs": ("--lower-pair",),
    "fit level": ("--level",), "choose the level": ("--select",),
    "outlier threshold": ("--exclude-outliers",), "skip a check": ("--accept",),
    "gate on noise ratio": ("--fail-above",), "gate on position error": ("--max-error",),
    "output file": ("--output", "-o"), "JSON output": ("--json",),
    "URDF output": ("--urdf-out",), "report": ("--report",), "payload": ("--payload",),
    "solver evaluations": ("--max-nfev",), "configuration count": ("--count", "-k"),
    "configuration file": ("--configurations",), "held-out count": ("--test-count",),
    "reading kind": ("--kind",), "planes touched": ("--planes",),
    "coordinates measured": ("--measure",), "length error": ("--length-error",),
    "angle error": ("--angle-error",), "model": ("--model",), "seed": ("--seed",),
    "held-out payload": ("--test-payload",), "joint compliance": ("--compliance",),
    "backlash": ("--backlash",), "temperature": ("--temperature",),
    "thermal expansion": ("--expansion",), "candidates": ("--candidates",),
    "observability index": ("--index",), "joint readings": ("--q",),
    "strict": ("--strict",), "long listing": ("--long",), "every model": ("--all",),
    "family": ("--family",), "property": ("--property",), "samples": ("--samples",),
    "workers": ("--workers",), "scheduler": ("--scheduler",),
    "check time limit": ("--check-timeout",), "JUnit output": ("--junitxml",),
    "Markdown output": ("--markdown",), "plot": ("--plot",),
    "counterexample folder": ("--save-counterexamples",),
    "gate on score": ("--fail-under",), "required score": ("--require",),
    "source model": ("--from",), "target": ("--to",), "table format": ("--format",),
    "help": ("--help", "-h"), "world link": ("--world-link",),
}
#: Former spellings, hidden for one release: old -> new.
DEPRECATED = {"--sigma-position": "--position-noise", "--sigma-orientation":
              "--orientation-noise", "--rotation-noise": "--orientation-noise",
              "--measurement": "--kind", "--max-evaluations": "--max-nfev",
              "--from-urdf": "--urdf"}
#: The global options of the group (cli/main.py).
GLOBAL = {"--plugin", "--quiet", "-q", "--verbose", "-v", "--version", "-V", "--help", "-h"}
SPELLING = {s: concept for concept, spellings in CONCEPTS.items() for s in spellings}


def _options():
    root = click.Context(main, **main.context_settings)
    for name in sorted(COMMANDS):
        for p in command(name).get_params(click.Context(command(name), parent=root)):
            if isinstance(p, click.Option):
                yield name, p


def _violations() -> set[tuple[str, str]]:
    out = set()
    for name, p in _options():
        for spelling in p.opts + p.secondary_opts:
            if spelling in DEPRECATED:
                if not p.hidden:
                    out.add((name, spelling))
            elif spelling not in SPELLING:
                out.add((name, spelling))
    return out


def test_every_option_is_one_concept_with_one_spelling():
    bad = _violations()
    assert not bad, f"options outside the grammar (add them to CONCEPTS and docs/cli.md, or " \
                    f"use the concept's spelling): {sorted(bad)}"


def test_no_concept_is_spelled_two_ways_across_commands():
    spelled: dict[str, set[str]] = {}
    for _, p in _options():
        if p.hidden or "--help" in p.opts:  # click's own, its short form cached per command
            continue
        concept = {SPELLING.get(s) for s in p.opts} - {None}
        assert len(concept) <= 1, f"{p.opts} spell two concepts"
        for c in concept:
            spelled.setdefault(c, set()).add(tuple(sorted(p.opts)))
    twice = {c: s for c, s in spelled.items() if len(s) > 1}
    assert not twice or set(twice) <= {"configuration count", "output file"}, twice
    for c in twice:  # a short form may be left out, never replaced by another long one
        longs = {o for opts in twice[c] for o in opts if o.startswith("--")}
        assert len(longs) == 1, (c, twice[c])


def test_deprecated_spellings_are_hidden_aliases():
    for name, p in _options():
        for spelling in p.opts:
            if spelling in DEPRECATED:
                assert p.hidden, (name, spelling)


def test_the_global_options():
    context = click.Context(main, **main.context_settings)
    opts = {s for p in main.get_params(context) for s in p.opts + p.secondary_opts}
    assert opts == GLOBAL


def test_docs_table_names_every_spelling():
    text = (Path(__file__).parents[2] / "docs" / "cli.md").read_text(encoding="utf-8")
    missing = [s for spellings in CONCEPTS.values() for s in spellings
               if f"`{s}" not in text]
    missing += [old for old in DEPRECATED if f"`{old}" not in text]
    assert not missing, f"docs/cli.md does not name {missing}"


def test_json_takes_a_dash_and_stands_alone_everywhere():
    for name, p in _options():
        if "--json" in p.opts:
            assert p.flag_value == "-" and p.type.allow_dash, name


@pytest.mark.parametrize("args, old, new", [
    (["compare", "dh", "--sigma-position", "0.05mm"], "--sigma-position", "--position-noise"),
    (["plan", "dh", "--rotation-noise", "1mrad"], "--rotation-noise", "--orientation-noise"),
    (["plan", "dh", "--measurement", "position"], "--measurement", "--kind point"),
])
def test_a_former_spelling_warns_naming_the_new_one(args, old, new):
    from click.testing import CliRunner

    cmd = command(args[0])
    rest = ["-k", "3", "-o", "x.csv"] if args[0] == "plan" else ["--measurements", "m.csv"]
    with CliRunner().isolation() as (_, _out, err):
        ctx = cmd.make_context(args[0], args[1:] + rest, parent=click.Context(main, obj={}))
        text = err.getvalue().decode()
    assert f"{old} is deprecated" in text and f"use {new}" in text
    concept = {"--position-noise": "position_noise", "--orientation-noise": "orientation_noise",
               "--kind point": "kind"}[new]
    assert ctx.params[concept] == {"position_noise": 5e-5, "orientation_noise": 1e-3,
                                   "kind": "point"}[concept]
