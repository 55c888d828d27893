"""Choosing the model from the data: ``select`` over 3 levels x 3 conventions with 5-fold
cross-validation, against one calibration, on the PUMA 560 timing job, in the same run.

    python benchmarks/bench_select.py [--rounds 5] [--models dh,mdh,cpc] [--folds 5]

The job (``benchmarks/calibration_figures.py``'s timing job): the PUMA 560 with 1 mm / 0.1
deg on every DH parameter, one tool point 50 mm / 0 / 100 mm off the flange, 100
identification readings (and 100 held out, not used by the selection), 0.05 mm noise. Timed,
in interleaved rounds (medians; one timing boundary: the library call, no file reading):

* one fit: ``calibrate`` of dh's ``CalibrationProblem`` with nothing cross-validated and no
  lower levels, and its ``identification_time`` (target: at most 0.05 s);
* one calibration as the command runs it: ``calibrate`` of dh's problem with its baselines;
* the selection: ``select`` of one problem per model, giving frames only, joint offsets and
  each model (the geometric level of 3 conventions; frames and offsets are the same for
  every convention and fitted once), each fitted to all readings and to 5 folds (target: at
  most 2 s).

Each timed call starts from the model, the nominal chain, the readings and the options:
``CalibrationProblem.from_measurements`` is inside the boundary, as the setup was inside the
former ``calibrate(model, params, structure, readings, **options)``.

It prints each time and the selection's ratio to one fit.
"""

from __future__ import annotations

import argparse

import numpy as np
from _timing import median_times_interleaved
from calibration_figures import ONE as MARKER
from calibration_figures import SIGMA, puma_timing_readings

from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
from kinmodels.calibration.select import select
from kinmodels.model.registry import load_registry


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--models", default="dh,mdh,cpc")
    parser.add_argument("--folds", type=int, default=5)
    args = parser.parse_args()
    registry = load_registry()
    nominal, sim = puma_timing_readings()
    meas = sim.measurements
    models = [registry.model(n) for n in args.models.split(",")]
    dh = models[0]
    options = FitOptions(sigma_position=SIGMA, markers=MARKER)

    def problem(model, opts=options):
        # the nominal chain: its start is the model's from_screw in its structure_for
        return CalibrationProblem.from_measurements(model, nominal, meas, opts)

    ident = []
    single = options.replace(baselines=False, cross_validation=False)

    def one_fit():
        r = calibrate(problem(dh, single))
        ident.append(r.identification_time)

    def one_calibration():
        calibrate(problem(dh))

    def selection():
        return select([problem(m) for m in models], folds=args.folds)

    selection()  # warm: imports, caches
    fit_t, cal_t, sel_t = median_times_interleaved([one_fit, one_calibration, selection],
                                                    args.rounds)
    sel = selection()
    print(f"PUMA 560 timing job, {args.rounds} interleaved rounds, medians:")
    print(f"  one fit (dh, no baselines, no validation): {fit_t:.4f} s; its identification "
          f"{np.median(ident):.4f} s (target <= 0.05 s)")
    print(f"  one calibration with its baselines:         {cal_t:.4f} s")
    print(f"  select, frames + offsets + {args.models} ({len(sel.candidates)} candidates), "
          f"{args.folds}-fold: {sel_t:.4f} s (target <= 2 s), {sel_t / fit_t:.1f} x one fit")
    print(f"  chosen: {sel.choice.label} ({sel.choice.unknowns} unknowns)")


if __name__ == "__main__":
    main()
