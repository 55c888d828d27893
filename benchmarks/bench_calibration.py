"""The PUMA 560 calibration job run by kinmodels and by peer libraries, side by side.

    python benchmarks/bench_calibration.py --setup      # once: the peers' own environments
    python benchmarks/bench_calibration.py [--seed 0] [--rounds 3] [--kinds position pose]
                                           [--peers pybotics robotkinecal figaroh]
    python benchmarks/bench_calibration.py --plan-study 6 [-k 20]   # does planning pay?

The job (issue 8, benchmarks/calibration_job.py): the PUMA 560 of its standard DH table; a
true robot with 1 mm on every DH length (d, a) and 0.1 deg on every DH angle (theta offset,
alpha), each of random sign; one tool point 5 cm / 3 cm / 10 cm off the flange (its offset
known nominally, identified by every tool); 100 identification and 100 held-out
configurations uniform within the PUMA's joint limits; 0.05 mm Gaussian noise per coordinate,
and for the ``pose`` job the flange's orientation at 0.05 mrad per rotation component. The
job's numbers are made with numpy alone, written to a ``.npz``, and every tool reads the same
file.

One timing boundary for every tool (:func:`calibration_job.timed_fit`): the fit alone, from
parsed arrays, after the tool's setup (constructors, FIGAROH's URDF and YAML) and one untimed
warm-up fit in the same process. For kinmodels that is its identification
(``CalibrationResult.identification_time``: the readings' checks, the frames-first fit, the
identifiable unknowns, the fit with its restart test and the covariance; not the lower
levels' validation); for pybotics ``least_squares`` on its objective; for robotkinecal
``solve``; for FIGAROH ``initialize`` (its data and QR base set) and ``solve``. Each of
``--rounds`` rounds (>= 3) runs every tool once in turn, so a slow spell of a shared machine
lands on all of them, and the times printed are the medians over the rounds. pybotics runs
in both of ``least_squares``' methods its recipe can take (``trf``, scipy's default, and
``lm``), each its own row. Printed per tool: the median time, the held-out RMS position
error against the noisy held-out readings (the noise floor is sqrt(3) * 0.05 mm =
0.0866 mm), the RMS against the noiseless truth on the same configurations, orientations for
the pose job, and the number of parameters identified; then each as a ratio to kinmodels.

The peers are never dependencies of kinmodels: ``--setup`` makes one virtual environment per
peer (their pins conflict with each other) under ``$KINMODELS_PEERS`` (default
``~/.cache/kinmodels/peers-<name>``, outside the repository) with ``pip install <name>``, and
benchmarks/calibration_peers.py runs inside each (``NAME DATA.npz OUT.json``), importing only
the peer and the job. A peer that is not installed, fails, or has no recipe for a job's kind
is reported as such: nothing is made up.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from calibration_job import (
    ANGLE_ERROR,
    COUNT,
    LENGTH_ERROR,
    NOISE,
    PUMA_DH,
    PUMA_LIMITS_DEG,
    ROTATION_NOISE,
    TOOL_POINT,
    make_job,
    rotation,
    scores,
    timed_fit,
)

PEERS = ("pybotics", "robotkinecal", "figaroh")
#: The variants each peer runs in, each its own row (``None``: its one recipe).
VARIANTS = {"pybotics": ("trf", "lm")}


def peer_python(name: str) -> Path:
    root = Path(os.environ.get("KINMODELS_PEERS", Path.home() / ".cache" / "kinmodels"))
    return root / f"peers-{name}" / "bin" / "python"


# --------------------------------------------------------------------------- kinmodels
def nominal_urdf() -> str:
    """The nominal PUMA 560 with the tool point as its ``tool`` link, as a URDF (for FIGAROH,
    which reads robots from URDF), written by kinmodels.io.urdf_out."""
    from kinmodels.io.urdf_out import urdf_from_chain
    from kinmodels.robots import BY_NAME

    chain = BY_NAME["puma560"].chain()
    tool = np.array(chain.tool)
    tool[:3, 3] += tool[:3, :3] @ TOOL_POINT
    return urdf_from_chain(chain.with_tool(tool), name="puma560",
                           limits=[tuple(lim) for lim in np.radians(PUMA_LIMITS_DEG)])


def run_kinmodels(job: dict) -> dict:
    """kinmodels' ``dh`` fit of the job, timed as every tool is (:func:`timed_fit`)."""
    from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
    from kinmodels.io.measurements import Measurements
    from kinmodels.kinematics.quaternions import quaternion_from_rotation
    from kinmodels.model.registry import load_registry
    from kinmodels.robots import PUMA560_DH, resolve_nominal

    assert np.allclose(np.array([r[:4] for r in PUMA560_DH]), PUMA_DH)
    reg = load_registry()
    robot = reg.robot("puma560")
    assert np.allclose(np.degrees(robot.joint_limits()), PUMA_LIMITS_DEG)
    model, nominal = reg.model("dh"), resolve_nominal(robot)
    pose = job["kind"] == "pose"
    n = COUNT
    train = Measurements(
        q=job["q_train"], kind="pose" if pose else "point", positions=job["p_train"],
        quaternions=quaternion_from_rotation(job["R_train"]) if pose else None,
        markers=np.full(n, "1", dtype=object), weights=np.ones(n),
        sets=np.full(n, "train", dtype=object), lines=np.zeros(n, int), source="train")
    options = FitOptions(sigma_position=NOISE, sigma_orientation=ROTATION_NOISE if pose else None,
                         markers={"1": job["tool_point"]})

    def setup():
        return CalibrationProblem.from_measurements(model, nominal, train, options)

    _, result = timed_fit(setup, calibrate)
    predicted = result.predict_positions(job["q_test"], "1")
    rotations = None
    if pose:
        from kinmodels.kinematics.chain import forward_kinematics

        turn = rotation(np.asarray(result.markers["1"])[3:6])
        poses = result.frame @ forward_kinematics(result.chain, job["q_test"])
        rotations = poses[:, :3, :3] @ turn
    return {"time_s": result.identification_time, "parameters": len(result.identified),
            "note": f"dh model, {result.message}", **scores(job, predicted, rotations)}


def plan_study(seeds: int, k: int, candidates: int) -> None:
    """Does planning pay? Per seed: a true PUMA (kinmodels.calibration.simulate's errors:
    1 mm / 0.1 deg on every axis line, direction, offset and the tool), ``candidates``
    configurations, ``k`` of them chosen at random and ``k`` by ``plan_configurations``
    (O1); each set measured (one tool point, 0.05 mm noise) and calibrated; the RMS against
    the truth on 200 other configurations, and the predicted mean standard deviation, for
    both."""
    from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
    from kinmodels.calibration.planning import candidate_configurations, plan_configurations
    from kinmodels.calibration.simulate import perturbed_chain
    from kinmodels.io.measurements import Measurements
    from kinmodels.kinematics.chain import forward_kinematics
    from kinmodels.model.registry import load_registry

    reg = load_registry()
    model, chain = reg.model("dh"), reg.robot("puma560").chain()
    # few readings: LM needs more steps than by default
    options = FitOptions(sigma_position=NOISE, markers={"1": TOOL_POINT}, max_nfev=2000)
    tool = np.array(chain.tool)
    tool[:3, 3] += tool[:3, :3] @ TOOL_POINT
    at_point = chain.with_tool(tool)  # the measured point as the tool origin, for planning

    def points(true, q, noise, rng):
        t = forward_kinematics(true, q)
        p = t[:, :3, 3] + t[:, :3, :3] @ TOOL_POINT
        n = len(q)
        return Measurements(q=q, kind="point", positions=p + rng.normal(scale=noise, size=p.shape),
                            quaternions=None, markers=np.full(n, "1", dtype=object),
                            weights=np.ones(n), sets=np.full(n, "train", dtype=object),
                            lines=np.zeros(n, int))

    print(f"planning study: PUMA 560 dh, one tool point, {k} of {candidates} candidates, "
          f"O1; RMS against the truth on 200 held-out configurations (mm)")
    print(f"{'seed':>4}{'O1 random':>11}{'O1 planned':>12}{'random':>9}{'planned':>9}")
    out = {"random": [], "planned": []}
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        true, _ = perturbed_chain(chain, rng, length_error=LENGTH_ERROR, angle_error=ANGLE_ERROR)
        cand = candidate_configurations([(-np.pi, np.pi)] * 6, candidates, rng)
        plan = plan_configurations(model, model.from_screw(at_point),
                                   model.structure_for(at_point), cand, k, index="O1",
                                   measurement="position", seed=seed)
        truth = points(true, rng.uniform(-np.pi, np.pi, (200, 6)), 0.0, rng)
        for name, rows in (("random", plan.random_chosen), ("planned", plan.chosen)):
            result = calibrate(CalibrationProblem.from_measurements(
                model, chain, points(true, cand[rows], NOISE, rng), options))
            err = np.linalg.norm(result.predict_positions(truth.q, "1") - truth.positions,
                                 axis=1)
            out[name].append(float(np.sqrt(np.mean(err**2))))
        print(f"{seed:>4}{plan.before['O1']:>11.4f}{plan.after['O1']:>12.4f}"
              f"{out['random'][-1] * 1e3:>9.4f}{out['planned'][-1] * 1e3:>9.4f}")
    better = sum(p < r for p, r in zip(out["planned"], out["random"]))
    print(f"median: random {np.median(out['random']) * 1e3:.4f} mm, planned "
          f"{np.median(out['planned']) * 1e3:.4f} mm (ratio "
          f"{np.median(out['planned']) / np.median(out['random']):.2f}); planned better in "
          f"{better} of {seeds}")


def peer_in_its_venv(name: str, data: Path, variant: str | None) -> dict:
    python = peer_python(name)
    if not python.exists():
        return {"error": f"not installed ({python} missing; run with --setup)"}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        peers = Path(__file__).with_name("calibration_peers.py")
        proc = subprocess.run([str(python), str(peers), name, str(data), str(out)]
                              + (["--variant", variant] if variant else []),
                              capture_output=True, text=True, timeout=1800)
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
            return {"error": "failed: " + " | ".join(tail)}
        return json.loads(out.read_text())


def median_row(runs: list[dict]) -> dict:
    """The rounds of one tool as one row: the median time, the last round's scores (every
    round fits the same readings), or the first error."""
    bad = [r for r in runs if "error" in r]
    if bad:
        return bad[0]
    return {**runs[-1], "time_s": float(np.median([r["time_s"] for r in runs])),
            "times": [r["time_s"] for r in runs]}


def print_table(kind: str, rows: dict, seed: int, rounds: int) -> None:
    ref = rows["kinmodels"]
    floor = np.sqrt(3) * NOISE
    print(f"\n{kind} job: PUMA 560, 1 mm / 0.1 deg on every DH parameter, {COUNT} + {COUNT} "
          f"readings of one tool point within the joint limits, {NOISE * 1e3:g} mm noise "
          f"(held-out floor {floor * 1e3:.4f} mm)"
          + (f", orientations at {ROTATION_NOISE * 1e3:g} mrad" if kind == "pose" else "")
          + f"; seed {seed}; time: median of {rounds} interleaved rounds, the fit alone after "
          "setup and a warm-up; x: ratio to kinmodels")
    pose = kind == "pose"
    print(f"{'tool':<17}{'time s':>9}{'x':>8}{'held-out mm':>13}{'x':>7}{'truth mm':>10}"
          f"{'x':>7}" + (f"{'truth mrad':>12}" if pose else "") + f"{'params':>8}  note")
    for name, r in rows.items():
        if "error" in r:
            print(f"{name:<17}{r['error']}")
            continue
        print(f"{name:<17}{r['time_s']:>9.4f}{r['time_s'] / ref['time_s']:>8.2f}"
              f"{r['held_out_rms_m'] * 1e3:>13.5f}"
              f"{r['held_out_rms_m'] / ref['held_out_rms_m']:>7.3f}"
              f"{r['truth_rms_m'] * 1e3:>10.5f}{r['truth_rms_m'] / ref['truth_rms_m']:>7.2f}"
              + (f"{r.get('truth_rms_rad', np.nan) * 1e3:>12.5f}" if pose else "")
              + f"{r['parameters']:>8}  {r['note']}")


def setup(peers) -> None:
    for name in peers:
        env = peer_python(name).parents[1]
        if not env.exists():
            subprocess.run([sys.executable, "-m", "venv", str(env)], check=True)
        subprocess.run([str(env / "bin" / "python"), "-m", "pip", "install", name], check=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--setup", action="store_true", help="create the peers' environments")
    parser.add_argument("--peers", nargs="*", default=list(PEERS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=3,
                        help="interleaved rounds (at least 3); medians are printed")
    parser.add_argument("--kinds", nargs="*", default=["position", "pose"],
                        choices=["position", "pose"])
    parser.add_argument("--plan-study", type=int, metavar="SEEDS",
                        help="instead: planned against random configurations over SEEDS jobs")
    parser.add_argument("-k", type=int, default=20, help="configurations of the plan study")
    args = parser.parse_args()
    if args.plan_study:
        plan_study(args.plan_study, args.k, 400)
        return
    if args.setup:
        setup(args.peers)
        return
    if args.rounds < 3:
        parser.error("--rounds: at least 3, for a median that one slow round cannot move")
    tools = [("kinmodels", None, None)] + [
        (f"{name} {v}" if v else name, name, v)
        for name in args.peers for v in VARIANTS.get(name, (None,))]
    for kind in args.kinds:
        job = make_job(args.seed, kind)
        job["urdf"] = nominal_urdf()
        job["limits_deg"] = PUMA_LIMITS_DEG
        runs: dict[str, list[dict]] = {label: [] for label, _, _ in tools}
        with tempfile.TemporaryDirectory() as tmp:
            data = Path(tmp) / "job.npz"
            np.savez(data, **job)
            for _ in range(args.rounds):
                for label, peer, variant in tools:
                    runs[label].append(run_kinmodels(job) if peer is None else
                                       peer_in_its_venv(peer, data, variant))
        print_table(kind, {label: median_row(r) for label, r in runs.items()}, args.seed,
                    args.rounds)


if __name__ == "__main__":
    main()
