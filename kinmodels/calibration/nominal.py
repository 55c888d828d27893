"""What the nominal robot gives a calibration, a simulation and a plan besides its chain: a
model's start parameters (from the chain, or from a parameter table such as ``kinmodels
convert`` writes) and the joint limits configurations are drawn within.

The nominal robot itself is :func:`kinmodels.robots.resolve_nominal`'s
:class:`~kinmodels.robots.NominalRobot`.
"""

from __future__ import annotations

import itertools

import numpy as np

from kinmodels.errors import CalibrationError, KinmodelsError, StructureError
from kinmodels.robots import NominalRobot


def parsed_structure(model, text):
    """A structure text (plain kinds, ``RRR:2=beta``, or the printed form) as ``model``'s
    structure; :class:`~kinmodels.errors.StructureError` for anything else."""
    from kinmodels.model.convert import parse_structure

    if not isinstance(text, str):
        raise StructureError(f"structure: expected text such as 'RRRRRR', got {text!r}")
    return parse_structure(model, text)


def structure_from_names(model, table) -> str | None:
    """The all-revolute structure whose parameter names are exactly those of the parameter
    ``table`` (a file; what ``kinmodels convert`` writes for such a robot, per-joint options
    included, as hayati's ``beta``), else ``None``: the names decide the joint count and each
    joint's option."""
    from kinmodels.io.param_tables import names_fit, table_names
    from kinmodels.model.convert import structure_text

    names = set(table_names(table))
    options = model.joint_choice.options if model.joint_choice is not None else (None,)
    for n in range(1, len(names) + 1):
        for combo in itertools.product(options, repeat=n if options != (None,) else 0):
            try:  # some options are not allowed on some joints (beta on the last)
                struct = model.make_structure("R" * n, dict(enumerate(combo, start=1)) or None)
                if names_fit(names, model.parameter_names(struct)):  # base, tool optional
                    return structure_text(struct)
            except KinmodelsError:
                continue
    return None


def nominal_start(model, nominal: NominalRobot | None = None, *, table=None,
                  structure: str | None = None, joint_count: int | None = None,
                  notes: list | None = None):
    """``model``'s start ``(params (k,), structure)``: from the ``nominal`` robot's chain
    (``model.from_screw``, in the structure ``model`` uses for it, which ``structure``, if
    given, must be), or from a parameter ``table`` file (then no nominal robot) in
    ``structure``, else the table's own ``"structure"``, else the all-revolute one whose
    parameter names are the table's, else ``joint_count`` revolute joints. A table's names
    may carry units (``d1[mm]``) and leave out the base and tool entries (zero); ``notes``, if
    given, receives what was assumed."""
    if table is None:
        if nominal is None:
            raise CalibrationError("a start needs the nominal robot or a parameter table")
        own = model.structure_for(nominal.chain)
        if structure and parsed_structure(model, structure) != own:
            raise CalibrationError(f"structure {structure!r} differs from the one "
                                   f"{model.name!r} uses for this robot ({own!r}); give a "
                                   "parameter table for a start in that structure")
        return model.from_screw(nominal.chain), own
    if nominal is not None:
        raise CalibrationError("give the nominal robot or a parameter table, not both")
    from kinmodels.io.param_tables import read_parameter_table, table_structure

    text = (structure or table_structure(table) or structure_from_names(model, table)
            or "R" * int(joint_count or 0))
    parsed = parsed_structure(model, text)
    return read_parameter_table(table, model.parameter_names(parsed),
                                units=model.parameter_units(parsed), notes=notes), parsed


def drawing_limits(nominal: NominalRobot) -> tuple[np.ndarray, str]:
    """Joint limits ``(n, 2)`` for drawing configurations of ``nominal``, and where they come
    from: its stated limits, completed where none is stated by
    :func:`~.simulate.default_limits` ([-pi, pi] rad for a revolute joint, [-L/2, L/2] for a
    prismatic one)."""
    from kinmodels.calibration.simulate import default_limits

    limits = np.array(nominal.joint_limits, dtype=float)
    missing = np.isnan(limits).any(axis=1)
    if missing.all():
        return default_limits(nominal.chain), "default ([-pi, pi] rad, [-L/2, L/2])"
    limits[missing] = default_limits(nominal.chain)[missing]
    return limits, nominal.limits_source + (" ([-pi, pi] for its joints without limits)"
                                            if missing.any() else "")
