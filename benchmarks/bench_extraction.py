"""Extraction (``from_screw``) of the DH family with component cross products against the same
code calling ``np.cross`` and ``np.dot``/``np.linalg.norm`` on 3-vectors, in one run.

    python benchmarks/bench_extraction.py

Prints the time per 6R extraction and the ratio (numpy calls / components) for each model.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import kinmodels.plugins._dh_frames as DF  # noqa: E402
import kinmodels.plugins._link_frames as LF  # noqa: E402
from _timing import best_time  # noqa: E402

import kinmodels.kinematics.geometry as G  # noqa: E402
from kinmodels.kinematics.sampling import random_chain  # noqa: E402
from kinmodels.model.registry import load_registry  # noqa: E402

MODULES = (G, DF, LF)
COMPONENTS = {name: getattr(G, name) for name in ("cross3", "dot3", "norm3")}
NUMPY = {"cross3": np.cross, "dot3": lambda a, b: float(np.dot(a, b)),
         "norm3": lambda a: float(np.linalg.norm(a))}


def use(impl):
    for module in MODULES:
        for name, fn in impl.items():
            if hasattr(module, name):
                setattr(module, name, fn)


def main():
    registry = load_registry(strict=True)
    rng = np.random.default_rng(0)
    chains = [random_chain(rng, "RRRRRR") for _ in range(20)]
    print(f"{'model':<14}{'numpy us':>10}{'components us':>15}{'ratio':>8}")
    for name in ("dh", "mdh", "hayati", "hsu_everett", "dh5", "cpc", "stone"):
        model = registry.model(name).convention  # the plugin's own hook, not the facade
        structures = [model.structure_for(c) for c in chains]

        def run():
            for c, s in zip(chains, structures):
                model._from_screw(c, s)

        times = {}
        for label, impl in (("numpy", NUMPY), ("components", COMPONENTS)):
            use(impl)
            times[label] = best_time(run, 15) / len(chains)
        use(COMPONENTS)
        print(f"{name:<14}{times['numpy'] * 1e6:>10.0f}{times['components'] * 1e6:>15.0f}"
              f"{times['numpy'] / times['components']:>8.2f}")


if __name__ == "__main__":
    main()
