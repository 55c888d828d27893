"""Work that is the same in every model's cell of a run, computed once per run.

Mapping a partner's parameters into the model under test starts with the partner's own
parameters of the drawn chain, their canonical chain and their forward kinematics at the
drawn configurations. Every model's equivalence cell draws the same geometries and the same
configurations (both are seeded by seed, property and family only), so that part is the same
in the cell of every model, and a sweep over thirteen models used to compute it thirteen
times; likewise the perturbed chains of every model's proportionality cell. :class:`PartnerMemo`
keeps them per process and, when given a directory, shares them between the forked processes
of one run through files there: keyed by the exact bytes of the inputs (and the partner's
name), so an entry is only ever reused for the very same inputs (a model's methods are pure
functions of their arguments, the contract every plugin follows). Only the partners' own
calls and the harness's own geometry are kept; the calls of the model under test always
run.
"""

from __future__ import annotations

import hashlib
import os
import pickle
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from kinmodels.errors import KinmodelsError

#: The partner model whose code this process runs now (``None``: the model under test's or
#: the harness's), so that a time limit striking in it names it (:func:`partner_running`).
running: str | None = None
#: Set by a worker process: called with the partner's name when its code starts and ``None``
#: when it ends, so that the pool, which cannot read this process's variables, can name the
#: partner whose code hung or crashed its worker.
on_running = None


@contextmanager
def partner_running(name: str):
    """Marks partner ``name``'s code as running (:data:`running`) for the ``with`` block."""
    global running
    previous, running = running, name
    if on_running:
        on_running(name)
    try:
        yield
    finally:
        running = previous
        if on_running:
            on_running(previous)


#: Entries kept in a process's own memory (each a few kilobytes): more than one run's
#: equivalence draws (5 families x ~30 geometries x a dozen partners).
MEMORY_ENTRIES = 4096


@dataclass(frozen=True)
class PartnerSide:
    """A partner model's own results for a chain at configurations ``q``: ``structure``
    and ``params`` (None with ``error`` if it cannot express the chain), its ``forward``
    poses and ``canonical`` chain (None with ``forward_error`` / ``canonical_error``)."""

    structure: object = None
    params: object = None
    canonical: object = None
    forward: object = None
    error: str | None = None
    canonical_error: str | None = None
    forward_error: str | None = None


def chain_bytes(chain) -> tuple:
    """The exact numbers of ``chain``, for a key."""
    return (chain.structure.encode(), np.asarray(chain.axes).tobytes(),
            np.asarray(chain.points).tobytes(), np.asarray(chain.tool).tobytes())


def _key(namespace: str, parts) -> str:
    digest = hashlib.sha256()
    for part in (namespace.encode(), *parts):
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return digest.hexdigest()


def _array_bytes(a) -> tuple:
    a = np.ascontiguousarray(a, dtype=float)
    return a.tobytes(), str(a.shape).encode()


def partner_side(other, chain, q, name: str | None = None) -> PartnerSide:
    """``other``'s own results for ``chain`` at ``q``, computed (in the order the mapping
    needs them: structure and parameters, canonical chain, then forward kinematics), its
    code marked as partner ``name``'s (default ``other.name``) while it runs."""
    with partner_running(name or other.name):
        return _partner_side(other, chain, q)


def _partner_side(other, chain, q) -> PartnerSide:
    try:
        structure = other.structure_for(chain)
        params = other.from_screw(chain)
    except KinmodelsError as exc:
        return PartnerSide(error=str(exc))
    canonical = forward = canonical_error = forward_error = None
    try:
        canonical = other.to_screw(params, structure)
    except KinmodelsError as exc:
        canonical_error = str(exc)
    try:
        forward = other.forward(params, q, structure)
    except KinmodelsError as exc:
        forward_error = str(exc)
    return PartnerSide(structure, params, canonical, forward, None, canonical_error,
                       forward_error)


class PartnerMemo:
    """:func:`partner_side` remembered: in this process, and in ``directory`` if given
    (written atomically, so that a process reading it sees a whole entry or none)."""

    def __init__(self, directory: str | None = None, *, enabled: bool = True):
        self.directory, self.enabled = directory, enabled
        self._memory: dict[str, PartnerSide] = {}
        self.hits = self.misses = 0

    def side(self, name: str, other, chain, q) -> PartnerSide:
        """:func:`partner_side` of partner ``name`` (the model ``other``)."""
        return self.remembered("side", (name.encode(), *chain_bytes(chain), *_array_bytes(q)),
                               lambda: partner_side(other, chain, q, name))

    def perturbed(self, chain, direction, size: float):
        """:func:`kinmodels.kinematics.sampling.perturb_chain` (harness-side work: every model's
        proportionality cell perturbs the same geometries along the same directions)."""
        from kinmodels.kinematics.sampling import perturb_chain

        key = (*chain_bytes(chain), *_array_bytes(direction), np.float64(size).tobytes())
        return self.remembered("perturbed", key, lambda: perturb_chain(chain, direction, size))

    def remembered(self, namespace: str, parts, compute):
        """``compute()``, or what it returned for the same ``namespace`` and key ``parts``
        (byte strings) before, here or in another process sharing the directory."""
        if not self.enabled:  # nothing would be asked twice: keys cost more than they save
            return compute()
        key = _key(namespace, parts)
        found = self._memory.get(key)
        if found is None and self.directory:
            found = self._read(key)
        if found is None:
            self.misses += 1
            found = compute()
            self._write(key, found)
        else:
            self.hits += 1
        if len(self._memory) >= MEMORY_ENTRIES:
            self._memory.clear()
        self._memory[key] = found
        return found

    def _path(self, key: str) -> str:
        return os.path.join(self.directory, key + ".pickle")

    def _read(self, key: str):
        try:
            with open(self._path(key), "rb") as f:
                return pickle.load(f)
        except (OSError, EOFError, pickle.UnpicklingError):
            return None

    def _write(self, key: str, value) -> None:
        if not self.directory:
            return
        try:
            data = pickle.dumps(value)
        except Exception:  # noqa: BLE001 - a plugin's object that cannot be pickled
            return
        path = self._path(key)
        tmp = f"{path}.{os.getpid()}.tmp"  # one writer per process: a name of its own
        try:
            with open(tmp, "wb") as f:
                f.write(data)
            os.replace(tmp, path)
        except OSError:  # a full or vanished directory: the memo is an optimisation only
            pass


#: The memo of this process; a pool sets its directory for its children.
memo = PartnerMemo()


def share_through(directory: str | None, *, enabled: bool = True) -> None:
    """Make this process's memo (and that of the processes it forks) use ``directory``, or
    remember nothing if not ``enabled``."""
    global memo
    memo = PartnerMemo(directory, enabled=enabled)
