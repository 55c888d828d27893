"""``kinmodels calibrate`` loads what a fit needs and no more: no scipy (the solver, the
pivoted QR and the quantiles are numpy's and the standard library's), no matplotlib or report
module without a report, no Pinocchio for a robot given by its table.
benchmarks/bench_startup.py times the whole command against ``python -c pass``."""

from __future__ import annotations

import subprocess
import sys

from kinmodels.calibration.simulate import simulate
from kinmodels.io.measurements import measurements_to_csv

#: Modules a fit without a report has no use for: importing scipy.optimize costs ~0.35 s
#: (numpy included) of a command whose fits take ~0.2 s; scipy.stats ~0.7 s more; matplotlib
#: and Pinocchio (a URDF robot's, not a DH table's) hundreds of milliseconds, the report's
#: own module tens.
UNNEEDED = ("scipy", "scipy.stats", "matplotlib", "pinocchio", "kinmodels.io.pinocchio_bridge",
            "kinmodels.calibration.report")

PROBE = """
import sys
from kinmodels.cli.main import main
try:
    main(sys.argv[1:], standalone_mode=False)
finally:
    print("LOADED", *sorted(m for m in {unneeded!r} if m in sys.modules))
"""


def test_calibrate_loads_no_scipy_plotting_or_pinocchio(registry, tmp_path):
    robot = registry.robot("puma560")
    sim = simulate(robot.chain(), count=20, test_count=0, position_noise=5e-5,
                   orientation_noise=5e-5, seed=4, limits=robot.joint_limits())
    job = tmp_path / "job.csv"
    job.write_text(measurements_to_csv(sim.measurements))
    done = subprocess.run(
        [sys.executable, "-c", PROBE.format(unneeded=UNNEEDED), "calibrate", "dh", "--robot",
         "puma560", "--measurements", str(job), "--position-noise", "0.05mm",
         "--orientation-noise", "0.05mrad", "--kfold", "2", "--json", str(tmp_path / "r.json")],
        capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "r.json").stat().st_size > 0  # the fit ran to its end
    loaded = done.stdout.strip().splitlines()[-1].split()
    assert loaded == ["LOADED"], loaded
