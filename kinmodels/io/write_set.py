"""Several outputs written as a set: all or none.

Each output is first written to a temporary file in its own folder and fsynced (a full disk
or a missing folder fails here, and every output is left as it was); only then are the
temporaries renamed onto their paths, each rename atomic (POSIX ``rename``).
"""

from __future__ import annotations

import os
from pathlib import Path


def stage_atomic(outputs) -> list[tuple[Path, Path]]:
    """Write each ``(path, text)`` of ``outputs`` to a temporary file beside it (fsynced, the
    mode :func:`write_atomic` gives), none renamed yet; returns ``(temporary, path)`` pairs
    for :func:`commit_staged`. On a failure the temporaries already written are removed and
    the :class:`~kinmodels.errors.OutputFileError` raised: no output is touched."""
    if not outputs:
        return []
    from kinmodels.io.chain_io import staged_write  # tempfile's imports: when written

    staged: list[tuple[Path, Path]] = []
    try:
        for path, text in outputs:
            staged.append(staged_write(path, text))
    except BaseException:
        discard_staged(staged)
        raise
    return staged


def discard_staged(staged) -> None:
    """Remove the temporaries of :func:`stage_atomic`."""
    for tmp, _ in staged:
        Path(tmp).unlink(missing_ok=True)


def commit_staged(staged) -> None:
    """Rename each staged temporary onto its path (each rename atomic)."""
    try:
        for k, (tmp, path) in enumerate(staged):
            os.replace(tmp, path)
    except OSError as exc:
        from kinmodels.io.chain_io import _output_error

        discard_staged(staged[k:])
        raise _output_error(path, exc) from None


def write_all_atomic(outputs) -> None:
    """Write every ``(path, text)`` of ``outputs`` or none: all are written to temporaries
    first (a full disk fails there, leaving every output as it was), then renamed."""
    commit_staged(stage_atomic(outputs))
