"""Identification Jacobians: exact (analytic) against complex step and central differences,
and a small SVD with threaded against single-threaded BLAS, in the same run.

    python benchmarks/bench_jacobian.py [--configs 100] [--repeats 15] [--robot puma560]
                                        [--models dh mdh ... poe]
                                        [--higher-pair-robot ur5]
                                        [--higher-pair-models mdh+poly2 ...]

For each model, times ``identification_jacobian`` of the robot's parameters (from
``from_screw``) at ``configs`` random readings by the model's exact Jacobian, by complex step
and by central differences (two real forward evaluations per parameter), and prints the
best-of-``repeats`` times (the three methods timed in turn within each round, so that a slow
spell of the machine lands on all three), the speed-ups of the exact Jacobian (target for
``dh`` on the PUMA 560 at 100 configurations: at least 20x over central differences) and the
largest differences, so speed and correctness show together. Then the same for the higher-pair
models on ``--higher-pair-robot`` (default ``mdh+poly2`` on the UR5, 144 parameters;
coefficients drawn at 1e-3 so that the corrections are not the identity). It stops if the exact
and the complex-step Jacobians differ beyond 1e-12 (relative to max(1, max |J|)).

Then the SVD of a 300 x 36 matrix (a Jacobian's size) with the BLAS threads the machine
gives against one thread (``kinmodels.calibration.blas.single_threaded``).
"""

from __future__ import annotations

import argparse

import numpy as np
import threadpoolctl
from _timing import best_time, best_times_interleaved

from kinmodels.calibration.blas import single_threaded
from kinmodels.calibration.identification import (
    identification_jacobian,
    length_scales,
    pose_rows,
)
from kinmodels.model.registry import load_registry

#: Exact against complex step, relative to max(1, max |J|): both exact to round-off.
EXACT_AGREEMENT = 1e-12
#: Central differences' round-off is ~eps / h = 2.2e-10 with h = 1e-6; 1e-7 is far above
#: it and far below any wrong derivative.
CENTRAL_AGREEMENT = 1e-7


def two_point_central(model, params, q, structure, length, rel_step=1e-6):
    """The identification Jacobian by two-point central differences (two real forward
    evaluations per parameter, step 1e-6 relative): the baseline of the speed-up."""
    scales = length_scales(model, structure, length)
    poses = model.forward(params, q, structure)
    cols = []
    for j in range(params.size):
        h = rel_step * max(scales[j], abs(params[j]))
        hi, lo = params.copy(), params.copy()
        hi[j] += h
        lo[j] -= h
        cols.append(pose_rows(poses, (model.forward(hi, q, structure)
                                      - model.forward(lo, q, structure)) / (2 * h), length))
    return (np.stack(cols, axis=-1) * scales).reshape(-1, params.size)


def bench_models(args) -> dict:
    reg = load_registry()
    ratios = {}
    for robot, names in ((args.robot, args.models), (args.higher_pair_robot,
                                                      args.higher_pair_models)):
        if not names:
            continue
        chain = reg.robot(robot).chain()
        rng = np.random.default_rng(0)
        q = rng.uniform(-np.pi, np.pi, size=(args.configs, chain.n))
        print(f"robot {robot} ({chain.structure}), {args.configs} configurations, "
              f"best of {args.repeats}")
        for name in names:
            ratios[name] = bench_model(reg.model(name), name, chain, q, args.repeats)
    return ratios


def bench_model(model, name, chain, q, repeats) -> float:
    """Times and prints one model's Jacobians; returns central / exact time."""
    length = chain.characteristic_length()
    structure = model.structure_for(chain)
    params = model.from_screw(chain)
    if model.higher_pair:  # a joint-error model: its coefficients drawn so that they matter
        coeffs = model.coefficient_indices(structure)
        params[coeffs] = np.random.default_rng(1).normal(0, 1e-3, coeffs.size)

    def jac(method):
        if method == "central":
            return two_point_central(model, params, q, structure, length)
        return identification_jacobian(model, params, q, structure, length=length,
                                       method=method)

    _, choice = identification_jacobian(model, params, q, structure, length=length,
                                        return_method=True)
    exact = jac("auto")
    cs, fd = jac("complex-step"), jac("central")
    scale = max(1.0, float(np.max(np.abs(cs))))
    err_cs = float(np.max(np.abs(exact - cs)))
    err_fd = float(np.max(np.abs(exact - fd)))
    t_ex, t_cs, t_fd = best_times_interleaved(
        [lambda: jac("auto"), lambda: jac("complex-step"), lambda: jac("central")], repeats)
    print(f"  {name:12s} {params.size:3d} parameters, Jacobian {cs.shape[0]} x "
          f"{cs.shape[1]}, auto = {choice.method}")
    print(f"    {choice.method:20s} {t_ex * 1e3:8.2f} ms")
    print(f"    complex step:        {t_cs * 1e3:8.2f} ms   ({t_cs / t_ex:5.1f}x slower; "
          f"max |difference| {err_cs:.1e})")
    print(f"    central differences: {t_fd * 1e3:8.2f} ms   ({t_fd / t_ex:5.1f}x slower; "
          f"max |difference| {err_fd:.1e}, max |J| {scale:.2g})")
    if choice.method == "analytic" and err_cs > EXACT_AGREEMENT * scale:
        raise SystemExit(f"{name}: exact and complex-step Jacobians differ by {err_cs:.3g}")
    if err_fd > CENTRAL_AGREEMENT * scale:
        raise SystemExit(f"{name}: central differences differ by {err_fd:.3g}")
    return t_fd / t_ex


def bench_svd(repeats: int) -> float:
    a = np.random.default_rng(1).standard_normal((300, 36))
    threads = max((i.get("num_threads", 1) for i in threadpoolctl.threadpool_info()), default=1)
    t_threaded = best_time(lambda: np.linalg.svd(a, compute_uv=False), repeats * 5)

    def single():
        with single_threaded():
            return np.linalg.svd(a, compute_uv=False)

    t_single = best_time(single, repeats * 5)
    print(f"SVD 300 x 36: {threads} BLAS threads {t_threaded * 1e3:7.3f} ms, single-threaded "
          f"(limit included) {t_single * 1e3:7.3f} ms, ratio {t_threaded / t_single:.1f}x")
    return t_threaded / t_single


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--robot", default="puma560", help="a catalogue robot")
    ap.add_argument("--models", nargs="+", default=["dh", "mdh", "dh5", "hsu_everett", "stone",
                                                    "sheth_uicker", "mooring", "poe",
                                                    "hayati", "cpc"])
    ap.add_argument("--higher-pair-robot", default="ur5", help="a catalogue robot")
    ap.add_argument("--higher-pair-models", nargs="*", default=["mdh+poly2"],
                    help="higher-pair models, measured with small random coefficients")
    args = ap.parse_args(argv)
    ratios = bench_models(args)
    ratios["svd threaded / single"] = bench_svd(args.repeats)
    return ratios


if __name__ == "__main__":
    main()
