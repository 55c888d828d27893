"""Tall Jacobians held block by block: what a fit of many readings needs of its Jacobian
without the whole matrix in memory.

A least-squares step, the choice of unknowns, the combinations held unknowns are identified
as, the covariance and the condition number depend on a Jacobian ``J`` ``(m, n)`` only through
``J^T J`` and ``J^T f``, that is through the R factor of ``[J | f]``, ``(n + 1, n + 1)``.
That factor is accumulated over blocks of rows, ``R <- R of [R; B]`` per block ``B``
(Golub and Van Loan, *Matrix computations*, 4th ed., sec. 5.2 and 6.5.3, updating a QR
factorisation by rows); Householder QR is columnwise backward stable (Higham, *Accuracy and
stability of numerical algorithms*, thm. 19.4), so a column 1e-11 of the largest keeps its
relative accuracy, as in one QR of the whole matrix. Only the readings' leverages need the
rows one by one, and they are streamed again.

Memory: one block of rows, ``BLOCK_READINGS`` readings at a time, instead of the ~90 bytes per
Jacobian entry of a dense fit (12.6 GB for 10^6 point readings of a 6-joint arm).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from kinmodels.errors import CalibrationError

#: Readings per block of a tall Jacobian: 16384 point readings of 48 unknowns are 19 MB per
#: copy of the block; the fit of a block costs the same per reading as the fit of all of them
#: (the blocks are large enough for numpy's vectorised arithmetic to dominate).
BLOCK_READINGS = 16_384


@dataclass(frozen=True, eq=False)
class RowBlocks:
    """A Jacobian ``(rows, columns)`` given by its rows in blocks: ``blocks()`` yields arrays
    ``(b, columns)`` in row order that together hold all ``rows``, computing each when asked
    (and may be asked again)."""

    rows: int
    columns: int
    blocks: Callable[[], Iterator[np.ndarray]]

    @property
    def shape(self) -> tuple[int, int]:
        return self.rows, self.columns

    def __iter__(self):
        start = 0
        for block in self.blocks():
            yield start, block
            start += len(block)
        if start != self.rows:
            raise CalibrationError(f"the Jacobian's blocks hold {start} rows, not {self.rows}")


def _finite(block: np.ndarray, start: int, where: str) -> np.ndarray:
    block = np.asarray(block, dtype=float)
    if not np.all(np.isfinite(block)):
        i, j = np.unravel_index(int(np.argmax(~np.isfinite(block))), block.shape)
        raise CalibrationError(f"the Jacobian is not finite at {where} (entry ({start + i}, {j}) "
                               f"is {block[i, j]}): a derivative of the model overflowed or "
                               "divided by zero there")
    return block


def stacked_r(blocks: RowBlocks, f: np.ndarray | None = None, weights: np.ndarray | None = None,
              where: str = "the solution") -> np.ndarray:
    """The R factor ``(n + 1, n + 1)`` of ``[W J | f]`` (``(n, n)`` of ``W J`` without
    ``f``), ``J`` ``(m, n)`` the stacked ``blocks``, ``f`` ``(m,)``, ``W`` the diagonal of row
    ``weights`` ``(m,)`` (default 1). Needs ``m >= n + 1``. A Jacobian entry that is not finite
    is a :class:`~kinmodels.errors.CalibrationError` naming it (and ``where``)."""
    width = blocks.columns + (f is not None)
    r = np.zeros((0, width))
    for start, block in blocks:
        block = _finite(block, start, where)
        stop = start + len(block)
        if weights is not None:
            block = block * weights[start:stop, None]
        if f is not None:
            block = np.column_stack([block, f[start:stop]])
        r = np.linalg.qr(np.vstack([r, block]), mode="r")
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

    @property
    def shape(self) -> tuple[int, int]:
        return self.blocks.shape

    @classmethod
    def of(cls, blocks: RowBlocks) -> "TallJacobian":
        return cls(stacked_r(blocks), blocks)


def leverages(blocks: RowBlocks, columns, v: np.ndarray, s: np.ndarray, rows: int
              ) -> np.ndarray:
    """The leverage ``(rows,)`` of each of the first ``rows`` rows of ``J[:, columns]``, the
    stacked ``blocks``, from that matrix's SVD ``s`` ``(p,)``, ``v`` ``(n, p)`` (the kept
    singular values and their right vectors): ``h_i = |J_i V / s|^2``, the diagonal of the hat
    matrix ``U U^T``."""
    out = np.empty(rows)
    columns = np.asarray(columns, dtype=int)
    for start, block in blocks:
        if start >= rows:
            break
        stop = min(start + len(block), rows)
        u = block[:stop - start][:, columns] @ (v / s)
        out[start:stop] = np.einsum("ij,ij->i", u, u)
    return out
