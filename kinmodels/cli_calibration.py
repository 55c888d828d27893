"""The ``calibrate`` command: a thin layer over :mod:`kinmodels.calibration`.

Every input is read and validated, and every output rendered to text, before the first file
is written; each file is written atomically. Bad input exits with code 2 and writes nothing.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import click
import numpy as np

from .cli import KinmodelsCLIError, _console, _guard, _registry
from .cli_inputs import (angle_of, checked_outputs, length_of, nominal_chain, parse_markers,
                         parse_payload, parse_quantity, parsed_structure, stated_joint_limits,
                         structure_from_names, torque_function, write_all)
from .numbers import ascii_float

__all__ = ["calibrate_cmd", "parse_quantity"]


# ------------------------------------------------------------------------------ calibrate
def _nominal_params(ctx, model, robot, chain_file, urdf, tip, params_file, structure, n_joints):
    if params_file is None:
        chain = nominal_chain(ctx, robot, chain_file, urdf, tip)
        own = model.structure_for(chain)
        if structure and parsed_structure(model, structure) != own:
            raise KinmodelsCLIError(f"--structure {structure!r} differs from the one "
                                    f"{model.name!r} uses for this robot ({own!r}); give "
                                    "--params for a parameter table in that structure")
        return model.from_screw(chain), own
    if any(x is not None for x in (robot, chain_file, urdf)):
        raise KinmodelsCLIError("give one of --robot, --chain, --urdf or --params")
    from .param_tables import read_parameter_table, table_structure

    text = (structure or table_structure(params_file)
            or structure_from_names(model, params_file) or "R" * n_joints)
    structure = parsed_structure(model, text)
    return read_parameter_table(params_file, model.parameter_names(structure)), structure


def _nominal_limits(ctx, robot, chain_file, urdf, tip, n):
    """The nominal robot's joint limits ``(n, 2)`` for the calibrated URDF (NaN rows, written
    continuous, where none is stated; all NaN for a ``--params`` table)."""
    if robot is None and chain_file is None and urdf is None:
        return np.full((n, 2), np.nan)
    chain = nominal_chain(ctx, robot, chain_file, urdf, tip)
    return stated_joint_limits(ctx, robot, chain, urdf)[0]


def _parse_priors(entries) -> dict:
    out = {}
    for entry in entries:
        m = re.match(r"^([^=]+)=([^,]+),(.+)$", entry.strip())
        try:
            mean, std = ascii_float(m.group(2)), ascii_float(m.group(3))
            if not (np.isfinite(mean) and np.isfinite(std) and std > 0):
                raise ValueError
        except (AttributeError, ValueError):
            raise KinmodelsCLIError(f"--prior: expected NAME=MEAN,STD (SI units, finite, "
                                    f"STD > 0), got {entry!r}") from None
        out[m.group(1).strip()] = (mean, std)
    return out


def _summary(result, console) -> None:
    from rich.table import Table

    table = Table(title=f"{result.model_name}: identified unknowns ({len(result.identified)} "
                        f"of {len(result.estimates)})")
    for col in ("unknown", "nominal", "calibrated", "std", "unit"):
        table.add_column(col, justify="right" if col != "unknown" else "left")
    for e in result.estimates:
        if e.status == "identified":
            table.add_row(e.name, f"{e.nominal:.6g}", f"{e.value:.9g}", f"{e.std:.2g}", e.unit)
    console.print(table)
    for e in result.estimates:
        if e.status != "identified" and e.kind == "model":
            console.print(f"  {e.status}: {e.note or e.name}")

    def line(label, s):
        if s is None:
            return
        rot = (f", orientation RMS {s.orientation_rms:.3g} rad (max {s.orientation_max:.3g})"
               if s.orientation_rms is not None else "")
        console.print(f"{label}: {s.count} readings, position RMS {s.position_rms * 1e3:.4g} mm "
                      f"(max {s.position_max * 1e3:.4g}){rot}")

    line("training, before", result.train_before)
    line("training, after ", result.train_after)
    if result.validation_after is not None:
        line(f"held out ({result.validation_source}), before", result.validation_before)
        line(f"held out ({result.validation_source}), after ", result.validation_after)
    plural = "" if result.iterations == 1 else "s"
    console.print(f"identification {result.identification_time:.3f} s, "
                  f"{result.iterations} evaluation{plural}, Jacobian {result.jacobian_method}, "
                  f"condition number {result.condition_number:.3g}, residual "
                  f"{result.residual_scale:.3g} x stated noise")
    for d in result.diagnoses:
        console.print(f"[yellow]note:[/yellow] {d}")


@click.command("calibrate")
@click.argument("model_name", metavar="MODEL")
@click.option("--robot", help="Nominal robot from the catalogue.")
@click.option("--chain", "chain_file", type=click.Path(dir_okay=False), help="Nominal chain file.")
@click.option("--urdf", type=click.Path(dir_okay=False), help="Nominal URDF (with --tip).")
@click.option("--tip", help="The URDF frame ending the chain.")
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="Nominal parameters of MODEL: JSON {name: value} or CSV name,value (SI "
                   "units), as `kinmodels convert` writes.")
@click.option("--structure", help="The model's structure for --params (default R per joint).")
@click.option("--measurements", "meas_file", required=True, type=click.Path(dir_okay=False))
@click.option("--validate", "validate_file", type=click.Path(dir_okay=False),
              help="Held-out readings (besides the 'test' rows of --measurements).")
@click.option("--kfold", type=click.IntRange(2), help="Cross-validate when nothing is held out.")
@click.option("--sigma-position", default="0.1mm", show_default=True,
              help="Position noise per coordinate.")
@click.option("--sigma-orientation", help="Orientation noise (default sigma-position / L).")
@click.option("--fix", "fix", multiple=True, metavar="NAME", help="Hold an unknown at nominal.")
@click.option("--free", "free", multiple=True, metavar="NAME",
              help="Choose this unknown before any other.")
@click.option("--prior", "priors", multiple=True, metavar="NAME=MEAN,STD")
@click.option("--loss", default="linear", show_default=True,
              type=click.Choice(["linear", "soft_l1", "huber", "cauchy", "arctan"]))
@click.option("--marker", "markers", multiple=True, metavar="ID=x,y,z",
              help="Nominal marker offset in the tool frame (repeatable; default zero).")
@click.option("--lower-pair", is_flag=True,
              help="Hold unconstrained twists (poe) to unit rotation and no pitch.")
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Write the calibrated chain file.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="Write the full result as JSON.")
@click.option("--urdf-out", type=click.Path(dir_okay=False), help="Write a calibrated URDF.")
@click.option("--report", "report_path", type=click.Path(dir_okay=False),
              help="Write a report (.md or .html).")
@click.option("--payload", help="Payload of readings whose file states none: MASS,x,y,z (kg; "
                                "centre of mass in the tool frame, m or [mm]).")
@click.option("--max-evaluations", type=click.IntRange(1),
              help="Limit on the solver's residual evaluations per fit (default "
                   "kinmodels.calibration.MAX_EVALUATIONS, 2000).")
@click.pass_context
@_guard
def calibrate_cmd(ctx, model_name, robot, chain_file, urdf, tip, params_file, structure,
                  meas_file, validate_file, kfold, sigma_position, sigma_orientation, fix, free,
                  priors, loss, markers, lower_pair, output, json_path, urdf_out,
                  report_path, payload, max_evaluations) -> None:
    """Identify MODEL's parameters from measured points or poses."""
    from .calibration import calibrate
    from .chain_io import chain_to_json
    from .measurements import load_measurements

    if report_path and Path(report_path).suffix.lower() not in (".md", ".html", ".htm"):
        raise KinmodelsCLIError(f"--report: {report_path!r} must end in .md or .html")
    checked_outputs({"--measurements": meas_file, "--validate": validate_file,
                     "--chain": chain_file, "--urdf": urdf, "--params": params_file},
                    {"-o": output, "--json": json_path, "--urdf-out": urdf_out,
                     "--report": report_path})
    model = _registry(ctx).model(model_name)
    meas = load_measurements(meas_file)
    validation = load_measurements(validate_file) if validate_file else None
    nominal, structure = _nominal_params(ctx, model, robot, chain_file, urdf, tip, params_file,
                                         structure, meas.joint_count)
    torques = (torque_function(ctx, robot, urdf, tip)
               if "torque" in model.required_inputs(structure) else None)
    result = calibrate(model, nominal, structure, meas, validation=validation, kfold=kfold,
                       sigma_position=length_of(sigma_position, "--sigma-position"),
                       sigma_orientation=angle_of(sigma_orientation, "--sigma-orientation"),
                       fix=fix, free=free, priors=_parse_priors(priors), loss=loss,
                       markers=parse_markers(markers), lower_pair=lower_pair,
                       payload=parse_payload(payload, "--payload"),
                       max_iterations=max_evaluations, torques=torques)
    if (output or urdf_out) and result.chain is None:
        raise KinmodelsCLIError(f"model {model_name!r}: no lower-pair chain is the calibrated "
                                "robot (its joint corrections vary with the readings): no "
                                "chain or URDF written; --json or --report alone keep its "
                                "parameters")
    outputs = []
    if output:
        outputs.append((output, chain_to_json(result.chain) + "\n"))
    if json_path:
        data = result.to_dict() | {"command": "kinmodels " + " ".join(sys.argv[1:]),
                                   "measurements": meas_file, "validate": validate_file}
        outputs.append((json_path, json.dumps(data, indent=2) + "\n"))
    if urdf_out:
        try:
            from .urdf_out import urdf_from_chain
        except ImportError:
            raise KinmodelsCLIError("--urdf-out: kinmodels.urdf_out is not available") from None
        outputs.append((urdf_out, urdf_from_chain(
            result.chain, name=f"{model_name}_calibrated",
            limits=_nominal_limits(ctx, robot, chain_file, urdf, tip, result.chain.n))))
    report = None
    if report_path:
        try:
            from .calibration_report import write_report as report
        except ImportError:
            raise KinmodelsCLIError("--report: kinmodels.calibration_report is not "
                                    "available") from None
    _summary(result, _console())
    written = []
    if report is not None:  # first: it computes the most, so a failure leaves nothing written
        from .reading_inputs import complete_inputs

        def completed(m):  # the per-reading inputs the fit used (torques, directions, ...)
            return None if m is None else complete_inputs(
                m, model, structure, torques, parse_payload(payload, "--payload"))

        written += [str(p) for p in report(result, report_path, model=model,
                                           measurements=completed(meas),
                                           validation=completed(validation))]
    write_all(outputs)
    written += [path for path, _ in outputs]
    for path in written:
        click.echo(f"wrote {path}")
