"""How kinmodels scales with the number of readings: simulate, parse (CSV and JSON) and
calibrate 10^3 .. 10^6 point readings of the PUMA 560, each step a whole process, timed from
its start to its end, with its peak memory (its own and its forked children's).

    python benchmarks/bench_scale.py              # 10^3 .. 10^6
    python benchmarks/bench_scale.py --max 100000 # 10^3 .. 10^5
    python benchmarks/bench_scale.py --sizes 1000000 --steps simulate "parse csv"

Prints, per step and size, the wall time and peak memory, and the growth per tenfold (time at
N over time at N/10: 10 is linear, 100 quadratic). The goals (issue 16, on a 2-core machine):
calibrate 10^6 readings in <= 60 s and <= 2 GB, parse 10^6 CSV rows in <= 5 s, simulate 10^6
in <= 10 s. Each step runs in its own process, so one step's memory never counts in another's.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PARSE = ("import sys\nfrom kinmodels.io.measurements import load_measurements\n"
         "m = load_measurements(sys.argv[1])\nassert len(m.q) > 0\n")
KINMODELS = [sys.executable, "-m", "kinmodels"]
#: How often the memory of a step's processes is sampled (s).
SAMPLE_EVERY = 0.05


def _tree(pid: int) -> list[int]:
    """``pid`` and its descendants (Linux ``/proc``)."""
    out = [pid]
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as f:
                for child in f.read().split():
                    out += _tree(int(child))
    except OSError:
        pass
    return out


def _pss_kib(pid: int) -> int:
    """The proportional set size of ``pid`` (KiB): its private pages and its share of the
    pages it shares (a forked child's copy-on-write pages are counted once over both)."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as f:
            for line in f:
                if line.startswith("Pss:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def measured(argv: list[str]) -> tuple[float, float]:
    """Wall time (s) and peak memory (MB) of ``argv`` run as a process, exiting on a failure.
    Memory: the larger of the process's peak resident set (ru_maxrss, which sees every
    spike) and the peak of the summed PSS of it and its forked children, sampled every
    :data:`SAMPLE_EVERY` s (a calibration of many readings forks a second process for half of
    each Jacobian pass, whose own memory the first figure does not count)."""
    start = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL)
    peak = 0
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        peak = max(peak, sum(_pss_kib(p) for p in _tree(proc.pid)))
        time.sleep(SAMPLE_EVERY)
    seconds = time.perf_counter() - start
    proc.returncode = code = os.waitstatus_to_exitcode(status)
    if code != 0:
        sys.exit(f"failed (exit {code}): {' '.join(argv)}")
    return seconds, max(peak, usage.ru_maxrss) / 1024  # ru_maxrss: KiB on Linux


def steps(n: int, folder: Path) -> dict[str, list[str]]:
    csv, js = folder / f"sim{n}.csv", folder / f"sim{n}.json"
    return {
        "simulate": [*KINMODELS, "simulate", "--robot", "puma560", "--count", str(n), "--kind",
                     "point", "--model", "mdh", "--seed", "1", "-o", str(csv)],
        "simulate json": [*KINMODELS, "simulate", "--robot", "puma560", "--count", str(n),
                          "--kind", "point", "--model", "mdh", "--seed", "1", "-o", str(js)],
        "parse csv": [sys.executable, "-c", PARSE, str(csv)],
        "parse json": [sys.executable, "-c", PARSE, str(js)],
        "calibrate": [*KINMODELS, "calibrate", "mdh", "--robot", "puma560", "--measurements",
                      str(csv), "--position-noise", "0.05mm", "--json",
                      str(folder / f"cal{n}.json")],
    }


#: The step whose file a step reads: it runs first (and is reported) when not asked for.
NEEDS = {"parse csv": "simulate", "calibrate": "simulate", "parse json": "simulate json"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--max", type=int, default=1_000_000, help="largest count (1e3..)")
    parser.add_argument("--sizes", type=int, nargs="+", metavar="N",
                        help="these counts instead of the tenfold ones up to --max")
    parser.add_argument("--steps", nargs="+", choices=list(steps(1, Path("."))),
                        metavar="STEP", help="only these steps (and the simulation each "
                        f"reads): {', '.join(steps(1, Path('.')))}")
    args = parser.parse_args()
    sizes = args.sizes or [n for n in (1_000, 10_000, 100_000, 1_000_000) if n <= args.max]
    wanted = set(args.steps or steps(1, Path(".")))
    wanted |= {NEEDS[s] for s in wanted if s in NEEDS}
    rows: dict[str, list[tuple[int, float, float]]] = {}
    with tempfile.TemporaryDirectory(prefix="kinmodels-scale-") as tmp:
        for n in sizes:
            for step, argv in steps(n, Path(tmp)).items():
                if step not in wanted:
                    continue
                seconds, mb = measured(argv)
                rows.setdefault(step, []).append((n, seconds, mb))
                print(f"{step:14s} {n:>9,d} readings: {seconds:8.2f} s {mb:8.0f} MB",
                      flush=True)
            if "calibrate" not in wanted:
                continue
            result = json.loads((Path(tmp) / f"cal{n}.json").read_text())
            print(f"{'':14s} calibrated: residual {result['residual_scale']:.4g} x the stated "
                  f"noise, {result['nfev']} evaluations", flush=True)
    print("\ngrowth per tenfold (time at N / time at N/10; 10 = linear)")
    for step, runs in rows.items():
        ratios = [f"{b[1] / a[1]:.1f}x" for a, b in zip(runs, runs[1:])]
        print(f"{step:14s} " + "  ".join(ratios))


if __name__ == "__main__":
    main()
