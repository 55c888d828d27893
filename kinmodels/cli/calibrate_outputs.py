"""The files ``kinmodels calibrate`` writes besides its tables: the calibrated chain (``-o``)
and URDF (``--urdf-out``), named and limited as the nominal robot, and the JSON record
(``--json``) with its inputs, gates and what could not be written."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

__all__ = ["calibrate_outputs", "urdf_target", "world_link_clash"]


#: Parameter names of unconstrained joint twists (the ``poe`` model's), which only
#: ``--lower-pair`` holds to a lower-pair chain.
_TWIST = re.compile(r"^xi\d+_(vx|vy|vz|wx|wy|wz)$")


def _no_chain_reason(result) -> str:
    if any(_TWIST.match(name) for name in result.parameter_names):
        return (f"model {result.model_name!r} fits unconstrained twists, and unconstrained "
                "twists have no lower-pair chain: calibrate with --lower-pair to get one")
    return (f"model {result.model_name!r}: no lower-pair chain is the calibrated robot (its "
            "joint corrections vary with the readings); --json and --report keep its "
            "parameters")


def urdf_target(registry, opts: dict, nominal) -> dict:
    """Where a calibrated URDF goes: ``urdf`` (the nominal URDF's path) and ``tip`` for a
    --urdf source or a catalogue robot read from one (else a URDF is made of the nominal
    chain); and the ``nominal`` chain, whose joint names the calibrated chain takes."""
    chain = None if nominal is None else nominal.chain
    if opts.get("urdf"):
        return {"urdf": opts["urdf"], "tip": opts["tip"], "nominal": chain}
    if opts.get("robot") is not None:
        entry = registry.robot(opts["robot"])
        if getattr(entry, "urdf", None) is not None:
            return {"urdf": str(entry.urdf_path()), "tip": entry.tip, "nominal": chain}
    return {"nominal": chain}


def world_link_clash(world_link: str, target: dict, model_name: str) -> str | None:
    """Why ``--world-link`` cannot be added to the URDF of :func:`urdf_target`'s ``target``
    (the nominal URDF, or the one made of the nominal chain): a link or joint of that name
    is there already; ``None`` when it can. Asked before the fit, so a clash costs none."""
    import io

    from kinmodels.io.urdf_frames import link_and_joint_names
    from kinmodels.io.urdf_out import urdf_from_chain

    if target.get("urdf"):
        source, taken = target["urdf"], link_and_joint_names(target["urdf"])
    elif target.get("nominal") is not None:
        text = urdf_from_chain(target["nominal"], name=f"{model_name}_calibrated")
        source, taken = "the URDF made of the nominal chain", link_and_joint_names(
            io.StringIO(text))
    else:
        return None
    if {world_link, f"{world_link}_joint"} & taken:
        return (f"--world-link {world_link}: {source} already has a link or joint "
                f"{world_link!r} or {world_link + '_joint'!r}")
    return None


def calibrate_outputs(result, problem, paths: dict, gates: dict, sources: dict, target: dict
             ) -> tuple[list[tuple[str, str]], dict, list[str]]:
    """The ``(path, text)`` of the outputs ``paths`` asks for (``{option: path or None}``):
    the calibrated chain and URDF unless a gate failed (``gates["failed"]``), the JSON with the
    input ``sources``, the gates and what could not be written; ``{option: reason}`` of
    the outputs that cannot be made; and notes on what was made (limits filled in, an added
    tool link). ``target`` is :func:`urdf_target`'s, with the ``world_link`` asked for."""
    failed = gates["failed"]
    output, urdf_out = paths["-o"], paths["--urdf-out"]
    unwritten: dict[str, str] = {}
    texts: dict[str, str] = {}
    if (output or urdf_out) and not failed:
        if result.chain is None:
            why = _no_chain_reason(result)
            unwritten |= {option: why for option in ("-o", "--urdf-out") if paths[option]}
        else:
            texts = _chain_texts(result, problem, target, paths, unwritten)
    notes = texts.get("notes", [])
    outputs = []
    if output and "-o" in texts:
        outputs.append((output, texts["-o"]))
    if paths["--json"]:
        from kinmodels.strict_json import strict_dumps

        # what a failed gate keeps back, as the report and the terminal say it
        held_back = {paths[k]: "a gate failed: " + "; ".join(failed)
                     for k in ("-o", "--urdf-out") if failed and paths[k]}
        data = result.to_dict() | {**sources, "gates": gates, "not_written": held_back | {
            paths[k]: v for k, v in unwritten.items()}}
        data["diagnoses"] = list(data.get("diagnoses", [])) + [
            f"not written: {option} {paths[option]}: {why}" for option, why in unwritten.items()]
        if "--urdf-out" in texts:
            data["urdf"] = {"path": urdf_out, "tip": texts["tip"],
                            "world_link": target.get("world_link"), "notes": notes}
        outputs.append((paths["--json"], strict_dumps(data, indent=2) + "\n"))
    if urdf_out and "--urdf-out" in texts:
        outputs.append((urdf_out, texts["--urdf-out"]))
    return outputs, unwritten, notes


def _chain_texts(result, problem, target, paths, unwritten) -> dict:
    """The calibrated chain file and URDF texts, named and limited as the nominal robot; what
    cannot be made goes into ``unwritten`` (``{option: reason}``)."""
    import xml.etree.ElementTree as ET

    from kinmodels.cli.inputs import limits_for_a_urdf
    from kinmodels.errors import KinmodelsError
    from kinmodels.io.chain_io import chain_to_json
    from kinmodels.io.joint_limits import joint_limits_of, with_names_and_limits
    from kinmodels.io.urdf_frames import urdf_ratings
    from kinmodels.io.urdf_into import calibration_urdf

    nominal = target.get("nominal")
    names = nominal.names if nominal is not None and nominal.n == result.chain.n else None
    limits = problem.joint_limits
    if limits is not None and np.shape(limits) != (result.chain.n, 2):
        limits = None
    urdf = target.get("urdf")
    try:
        urdf_text = Path(urdf).read_text(encoding="utf-8") if urdf else None
        ratings = (urdf_ratings(urdf_text, names) if urdf_text and names else
                   [joint_limits_of(j) for j in nominal.joints] if names else None)
    except (KinmodelsError, OSError, ET.ParseError) as exc:
        urdf_text, ratings = None, None
        unwritten["--urdf-out"] = f"cannot read {urdf}: {exc}"
    chain = with_names_and_limits(result.chain, names, limits, ratings)
    texts = {"-o": chain_to_json(chain) + "\n"} if paths["-o"] else {}
    if paths["--urdf-out"] and "--urdf-out" not in unwritten:
        notes = []
        urdf_limits = limits
        if urdf_text is None:  # a URDF made of the nominal chain: as convert makes one
            urdf_limits, note = limits_for_a_urdf(chain, limits)
            notes += [f"--urdf-out: {note}"] if note else []
        try:
            made = calibration_urdf(
                chain, name=f"{result.model_name}_calibrated",
                urdf_text=urdf_text,
                tip=target.get("tip"), nominal=_named(nominal, names, urdf_limits, chain),
                limits=urdf_limits, source=str(urdf or "the chain's URDF"),
                world_link=target.get("world_link"), frame=result.frame)
        except (KinmodelsError, OSError) as exc:
            unwritten["--urdf-out"] = str(exc)
        else:
            if urdf_text is not None and made.tip != target.get("tip"):
                notes.append(f"--urdf-out: the calibrated tool is the new link {made.tip!r}, "
                             f"on a fixed joint from {target.get('tip')!r} (the tip is a "
                             "moving joint's own link): name it as the tool frame")
            texts |= {"--urdf-out": made.text, "tip": made.tip, "notes": notes}
    return texts


def _named(nominal, names, limits, chain):
    """The nominal chain with the names, limits, effort and velocity the calibrated one
    carries (the URDF made of it is the one the calibration is written into)."""
    from kinmodels.io.joint_limits import joint_limits_of, with_names_and_limits

    if nominal is None or names is None:
        return chain
    return with_names_and_limits(nominal, names, limits,
                                 [joint_limits_of(j) for j in chain.joints])
