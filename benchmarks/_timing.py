"""Timing shared by the benchmarks (run them as scripts: ``python benchmarks/bench_fk.py``)."""

import time

import numpy as np


def best_time(fn, repeats: int) -> float:
    """The shortest wall time of ``repeats`` calls of ``fn`` (seconds): the least disturbed."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def best_times_interleaved(fns, repeats: int) -> list[float]:
    """The shortest wall time of each of ``fns`` over ``repeats`` rounds, each round calling
    every function once in turn: a slow spell of a shared machine lands on all of them, so
    their ratios hold where separate runs of best-of-``repeats`` drift apart."""
    best = [np.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            start = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - start)
    return best


def median_times_interleaved(fns, rounds: int) -> list[float]:
    """The median wall time of each of ``fns`` over ``rounds`` rounds, each round calling
    every function once in turn (as :func:`best_times_interleaved`)."""
    times = [[] for _ in fns]
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            start = time.perf_counter()
            fn()
            times[i].append(time.perf_counter() - start)
    return [float(np.median(t)) for t in times]
