"""Batched forward kinematics of every built-in convention and of the canonical chain against
Pinocchio, in the same run; and the fixed cost of one small call.

    python benchmarks/bench_fk.py [--configs 10000] [--repeats 7] [--robot puma560]

Pinocchio's ``forwardKinematics`` + ``updateFramePlacement`` (the tool frame) is called once per
configuration on the same chain and readings; each convention's ``Model.forward`` (parameters
from ``from_screw``) and ``kinmodels.kinematics.chain.forward_kinematics`` take all configurations at
once. Printed: best-of-``repeats`` times and the ratio to Pinocchio (targets: at most 0.5 for
the conventions, 0.3 for the canonical chain). Then the fixed cost: ``dh.forward`` at 8
configurations (target at most 60 us) against Pinocchio including building its model from the
chain. Every result is checked against Pinocchio, so a fast wrong answer cannot pass.
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin
from _timing import best_time

from kinmodels.io.pinocchio_bridge import model_from_chain
from kinmodels.kinematics.chain import forward_kinematics
from kinmodels.model.registry import load_registry

BUILTIN = ("dh", "mdh", "dh5", "hsu_everett", "hayati", "stone", "sheth_uicker", "cpc",
           "mooring", "poe")
#: Largest |difference| to Pinocchio accepted (entries of O(1) transforms, metres).
AGREEMENT = 1e-9


def pinocchio_loop(model, data, frame_id, q):
    out = np.empty((len(q), 4, 4))
    for i, qi in enumerate(q):
        pin.forwardKinematics(model, data, qi)
        out[i] = pin.updateFramePlacement(model, data, frame_id).homogeneous
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--robot", default="puma560", help="a catalogue robot")
    args = ap.parse_args(argv)

    reg = load_registry()
    chain = reg.robot(args.robot).chain()
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, size=(args.configs, chain.n))
    model, frame_id = model_from_chain(chain)
    data = model.createData()
    reference = pinocchio_loop(model, data, frame_id, q)
    print(f"robot {args.robot} ({chain.structure}), {args.configs} configurations, "
          f"best of {args.repeats} (each timed interleaved with Pinocchio, so that a load "
          f"from elsewhere on the machine hits both)")
    ratios = {}

    def report(label, fn):
        err = float(np.max(np.abs(fn() - reference)))
        t, t_pin = np.inf, np.inf
        for _ in range(args.repeats):
            t_pin = min(t_pin, best_time(lambda: pinocchio_loop(model, data, frame_id, q), 1))
            t = min(t, best_time(fn, 1))
        ratios[label] = t / t_pin
        print(f"  {label:22s} {t * 1e3:7.2f} ms; pinocchio {t_pin * 1e3:6.2f} ms;  ratio "
              f"{t / t_pin:5.2f}x   (max |difference| {err:.1e})")
        if err > AGREEMENT:
            raise SystemExit(f"{label}: differs from Pinocchio by {err:.3g}")

    report("canonical chain", lambda: forward_kinematics(chain, q))
    for name in BUILTIN:
        m = reg.model(name)
        structure = m.structure_for(chain)
        params = m.from_screw(chain)
        report(f"{name}.forward", lambda m=m, p=params, s=structure: m.forward(p, q, s))

    dh = reg.model("dh")
    structure, params = dh.structure_for(chain), dh.from_screw(chain)
    q8 = q[:8]
    def pinocchio_small():
        m, fid = model_from_chain(chain)
        return pinocchio_loop(m, m.createData(), fid, q8)

    t_small, t_pin_small = np.inf, np.inf
    for _ in range(20):
        t_small = min(t_small, best_time(lambda: dh.forward(params, q8, structure), 20))
        t_pin_small = min(t_pin_small, best_time(pinocchio_small, 5))
    err = float(np.max(np.abs(dh.forward(params, q8, structure) - pinocchio_small())))
    print(f"fixed cost at 8 configurations: dh.forward {t_small * 1e6:6.1f} us (target <= 60), "
          f"pinocchio with model building {t_pin_small * 1e6:6.1f} us, ratio "
          f"{t_small / t_pin_small:.2f}x (max |difference| {err:.1e})")
    ratios["dh.forward at 8 [us]"] = t_small * 1e6
    return ratios


if __name__ == "__main__":
    main()
