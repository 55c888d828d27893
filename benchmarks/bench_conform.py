"""``kinmodels conform``: the cells of the named models measured serially in one process as
before (shrinking that draws without bound, every partner model's own side of equivalence
recomputed in every cell) and as now (a bound on the shrinker's draws, partner sides
remembered), the same verdicts checked; then the cells on the worker pool (a fork per cell,
longest first) and the whole command end to end. CPU seconds of this process (the machine
may be shared) and wall seconds. Run: ``python benchmarks/bench_conform.py [MODEL...]``.

The pool's ratio is bounded by the cores and by its longest cell; its overhead is what the
ratio falls short of that bound.
"""

import resource
import subprocess
import sys
import time
from dataclasses import replace

from kinmodels.conformance import partner_memo
from kinmodels.conformance.cells import Options, equivalence_partners, measure_cell
from kinmodels.conformance.pool import available_cores, plan_cells, run_local

from kinmodels.model.registry import load_registry

#: A draw budget no failing cell reaches: shrinking as it was before the bound.
UNBOUNDED_DRAWS = 10**9


class _Forgetful(partner_memo.PartnerMemo):
    """A memo that remembers nothing: every cell computes the partners' sides itself."""

    def side(self, name, other, chain, q):
        return partner_memo.partner_side(other, chain, q)


def _serial(registry, tasks, options):
    """(CPU s, wall s, longest cell wall s, pass counts) of the cells measured here."""
    cpu, wall, longest, counts = time.process_time(), time.perf_counter(), 0.0, []
    for t in tasks:
        start = time.perf_counter()
        c = measure_cell(registry.model(t.model), t.property, t.family, options, registry)
        longest = max(longest, time.perf_counter() - start)
        counts.append((c.passed, c.total))
    return time.process_time() - cpu, time.perf_counter() - wall, longest, counts


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main(models) -> None:
    registry = load_registry()
    options = Options(others=equivalence_partners(registry.models))
    tasks = plan_cells(registry, models, options)
    partner_memo.memo = _Forgetful()
    before = _serial(registry, tasks, replace(options, shrink_draws=UNBOUNDED_DRAWS))
    # as the pool does: with one model no cell asks what another computed
    partner_memo.memo = partner_memo.PartnerMemo(enabled=len(set(models)) > 1)
    after = _serial(registry, tasks, options)
    same = "same pass counts" if before[3] == after[3] else "PASS COUNTS DIFFER"
    print(f"{' '.join(models)}: {len(tasks)} cells serially in process: before "
          f"{before[0]:.2f} CPU s ({before[1]:.2f} s wall), now {after[0]:.2f} CPU s "
          f"({after[1]:.2f} s wall): {before[0] / after[0]:.2f}x CPU; {same}")
    partner_memo.memo = partner_memo.PartnerMemo()
    workers = available_cores()
    children = _children_cpu()
    start = time.perf_counter()
    run_local(tasks, registry, options, workers=workers)
    pooled = time.perf_counter() - start
    bound = max(after[1] / workers, after[2])
    print(f"pool of {workers}: {pooled:.2f} s wall, {_children_cpu() - children:.2f} CPU s in "
          f"its workers: {after[1] / pooled:.2f}x the serial wall time (ideal "
          f"{after[1] / bound:.2f}x; longest cell {after[2]:.2f} s)")
    children = _children_cpu()
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "kinmodels", "conform", *models], check=False,
                   capture_output=True)
    print(f"kinmodels conform {' '.join(models)} (defaults): "
          f"{time.perf_counter() - start:.2f} s wall, {_children_cpu() - children:.2f} CPU s "
          "end to end")


if __name__ == "__main__":
    main(sys.argv[1:] or ["dh"])
