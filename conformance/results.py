"""What one check measured on one geometry, and what a property scored over a family.

Plain data, JSON-ready records: ``kinmodels conform`` gets them from its worker processes, the
pytest suite records them as test properties. A cell is identified by its fields (model,
property, family), never by a test's name.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

PROPERTIES = ("completeness", "equivalence", "proportionality")


@dataclass
class Measurement:
    """One check of one property on one geometry.

    ``value`` is the figure the verdict rests on (the worst error, amplification or rank
    shortfall), ``limit`` the bound it is held to, ``message`` the verdict in words.
    """

    passed: bool
    value: float
    limit: float
    message: str
    case: str = ""
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_error(cls, exc: Exception, limit: float, case, who: str = "") -> "Measurement":
        """The failed measurement for a kinmodels error raised while checking ``case``: a
        model that broke its contract, or a geometry it cannot express (said of ``who``)."""
        from kinmodels.errors import ModelContractError

        if isinstance(exc, ModelContractError):
            text = f"broken model: {exc}"
        else:
            text = f"{who + ' ' if who else ''}cannot express this geometry: {exc}"
        return cls(False, float("inf"), limit, text, case.description)


#: What became of a cell: measured (its geometries passed or failed), not applicable to the
#: model, crashed (the model's code raised ``SystemExit``/``KeyboardInterrupt``, exited, was
#: killed, or the cell ran past its time; charged to the model, counts 0), or a harness error
#: (an exception in kinmodels' own code: no verdict on the model, and the run exits 2).
#: "partner-failed": the check could not finish because a partner model (equivalence maps
#: into and from every other model) crashed or hung: no verdict on the model judged.
STATUSES = ("measured", "not-applicable", "crashed", "harness-error", "partner-failed")


@dataclass
class CellResult:
    """A property measured over a seeded sample of one geometry family, for one model."""

    model: str
    property: str
    family: str
    total: int
    passed: int
    worst: dict | None = None  # the worst Measurement, as a dict
    counterexample: str | None = None  # the minimal failing case, shrunk, in words
    applicable: bool = True
    note: str = ""
    extra: dict = field(default_factory=dict)  # e.g. the rank report of completeness
    status: str = "measured"  # one of STATUSES
    error: str = ""  # why a cell crashed or met a harness error, in words
    # the counterexample's geometry and how to replay it: chain (a chain file's document),
    # tool_orientation, measurement (with the failing parameter values), replay (a command)
    geometry: dict | None = None

    @property
    def fraction(self) -> float | None:
        if not self.applicable or self.status in ("harness-error", "partner-failed"):
            return None
        if self.status == "crashed":
            return 0.0
        return self.passed / self.total if self.total else 0.0

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.model, self.property, self.family)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["fraction"] = self.fraction
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "CellResult":
        d = {k: v for k, v in d.items() if k != "fraction"}
        return cls(**d)

    @classmethod
    def crashed(cls, model: str, prop: str, family: str, error: str) -> "CellResult":
        return cls(model, prop, family, 0, 0, status="crashed", error=error)

    @classmethod
    def partner_failed(cls, model: str, prop: str, family: str, error: str) -> "CellResult":
        return cls(model, prop, family, 0, 0, status="partner-failed", error=error)

    @classmethod
    def harness_error(cls, model: str, prop: str, family: str, error: str) -> "CellResult":
        return cls(model, prop, family, 0, 0, status="harness-error", error=error)
