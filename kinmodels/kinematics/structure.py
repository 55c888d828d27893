"""Joint structures.

A *plain structure* is a string of ``R`` (revolute) and ``P`` (prismatic), one upper-case letter
a joint: ``"RRPRRR"``. Every model takes one.

Some conventions also make a documented choice per joint that depends on the nominal geometry:
Hayati-Mirmirani uses a ``beta`` link instead of a DH link between nearly parallel axes, CPC
reverses a link frame's z axis to avoid its singularity. Such a model describes the choice by
:attr:`~kinmodels.model.Model.joint_choice` (a :class:`JointChoice`: what is chosen and the
options, the first being the default) and takes a :class:`Structure`, the joint kinds plus one
option per joint. ``model.structure_for(chain)`` gives the structure the model uses for a chain;
``model.make_structure("RRR", {2: "beta"})`` builds one by hand. Such a model also takes a plain
string, meaning the default option on every joint. ``str(structure)`` reads
``"RRR (link 2: beta)"``; a structure is hashable and compares by value.
"""

from __future__ import annotations

from dataclasses import dataclass

from kinmodels.errors import ParameterError, StructureError, quoted

#: The most joints a structure may have. Serial arms used in calibration have at most eight.
MAX_JOINTS = 32


#: Structures already found valid: models check theirs at every evaluation, and a model has
#: a handful. Bounded, so that a stream of distinct structures cannot grow it without end.
_VALID: set[str] = set()
_VALID_MAX = 4096


def check_structure(structure: str) -> str:
    """Return ``structure`` if it is a non-empty string of ``R`` and ``P``; raise otherwise."""
    if type(structure) is str and structure in _VALID:
        return structure
    if not isinstance(structure, str):
        raise StructureError(f"a joint structure is a string such as 'RRPRRR', not {structure!r}")
    if not structure:
        raise StructureError("a joint structure needs at least one joint ('R' or 'P')")
    pos = next((i for i, c in enumerate(structure) if c not in "RP"), None)
    if pos is not None:
        hint = (" (per-joint choices such as Hayati's beta links are a Structure, not lower-case "
                "letters)" if structure[pos] in "rp" else "")
        raise StructureError(
            f"joint structure {quoted(structure, 40)}: character {structure[pos]!r} at position "
            f"{pos + 1} is neither 'R' (revolute) nor 'P' (prismatic){hint}"
        )
    if len(structure) > MAX_JOINTS:
        raise StructureError(f"joint structure has {len(structure)} joints; at most {MAX_JOINTS}")
    if type(structure) is str and len(_VALID) < _VALID_MAX:
        _VALID.add(structure)
    return structure


@dataclass(frozen=True)
class JointChoice:
    """A model's documented per-joint choice.

    ``label`` names what is chosen (``"link"``, ``"frame z"``), ``options`` the values it takes,
    the first being the default (``("dh", "beta")``), ``meaning`` one sentence per option, in
    the same order, for documentation and reports.
    """

    label: str
    options: tuple[str, ...]
    meaning: tuple[str, ...] = ()

    def __post_init__(self):
        if not self.options or len(set(self.options)) != len(self.options):
            raise StructureError(f"joint choice {self.label!r}: options must be distinct and "
                                 f"non-empty, got {self.options!r}")

    @property
    def default(self) -> str:
        return self.options[0]


@dataclass(frozen=True)
class Structure:
    """Joint kinds plus one model-specific choice per joint.

    ``kinds`` is a plain structure (``"RRPRRR"``), ``choices`` one entry of ``choice.options``
    per joint, ``choice`` the model's :class:`JointChoice`. Raises
    :class:`~kinmodels.errors.StructureError` naming what is wrong.
    """

    kinds: str
    choices: tuple[str, ...]
    choice: JointChoice

    def __post_init__(self):
        check_structure(self.kinds)
        if not isinstance(self.choice, JointChoice):
            raise StructureError(f"a Structure's choice is a JointChoice, got {self.choice!r}")
        choices = (self.choices,) if isinstance(self.choices, str) else tuple(self.choices)
        object.__setattr__(self, "choices", choices)
        if len(choices) != len(self.kinds):
            raise StructureError(f"structure {self.kinds!r} has {len(self.kinds)} joints but "
                                 f"{len(choices)} {self.choice.label} choices {choices!r}")
        for i, c in enumerate(choices, start=1):
            if c not in self.choice.options:
                raise StructureError(f"structure {self.kinds!r}: {self.choice.label} of joint "
                                     f"{i} is {c!r}, not one of {self.choice.options}")

    @classmethod
    def of(cls, kinds: str, choice: JointChoice, chosen=None) -> "Structure":
        """``kinds`` with the default option except at the 1-based joints of ``chosen``
        (a mapping joint -> option)."""
        check_structure(kinds)
        chosen = dict(chosen or {})
        for j in chosen:
            if isinstance(j, bool) or not isinstance(j, int) or not 1 <= j <= len(kinds):
                raise StructureError(f"structure {kinds!r}: no joint {j!r} (joints are "
                                     f"numbered 1 to {len(kinds)})")
        return cls(kinds, tuple(chosen.get(i, choice.default)
                                for i in range(1, len(kinds) + 1)), choice)

    def joints_with(self, option: str) -> tuple[int, ...]:
        """The 1-based joints whose choice is ``option``."""
        return tuple(i for i, c in enumerate(self.choices, start=1) if c == option)

    def __len__(self) -> int:
        return len(self.kinds)

    def __str__(self) -> str:
        chosen = [f"{self.choice.label} {i}: {c}" for i, c in enumerate(self.choices, start=1)
                  if c != self.choice.default]
        return f"{self.kinds} ({', '.join(chosen)})" if chosen else self.kinds


#: What a model's methods take as a structure: joint kinds (``"RRPRRR"``) or, for a model
#: with a per-joint choice, a :class:`Structure`.
StructureLike = str | Structure


def kinds_of(structure) -> str:
    """The plain ``R``/``P`` string of a plain structure or a :class:`Structure`."""
    return structure.kinds if isinstance(structure, Structure) else structure


def complete_parameter_count(structure, *, measurement: str = "pose") -> int:
    """Number of independent parameters a complete model needs (the seed's eq. 8).

    ``C = 4R + 2P + 6`` for full-pose measurement; ``4R + 2P + 3`` when only the position of a
    tool point (off the joint axes) is measured. The printed "4R - 2P + 6" is a scanning error:
    a prismatic axis adds two parameters, its direction. ``structure``: plain or
    :class:`Structure`.
    """
    structure = check_structure(kinds_of(structure))
    r, p = structure.count("R"), structure.count("P")
    if measurement == "pose":
        return 4 * r + 2 * p + 6
    if measurement == "position":
        return 4 * r + 2 * p + 3
    raise ParameterError(f"is 'pose' or 'position', not {measurement!r}",
                         parameter="measurement")
