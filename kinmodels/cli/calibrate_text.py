"""What ``calibrate`` and ``compare`` print: the identified unknowns, the levels fitted to the
same readings, the errors, the diagnoses, a selection's table, and the gates' verdicts."""

from __future__ import annotations

import click
import numpy as np
from rich.markup import escape
from rich.table import Table

from kinmodels.calibration.result import nominal_roundoff, position_mm
from kinmodels.cli.common import verbosity


def nominal_text(value: float, zero_within: float) -> str:
    """A nominal value as the table prints it: 0 within ``zero_within`` of zero (never
    ``-0``), else to 6 significant digits."""
    if np.isfinite(value):
        value = 0.0 if abs(value) <= zero_within else value + 0.0  # + 0.0: -0.0 becomes 0.0
    return f"{value:.6g}"


def _scale(stats) -> str:
    return "-" if stats is None or stats.scale is None else f"{stats.scale:.3g}"


def levels_table(levels, title: str) -> Table:
    """The levels (or a selection's candidates) side by side: unknowns, fit and held-out
    position RMS, held-out errors over the stated noise, chi-square."""
    table = Table(title=title, title_justify="left")
    for col in ("level", "model", "unknowns", "fit RMS mm", "held-out RMS mm",
                "held-out / noise", "chi-square / dof"):
        table.add_column(col, justify="left" if col in ("level", "model") else "right")
    for lv in levels:
        table.add_row(lv.level, lv.label, str(lv.unknowns), position_mm(lv.train),
                      position_mm(lv.held_out), _scale(lv.held_out), f"{lv.chi2:.5g} / {lv.dof}")
    return table


def _frames_not_fitted(result) -> list[str]:
    """A line per instrument frame or marker none of whose unknowns the fit identified (held
    or fixed: a model with its own base and tool cannot tell them apart), with the pose it
    stays at, in mm and deg: a camera's pose is read here, not only in --json."""
    groups: dict[str, list] = {}
    for e in result.estimates:
        if e.kind in ("frame", "marker"):
            groups.setdefault(e.name.rsplit("_", 1)[0], []).append(e)
    out = []
    for group, members in groups.items():
        if any(e.status == "identified" for e in members):
            continue  # in the table above
        values = [f"{e.value * 1e3:.4g} mm" if e.unit == "m" else f"{np.degrees(e.value):.4g} deg"
                  for e in members]
        status = "fixed" if all(e.status == "fixed" for e in members) else "held"
        names = ", ".join(e.name for e in members)
        out.append(f"{status}: {group} at {', '.join(values)} ({names})")
    return out


def print_result(result, console) -> None:
    """The result of one calibration, for people."""
    table = Table(title=f"{result.model_name}: identified unknowns ({len(result.identified)} "
                        f"of {len(result.estimates)})")
    for col in ("unknown", "nominal", "calibrated", "std", "unit"):
        table.add_column(col, justify="right" if col != "unknown" else "left")
    zero_within = {}  # unit -> round-off of a nominal zero
    for e in result.estimates:
        if e.status == "identified":
            if e.unit not in zero_within:
                zero_within[e.unit] = nominal_roundoff(result, e.unit)
            table.add_row(escape(e.name), nominal_text(e.nominal, zero_within[e.unit]),
                          f"{e.value:.9g}", f"{e.std:.2g}", escape(e.label or e.unit))
    console.print(table)
    if result.extra.get("level") == "frames":
        count = sum(e.kind == "model" for e in result.estimates)
        console.print(f"  held: the model's {count} parameters, at nominal (level frames fits "
                      "the instrument frame and the markers only)")
    else:
        for e in result.estimates:
            if e.status != "identified" and e.kind == "model":
                console.print(f"  {e.status}: {escape(e.note or e.name)}")
    for words in _frames_not_fitted(result):
        console.print(f"  {escape(words)}")
    if len(result.levels) > 1:
        source = result.levels[-1].source
        console.print(levels_table(result.levels, "levels on the same readings (held out: "
                                                  f"{source or 'none'})"))

    def line(label, s):
        if s is None:
            return
        parts = []
        if np.isfinite(s.position_rms):
            parts.append(f"position RMS {s.position_rms * 1e3:.4g} mm (max "
                         f"{s.position_max * 1e3:.4g})")
        if s.orientation_rms is not None:
            parts.append(f"orientation RMS {s.orientation_rms:.3g} rad (max "
                         f"{s.orientation_max:.3g})")
        console.print(f"{label}: {s.count} readings, " + ", ".join(parts))

    line("training, frames only", result.train_before)
    line("training, calibrated ", result.train_after)
    if result.validation_after is not None:
        line(f"held out ({result.validation_source}), frames only", result.validation_before)
        line(f"held out ({result.validation_source}), calibrated ", result.validation_after)
    plural = "" if result.nfev == 1 else "s"
    console.print(f"identification {result.identification_time:.3f} s, "
                  f"{result.nfev} evaluation{plural}, Jacobian {result.jacobian_method}, "
                  f"condition number {result.condition_number:.3g}, residual "
                  f"{result.residual_scale:.3g} x stated noise")
    for d in result.diagnoses:
        console.print(f"[yellow]note:[/yellow] {escape(d)}")
    if verbosity() > 0:
        click.echo(f"stated noise: {result.sigma_position * 1e3:.4g} mm per coordinate, "
                   f"{result.sigma_orientation:.4g} rad per component", err=True)
        for e in result.estimates:
            if e.status != "identified":
                click.echo(f"{e.status}: {e.name} at {e.value:.9g} {e.unit}", err=True)


def print_selection(selection, console) -> None:
    """A selection's table and its choice."""
    console.print(levels_table(selection.candidates, f"candidates, {selection.folds}-fold "
                                                     "cross-validated"))
    for note in selection.notes:
        console.print(f"[yellow]note:[/yellow] {escape(note)}")


def gates_failed(result, *, fail_above=None, max_error=None) -> list[str]:
    """The gates ``result`` does not meet, in words: held-out errors over ``fail_above`` times
    the stated noise, a held-out position RMS over ``max_error`` (m)."""
    held = result.validation_after
    out = []
    if fail_above is None and max_error is None:
        return out
    if held is None:
        return ["no readings were held out or cross-validated: the gates judge none"]
    if fail_above is not None and held.scale is not None and held.scale > fail_above:
        out.append(f"--fail-above {fail_above:g}: the held-out errors ({held.scale:.3g} times "
                   "the stated noise) exceed it")
    if max_error is not None and held.position_rms > max_error:
        out.append(f"--max-error {max_error * 1e3:g}mm: the held-out position RMS "
                   f"({held.position_rms * 1e3:.4g} mm) exceeds it")
    return out
