"""Scores from measured cells, and the gate.

* A **cell** (model, property, family) scores the fraction of its sampled geometries that pass.
* A **property score** is the mean of its cells' fractions over the families measured (each
  family counts the same, however hard), or ``None`` when the property does not apply to the
  model.
* The **overall score** is the mean of the applicable property scores.

All scores are in [0, 1]. A crashed cell (its model exited, was killed, raised ``SystemExit``
or ran past its time) counts 0; a harness error is no verdict on the model and is left out
(the run exits 2 instead).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .results import PROPERTIES, CellResult


@dataclass
class ModelScore:
    model: str
    properties: dict  # property -> score in [0, 1] or None
    overall: float | None
    cells: list = field(default_factory=list)  # CellResult
    category: str = "lower-pair"

    @property
    def errors(self) -> list[dict]:
        """The cells that crashed or met a harness error, as records."""
        return [{"model": c.model, "property": c.property, "family": c.family,
                 "status": c.status, "error": c.error}
                for c in self.cells if c.status in ("crashed", "harness-error", "partner-failed")]

    def to_dict(self) -> dict:
        return {"model": self.model, "category": self.category, "properties": self.properties,
                "overall": self.overall, "cells": [c.to_dict() for c in self.cells],
                "errors": self.errors}


@dataclass(frozen=True)
class GateFailure:
    """A requirement a model does not meet: ``property`` None for ``--fail-under``."""

    model: str
    property: str | None
    text: str

    def __str__(self) -> str:
        return self.text


def _mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def score_models(cells: list[CellResult], models: list[str] | None = None
                 ) -> dict[str, ModelScore]:
    """Scores per model, in the order of ``models`` (default: as the cells come)."""
    names = list(models or dict.fromkeys(c.model for c in cells))
    out = {}
    for name in names:
        mine = [c for c in cells if c.model == name]
        props = {}
        for prop in PROPERTIES:
            these = [c for c in mine if c.property == prop]
            if these and all(not c.applicable for c in these):
                props[prop] = None
                continue
            props[prop] = _mean([c.fraction for c in these])
        out[name] = ModelScore(name, props, _mean(props.values()), mine)
    return out


def gate_failures(scores: dict[str, ModelScore], fail_under: float | None,
                  requirements: dict[str, float]) -> list[GateFailure]:
    """Why the run should exit 1: each model whose overall score is below ``fail_under`` or a
    property score below its requirement. A property that does not apply to a model (the
    completeness of a higher-pair model) is not held to a requirement."""
    failures = []
    for s in scores.values():
        if fail_under is not None and (s.overall is None or s.overall < fail_under):
            failures.append(GateFailure(s.model, None, f"{s.model}: overall score "
                                        f"{_fmt(s.overall)} < {fail_under:g}"))
        for prop, need in requirements.items():
            got = s.properties.get(prop)
            if got is None:  # not applicable (a higher-pair model's completeness): no verdict
                continue
            if got < need:
                failures.append(GateFailure(s.model, prop,
                                            f"{s.model}: {prop} score {_fmt(got)} < {need:g}"))
    return failures


def requirement_failures(scores, fail_under, requirements) -> list[str]:
    """:func:`gate_failures` in words."""
    return [f.text for f in gate_failures(scores, fail_under, requirements)]


def failed_cells(scores: dict[str, ModelScore], failures: list[GateFailure]
                 ) -> dict[tuple[str, str, str], list[str]]:
    """The cells the gate fails, with why: for a model below ``--fail-under`` each of its
    cells short of a full score (all its cells if none scores), for a property below its
    requirement each of that property's cells short of a full score. Empty exactly when
    ``failures`` is."""
    out: dict[tuple[str, str, str], list[str]] = {}
    for f in failures:
        cells = [c for c in scores[f.model].cells
                 if f.property is None or c.property == f.property]
        short = [c for c in cells if c.fraction is not None and c.fraction < 1]
        for c in short or cells or []:
            out.setdefault(c.key, []).append(f.text)
        if not cells:  # a model without cells cannot fail silently
            out.setdefault((f.model, f.property or "overall", "-"), []).append(f.text)
    return out


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.3f}"
