"""The chunked fit against the one-batch fit of the same 10^4 point readings (PUMA 560, mdh,
0.05 mm): the tall path, its Jacobian accumulated block by block of 2048 readings
(kinmodels.calibration.tall), against the whole Jacobian (trust_region.TALL_MIN_ROWS raised).

    python benchmarks/chunked_vs_batch.py

Prints the largest relative difference of the identified values, and in their standard
deviations, the evaluations and residual scales of both, and exits 1 if a value differs by
more than SAME_VALUES relative (issue 16 asks for 1e-9).
"""
import sys

import numpy as np
from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate, tall, trust_region
from kinmodels.calibration.simulate import simulate
from kinmodels.model.registry import load_registry
from kinmodels.robots import resolve_nominal
#: The bound on the identified values' relative difference, as asked.
SAME_VALUES = 1e-9
reg = load_registry()
robot = reg.robot("puma560")
sim = simulate(robot.chain(), count=10_000, test_count=0, kind="point", seed=1,
               position_noise=5e-5, limits=robot.joint_limits())
def fit():
    return calibrate(CalibrationProblem.from_measurements(
        reg.model("mdh"), resolve_nominal(robot), sim.measurements,
        FitOptions(sigma_position=5e-5)))
tall.BLOCK_READINGS = 2048
chunked = fit()
trust_region.TALL_MIN_ROWS = 10**9
batch = fit()
a = np.array([e.value for e in chunked.estimates])
b = np.array([e.value for e in batch.estimates])
s = np.array([e.std for e in batch.estimates])
ok = np.array([e.status == "identified" for e in batch.estimates])
assert [e.status for e in chunked.estimates] == [e.status for e in batch.estimates]
rel = np.abs(a - b) / np.maximum(np.abs(b), 1e-300)
print("identified", ok.sum(), "max relative difference", rel[ok].max(),
      "max |diff|/std", (np.abs(a - b) / s)[ok].max())
print("nfev", chunked.nfev, batch.nfev, "residual scale", chunked.residual_scale,
      batch.residual_scale)
print("std max rel", max(abs(x.std / y.std - 1) for x, y in zip(chunked.estimates, batch.estimates)
                         if y.status == "identified"))
worst = rel[ok].max()
print("PASS" if worst <= SAME_VALUES else "FAIL", f"(bound {SAME_VALUES:g} relative)")
sys.exit(0 if worst <= SAME_VALUES else 1)
