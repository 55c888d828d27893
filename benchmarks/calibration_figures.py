"""Calibration figures: every lower-pair model on simulated UR10, Panda and PUMA 560 jobs.

    python benchmarks/calibration_figures.py [--robots puma560,ur10,panda] [--models dh,mdh,...]
                                             [--geometric-seeds 1,2,...,10]

Job (the issue's): 1 mm and 0.1 deg of error on every axis line, axis direction, joint offset
and the tool; 0.05 mm noise per coordinate (and 5e-5 rad per rotation component for poses); 100
identification and 100 held-out configurations within the robot's joint limits; full pose of a
tool point 100 mm off the flange, and the positions of three markers. Per model it prints the
unknowns identified, the identification time, the held-out position RMS against sqrt(3) sigma
and against the noise actually drawn (the true robot's own held-out error), and the largest
deviation of an identified unknown from the truth in reported standard deviations; "truth mm"
is the held-out position RMS of the calibrated model against the true robot (no noise). The
truth is taken in the same gauge: the noise-free fit of 300 exact readings of the true robot
with the same unknowns held where the fit held them (its residual, printed as "bias", says
whether the model describes the true robot exactly). With ``--geometric-seeds`` the jobs run
for each seed and a summary follows: per job and model the mean held-out RMS / floor, how many
seeds are within 5% of the floor, the mean RMS / drawn and the largest |z| over the seeds.

Non-geometric jobs (issue 9; ``--nongeometric`` runs only these): a UR10 with joint
compliances (1, 1, 1.5, 2, 2, 2) urad/N m, 0.01 deg of backlash on every joint, 5 kg at
(50, 0, 100) mm in the tool frame for the 150 identification readings and 12 kg at
(0, 50, 150) mm for the 100 held-out ones, 0.02 mm / 2e-5 rad noise, over several seeds: the
held-out RMS of mdh, mdh+backlash, mdh+compliance and mdh+compliance+backlash against the
floor and the noise drawn, and the largest |z| of the recovered compliances and backlashes.
Then the same robot at 10..40 degC with steel's 11.5 ppm/K: mdh against mdh+thermal.
``--base cpc`` runs them over another base convention. Both draw within the UR10's joint
limits, as ``kinmodels simulate`` does; the figures of docs/non-geometric.md come from its
own commands, run by benchmarks/nongeometric_figures.py.

Then the issue's timing job: the PUMA 560 with 1 mm / 0.1 deg errors on all DH parameters,
the position of one tool point off the flange, 100 + 100 readings, 0.05 mm noise, fitted with
dh; the identification time is the median of 9 runs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
from kinmodels.calibration.problem import Problem
from kinmodels.calibration.simulate import simulate
from kinmodels.model.registry import load_registry
from kinmodels.robots import resolve_nominal

SIGMA = 5e-5
#: "poe-lp" is poe held to lower-pair twists (unit rotation, no pitch).
MODELS = "dh,mdh,hayati,cpc,mooring,poe,poe-lp,sheth_uicker"
ONE = {"t": [0.05, 0.0, 0.1]}
THREE = {"a": [0.1, 0.0, 0.05], "b": [-0.05, 0.087, 0.05], "c": [-0.05, -0.087, 0.05]}


def figures(registry, robot: str, kind: str, markers: dict, models: list[str],
            seed: int = 1) -> dict:
    """Prints one job's table; returns ``{model: (RMS / floor, RMS / drawn, max |z|)}``."""
    nominal = resolve_nominal(registry.robot(robot))  # its chain and joint limits
    chain = nominal.chain
    job = dict(count=100, test_count=100, position_noise=SIGMA, orientation_noise=SIGMA,
               kind=kind, markers=markers, seed=seed, limits=nominal.joint_limits)
    sim = simulate(chain, **job)
    clean = simulate(chain, **(job | dict(position_noise=0.0, orientation_noise=0.0)))
    test = sim.measurements.sets == "test"
    drawn = np.sqrt(np.mean(np.sum((sim.measurements.positions[test]
                                    - clean.measurements.positions[test]) ** 2, axis=1)))
    exact = simulate(chain, **(job | dict(position_noise=0.0, orientation_noise=0.0, count=300,
                                          test_count=0)))
    print(f"\n{robot}, {kind}, {len(markers)} marker(s), seed {seed}: noise drawn on the held-out "
          f"readings {drawn * 1e3:.4f} mm RMS, sqrt(3) sigma {np.sqrt(3) * SIGMA * 1e3:.4f} mm")
    print(f"{'model':14s}{'ident':>6s}{'time s':>8s}{'RMS mm':>9s}{'/floor':>8s}{'/drawn':>8s}"
          f"{'truth mm':>9s}{'max|z|':>8s}{'bias mm':>10s}  jacobian")
    out = {}
    for name in models:
        model = registry.model(name.removesuffix("-lp"))
        structure = model.structure_for(chain)
        options = FitOptions(sigma_position=SIGMA, sigma_orientation=SIGMA, markers=markers,
                             lower_pair=name.endswith("-lp"))
        r = calibrate(CalibrationProblem.from_measurements(model, nominal, sim.measurements,
                                                           options))
        # held unknowns at the values the fit held them at (nominal, or a pilot fit's): the
        # fit's parameters as the start, its markers and frame as the stated ones
        g = calibrate(CalibrationProblem.from_measurements(
            model, nominal, exact.measurements,
            options.replace(free=r.identified, markers=r.markers, frame=r.frame,
                            fix=[e.name for e in r.estimates if e.status != "identified"]),
            start=(r.params, structure)))
        z = max(abs(r.estimate(n).value - g.estimate(n).value) / r.estimate(n).std
                for n in r.identified)
        rms = r.validation_after.position_rms
        x = np.concatenate([r.params, [e.value for e in r.estimates if e.kind != "model"]])
        against = Problem(model, structure, clean.measurements.subset(test), tuple(r.markers),
                          SIGMA, SIGMA).errors(x)[:, :3]  # the position rows
        truth = np.sqrt(np.mean(np.sum(against ** 2, axis=1)))
        print(f"{name:14s}{len(r.identified):6d}{r.identification_time:8.3f}{rms * 1e3:9.4f}"
              f"{rms / (np.sqrt(3) * SIGMA):8.3f}{rms / drawn:8.3f}{truth * 1e3:9.4f}{z:8.2f}"
              f"{g.train_after.position_rms * 1e3:10.2g}  {r.jacobian_method}")
        out[name] = (rms / (np.sqrt(3) * SIGMA), rms / drawn, z)
    return out


def summary(table: dict) -> None:
    """Per job and model over the seeds: the mean of RMS / floor, how many seeds are within
    5% of the floor, the mean of RMS / drawn and the largest |z|."""
    print("\nOver seeds: mean RMS/floor, seeds within 1.05 x floor, mean RMS/drawn, max |z|")
    for job, per_seed in table.items():
        print(f"  {job}")
        for name in per_seed[0]:
            a = np.array([row[name] for row in per_seed])
            print(f"    {name:14s}{a[:, 0].mean():7.3f}{int(np.sum(a[:, 0] <= 1.05)):4d}/"
                  f"{len(a):<3d}{a[:, 1].mean():7.3f}{a[:, 2].max():7.2f}")


def puma_timing_readings():
    """The nominal PUMA 560 and the readings of its timing job: DH-parameter errors of 1 mm
    and 0.1 deg of random sign, one tool point, 100 + 100 point readings at SIGMA."""
    from kinmodels.kinematics.dh_table import screw_from_dh
    from kinmodels.robots import PUMA560_DH

    rng = np.random.default_rng(7)
    rows = [(t + rng.choice([-1, 1]) * np.deg2rad(0.1), d + rng.choice([-1, 1]) * 1e-3,
             a + rng.choice([-1, 1]) * 1e-3, al + rng.choice([-1, 1]) * np.deg2rad(0.1), k)
            for t, d, a, al, k in PUMA560_DH]
    nominal, true = screw_from_dh(PUMA560_DH), screw_from_dh(rows)
    sim = simulate(nominal, count=100, test_count=100, position_noise=SIGMA, kind="point",
                   markers=ONE, true_chain=true, seed=1)
    return nominal, sim


def timing_job(registry) -> None:
    nominal, sim = puma_timing_readings()
    model = registry.model("dh")
    options = FitOptions(sigma_position=SIGMA, markers=ONE)
    times, ident = [], []
    for _ in range(9):
        t0 = time.perf_counter()  # the setup included, as in the former calibrate(...)
        r = calibrate(CalibrationProblem.from_measurements(model, nominal, sim.measurements,
                                                           options))
        times.append(time.perf_counter() - t0)
        ident.append(r.identification_time)
    print(f"\nPUMA 560 timing job (dh, 1 tool point, 100 + 100, DH-parameter errors): "
          f"identification {np.median(ident):.4f} s, calibrate() {np.median(times):.4f} s "
          f"(the lower levels and validation too), medians of 9; {len(r.identified)} identified, "
          f"{r.nfev} evaluations, held-out RMS {r.validation_after.position_rms * 1e3:.4f}"
          f" mm ({r.validation_after.position_rms / (np.sqrt(3) * SIGMA):.3f} x sqrt(3) sigma)")


NG_SIGMA = 2e-5
NG_COMPLIANCE = np.array([1.0, 1.0, 1.5, 2.0, 2.0, 2.0])
NG_MARKER = {"t": [0.0, 0.0, 0.1]}


def _drawn(sim, clean) -> float:
    test = sim.measurements.sets == "test"
    return float(np.sqrt(np.mean(np.sum((sim.measurements.positions[test]
                                         - clean.measurements.positions[test]) ** 2, axis=1))))


def nongeometric_jobs(registry, seeds, base: str = "mdh") -> None:
    nominal = resolve_nominal(registry.robot("ur10"))  # its chain, limits and torques
    chain, torques = nominal.chain, nominal.torques
    backlash = np.full(6, np.deg2rad(0.01))
    floor = np.sqrt(3) * NG_SIGMA
    print(f"\nUR10, compliance + backlash, 5 kg for identification, 12 kg held out; floor "
          f"sqrt(3) sigma = {floor * 1e3:.4f} mm")
    print(f"{'seed':>4s} {'model':26s}{'ident':>6s}{'time s':>8s}{'RMS mm':>9s}{'/floor':>8s}"
          f"{'/drawn':>8s}{'max|z| c':>9s}{'max|z| b':>9s}  jacobian")
    ng_options = FitOptions(sigma_position=NG_SIGMA, sigma_orientation=NG_SIGMA,
                            markers=NG_MARKER)
    for seed in seeds:
        job = dict(count=150, test_count=100, position_noise=NG_SIGMA,
                   orientation_noise=NG_SIGMA, kind="pose", markers=NG_MARKER, seed=seed,
                   compliance=NG_COMPLIANCE * 1e-6, backlash=backlash, torques=torques,
                   payload=(5.0, np.array([0.05, 0.0, 0.1])),
                   test_payload=(12.0, np.array([0.0, 0.05, 0.15])),
                   limits=nominal.joint_limits)  # as `kinmodels simulate` draws
        sim = simulate(chain, **job)
        drawn = _drawn(sim, simulate(chain, **(job | dict(position_noise=0.0,
                                                          orientation_noise=0.0))))
        for name in (base, f"{base}+backlash", f"{base}+compliance",
                     f"{base}+compliance+backlash"):
            model = registry.model(name)
            r = calibrate(CalibrationProblem.from_measurements(model, nominal,
                                                               sim.measurements, ng_options))
            zc = [abs(e.value - NG_COMPLIANCE[int(e.name[-1]) - 1]) / e.std
                  for e in r.estimates if e.name.startswith("compliance") and e.std == e.std]
            zb = [abs(e.value - backlash[0]) / e.std
                  for e in r.estimates if e.name.startswith("backlash") and e.std == e.std]
            rms = r.validation_after.position_rms
            print(f"{seed:4d} {name:26s}{len(r.identified):6d}{r.identification_time:8.3f}"
                  f"{rms * 1e3:9.4f}{rms / floor:8.3f}{rms / drawn:8.3f}"
                  f"{max(zc, default=np.nan):9.2f}{max(zb, default=np.nan):9.2f}  "
                  f"{r.jacobian_method}")
    job = dict(count=150, test_count=100, position_noise=NG_SIGMA, orientation_noise=NG_SIGMA,
               kind="pose", markers=NG_MARKER, seed=1, temperature=(10.0, 40.0),
               expansion=11.5e-6, limits=nominal.joint_limits)
    sim = simulate(chain, **job)
    print("\nUR10 at 10..40 degC, expansion 11.5 ppm/K (steel)")
    for name in (base, f"{base}+thermal"):
        model = registry.model(name)
        r = calibrate(CalibrationProblem.from_measurements(model, nominal, sim.measurements,
                                                           ng_options))
        rms = r.validation_after.position_rms
        extra = ""
        if name.endswith("thermal"):
            e = r.estimate("expansion")
            extra = f"  expansion {e.value:.3f} +- {e.std:.3f} ppm/K (truth 11.5)"
        print(f"  {name:14s} held-out RMS {rms * 1e3:.4f} mm = {rms / floor:.3f} x floor{extra}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--robots", default="puma560,ur10,panda")
    parser.add_argument("--models", default=MODELS)
    parser.add_argument("--no-markers", action="store_true", help="skip the three-marker job")
    parser.add_argument("--nongeometric", action="store_true",
                        help="run only the non-geometric jobs")
    parser.add_argument("--seeds", default="1,2,3,4,5", help="seeds of the non-geometric jobs")
    parser.add_argument("--geometric-seeds", default="1",
                        help="seeds of the geometric jobs (a summary over them at the end)")
    parser.add_argument("--base", default="mdh", help="base convention of the non-geometric "
                                                      "models (any lower-pair serial-link one)")
    args = parser.parse_args()
    registry = load_registry()
    if args.nongeometric:
        nongeometric_jobs(registry, [int(x) for x in args.seeds.split(",")], args.base)
        return
    models = args.models.split(",")
    jobs = [(robot, "pose", ONE) for robot in args.robots.split(",")]
    if not args.no_markers:
        jobs.append(("puma560", "point", THREE))
    table = {}
    for seed in [int(x) for x in args.geometric_seeds.split(",")]:
        for robot, kind, markers in jobs:
            table.setdefault(f"{robot} {kind} ({len(markers)} marker(s))", []).append(
                figures(registry, robot, kind, markers, models, seed))
    summary(table)
    timing_job(registry)


if __name__ == "__main__":
    main()
