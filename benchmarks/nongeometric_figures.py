"""The figures of docs/non-geometric.md, from the page's own commands.

    python benchmarks/nongeometric_figures.py [--seeds 1,2,3,4,5] [--base mdh] [--check]

Runs, in process and in a temporary folder, the page's ``kinmodels simulate`` of the UR10 job
(compliance, backlash, 5 kg for identification and 12 kg held out) once per seed, and its
``kinmodels calibrate`` for BASE, BASE+backlash, BASE+compliance and BASE+compliance+backlash
(each with ``--json`` added, to read the estimates; the figures are those the command prints).
Per seed and model it prints the held-out position RMS against the floor ``sqrt(3) sigma``
and against the noise drawn (the held-out RMS of the same readings simulated without noise,
``--position-noise 0 --orientation-noise 0``, same seed), the largest ``|value - truth| / std``
of the recovered compliances and backlashes (the truth from ``STEM.truth-params.json``), and
the solver's evaluations; then the range of each over the seeds, as the page's table gives
it. ``--check`` compares that table with the page's (docs_figures.ROUNDOFF_UNITS of the last
printed digit). The thermal job's figures sit beside their commands on the page and run in
tests/test_docs_pages.py.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from docs_figures import DOCS, ROUNDOFF_UNITS, last_digit, run  # noqa: E402

PAGE = DOCS / "non-geometric.md"
SIGMA = 2e-5  # metres: the job's --position-noise 0.02mm
FLOOR = np.sqrt(3) * SIGMA
#: The page's commands, {seed} and {model} filled in by the script (seed 1 on the page).
SIMULATE = ("kinmodels simulate --robot ur10 -o job.csv --count 150 --test-count 100 "
            "--marker t=0,0,100[mm] --position-noise 0.02mm --orientation-noise 2e-5 "
            "--seed {seed} --payload 5,50,0,100[mm] --test-payload 12,0,50,150[mm] "
            "--compliance 1e-6,1e-6,1.5e-6,2e-6,2e-6,2e-6 --backlash 0.01deg")
CALIBRATE = ("kinmodels calibrate {model} --robot ur10 --measurements job.csv "
             "--marker t=0,0,100[mm] --position-noise 0.02mm --orientation-noise 2e-5")
EFFECTS = ("", "+backlash", "+compliance", "+compliance+backlash")
COLUMNS = ("held-out RMS / floor", "/ noise drawn", "max \\|z\\| compliances",
           "max \\|z\\| backlash", "evaluations")


def _held_out_rms(csv: Path) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(N, 3)`` m of a measurement file's held-out rows, and the rows' mask."""
    rows = np.genfromtxt(csv, delimiter=",", names=True, dtype=None, encoding=None)
    test = rows["set"] == "test"
    return np.column_stack([rows[c] for c in ("x", "y", "z")])[test], test


def _must(command: str, cwd: Path) -> str:
    code, output = run(command, cwd)
    if code != 0:
        raise SystemExit(f"{command}: exit {code}\n{output}")
    return output


def seed_figures(seed: int, base: str, cwd: Path) -> dict[str, tuple[float, ...]]:
    """``{model: (RMS/floor, RMS/drawn, max|z| compliance, max|z| backlash, nfev)}``."""
    _must(SIMULATE.format(seed=seed), cwd)
    clean = SIMULATE.format(seed=seed).replace("job.csv", "clean.csv").replace(
        "--position-noise 0.02mm --orientation-noise 2e-5",
        "--position-noise 0 --orientation-noise 0")
    _must(clean, cwd)
    noisy, _ = _held_out_rms(cwd / "job.csv")
    exact, _ = _held_out_rms(cwd / "clean.csv")
    drawn = float(np.sqrt(np.mean(np.sum((noisy - exact) ** 2, axis=1))))
    truth = json.loads((cwd / "job.truth-params.json").read_text())["nongeometric_si"]
    true_c = np.array(truth["compliance"]) * 1e6  # the model's unit: urad per N m
    true_b = np.array(truth["backlash"])
    out = {}
    for effect in EFFECTS:
        model = base + effect
        _must(f"{CALIBRATE.format(model=model)} --json {model}.json", cwd)
        result = json.loads((cwd / f"{model}.json").read_text())
        rms = result["validation"]["after"]["position_rms"]
        z = {"compliance": [], "backlash": []}
        for e in result["estimates"]:
            name = e["name"].rstrip("0123456789")
            if name in z and e["status"] == "identified":
                true = (true_c if name == "compliance" else true_b)[int(e["name"][len(name):]) - 1]
                z[name].append(abs(e["value"] - true) / e["std"])
        out[model] = (rms / FLOOR, rms / drawn, max(z["compliance"], default=np.nan),
                      max(z["backlash"], default=np.nan), float(result["nfev"]))
        print(f"{seed:4d} {model:26s}{rms * 1e3:9.4f}{rms / FLOOR:8.3f}{rms / drawn:8.3f}"
              f"{out[model][2]:9.2f}{out[model][3]:9.2f}{result['nfev']:6d}", flush=True)
    return out


def ranges(per_seed: list[dict]) -> dict[str, list[str]]:
    """``{model: ["lo–hi", ...]}`` per column of the page's table: two decimals, and the
    evaluations as integers."""
    table = {}
    for model in per_seed[0]:
        a = np.array([row[model] for row in per_seed])
        table[model] = ["" if np.isnan(col).all() else f"{np.nanmin(col):.2f}–{np.nanmax(col):.2f}"
                        for col in a[:, :4].T] + [f"{a[:, 4].min():.0f}–{a[:, 4].max():.0f}"]
    return table


def page_table() -> dict[str, list[str]]:
    """The page's seed table (the one headed by COLUMNS[0]): ``{model: [cell, ...]}``."""
    lines = PAGE.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if COLUMNS[0] in line and line.startswith("|"))
    table = {}
    for line in lines[start + 2:]:
        m = re.match(r"^\| `([^`]+)` \|(.*)\|\s*$", line)
        if not m:
            break
        table[m.group(1)] = [c.strip() for c in m.group(2).split("|")]
    return table


def compare(printed: dict, page: dict) -> list[str]:
    problems = []
    for model, cells in printed.items():
        if model not in page:
            problems.append(f"{model}: not in the page's table")
            continue
        if len(page[model]) != len(cells):
            problems.append(f"{model}: the page has {len(page[model])} columns, not {len(cells)}")
            continue
        for column, mine, theirs in zip(COLUMNS, cells, page[model]):
            pairs = list(zip(re.split("[–-]", mine) if mine else [],
                             re.split("[–-]", theirs) if theirs else []))
            if (not mine) != (not theirs) or not all(
                    abs(float(m) - float(t)) <= ROUNDOFF_UNITS * last_digit(t) * (1 + 1e-9)
                    for m, t in pairs):
                problems.append(f"{model}, {column}: printed {mine!r}, the page says {theirs!r}")
    return problems


def torque_change(seed: int, cwd: Path) -> str:
    """How much the joint torques at the true (deflected) positions differ from those at the
    readings, where the model evaluates them: the largest change over the job's readings, as
    a fraction of the largest torque."""
    from kinmodels.model.registry import load_registry
    from kinmodels.robots import resolve_nominal

    _must(SIMULATE.format(seed=seed), cwd)
    rows = np.genfromtxt(cwd / "job.csv", delimiter=",", names=True, dtype=None, encoding=None)
    q = np.column_stack([rows[f"q{i}"] for i in range(1, 7)])
    mass = rows["payload_masskg"]
    com = np.column_stack([rows[f"payload_{a}m"] for a in "xyz"])
    truth = json.loads((cwd / "job.truth-params.json").read_text())["nongeometric_si"]
    torques = resolve_nominal(load_registry().robot("ur10")).torques
    tau = np.asarray(torques(q, mass, com))
    moved = np.asarray(torques(q - np.array(truth["compliance"]) * tau, mass, com))
    return (f"torques at the deflected positions differ from those at the readings by at most "
            f"{np.max(np.abs(moved - tau)) / np.max(np.abs(tau)):.1e} of the largest torque "
            f"({np.max(np.abs(tau)):.0f} N m; seed {seed}, {len(q)} readings)")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--torque-change", action="store_true",
                        help="only: the torques' change by the deflections they cause (seed 1)")
    parser.add_argument("--seeds", default="1,2,3,4,5")
    parser.add_argument("--base", default="mdh", help="any lower-pair serial-link convention")
    parser.add_argument("--check", action="store_true", help="compare with the page's table")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    if args.torque_change:
        with tempfile.TemporaryDirectory(prefix="nongeometric-") as tmp:
            print(torque_change(seeds[0], Path(tmp)))
        return
    print(f"UR10, compliance + backlash, floor sqrt(3) sigma = {FLOOR * 1e3:.4f} mm")
    print(f"{'seed':>4s} {'model':26s}{'RMS mm':>9s}{'/floor':>8s}{'/drawn':>8s}"
          f"{'max|z| c':>9s}{'max|z| b':>9s}{'nfev':>6s}")
    with tempfile.TemporaryDirectory(prefix="nongeometric-") as tmp:
        per_seed = [seed_figures(seed, args.base, Path(tmp)) for seed in seeds]
    table = ranges(per_seed)
    print(f"\nseeds {args.seeds}:\n\n| model | " + " | ".join(COLUMNS) + " |")
    print("| --- " * (len(COLUMNS) + 1) + "|")
    for model, cells in table.items():
        print(f"| `{model}` | " + " | ".join(cells) + " |")
    if args.check:
        problems = compare(table, page_table())
        print("\n" + ("\n".join(problems) if problems else f"the page's table agrees ({PAGE})"))
        raise SystemExit(1 if problems else 0)


if __name__ == "__main__":
    main()
