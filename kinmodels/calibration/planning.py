"""Measurement planning: choose ``k`` of a set of candidate configurations that maximise an
observability index (:mod:`kinmodels.calibration.observability`) of a model's identification
Jacobian.

The Jacobian of every candidate is computed once; a configuration set is scored from its
information matrix ``M = sum_i J_i^T J_i`` (``J_i`` the candidate's rows, columns scaled by
the root-mean-square column norms over all candidates, so that every set is scored on the
same scale). The search is

1. greedy: start empty and add, one at a time, the candidate that most increases the index
   (``log det`` of ``M + eps I`` while the set is still too small to see every parameter);
2. exchange (Fedorov's exchange, as in DETMAX-style design-of-experiments searches): among
   every pair (a chosen configuration out, an unchosen candidate in) take the swap that
   most increases the index, and repeat until no swap increases it by more than a relative
   ``1e-12`` or ``max_swaps`` is reached. Each pass scores all ``k (N - k)`` swaps with batched
   symmetric eigenvalue problems of size ``m``.

V. V. Fedorov, *Theory of optimal experiments*, Academic Press 1972; T. J. Mitchell,
"An algorithm for the construction of D-optimal experimental designs", Technometrics 16(2),
1974. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinmodels.calibration.blas import single_threaded
from kinmodels.calibration.identification import (
    identification_jacobian,
    independent_columns,
    length_scales,
    numerical_rank,
)
from kinmodels.calibration.observability import (
    INDEX_NAMES,
    indices_from_eigenvalues,
    predicted_standard_deviations,
    row_noise,
)
from kinmodels.errors import ParameterError, ShapeError
from kinmodels.kinematics.structure import StructureLike

#: Regularisation of the greedy start, relative to the mean diagonal of one candidate's
#: information: small enough not to change the ranking once a set sees every parameter,
#: large enough that ``log det`` ranks sets that do not yet.
GREEDY_RIDGE = 1e-9
#: Relative improvement below which an exchange pass stops (round-off of the index).
EXCHANGE_RTOL = 1e-12


def plan_memory(candidates: int, parameters: int, rows: int) -> int:
    """Bytes :func:`plan_configurations` needs for ``candidates`` of a model with
    ``parameters`` parameters ``p``, ``rows`` ``r`` (6 pose, 3 position) rows a reading.

    In 8-byte words a candidate: the identification Jacobian and its scaled copies
    (``4 r p``), the information blocks with the greedy start's trial copies and eigenvalue
    work (``4 p**2``). Measured with dh on puma560 (p = 30, pose rows): 5000 -> 20000
    candidates raised the peak resident memory from 219548 kB to 682152 kB, 31 kB a
    candidate, where this gives 34.6 kB.
    """
    return 8 * int(candidates) * (4 * rows * parameters + 4 * parameters ** 2)


#: Bytes a simulated reading of a six-joint robot takes, from drawing to the text written
#: (peak resident memory of ``simulate --robot puma560 -o x.csv``: ``--count 20000`` 100112 kB,
#: ``100000`` 325196 kB, so 2.8 kB a pose reading; JSON and point readings take less).
SIMULATION_BYTES_PER_READING = 3000


def simulation_memory(readings: int, joints: int) -> int:
    """Bytes ``simulate`` needs for ``readings`` readings of a robot of ``joints`` joints
    (:data:`SIMULATION_BYTES_PER_READING`, in proportion above six joints)."""
    return int(SIMULATION_BYTES_PER_READING * int(readings) * max(1.0, joints / 6))


def available_memory() -> int | None:
    """Bytes a new allocation can have on this machine: ``MemAvailable`` of ``/proc/meminfo``
    (Linux), else the physical memory (``os.sysconf``), else ``None`` (unknown)."""
    import os

    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def byte_text(count: float) -> str:
    """``2.7 TiB``: a number of bytes in binary units."""
    if count < 1024:
        return f"{int(count)} B"
    unit = "KiB"
    for unit in ("KiB", "MiB", "GiB", "TiB"):
        count /= 1024
        if count < 1024:
            break
    return f"{count:.3g} {unit}"


def memory_shortfall(needed: float) -> str | None:
    """Why ``needed`` bytes cannot be allocated here (``None`` if they can, or the machine's
    memory is unknown): the need and what is available, in binary units."""
    have = available_memory()
    if have is None or needed <= have:
        return None
    return (f"would need about {byte_text(needed)} of memory, more than the {byte_text(have)} "
            "available on this machine")


@dataclass(frozen=True, eq=False)
class Plan:
    """What :func:`plan_configurations` chose, with the index before and after.

    ``configurations`` ``(k, n)``; ``chosen`` their rows in the candidates; ``random_chosen``
    the random baseline's rows (``k`` drawn without replacement); ``index`` the maximised
    index's name; ``before``/``greedy``/``after``: every index of :data:`INDEX_NAMES` for the
    random set, the greedy set and the exchanged set. ``parameters``: the names of the
    parameters the candidates can identify (scored); ``held``: the others (dependent, held at
    nominal). ``std_before``/``std_after`` ``(len(parameters),)``: predicted standard
    deviations in the parameters' units (m, rad) for the noise given. ``swaps``: exchanges
    made after the greedy start.
    """

    configurations: np.ndarray
    chosen: np.ndarray
    random_chosen: np.ndarray
    index: str
    before: dict
    greedy: dict
    after: dict
    parameters: tuple[str, ...]
    held: tuple[str, ...]
    std_before: np.ndarray
    std_after: np.ndarray
    swaps: int


def candidate_configurations(limits, count: int, rng: np.random.Generator) -> np.ndarray:
    """``(count, n)`` configurations drawn uniformly within ``limits`` ``(n, 2)``."""
    lim = np.asarray(limits, dtype=float)
    if lim.ndim != 2 or lim.shape[1] != 2 or not np.all(np.isfinite(lim)) \
            or np.any(lim[:, 0] > lim[:, 1]):
        raise ShapeError(f"joint limits: expected finite (n, 2) rows lower <= upper, got "
                         f"{lim.tolist()}")
    if count < 1:
        raise ShapeError(f"candidate count must be at least 1, got {count}")
    short = memory_shortfall(8.0 * count * lim.shape[0])
    if short:
        raise ParameterError(f"{count} candidates: drawing them {short}", parameter="count")
    return rng.uniform(lim[:, 0], lim[:, 1], size=(count, lim.shape[0]))


def _score(info: np.ndarray, index: str, configurations: int) -> np.ndarray:
    return indices_from_eigenvalues(np.linalg.eigvalsh(info), configurations)[index]


def _greedy(blocks: np.ndarray, k: int, index: str) -> list[int]:
    count, m = blocks.shape[0], blocks.shape[-1]
    ridge = GREEDY_RIDGE * float(np.mean(np.trace(blocks, axis1=1, axis2=2))) / m
    info = ridge * np.eye(m)
    chosen: list[int] = []
    free = np.ones(count, bool)
    for step in range(k):
        trial = info[None] + blocks[free]
        lam = np.linalg.eigvalsh(trial)
        score = indices_from_eigenvalues(lam, step + 1)[index]
        if not np.any(score > 0):  # the set cannot see every parameter yet: log det instead
            score = np.sum(np.log(np.maximum(lam, ridge * 1e-3)), axis=-1)
        pick = int(np.flatnonzero(free)[int(np.argmax(score))])
        chosen.append(pick)
        free[pick] = False
        info = info + blocks[pick]
    return chosen


def _exchange(blocks: np.ndarray, chosen: list[int], index: str,
              max_swaps: int) -> tuple[list[int], int]:
    chosen = list(chosen)
    k = len(chosen)
    info = blocks[chosen].sum(axis=0)
    best = float(_score(info, index, k))
    swaps = 0
    while swaps < max_swaps:
        out_set = np.array(chosen)
        free = np.setdiff1d(np.arange(blocks.shape[0]), out_set)
        if free.size == 0:
            break
        top, pair = best, None
        for pos, out in enumerate(out_set):
            trial = (info - blocks[out])[None] + blocks[free]
            score = _score(trial, index, k)
            j = int(np.argmax(score))
            if score[j] > top:
                top, pair = float(score[j]), (pos, int(free[j]))
        if pair is None or top <= best * (1 + EXCHANGE_RTOL):
            break
        pos, new = pair
        info = info - blocks[chosen[pos]] + blocks[new]
        chosen[pos] = new
        best = top
        swaps += 1
    return chosen, swaps


def choose_configurations(blocks, k: int, index: str, *, max_swaps: int = 1000):
    """Greedy start, then Fedorov exchanges (see the module), on per-candidate information
    blocks ``(N, m, m)`` (``J_i^T J_i``, scaled). Returns the greedy rows, the exchanged rows
    ``(k,)`` and the number of swaps made."""
    blocks = np.asarray(blocks, dtype=float)
    if blocks.ndim != 3 or blocks.shape[1] != blocks.shape[2]:
        raise ShapeError(f"information blocks: expected (N, m, m), got {blocks.shape}")
    if not 1 <= k <= blocks.shape[0]:
        raise ShapeError(f"k = {k}: choose between 1 and the {blocks.shape[0]} candidates")
    with single_threaded():
        greedy = _greedy(blocks, k, index)
        chosen, swaps = _exchange(blocks, greedy, index, max_swaps)
    return np.array(greedy), np.array(chosen), swaps


def plan_configurations(model, params, structure: StructureLike, candidates, k: int, *,
                        index: str = "O1", measurement: str = "pose",
                        position_sigma: float = 5e-5, rotation_sigma: float = 1.7e-4,
                        length: float | None = None, max_swaps: int = 1000,
                        seed: int = 0) -> Plan:
    """Choose ``k`` of ``candidates`` ``(N, n)`` maximising ``index`` (one of
    :data:`INDEX_NAMES`) of ``model``'s identification Jacobian at ``params``, by a greedy
    start and Fedorov exchanges (see the module). The index is computed on the parameters the
    candidates can identify (a column-pivoted QR of all the candidates' Jacobian; the others
    are reported as ``held``). ``measurement``: ``"pose"`` or ``"position"`` (of the tool
    origin). ``position_sigma`` (m) and ``rotation_sigma`` (rad): measurement noise, for the
    predicted standard deviations. ``length``: the L of the rows (default: the chain's
    characteristic length). ``seed`` draws the random baseline.

    Raises :class:`~kinmodels.errors.ShapeError` for bad candidates or ``k`` and
    :class:`~kinmodels.errors.ParameterError` for an unknown index.
    """
    if index not in INDEX_NAMES:
        raise ParameterError(f"unknown observability index {index!r}; choose one of "
                             f"{', '.join(INDEX_NAMES)}", parameter="index")
    cand = np.asarray(candidates, dtype=float)
    n = len(model.joint_kinds(structure))
    if cand.ndim != 2 or cand.shape[1] != n or not np.all(np.isfinite(cand)):
        raise ShapeError(f"candidates: expected finite readings of shape (N, {n}), got "
                         f"{cand.shape}")
    rows = 6 if measurement == "pose" else 3
    if not 1 <= k <= cand.shape[0]:
        raise ShapeError(f"k = {k}: choose between 1 and the {cand.shape[0]} candidates")
    short = memory_shortfall(plan_memory(cand.shape[0], len(model.parameter_names(structure)),
                                         rows))
    if short:
        raise ParameterError(f"{cand.shape[0]} candidates: a plan of them {short}",
                             parameter="candidates")
    if length is None:
        length = model.to_screw(params, structure).characteristic_length()
    jac = identification_jacobian(model, params, cand, structure, length=length,
                                  measurement=measurement)
    units = length_scales(model, structure, length)
    names = model.parameter_names(structure)
    keep = np.sort(independent_columns(jac, numerical_rank(jac)[0]))
    if k * rows < keep.size:
        raise ShapeError(f"k = {k} configurations give {k * rows} rows for the {keep.size} "
                         f"identifiable parameters; choose k >= {-(-keep.size // rows)}")
    jac = jac[:, keep]
    scales = np.linalg.norm(jac, axis=0) / np.sqrt(cand.shape[0])
    blocks_rows = (jac / scales).reshape(cand.shape[0], rows, keep.size)
    blocks = np.einsum("cri,crj->cij", blocks_rows, blocks_rows)

    rng = np.random.default_rng(seed)
    random_chosen = np.sort(rng.choice(cand.shape[0], size=k, replace=False))
    greedy, chosen, swaps = choose_configurations(blocks, k, index, max_swaps=max_swaps)

    def all_indices(sel):
        lam = np.linalg.eigvalsh(blocks[sel].sum(axis=0))
        return {key: float(v) for key, v in indices_from_eigenvalues(lam, len(sel)).items()}

    noise = row_noise(k, measurement=measurement, position_sigma=position_sigma,
                      rotation_sigma=rotation_sigma, length=length)

    def stds(sel):
        sub = jac.reshape(cand.shape[0], rows, keep.size)[sel].reshape(-1, keep.size)
        return predicted_standard_deviations(sub, noise, units[keep])

    held = tuple(name for i, name in enumerate(names) if i not in set(keep.tolist()))
    return Plan(configurations=cand[chosen], chosen=chosen, random_chosen=random_chosen,
                index=index, before=all_indices(random_chosen), greedy=all_indices(greedy),
                after=all_indices(chosen), parameters=tuple(names[i] for i in keep),
                held=held, std_before=stds(random_chosen), std_after=stds(chosen),
                swaps=swaps)
