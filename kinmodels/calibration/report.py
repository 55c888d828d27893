"""The calibration report, Markdown or HTML, of a
:class:`~kinmodels.calibration.CalibrationResult`.

Sections: a summary (convergence, time, rank, condition number, residual scale); the levels
fitted to the same readings (frames only, joint offsets, the model: unknowns, fit and held-out
errors, chi-square); the diagnoses; outliers; errors before (the frames-only baseline: the
nominal robot with its instrument frame and markers fitted) and after (RMS and maximum,
training and held-out); the parameter table (nominal, calibrated, change, standard deviation,
status; lengths in mm, angles in deg); the identifiability summary (what is held, at what
value, and the combination identified instead, strongly correlated pairs); figures: error
histograms before and after, error against reading and against each joint, and the
correlation matrix. An HTML report embeds its figures (base64 PNG) and stands alone; a
Markdown report writes them beside it, in ``<stem>_files/``.

The per-reading errors are the result's own (``CalibrationResult.reading_errors``, computed by
the calibration from the same residuals as its statistics); the figure against the joints
needs the readings (``measurements``).
"""

from __future__ import annotations

import base64
import html
import os
from pathlib import Path

import numpy as np

from kinmodels.calibration.diagnosis import change
from kinmodels.calibration.report_figures import (
    against_joints_png,
    against_reading_png,
    correlation_png,
    histogram_png,
    unplottable,
)
from kinmodels.calibration.result import nominal_roundoff, position_mm
from kinmodels.errors import ReportError
from kinmodels.io.chain_io import write_atomic


def _value_text(value: float, unit: str, zero_within: float = 0.0) -> str:
    """``value`` (SI) in the report's unit (mm, deg); within ``zero_within`` (SI) of zero, 0
    (never ``-0``)."""
    if not np.isfinite(value):
        return "-"
    value = 0.0 if abs(value) <= zero_within else value + 0.0  # + 0.0: -0.0 becomes 0.0
    if unit == "m":
        return f"{value * 1e3:.5g}"
    if unit == "rad":
        return f"{np.degrees(value):.5g}"
    return f"{value:.5g}"


_UNIT_SHOWN = {"m": "mm", "rad": "deg", "1": "1"}


def _stats_row(label, before, after, pose: bool):
    def mm(s, key):
        v = None if s is None else getattr(s, key)
        return "-" if v is None or not np.isfinite(v) else f"{v * 1e3:.4g}"

    def deg(s, key):
        v = None if s is None else getattr(s, key)
        return "-" if v is None else f"{np.degrees(v):.4g}"

    row = [label, str(after.count if after else before.count), mm(before, "position_rms"),
           mm(after, "position_rms"), mm(before, "position_max"), mm(after, "position_max")]
    if pose:
        row += [deg(before, "orientation_rms"), deg(after, "orientation_rms")]
    return row


def _level_rows(result) -> list[list[str]]:
    rows = []
    for lv in result.levels:
        scale = "-" if lv.held_out is None or lv.held_out.scale is None else \
            f"{lv.held_out.scale:.3g}"
        rows.append([lv.label, lv.level, str(lv.unknowns), position_mm(lv.train),
                     position_mm(lv.held_out), scale, f"{lv.chi2:.5g} / {lv.dof}"])
    return rows


def _provenance_blocks(provenance) -> list[tuple]:
    from kinmodels.io.provenance import Provenance

    if isinstance(provenance, dict):
        provenance = Provenance.from_dict(provenance)
    return [("h", 2, "Provenance"),
            ("table", ["of this report", "value"], [list(r) for r in provenance.rows()])]


def report_blocks(result, *, model=None, measurements=None, validation=None,
                  gates=None, provenance=None) -> list[tuple]:
    """The report as blocks: ``("h", level, text)``, ``("p", text)``, ``("list", items)``,
    ``("table", header, rows)``, ``("figure", name, png_bytes, caption)``. ``measurements``
    (the training readings, with any ``test`` rows) adds the figure against the joints;
    ``gates`` (the gates asked for: ``{"fail_above": ..., "max_error": ..., "failed":
    [message, ...], "not_written": [path, ...]}``) adds their verdict first; ``model`` and
    ``validation`` are accepted for callers of earlier versions, unused; ``provenance`` (a
    :class:`~kinmodels.io.provenance.Provenance` or its ``to_dict()``) adds where the report
    came from, second."""
    pose = result.validation_after is not None and \
        result.validation_after.orientation_rms is not None or \
        result.train_after.orientation_rms is not None
    blocks: list[tuple] = [("h", 1, f"Calibration of {result.model_name} ({result.structure})")]
    if provenance is not None:
        blocks += _provenance_blocks(provenance)
    gates = gates or {}
    asked = {k: v for k, v in gates.items() if k in ("fail_above", "max_error")
             and v is not None}
    if asked:
        limits = ", ".join(f"--max-error {v * 1e3:g} mm" if k == "max_error" else
                           f"--fail-above {v:g}" for k, v in asked.items())
        failed = list(gates.get("failed") or [])
        skipped = list(gates.get("not_written") or [])
        blocks += [("h", 2, "Gates: FAILED" if failed else "Gates: passed"),
                   ("list", failed + ([f"not written: {', '.join(skipped)}"] if skipped
                                      else []))
                   if failed else ("p", f"Every gate asked for ({limits}) is met.")]
    state = "converged" if result.converged else "did NOT converge"
    blocks.append(("p", f"{result.kind} measurements; trust-region least squares "
                        f"({result.loss} loss) {state} after {result.nfev} evaluations "
                        f"({result.message}); "
                        f"Jacobian: {result.jacobian_method}; identification time "
                        f"{result.identification_time:.3g} s."))
    blocks.append(("p", f"{len(result.identified)} unknowns identified (rank {result.rank}); "
                        f"condition number {result.condition_number:.4g}; residual scale "
                        f"{result.residual_scale:.4g} (1 when the stated noise "
                        f"{result.sigma_position * 1e3:g} mm / "
                        f"{np.degrees(result.sigma_orientation):.3g} deg is right)."))
    if result.levels:
        blocks += [("h", 2, "Levels on the same readings"),
                   ("p", "Each level fitted to the same training readings: frames only is the "
                         "nominal robot with the instrument frame and markers fitted (the "
                         "baseline), joint offsets adds the readings' zeros, the last is this "
                         "calibration. Held-out errors are on readings no fit used "
                         f"({result.levels[-1].source or 'none held out'})."),
                   ("table", ["level", "kind", "unknowns", "fit RMS (mm)",
                              "held-out RMS (mm)", "held-out / noise", "chi-square / dof"],
                    _level_rows(result))]
    if result.diagnoses:
        blocks += [("h", 2, "Diagnoses"), ("list", list(result.diagnoses))]
    if result.outliers:
        blocks += [("h", 2, "Outliers"),
                   ("list", [f"line {o.line} (reading {o.index}, marker {o.marker}): "
                             f"{o.sigmas:.3g} sigma" + (", left out of the fit" if o.excluded
                                                         else "")
                             for o in result.outliers])]

    header = ["readings", "count", "RMS before (mm)", "RMS after (mm)", "max before (mm)",
              "max after (mm)"] + (["RMS before (deg)", "RMS after (deg)"] if pose else [])
    rows = [_stats_row("identification", result.train_before, result.train_after, pose)]
    if result.validation_before is not None:
        rows.append(_stats_row(f"held out ({result.validation_source})",
                               result.validation_before, result.validation_after, pose))
    blocks += [("h", 2, "Errors before and after"),
               ("p", "Before: the frames-only baseline (the nominal robot with the instrument "
                     "frame and markers fitted to the same readings)."),
               ("table", header, rows)]

    blocks.append(("h", 2, "Parameters"))
    prow = []
    for e in result.estimates:
        unit = e.label or _UNIT_SHOWN.get(e.unit, e.unit)
        shown = "1" if e.label else e.unit
        prow.append([e.name, unit, _value_text(e.nominal, shown, nominal_roundoff(result, shown)),
                     _value_text(e.value, shown),
                     _value_text(change(e), shown), _value_text(e.std, shown),
                     e.status, e.note])
    blocks.append(("table", ["unknown", "unit", "nominal", "calibrated", "change", "std",
                             "status", "note"], prow))

    blocks.append(("h", 2, "Identifiability"))
    held = result.held
    fixed = [e.name for e in result.estimates if e.status == "fixed"]
    items = [f"identified: {len(result.identified)} of {len(result.estimates)} unknowns"]
    items += [f"held: {name} ({note})" if note else f"held at nominal: {name}"
              for name, note in held.items()]
    if fixed:
        items.append("fixed by the user: " + ", ".join(fixed))
    items += [f"strongly correlated: {a} and {b} ({c:+.3f})"
              for a, b, c in result.strong_correlations]
    blocks.append(("list", items))

    sets = {k: v for k, v in result.reading_errors.items() if len(v[0])}
    train = None
    if sets and measurements is not None:
        # readings that are not this result's are refused before any figure is drawn
        train = measurements.subset(measurements.sets == "train")
        if train.count != len(sets["identification"][1]):
            raise ReportError(f"{measurements.source}: {train.count} training readings, "
                              f"the result has {len(sets['identification'][1])}")
    blocks.append(("h", 2, "Figures"))
    if sets:
        left_out = unplottable(sets)
        if left_out:
            blocks.append(("list", left_out))
        blocks += [("figure", "errors_histogram.png", histogram_png(sets),
                    "Position error per reading, before (frames only) and after calibration"),
                   ("figure", "errors_by_reading.png", against_reading_png(sets),
                    "Position error against reading (identification readings first)")]
        if train is not None:
            after = sets["identification"][1]
            blocks.append(("figure", "errors_by_joint.png", against_joints_png(train.q, after),
                           "Calibrated position error of the identification readings against "
                           "each joint reading"))
        else:
            blocks.append(("p", "The errors against each joint reading need the readings "
                                "(the report was written without them)."))
    else:
        blocks.append(("p", "Per-reading errors were not recorded in this result."))
    if len(result.identified) > 1:
        blocks.append(("figure", "correlation.png",
                       correlation_png(list(result.identified), result.correlation),
                       "Correlation matrix of the identified unknowns"))
    return blocks


# --------------------------------------------------------------------------- rendering
def _md_cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks, figure_folder: str) -> tuple[str, dict[str, bytes]]:
    """Markdown text and the figures ``{relative path: png}`` it links to."""
    out, files = [], {}
    for block in blocks:
        kind = block[0]
        if kind == "h":
            out.append("#" * block[1] + " " + block[2])
        elif kind == "p":
            out.append(block[1])
        elif kind == "list":
            out.append("\n".join(f"- {_md_cell(item)}" for item in block[1]))
        elif kind == "table":
            header, rows = block[1], block[2]
            lines = ["| " + " | ".join(map(_md_cell, header)) + " |",
                     "|" + "|".join("---" for _ in header) + "|"]
            lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in rows]
            out.append("\n".join(lines))
        elif kind == "figure":
            rel = f"{figure_folder}/{block[1]}"
            files[rel] = block[2]
            out.append(f"![{block[3]}]({rel})")
    return "\n\n".join(out) + "\n", files


def render_html(blocks) -> str:
    """A self-contained HTML page (figures embedded as base64 PNG)."""
    esc = html.escape
    body = []
    title = "Calibration report"
    for block in blocks:
        kind = block[0]
        if kind == "h":
            if block[1] == 1:
                title = block[2]
            body.append(f"<h{block[1]}>{esc(block[2])}</h{block[1]}>")
        elif kind == "p":
            body.append(f"<p>{esc(block[1])}</p>")
        elif kind == "list":
            body.append("<ul>" + "".join(f"<li>{esc(str(i))}</li>" for i in block[1]) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{esc(str(h))}</th>" for h in block[1])
            rows = "".join("<tr>" + "".join(f"<td>{esc(str(c))}</td>" for c in row) + "</tr>"
                           for row in block[2])
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "figure":
            data = base64.b64encode(block[2]).decode("ascii")
            body.append(f'<figure><img alt="{esc(block[3])}" src="data:image/png;base64,{data}">'
                        f"<figcaption>{esc(block[3])}</figcaption></figure>")
    style = ("body{font-family:sans-serif;max-width:70em;margin:2em auto}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;"
             "text-align:right}img{max-width:100%}")
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{esc(title)}</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def write_report(result, path: str | os.PathLike, *, model=None, measurements=None,
                 validation=None, gates=None, provenance=None) -> list[Path]:
    """Write the report to ``path`` (``.md`` or ``.html``/``.htm``), atomically; a Markdown
    report's figures go to ``<stem>_files/`` beside it. ``model``, ``measurements`` (the
    identification file, with any ``test`` rows) and ``validation`` (held-out readings) add
    the per-reading figures; ``gates`` and ``provenance`` as :func:`report_blocks`. Returns
    the files written."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".md", ".html", ".htm"):
        raise ReportError(f"{path}: a report is .md or .html, not {suffix or 'no suffix'!r}")
    blocks = report_blocks(result, model=model, measurements=measurements,
                           validation=validation, gates=gates, provenance=provenance)
    if suffix != ".md":
        write_atomic(path, render_html(blocks))
        return [path]
    folder = f"{path.stem}_files"
    text, files = render_markdown(blocks, folder)
    written = []
    if files:
        (path.parent / folder).mkdir(exist_ok=True)
    for rel, data in files.items():
        target = path.parent / rel
        write_atomic(target, data)
        written.append(target)
    write_atomic(path, text)
    return [path, *written]
