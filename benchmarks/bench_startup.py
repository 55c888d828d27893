"""The whole ``kinmodels calibrate`` command, process start to exit, against ``python -c pass``.

    python benchmarks/bench_startup.py [--rounds 5] [--command calibrate|fk|robots]
                                       [--tree DIR ...]   # copies of the package, compared

The job is the smoke test's (tests/cli/test_smoke.py ``puma_job``): 20 PUMA 560 poses
simulated at 0.05 mm and 0.05 mrad of noise (seed 4, within the robot's joint limits), fitted
by ``dh`` at that noise. Each round runs every process once in turn (interleaved, so a slow
spell of a shared machine lands on all of them); the figures are medians over the rounds of
wall time from ``subprocess.run`` to its return. Printed: the median of each process, the
command's minus the interpreter's (what kinmodels costs), and their ratio. The import costs
behind a figure come from ``python -X importtime -m kinmodels calibrate ...`` (the
executable's own start, :func:`kinmodels.cli.run`).

``--tree DIR`` (repeatable): time the commands of each ``DIR/kinmodels`` too (a copy of a
revision with ``plugins`` and ``conformance`` copied in as its subpackages), in the same
rounds, as ``python -S`` with ``PYTHONPATH=DIR:<site-packages>``: the skipped ``site`` would
otherwise install the editable install's finder, which wins over the path. The bare
interpreter is then timed as ``python -S`` too.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

import numpy as np


def make_job(folder: Path) -> Path:
    """The smoke test's measurement file, written into ``folder``."""
    from kinmodels.calibration.simulate import simulate
    from kinmodels.io.measurements import measurements_to_csv
    from kinmodels.robots import BY_NAME

    robot = BY_NAME["puma560"]
    sim = simulate(robot.chain(), count=20, test_count=0, position_noise=5e-5,
                   orientation_noise=5e-5, seed=4, limits=robot.joint_limits())
    path = folder / "job.csv"
    path.write_text(measurements_to_csv(sim.measurements))
    return path


def commands(job: Path, tree: Path | None) -> dict[str, list[str]]:
    """The processes timed, by name: the bare interpreter, then kinmodels' commands."""
    python = [sys.executable] + (["-S"] if tree is not None else [])
    cli = python + ["-m", "kinmodels"]
    return {
        "python -c pass": python + ["-c", "pass"],
        "calibrate": cli + ["calibrate", "dh", "--robot", "puma560", "--measurements", str(job),
                            "--position-noise", "0.05mm", "--orientation-noise", "0.05mrad"],
        "fk": cli + ["fk", "dh", "--robot", "puma560", "--q", "0.1,0.2,0.3,0.4,0.5,0.6"],
        "robots": cli + ["robots"],
    }


def environment(tree: Path | None) -> dict[str, str] | None:
    """The environment of processes importing ``tree``'s kinmodels (``None``: the installed)."""
    if tree is None:
        return None
    site = sysconfig.get_paths()["purelib"]
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(tree.resolve()), site]))


def run(argv: list[str], env: dict[str, str] | None, cwd: str) -> float:
    """Wall time (s) of one process run in ``cwd`` (away from a checkout, whose package the
    interpreter's first path entry would import); a failed one stops the benchmark."""
    start = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited {done.returncode}:\n{done.stderr}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--command", action="append", choices=("calibrate", "fk", "robots"))
    parser.add_argument("--tree", type=Path, action="append", default=[])
    args = parser.parse_args()
    chosen = args.command or ["calibrate"]
    trees = args.tree or [None]
    with tempfile.TemporaryDirectory(prefix="kinmodels-startup-") as tmp:
        job = make_job(Path(tmp))
        timed = {}  # label -> (argv, env)
        for tree in trees:
            every, env = commands(job, tree), environment(tree)
            where = "" if tree is None else f" ({tree})"
            if "python -c pass" not in timed:
                timed["python -c pass"] = (every["python -c pass"], env)
            for name in chosen:
                timed[f"kinmodels {name}{where}"] = (every[name], env)
        times: dict[str, list[float]] = {label: [] for label in timed}
        for _ in range(args.rounds):
            for label, (argv, env) in timed.items():
                times[label].append(run(argv, env, tmp))
    medians = {label: float(np.median(t)) for label, t in times.items()}
    bare = medians["python -c pass"]
    mode = "python -S, kinmodels from each tree" if args.tree else "the installed kinmodels"
    print(f"medians of {args.rounds} interleaved rounds (wall time of the whole process; {mode})")
    for label, m in medians.items():
        extra = ("" if label == "python -c pass" else
                 f"   {m - bare:7.3f} s over the interpreter, {m / bare:6.1f}x python -c pass")
        print(f"  {label:<32} {m:7.3f} s{extra}")


if __name__ == "__main__":
    main()
