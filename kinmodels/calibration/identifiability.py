"""Which unknowns the data identifies, and what combination stands for each one it does not.

The choice is a pivoted QR (Businger-Golub) of the column-scaled Jacobian, in stages: the
parameters a user frees first, then the model's parameters, then the measurement frame and
the marker offsets. Within a stage the column with the largest norm left after projecting out
the columns already chosen comes next; a stage ends when no column of it has more than
:data:`PIVOT_RTOL` left, so an unknown of a later stage is chosen only for a direction the
earlier stages cannot move (the model's base parameters are kept and the frame redundant with
them held, not the other way round).

A held unknown ``h`` moves the measurements as a combination ``sum_j c_j p_j`` of chosen
ones; the data then determines only ``p_j + c_j h`` for each such ``j``: "d2 + d3 only as a
sum".
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.identification import (
    RANK_RTOL,
    gram_factor,
    numerical_rank,
    pivoted_columns,
    unit_columns,
)

#: A unit column with less than this norm left after projecting out the chosen columns is a
#: combination of them. Exact dependencies leave ~1e-14 (round-off of exact Jacobians);
#: genuine directions of the catalogue arms leave more than 1e-5 (RANK_RTOL's argument), so
#: 1e-8 separates the two with three orders of margin on each side.
PIVOT_RTOL = 1e-8
#: Two unit columns whose inner product is within this of +-1 are the same direction (exact
#: Jacobians are exact to ~1e-15), so which of them is kept is a tie.
PARALLEL_TOL = 1e-10
#: Terms of a held unknown's combination smaller than this (relative to the largest) are not
#: named: they come from small misalignments of the robot and would bury the main relation.
COEFFICIENT_RTOL = 1e-2
#: A single term of coefficient within this of +-1 is reported as a sum or a difference (the
#: misalignments of a calibrated robot bend exact sums by ~1e-3 for 1 mm / 1 m errors).
SUM_RTOL = 1e-2


def staged_pivots(jac: np.ndarray, stages: list[list[int]], rtol: float = PIVOT_RTOL,
                  weak: np.ndarray | None = None) -> list[int]:
    """Columns chosen by a pivoted QR of the unit-column ``jac`` ``(m, p)``, stage by stage
    (``stages``: lists of column indices; columns in no stage, or ``weak`` ``(p,)`` bool, are
    never chosen)."""
    unit = unit_columns(jac, weak=weak)
    chosen: list[int] = []
    basis = np.zeros((unit.shape[0], 0))
    for stage in stages:
        if not stage:
            continue
        block = unit[:, stage]
        for _ in range(2):  # twice: projecting out the chosen columns stays exact to round-off
            block = block - basis @ (basis.T @ block)
        picked = pivoted_columns(block, len(stage), None, floor=rtol)
        chosen += [stage[j] for j in picked]
        if picked:
            basis, _ = np.linalg.qr(unit[:, chosen])
    return _prefer_first(unit, stages, chosen)


def _prefer_first(unit: np.ndarray, stages: list[list[int]], chosen: list[int]) -> list[int]:
    """Between two parallel unit columns of one stage (a tie, broken by round-off in the QR)
    keep the first one: the choice then never depends on round-off."""
    chosen = list(chosen)
    for stage in stages:
        held = [i for i in sorted(stage) if i not in chosen]
        for h in held:
            later = [c for c in chosen if c in stage and c > h]
            if not later:
                continue
            cos = np.abs(unit[:, later].T @ unit[:, h])
            j = int(np.argmax(cos))
            if cos[j] > 1 - PARALLEL_TOL:
                chosen[chosen.index(later[j])] = h
    return chosen


def _term(coef: float, name: str) -> str:
    mag = abs(coef)
    text = name if abs(mag - 1) < 1e-6 else f"{mag:.4g}*{name}"
    return ("- " if coef < 0 else "+ ") + text


def held_combination(coef: np.ndarray, zero: bool, chosen: list[int], held: int, names,
                     units, held_at: str = "nominal") -> str:
    """In words, the combination identified instead of the held unknown ``held``, from the
    coefficients ``coef`` ``(len(chosen),)`` of its column on the chosen ones (``zero``: the
    column itself is zero); ``held_at`` says at what value it is held."""
    h = names[held]
    top = float(np.max(np.abs(coef), initial=0.0))
    keep = [i for i in np.argsort(-np.abs(coef)) if abs(coef[i]) > COEFFICIENT_RTOL * top]
    if zero or not keep:
        return f"{h} does not move the measurements: held at {held_at}"
    pairs = [(float(coef[i]), names[chosen[i]], units[chosen[i]]) for i in keep[:4]]
    more = " (and smaller terms)" if len(keep) > 4 or np.sum(np.abs(coef) > 0) > len(keep) else ""
    if len(pairs) == 1 and abs(abs(pairs[0][0]) - 1) < SUM_RTOL and pairs[0][2] == units[held]:
        c, other, _ = pairs[0]
        how = "a sum" if c > 0 else "a difference"
        return f"{other} {'+' if c > 0 else '-'} {h} only as {how}{more}: {h} held at {held_at}"
    combos = ", ".join(f"{other} {_term(c, h)}" for c, other, _ in pairs)
    return f"{h} held at {held_at}: it moves the measurements as a combination; identified " \
           f"instead: {combos}{more}"


def choose_unknowns(jac: np.ndarray, stages: list[list[int]], rtol: float = RANK_RTOL,
                    weak: np.ndarray | None = None) -> tuple[list[int], int]:
    """The chosen columns (sorted) and the numerical rank of the candidate columns; ``weak``
    ``(p,)`` bool: columns zero to round-off (default: by norm, ZERO_COLUMN_RTOL)."""
    cand = sorted(i for s in stages for i in s)
    jac = gram_factor(jac)
    rank, _ = numerical_rank(jac[:, cand], rtol, None if weak is None else weak[cand])
    chosen = staged_pivots(jac, stages, weak=weak)
    if len(chosen) > rank:  # the stage threshold kept a direction the SVD calls round-off
        chosen = chosen[:rank]
    return sorted(chosen), rank


def held_notes(jac: np.ndarray, stages: list[list[int]], chosen: list[int], names,
               units, held_at: str | dict = "nominal") -> dict[int, str]:
    """Each held candidate with the combination identified instead, in words; ``held_at``
    says at what value (a dict: per unknown, ``"nominal"`` for those it does not name)."""
    held = [i for s in stages for i in s if i not in chosen]
    if not held:
        return {}
    jac = gram_factor(jac)
    norms = np.linalg.norm(jac, axis=0)
    coef = np.linalg.lstsq(jac[:, chosen], jac[:, held], rcond=None)[0] if chosen else \
        np.zeros((0, len(held)))
    zero = norms[held] <= 1e-12 * max(float(np.max(norms)), 1e-300)
    where = held_at if isinstance(held_at, dict) else {}
    default = held_at if isinstance(held_at, str) else "nominal"
    return {i: held_combination(coef[:, k], bool(zero[k]), chosen, i, names, units,
                                where.get(i, default))
            for k, i in enumerate(held)}
