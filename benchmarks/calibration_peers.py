"""The peers' side of benchmarks/bench_calibration.py: each peer library's own recipe for the
job of :mod:`calibration_job`, run inside that peer's virtual environment (which has no
kinmodels), as

    python benchmarks/calibration_peers.py NAME DATA.npz OUT.json [--variant V]

writing the peer's time, scores and parameter count as JSON. The time is
:func:`calibration_job.timed_fit`'s: the fit alone, after the peer's setup (its robot's
constructor, FIGAROH's URDF, YAML and CSV) and one untimed warm-up, as kinmodels' is timed. A
peer without a recipe for the job's kind (pybotics and robotkinecal fit positions only)
writes ``{"error": ...}``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from calibration_job import COUNT, scores, timed_fit


def mdh_from_dh(dh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Craig (modified DH) rows ``(alpha, a, theta, d)`` of a standard DH table and the transform
    left after the last joint: ``Rz Tz Tx Rx`` links regroup as ``Rx(alpha_{i-1}) Tx(a_{i-1})
    Rz(theta_i) Tz(d_i)`` (Tx and Rx about the same axis commute), ``Tx(a_n) Rx(alpha_n)`` last."""
    mdh = np.zeros((len(dh), 4))
    mdh[:, 2], mdh[:, 3] = dh[:, 0], dh[:, 1]
    mdh[1:, 0], mdh[1:, 1] = dh[:-1, 3], dh[:-1, 2]
    a, alpha = dh[-1, 2], dh[-1, 3]
    last = np.array([[1, 0, 0, a], [0, np.cos(alpha), -np.sin(alpha), 0],
                     [0, np.sin(alpha), np.cos(alpha), 0], [0, 0, 0, 1]])
    return mdh, last


def peer_pybotics(job: dict, variant: str) -> dict:
    """pybotics' own calibration recipe: an OptimizationHandler over its MDH chain and tool
    position, and scipy's least_squares on its per-reading absolute position errors
    (``variant``: the solver's method, ``trf`` scipy's default or ``lm`` MINPACK's)."""
    import scipy.optimize
    from pybotics.optimization import OptimizationHandler, optimize_accuracy
    from pybotics.robot import Robot

    mdh, last = mdh_from_dh(job["nominal_dh"])

    def setup():
        robot = Robot.from_parameters(mdh)
        tool = last.copy()
        tool[:3, 3] = last[:3, :3] @ job["tool_point"] + last[:3, 3]
        robot.tool.matrix = tool
        robot.joint_limits = np.radians(job["limits_deg"]).T
        handler = OptimizationHandler(robot=robot, kinematic_chain_mask=True,
                                      tool_mask=[True, True, True, False, False, False])
        return handler, handler.generate_optimization_vector()

    def fit(state, max_nfev=None):
        handler, x0 = state
        res = scipy.optimize.least_squares(optimize_accuracy, x0, method=variant,
                                           max_nfev=max_nfev,
                                           args=(handler, job["q_train"], job["p_train"]))
        handler.apply_optimization_vector(res.x)
        return handler, res

    # a fit takes tens of seconds (lm) to minutes (trf): the warm-up is one of its steps
    elapsed, (handler, res) = timed_fit(setup, fit, warm=lambda state: fit(state, 2))
    pred = np.array([handler.robot.fk(q)[:3, 3] for q in job["q_test"]])
    return {"time_s": elapsed, "parameters": int(len(res.x)),
            "note": f"MDH chain (24) + tool position (3), least_squares {variant}: "
                    f"{res.message}", **scores(job, pred)}


def run_peer(name: str, data: Path, out: Path, variant: str | None) -> None:
    job = dict(np.load(data))
    job["kind"] = str(job["kind"])
    if job["kind"] == "pose" and name != "figaroh":  # their recipes fit positions only
        result = {"error": f"no pose recipe here: {name}'s is of positions"}
    elif name == "pybotics":
        result = peer_pybotics(job, variant or "trf")
    else:
        result = {"robotkinecal": peer_robotkinecal, "figaroh": peer_figaroh}[name](job)
    out.write_text(json.dumps(result))


def peer_robotkinecal(job: dict) -> dict:
    """robotkinecal's SerialRobotKineCal (POE, Li et al. 2016) on a roboticstoolbox Robot of the
    nominal table: link i is ``Tz(d) Tx(a) Rx(alpha)`` of row i - 1, ``Rz(theta_i)`` and the
    joint's ``Rz(q_i)`` (the variable last, as roboticstoolbox requires); the tool point last."""
    import contextlib
    import io

    import roboticstoolbox as rtb
    from robotkinecal import SerialRobotKineCal

    et = rtb.ET
    links, parent, const = [], None, None
    for i, (theta, d, a, alpha) in enumerate(job["nominal_dh"]):
        head = et.Rz(theta) if const is None else const * et.Rz(theta)
        parent = rtb.Link(head * et.Rz(jindex=i), name=f"link{i + 1}", parent=parent)
        links.append(parent)
        const = et.tz(d) * et.tx(a) * et.Rx(alpha)
    x, y, z = job["tool_point"]
    links.append(rtb.Link(const * et.tx(x) * et.ty(y) * et.tz(z), name="ee", parent=parent))
    robot = rtb.Robot(links)

    def setup():
        cal = SerialRobotKineCal(robot, ee_name="ee")
        cal.set_observations(list(job["q_train"]), list(job["p_train"]))
        return cal

    def fit(cal):
        with contextlib.redirect_stdout(io.StringIO()):  # its rank warnings
            result = cal.solve()
        return cal, result

    elapsed, (cal, result) = timed_fit(setup, fit)
    pred = np.array([cal.forward_kinematics(cal.N_JOINTS + 1, q).t for q in job["q_test"]])
    last = result.iteration_results[-1]
    rank = int(np.linalg.matrix_rank(last.A_all))  # what it identifies; the rest stay put
    return {"time_s": elapsed, "parameters": rank,
            "note": f"POE twists 4/joint + tool point ({cal.N_PARAMS}, rank {rank}), "
                    f"{result.nb_iterations_executed} "
                    f"iterations, converged={result.has_converged} "
                    f"(final step {float(np.linalg.norm(last.twist_corrections)):.1e})",
            **scores(job, pred)}


def peer_figaroh(job: dict) -> dict:
    """FIGAROH's BaseCalibration (``full_params``: six placement errors per joint, reduced to
    the identifiable base set by its QR analysis; the tool point as unknown ``pEE``) on a URDF
    of the nominal robot written by kinmodels.io.urdf_out, its unified YAML configuration and its
    CSV layout; the cost is the plain position residual, the base frame known (identity)."""
    import contextlib
    import io
    import warnings

    import pandas as pd
    import pinocchio as pin
    import yaml
    from figaroh.calibration.base_calibration import BaseCalibration
    from figaroh.calibration.calibration_tools import calc_updated_fkm

    names = [f"j{i + 1}" for i in range(6)]
    pose = job["kind"] == "pose"
    work = Path(tempfile.mkdtemp(prefix="figaroh-"))
    (work / "robot.urdf").write_text(str(job["urdf"]))
    table = {"x1": job["p_train"][:, 0], "y1": job["p_train"][:, 1], "z1": job["p_train"][:, 2]}
    if pose:  # its CSV layout: roll, pitch, yaw (pinocchio's rpy) as phix1, phiy1, phiz1
        rpy = np.array([pin.rpy.matrixToRpy(r) for r in job["R_train"]])
        table.update(phix1=rpy[:, 0], phiy1=rpy[:, 1], phiz1=rpy[:, 2])
    table.update({n: job["q_train"][:, i] for i, n in enumerate(names)})
    pd.DataFrame(table).to_csv(work / "train.csv", index=False)
    config = {"schema_version": "2.0", "robot": {"name": "puma560"}, "tasks": {"calibration": {
        "enabled": True, "type": "calibration",
        "kinematics": {"base_frame": "universe", "tool_frame": "tool"},
        "joints": {"active_joints": names},
        "parameters": {"calibration_level": "full_params", "include_non_geometric": False,
                       "outlier_threshold": 1.0},  # no outliers in this job: keep every row
        "measurements": {"markers": [{"measurable_dof": [True] * 3 + [pose] * 3}],
                         "poses": {"base_pose": None, "tool_pose": None}},
        "data": {"number_of_samples": COUNT, "source_file": str(work / "train.csv")}}}}
    (work / "config.yaml").write_text(yaml.safe_dump(config))

    class PositionCalibration(BaseCalibration):
        # unweighted, as FIGAROH's: the job's 0.05 mm and 0.05 mrad are equal in m and rad
        def cost_function(self, var):
            res = self.PEE_measured - calc_updated_fkm(self.model, self.data, var,
                                                       self.q_measured, self.calib_config)
            if pose:  # component-major rows; an angle difference across +-pi is wrapped
                res = res.reshape(6, -1).copy()
                res[3:] = np.angle(np.exp(1j * res[3:]))
                res = res.ravel()
            return res

    def setup():  # reading the URDF and the YAML: setup, as kinmodels' chain and options
        robot = pin.RobotWrapper.BuildFromURDF(str(work / "robot.urdf"))
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cal = PositionCalibration(robot, str(work / "config.yaml"))
        cal.calib_config["known_baseframe"] = True  # the instrument frame is the base
        cal.calib_config["known_tipframe"] = False  # the tool point is identified
        return cal

    def fit(cal):  # its identifiable base set (QR) and the fit, as kinmodels' identification
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cal.initialize()
            cal.solve(enable_logging=False)
        return cal

    elapsed, cal = timed_fit(setup, fit)
    # component-major: all x, then all y, then all z (then the rpy angles)
    pred = np.asarray(calc_updated_fkm(cal.model, cal.data, cal.var_, job["q_test"],
                                       cal.calib_config)).reshape(6 if pose else 3, -1).T
    rotations = np.array([pin.rpy.rpyToMatrix(a) for a in pred[:, 3:]]) if pose else None
    return {"time_s": elapsed, "parameters": int(len(cal.var_)),
            "note": f"full_params base set ({len(cal.var_)}), {cal.STATUS}",
            **scores(job, pred[:, :3], rotations)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("name", choices=["pybotics", "robotkinecal", "figaroh"])
    parser.add_argument("data", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--variant", help="pybotics: least_squares' method (trf, lm)")
    args = parser.parse_args()
    run_peer(args.name, args.data, args.out, args.variant)


if __name__ == "__main__":
    main()
