"""Chain-file loading is linear in the joints: timings at growing sizes, in one run.

    python benchmarks/bench_chain_io.py [--sizes 1000,10000,100000] [--repeats 3]

For each size it writes a chain file of that many revolute joints, times ``load_chain`` (best
of ``repeats``) and prints the time per joint, which stays flat when loading is linear, and its
ratio to the smallest size's. It also times the duplicate-name check the chain used to make
(``list.count`` per name, quadratic) against the set-based one on the same names, up to 10^4
joints (at 10^5 the quadratic one takes minutes).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from _timing import best_time

from kinmodels.io.chain_io import chain_to_dict, load_chain
from kinmodels.kinematics.sampling import random_chain

#: The largest size at which the quadratic check is timed.
QUADRATIC_CHECK_MAX = 10_000


def _document(n: int) -> dict:
    doc = chain_to_dict(random_chain(np.random.default_rng(0), "R"))
    joint = doc["joints"][0]
    doc["joints"] = [dict(joint, name=f"j{i}") for i in range(n)]
    return doc


def _quadratic_duplicates(names: list[str]) -> list[str]:
    return sorted({n for n in names if names.count(n) > 1})


def _linear_duplicates(names: list[str]) -> list[str]:
    seen: set[str] = set()
    return sorted({n for n in names if n in seen or seen.add(n)})


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        base = None
        print(f"{'joints':>8} {'load (s)':>10} {'us/joint':>9} {'vs first':>9}")
        for n in sizes:
            path = Path(tmp) / f"chain{n}.json"
            path.write_text(json.dumps(_document(n)))
            seconds = best_time(lambda p=path: load_chain(p), args.repeats)
            per_joint = seconds / n
            base = base or per_joint
            print(f"{n:>8} {seconds:>10.3f} {per_joint * 1e6:>9.1f} {per_joint / base:>8.2f}x")
    print(f"\n{'joints':>8} {'list.count (s)':>15} {'set (s)':>9} {'ratio':>8}")
    for n in (s for s in sizes if s <= QUADRATIC_CHECK_MAX):
        names = [f"j{i}" for i in range(n)]
        slow = best_time(lambda: _quadratic_duplicates(names), 1)
        fast = best_time(lambda: _linear_duplicates(names), args.repeats)
        print(f"{n:>8} {slow:>15.4f} {fast:>9.5f} {slow / fast:>7.0f}x")


if __name__ == "__main__":
    main()
