"""The same robot in another convention, as a chain file or as a URDF.

A source (a parameter table of one convention, or a canonical chain from a chain file or a
URDF) becomes its canonical chain; the target convention's ``from_screw`` extracts the exact
parameters, or refuses with :class:`~kinmodels.errors.ExtractionError` and the reason (a
convention that cannot express the geometry exactly in floating point, such as DH near
parallel axes, whose extraction misfits beyond 1e-9 L). Every result is checked: the forward
kinematics of what is written (the target's parameters, the chain read back from its JSON, the
URDF loaded back by Pinocchio) against the source's own forward kinematics at
:data:`CHECK_SAMPLES` seeded random readings, as the largest position difference relative to
the chain's characteristic length L and the largest rotation difference (rad).

Pure numpy over the core; the models come from the caller (the CLI looks them up).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kinmodels.errors import (
    ArgumentTypeError,
    ExtractionError,
    ParameterError,
    StructureError,
)
from kinmodels.kinematics.chain import SAME_ROBOT_TOLERANCE, Chain, forward_kinematics
from kinmodels.kinematics.screw import pose_error
from kinmodels.kinematics.structure import Structure

#: A conversion passes when what it writes reproduces the source's forward kinematics within
#: this fraction of L (and rad): the extractions are exact up to round-off (~1e-15 L for
#: unit-scale chains, amplified by near-singular geometries such as DH's d ~ L/eps), so the
#: library's "same robot" tolerance leaves six orders of margin and still catches a misfit.
CONVERT_TOLERANCE = SAME_ROBOT_TOLERANCE
#: Random readings of the forward-kinematics check (revolute in [-pi, pi], prismatic in
#: [-L, L]): 64 spread over the whole range; a misfit of any parameter shows at almost every
#: reading, so more add time, not power.
CHECK_SAMPLES = 64
#: What ``target`` may be besides a model.
OUTPUT_KINDS = ("chain", "urdf")


@dataclass(frozen=True)
class Table:
    """A source parameter table: ``model`` (a Model), its ``structure``, the values ``(k,)``."""

    model: object
    params: np.ndarray
    structure: object


@dataclass(frozen=True)
class Conversion:
    """The result of :func:`convert`.

    ``chain``: the robot; ``target``: the target model's name, ``"chain"`` or ``"urdf"``;
    ``structure``/``names``/``params`` the target table (``None`` for chain and URDF);
    ``text`` the output file's text (table JSON, chain JSON or URDF); ``position_deviation``
    (relative to ``length`` = L) and ``rotation_deviation`` (rad) the forward-kinematics check.
    """

    chain: Chain
    target: str
    structure: object
    names: tuple[str, ...] | None
    params: np.ndarray | None
    text: str
    position_deviation: float
    rotation_deviation: float
    length: float
    samples: int = field(default=CHECK_SAMPLES)

    @property
    def within_tolerance(self) -> bool:
        return max(self.position_deviation, self.rotation_deviation) <= CONVERT_TOLERANCE


def parse_structure(model, text: str):
    """A structure for ``model`` from text: plain kinds (``"RRPRRR"``), kinds with per-joint
    options ``"RRRRRR:2=beta,3=beta"`` (1-based joints, options of the model's
    :attr:`~kinmodels.model.contract.Model.joint_choice`), or the printed form of a Structure
    (``"RRR (link 1: beta)"``). Raises :class:`~kinmodels.errors.StructureError`."""
    text = str(text).strip()
    printed = re.fullmatch(r"([A-Za-z]+)\s*\((.*)\)", text)
    if printed:
        kinds = printed.group(1)
        chosen = {}
        for part in filter(None, (p.strip() for p in printed.group(2).split(","))):
            m = re.fullmatch(r".*?(\d+)\s*:\s*(\S+)", part)
            if not m:
                raise StructureError(f"structure {text!r}: cannot read {part!r}")
            chosen[int(m.group(1))] = m.group(2)
        return model.make_structure(kinds, chosen)
    kinds, _, options = text.partition(":")
    chosen = {}
    for part in filter(None, (p.strip() for p in options.split(","))):
        joint, eq, option = part.partition("=")
        if not eq or not joint.strip().isdigit():
            raise StructureError(f"structure {text!r}: expected JOINT=OPTION after ':', "
                                 f"got {part!r}")
        chosen[int(joint)] = option.strip()
    return model.make_structure(kinds.strip(), chosen)


def structure_text(structure) -> str:
    """The form :func:`parse_structure` reads back: ``"RRR"`` or ``"RRR:1=beta"``."""
    if not isinstance(structure, Structure):
        return str(structure)
    chosen = [f"{i}={c}" for i, c in enumerate(structure.choices, start=1)
              if c != structure.choice.default]
    return structure.kinds + (":" + ",".join(chosen) if chosen else "")


def source_chain(source) -> Chain:
    """The canonical chain of a source (a :class:`Table` or a Chain)."""
    if isinstance(source, Chain):
        return source
    if isinstance(source, Table):
        return source.model.to_screw(source.params, source.structure)
    raise ArgumentTypeError(f"a conversion source is a Table or a Chain, got "
                            f"{type(source).__name__}")


def check_readings(chain: Chain, count: int = CHECK_SAMPLES, seed: int = 0) -> np.ndarray:
    """``(count, n)`` seeded random readings: revolute in [-pi, pi], prismatic in [-L, L]."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.0, 1.0, size=(count, chain.n))
    scale = np.array([np.pi if k == "R" else chain.characteristic_length()
                      for k in chain.structure])
    return q * scale


def _model_poses(model, params, q, structure) -> np.ndarray:
    """A model's poses at readings ``q``; a model of per-reading inputs (compliance,
    backlash, temperature) at its neutral ones, where it is its geometry (a conversion
    carries the geometry; its non-geometric parameters stay as they are)."""
    from kinmodels.model.inputs import neutral_inputs

    return model.forward(params, q, structure,
                         inputs=neutral_inputs(model, structure, len(q)) or None)


def _source_poses(source, chain: Chain, q: np.ndarray) -> np.ndarray:
    if isinstance(source, Table):
        return _model_poses(source.model, source.params, q, source.structure)
    return forward_kinematics(chain, q)


def _urdf_poses(text: str, chain: Chain, q: np.ndarray) -> np.ndarray:
    """Forward kinematics of the URDF text as Pinocchio loads it (tool frame ``tool``)."""
    import tempfile

    from kinmodels.io.pinocchio_bridge import urdf_forward

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.urdf"
        path.write_text(text, encoding="utf-8")
        return urdf_forward(path, "tool", list(chain.names), q)


def convert(source, target, *, fmt: str = "json", urdf_name: str = "robot",
            samples: int = CHECK_SAMPLES, seed: int = 0, limits=None) -> Conversion:
    """Convert ``source`` (a :class:`Table` or a Chain) to ``target``: a Model, ``"chain"`` or
    ``"urdf"``. ``fmt`` is the table format of a model target (``"json"``/``"csv"``),
    ``urdf_name`` the robot name of a URDF, ``limits`` its joint limits ``(n, 2)`` (NaN rows,
    and ``None`` for all, are written as continuous joints: see
    :func:`kinmodels.io.urdf_out.urdf_from_chain`).

    Raises :class:`~kinmodels.errors.ExtractionError` (naming the target) when the target
    convention cannot express the robot exactly. The returned deviation is measured, not
    asserted: see :attr:`Conversion.within_tolerance`.
    """
    # the writers' and readers' imports (tempfile's, difflib's) for a conversion only, not
    # for every importer of structure_text (the calibration's result)
    from kinmodels.io.chain_io import chain_from_json, chain_to_json
    from kinmodels.io.param_tables import table_text

    chain = source_chain(source)
    length = chain.characteristic_length()
    q = check_readings(chain, samples, seed)
    reference = _source_poses(source, chain, q)
    structure = names = params = None
    if isinstance(target, str):
        if target == "chain":
            text = chain_to_json(chain) + "\n"
            poses = forward_kinematics(chain_from_json(text, "<converted chain>"), q)
        elif target == "urdf":
            from kinmodels.io.urdf_out import urdf_from_chain

            text = urdf_from_chain(chain, name=urdf_name, limits=limits)
            poses = _urdf_poses(text, chain, q)
        else:
            raise ParameterError(f"{target!r}: expected a Model or one of {OUTPUT_KINDS}",
                                 parameter="target")
        name = target
    else:
        name = target.name
        try:
            params = target.from_screw(chain)
        except ExtractionError as exc:
            raise ExtractionError(f"cannot convert to {name!r}: {exc}") from exc
        structure = target.structure_for(chain)
        names = target.parameter_names(structure)
        text = table_text(names, params, fmt)
        poses = _model_poses(target, params, q, structure)
    dp, dr = pose_error(poses, reference)
    return Conversion(chain, name, structure, names, params, text,
                      float(np.max(dp)) / length, float(np.max(dr)), length, samples)
