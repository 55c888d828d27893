"""JUnit XML of a conformance run, from its cell records: one testcase per cell.

A testcase fails exactly where the gate (``--fail-under``, ``--require``) fails its cell, so a
CI reading the XML and one reading the exit code see the same verdict; without a gate none
fails. A harness error is an ``<error>`` (the run exits 2). Each testcase carries the cell's
score and counterexample as properties and in its ``system-out``; the testsuite carries the
run's provenance (command, inputs with their SHA-256, robots, models, version, date) as
properties.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from kinmodels.io.chain_io import write_atomic

from .report import replay_text, strict_dumps
from .scoring import ModelScore

SUITE_NAME = "kinmodels.conformance"


#: Characters XML 1.0 cannot carry, even escaped (a plugin's message may hold any).
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def _text(value) -> str:
    return "" if value is None else _NOT_XML.sub("?", str(value))


def _cell_output(cell) -> str:
    lines = [f"{cell.model} {cell.property} on {cell.family}: {cell.status}"]
    if cell.applicable and cell.status == "measured":
        lines.append(f"passed {cell.passed} of {cell.total} geometries")
    if cell.note:
        lines.append(f"n/a: {cell.note}")
    if cell.error:
        lines.append(cell.error)
    if cell.counterexample:
        lines.append(cell.counterexample)
    if cell.geometry:
        lines.append(f"replay: {replay_text(cell.geometry)}")
        lines.append("chain: " + strict_dumps(cell.geometry["chain"]))
    return "\n".join(lines) + "\n"


def junit_document(scores: dict[str, ModelScore], gate: dict, seconds: dict | None = None,
                   provenance=None) -> ET.ElementTree:
    """The XML tree; ``gate`` maps a cell key to why the gate fails it (see
    :func:`~kinmodels.conformance.scoring.failed_cells`), ``seconds`` a key to its run time,
    ``provenance`` (a :class:`~kinmodels.io.provenance.Provenance`) the suite's properties."""
    seconds = seconds or {}
    suites = ET.Element("testsuites")
    suite = ET.SubElement(suites, "testsuite", name=SUITE_NAME)
    if provenance is not None:
        props = ET.SubElement(suite, "properties")
        for name, value in provenance.properties():
            ET.SubElement(props, "property", name=name, value=_text(value))
    counts = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    total_time = 0.0
    keyed = {c.key for s in scores.values() for c in s.cells}
    for s in scores.values():
        for cell in s.cells:
            counts["tests"] += 1
            t = seconds.get(cell.key, 0.0)
            total_time += t
            case = ET.SubElement(suite, "testcase", classname=f"{SUITE_NAME}.{cell.model}",
                                 name=f"{cell.property}[{cell.family}]", time=f"{t:.3f}")
            props = ET.SubElement(case, "properties")
            for name, value in (("model", cell.model), ("property", cell.property),
                                ("family", cell.family), ("status", cell.status),
                                ("passed", cell.passed), ("total", cell.total),
                                ("score", cell.fraction), ("counterexample", cell.counterexample),
                                ("replay", replay_text(cell.geometry))):
                ET.SubElement(props, "property", name=name, value=_text(value))
            if cell.status in ("harness-error", "partner-failed"):  # no verdict: an error
                counts["errors"] += 1
                ET.SubElement(case, "error", message=_text(cell.error),
                              type="HarnessError" if cell.status == "harness-error"
                              else "PartnerFailed")
            elif cell.key in gate:
                counts["failures"] += 1
                reason = "; ".join(gate[cell.key])
                detail = cell.error or cell.counterexample or ""
                ET.SubElement(case, "failure", message=_text(reason),
                              type="BelowRequirement").text = _text(detail)
            elif not cell.applicable:
                counts["skipped"] += 1
                ET.SubElement(case, "skipped", message=_text(cell.note))
            ET.SubElement(case, "system-out").text = _text(_cell_output(cell))
    for key, reasons in gate.items():  # a gated model without cells
        if key not in keyed:
            counts["tests"] += 1
            counts["failures"] += 1
            case = ET.SubElement(suite, "testcase", classname=f"{SUITE_NAME}.{key[0]}",
                                 name=f"{key[1]}[{key[2]}]", time="0")
            ET.SubElement(case, "failure", message="; ".join(reasons), type="BelowRequirement")
    for k, v in counts.items():
        suite.set(k, str(v))
    suite.set("time", f"{total_time:.3f}")
    return ET.ElementTree(suites)


def write_junit(path, scores: dict[str, ModelScore], gate: dict, seconds: dict | None = None,
                provenance=None) -> None:
    tree = junit_document(scores, gate, seconds, provenance)
    ET.indent(tree)
    write_atomic(path, ET.tostring(tree.getroot(), encoding="unicode", xml_declaration=True)
                 + "\n")
