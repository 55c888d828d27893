"""Reports of a conformance run: terminal tables, JSON (schema-versioned), Markdown.

Every file is written atomically (a temporary file and a rename): an interrupted run never
leaves a half-written report, and never destroys the previous one.

The JSON is strict (no ``Infinity`` or ``NaN`` tokens): a non-finite number is written as
``null`` with a sibling ``"<key>_text"`` holding ``"inf"``, ``"-inf"`` or ``"nan"``; inside a
list, as that string.
"""

from __future__ import annotations

import sys

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from kinmodels.io.chain_io import write_atomic
from kinmodels.strict_json import strict_dumps

from .results import PROPERTIES
from .scoring import ModelScore

REPORT_SCHEMA = "kinmodels.conformance.report"
REPORT_VERSION = 1


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:.0f}%"


def report_document(scores: dict[str, ModelScore], meta: dict) -> dict:
    """The JSON document: ``provenance`` (a
    :meth:`kinmodels.io.provenance.Provenance.to_dict`, from ``meta["provenance"]``), the
    ``run``'s settings and verdicts, and the ``models``' scores and cells."""
    run = {k: v for k, v in meta.items() if k != "provenance"}
    return {"schema": REPORT_SCHEMA, "schema_version": REPORT_VERSION,
            "provenance": meta.get("provenance"), "run": run,
            "models": [s.to_dict() for s in scores.values()]}


def write_json(path, scores, meta) -> None:
    """The report as JSON, to ``path`` (atomically) or, for ``"-"``, to standard output."""
    text = strict_dumps(report_document(scores, meta), indent=2) + "\n"
    if str(path) == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
    else:
        write_atomic(path, text)


def model_table(score: ModelScore) -> Table:
    """One model: a row per family, a column per property (fraction passing, worst figure)."""
    table = Table(title=f"{score.model} ({score.category}): overall {_pct(score.overall)}",
                  title_justify="left")
    table.add_column("family")
    for prop in PROPERTIES:
        table.add_column(f"{prop} {_pct(score.properties.get(prop))}")
    families = list(dict.fromkeys(c.family for c in score.cells))
    for fam in families:
        row = [fam]
        for prop in PROPERTIES:
            cell = next((c for c in score.cells if c.family == fam and c.property == prop), None)
            if cell is None:
                row.append("-")
            elif cell.status == "crashed":
                row.append("[red]crashed[/red]")
            elif cell.status == "harness-error":
                row.append("[magenta]harness error[/magenta]")
            elif cell.status == "partner-failed":
                row.append("[yellow]partner failed[/yellow]")
            elif not cell.applicable:
                row.append("n/a")
            else:
                colour = "green" if cell.passed == cell.total else "red"
                row.append(f"[{colour}]{cell.passed}/{cell.total}[/{colour}]")
        table.add_row(*row)
    return table


def print_model(console: Console, score: ModelScore) -> None:
    console.print(model_table(score))
    ranked = [c for c in score.cells if c.property == "completeness" and c.extra.get("rank")]
    ranked.sort(key=lambda c: c.family != "catalogue")  # a real robot first, if measured
    if ranked:
        c = ranked[0]
        console.print(f"  rank ({c.family}, first geometry): "
                      f"{escape(c.extra['rank']['summary'])}")
    methods: dict = {}
    for c in score.cells:
        for method, count in c.extra.get("jacobian_methods", {}).items():
            methods[method] = methods.get(method, 0) + count
    if methods:
        used = ", ".join(f"{m} in {n} check(s)" for m, n in sorted(methods.items()))
        reason = next((c.extra["jacobian_fallback_reason"] for c in score.cells
                       if c.extra.get("jacobian_fallback_reason")), None)
        console.print(f"  Jacobian: {escape(used)}"
                      + (f" (central differences: {escape(reason)})" if reason else ""))
    notes = dict.fromkeys(c.note for c in score.cells if c.note)
    for note in notes:
        console.print(f"  n/a: {escape(note)}")
    found = sorted((c for c in score.cells if c.extra.get("dependence")),
                   key=lambda c: c.family != "catalogue")  # a real robot first, if measured
    if found:
        dep = found[0].extra["dependence"]
        console.print(f"  dependence ({found[0].family}, first geometry: "
                      f"{escape(found[0].worst['case'] if found[0].worst else '')}): "
                      f"{escape(str(dep.get('summary', dep)))}")
        fix = dep.get("recommended", {}).get("fix")
        if fix:
            console.print(f"    to fix: {escape(_grouped(fix))}")
    for c in score.cells:
        if c.counterexample:
            console.print(f"  [bold]{c.property}, {c.family}[/bold]: {escape(c.counterexample)}")
            replay = replay_text(c.geometry)
            if replay:
                console.print(f"    replay: {escape(replay)}")
    for e in score.errors:
        colour = {"crashed": "red", "partner-failed": "yellow"}.get(e["status"], "magenta")
        console.print(f"  [{colour}]{e['property']}, {e['family']}: {e['status']}: "
                      f"{escape(e['error'])}[/{colour}]")


def replay_text(geometry: dict | None) -> str | None:
    """A counterexample's replay command, or how to get the chain file it needs."""
    geometry = geometry or {}
    return geometry.get("replay") or geometry.get("replay_hint")


def provenance_lines(provenance) -> list[str]:
    """A :class:`~kinmodels.io.provenance.Provenance` in Markdown: the command, version, date,
    models and robots in a sentence, then one line per input file with its SHA-256."""
    lines = [f"Measured by `{provenance.command}` (kinmodels {provenance.version}, "
             f"{provenance.date}; models: {', '.join(provenance.model) or '-'}; robots: "
             f"{', '.join(provenance.robot) or 'the catalogue'})."]
    if provenance.inputs:
        lines += ["", "Inputs:", ""]
        lines += [f"- `{i.path}` ({i.option}, SHA-256 `{i.sha256}`, {i.size} bytes)"
                  for i in provenance.inputs]
    return lines


def _grouped(names: list[str]) -> str:
    """``j1_dz_c0, j1_rz_c0, theta2`` -> ``j1: dz_c0, rz_c0; base: theta2``."""
    groups: dict[str, list[str]] = {}
    for name in names:
        head, sep, rest = name.partition("_")
        if sep and head.startswith("j") and head[1:].isdigit():
            groups.setdefault(head, []).append(rest)
        else:
            groups.setdefault("base", []).append(name)
    return "; ".join(f"{k}: {', '.join(v)}" for k, v in groups.items())


def side_by_side(scores: dict[str, ModelScore]) -> Table:
    table = Table(title="conformance, side by side")
    table.add_column("model")
    for prop in PROPERTIES:
        table.add_column(prop, justify="right")
    table.add_column("overall", justify="right")
    for s in scores.values():
        table.add_row(s.model, *[_pct(s.properties.get(p)) for p in PROPERTIES], _pct(s.overall))
    return table


def markdown_table(scores: dict[str, ModelScore], provenance) -> str:
    """The side-by-side table and the per-family one, after the run's ``provenance`` (a
    :class:`~kinmodels.io.provenance.Provenance`)."""
    families = list(dict.fromkeys(c.family for s in scores.values() for c in s.cells))
    head = ["model"] + list(PROPERTIES) + ["overall"]
    lines = provenance_lines(provenance) + ["", "| " + " | ".join(head) + " |",
                                            "|" + "---|" * len(head)]
    for s in scores.values():
        lines.append("| " + " | ".join([f"`{s.model}`"] + [_pct(s.properties.get(p))
                                                              for p in PROPERTIES]
                                         + [_pct(s.overall)]) + " |")
    lines += ["", "Per family (passing / sampled; C = completeness, E = equivalence, "
              "P = proportionality):", "", "| model | " + " | ".join(families) + " |",
              "|" + "---|" * (len(families) + 1)]
    for s in scores.values():
        row = [f"`{s.model}`"]
        for fam in families:
            parts = []
            for prop in PROPERTIES:
                c = next((c for c in s.cells if c.family == fam and c.property == prop), None)
                parts.append(f"{prop[0].upper()} {_cell_md(c)}")
            row.append(", ".join(parts))
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def _cell_md(c) -> str:
    if c is None or not c.applicable:
        return "n/a"
    if c.status in ("crashed", "harness-error", "partner-failed"):
        return c.status
    return f"{c.passed}/{c.total}"
