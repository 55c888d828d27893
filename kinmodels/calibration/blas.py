"""How many threads BLAS and LAPACK use: one, for the small dense linear algebra of
identification and calibration (SVDs and QRs of a few hundred rows, or of one block of a tall
Jacobian), where on 2 cores a threaded BLAS spends more time starting and synchronising
threads than computing."""

from __future__ import annotations

import contextlib
import sys

_CONTROLLERS: dict = {}


def single_threaded():
    """Context manager limiting BLAS/LAPACK to one thread (threadpoolctl): numpy's, and
    scipy's once a command has loaded it (its wheels carry their own OpenBLAS, which a
    controller made before it was loaded would not see)."""
    try:
        import threadpoolctl
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        return contextlib.nullcontext()
    key = "scipy.linalg" in sys.modules
    if key not in _CONTROLLERS:
        _CONTROLLERS[key] = threadpoolctl.ThreadpoolController()
    return _CONTROLLERS[key].limit(limits=1, user_api="blas")
