"""Tall Jacobians held block by block: what a fit of many readings needs of its Jacobian
without the whole matrix in memory.

A least-squares step, the choice of unknowns, the combinations held unknowns are identified
as, the covariance and the condition number depend on a Jacobian ``J`` ``(m, n)`` only through
``J^T J`` and ``J^T f``, that is through the R factor of ``[J | f]``, ``(n + 1, n + 1)``.
That factor is accumulated over blocks of rows, ``R <- R of [R; R_B]`` per block ``B``, its
own R factor ``R_B`` by a tall-skinny QR (:func:`block_r`) (Golub and Van Loan, *Matrix
computations*, 4th ed., sec. 5.2 and 6.5.3, updating a QR factorisation by rows);
Householder QR is columnwise backward stable (Higham, *Accuracy and stability of numerical
algorithms*, thm. 19.4), so a column 1e-11 of the largest keeps its relative accuracy, as in
one QR of the whole matrix. Only the readings' leverages need the rows one by one, and they
are streamed again.

Memory: one block of rows, ``BLOCK_READINGS`` readings at a time, instead of the ~90 bytes per
Jacobian entry of a dense fit (12.6 GB for 10^6 point readings of a 6-joint arm).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from kinmodels.errors import CalibrationError

#: Readings per block of a tall Jacobian: 16384 point readings of 48 unknowns are 19 MB per
#: copy of the block; the fit of a block costs the same per reading as the fit of all of them
#: (the blocks are large enough for numpy's vectorised arithmetic to dominate: measured, 1024
#: to 8192 readings a block cost the same per reading, 512 twice as much).
BLOCK_READINGS = 16_384
#: A Jacobian of at least this many rows in two blocks or more is computed by two processes,
#: this one and a forked child, each taking half of the blocks
#: (:func:`kinmodels.io.table_columns.in_two_processes`): the blocks' work is independent,
#: and the two R factors stack into the R of all rows as blocks do.
PARALLEL_ROWS = 100_000
#: The residuals of at least this many rows in two blocks or more are computed so too: the
#: PUMA's 10^6 point readings (3 x 10^6 rows) took 0.66-0.74 s in two processes against
#: 0.78-1.37 s in one; a fit evaluates them a few dozen times. Below, a fork costs more than
#: the half it saves.
PARALLEL_VALUES = 1_000_000


@dataclass(frozen=True, eq=False)
class RowBlocks:
    """A Jacobian ``(rows, columns)`` given by its rows in blocks: ``block(i)`` computes block
    ``i`` ``(sizes[i], columns)`` (and may be asked again), the blocks in row order."""

    columns: int
    sizes: tuple[int, ...]
    block: Callable[[int], np.ndarray]

    @property
    def rows(self) -> int:
        return int(sum(self.sizes))

    def starts(self) -> np.ndarray:
        """The first row of each block ``(blocks,)``."""
        return np.concatenate([[0], np.cumsum(self.sizes)[:-1]]).astype(int)

    def computed(self, i: int, where: str) -> np.ndarray:
        """Block ``i`` as floats, checked: its shape, and every entry finite (else a
        :class:`~kinmodels.errors.CalibrationError` naming the entry and ``where``)."""
        block = np.asarray(self.block(i), dtype=float)
        if block.shape != (self.sizes[i], self.columns):
            raise CalibrationError(f"block {i} of the Jacobian has shape {block.shape}, not "
                                   f"{(self.sizes[i], self.columns)}")
        if not np.all(np.isfinite(block)):
            r, c = np.unravel_index(int(np.argmax(~np.isfinite(block))), block.shape)
            raise CalibrationError(
                f"the Jacobian is not finite at {where} (entry ({self.starts()[i] + r}, {c}) "
                f"is {block[r, c]}): a derivative of the model overflowed or divided by zero "
                "there")
        return block


def _halves(count: int, rows: int, work, parallel_rows: int) -> tuple:
    """``work(indices)`` over the first and the second half of ``count`` blocks of ``rows`` in
    all, the second in a forked child from ``parallel_rows`` rows. A calibration runs its BLAS
    on one thread (:func:`~.fit.calibrate`), and the child inherits that: two processes on two
    cores, not four threads (the QR of a block of 49152 rows by 49 took 99 ms on one thread and
    297 ms on two, on a loaded 2-core machine)."""
    from kinmodels.io.table_columns import in_two_processes

    half = (count + 1) // 2
    return in_two_processes(work, range(half), range(half, count),
                            parallel=count >= 2 and rows >= parallel_rows)


def stacked_values(sizes: tuple[int, ...], value: Callable[[int], np.ndarray]) -> np.ndarray:
    """``value(i)`` ``(sizes[i],)`` of every block, end to end ``(sum(sizes),)``: the
    residuals of many readings, the second half of the blocks computed by a forked child
    from :data:`PARALLEL_VALUES` rows."""
    def over(indices) -> np.ndarray:
        return np.concatenate([np.zeros(0)] + [value(i) for i in indices])

    return np.concatenate(_halves(len(sizes), int(sum(sizes)), over, PARALLEL_VALUES))


#: Rows per leaf of :func:`block_r`'s tall-skinny QR (at least four times the columns): a
#: leaf's Householder QR runs in the cache, where one QR of a whole block of 49152 rows
#: streams it from memory once per column (measured: 38 ms against 56 ms for 49152 by 46).
LEAF_ROWS = 256


def block_r(a: np.ndarray) -> np.ndarray:
    """The R factor ``(min(m, n), n)`` of ``a`` ``(m, n)`` by a tall-skinny QR: the R of each
    leaf of rows (:data:`LEAF_ROWS`, all leaves in one stacked QR), then the R of the leaves'
    R factors stacked (Demmel, Grigori, Hoemmen and Langou, *Communication-optimal parallel
    and sequential QR and LU factorizations*, SIAM J. Sci. Comput. 34, 2012: backward stable
    as Householder QR of the whole)."""
    m, n = a.shape
    leaf = max(LEAF_ROWS, 4 * n)
    leaves = m // leaf
    if leaves < 2 or n == 0:
        return np.linalg.qr(a, mode="r")
    head = np.linalg.qr(a[:leaves * leaf].reshape(leaves, leaf, n), mode="r")
    return np.linalg.qr(np.concatenate([head.reshape(-1, n), a[leaves * leaf:]]), mode="r")


def stacked_r(blocks: RowBlocks, f: np.ndarray | None = None, weights: np.ndarray | None = None,
              where: str = "the solution") -> np.ndarray:
    """The R factor ``(n + 1, n + 1)`` of ``[W J | f]`` (``(n, n)`` of ``W J`` without
    ``f``), ``J`` ``(m, n)`` the stacked ``blocks``, ``f`` ``(m,)``, ``W`` the diagonal of row
    ``weights`` ``(m,)`` (default 1). Needs ``m >= n + 1``. A Jacobian entry that is not finite
    is a :class:`~kinmodels.errors.CalibrationError` naming it (and ``where``)."""
    width = blocks.columns + (f is not None)
    starts = blocks.starts()

    def over(indices) -> np.ndarray:
        r = np.zeros((0, width))
        for i in indices:
            block = blocks.computed(i, where)
            rows = slice(starts[i], starts[i] + len(block))
            if weights is not None:
                block = block * weights[rows, None]
            if f is not None:
                block = np.column_stack([block, f[rows]])
            r = np.linalg.qr(np.vstack([r, block_r(block)]), mode="r")
        return r

    halves = _halves(len(blocks.sizes), blocks.rows, over, PARALLEL_ROWS)
    r = np.linalg.qr(np.vstack(halves), mode="r")
    if len(r) < width:
        raise CalibrationError(f"a Jacobian of {blocks.rows} rows has no R factor of "
                               f"{width} columns")
    return r


@dataclass(frozen=True, eq=False)
class TallJacobian:
    """A tall Jacobian ``(rows, columns)`` by its R factor ``r`` ``(columns, columns)``
    (``J^T J = R^T R``: the same column norms, inner products, singular values and right
    singular vectors) and its ``blocks``, the rows again for what needs them one by one."""

    r: np.ndarray
    blocks: RowBlocks


@dataclass(frozen=True, eq=False)
class ReducedRows:
    """A Jacobian ``J`` ``(rows, n)`` and the residuals ``f`` ``(rows,)`` at one point, by the
    R factor ``r`` ``(n + 1, n + 1)`` of ``[J | f]``: all a step of the plain loss needs there
    (``J^T J``, ``J^T f``; of a robust loss, the same of its weighted rows), from a pass over
    the readings made for something else, or for the step itself."""

    r: np.ndarray
    rows: int


def leverages(blocks: RowBlocks, columns, v: np.ndarray, s: np.ndarray, rows: int
              ) -> np.ndarray:
    """The leverage ``(rows,)`` of each of the first ``rows`` rows of ``J[:, columns]``, the
    stacked ``blocks``, from that matrix's SVD ``s`` ``(p,)``, ``v`` ``(n, p)`` (the kept
    singular values and their right vectors): ``h_i = |J_i V / s|^2``, the diagonal of the hat
    matrix ``U U^T``."""
    columns = np.asarray(columns, dtype=int)
    starts = blocks.starts()

    def over(indices) -> np.ndarray:
        out = [np.zeros(0)]
        for i in indices:
            if starts[i] < rows:
                u = blocks.computed(i, "the solution")[:rows - starts[i]][:, columns] @ (v / s)
                out.append(np.einsum("ij,ij->i", u, u))
        return np.concatenate(out)

    return np.concatenate(_halves(len(blocks.sizes), blocks.rows, over, PARALLEL_ROWS))
