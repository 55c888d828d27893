"""Identify higher-pair joint errors of a simulated RPR arm (docs/higher-pairs.md).

The arm: a vertical rotary column (joint 1, R), a horizontal boom along which a carriage slides
(joint 2, P, travel 0 to 0.5 m), and a wrist on the carriage turning about a vertical axis
(joint 3, R), the tool 0.2 m below the boom. The simulated robot ("truth") differs from the
nominal design by

* link errors: every modified-DH parameter perturbed (1 mm, 1 mrad);
* (a) a bent bar: the boom is a circular arc of radius ``BAR_RADIUS`` (200 m) in a plane at
  ``BAR_PLANE`` to the joint frame's x axis, so the carriage pitches by ``s / R`` and deviates
  sideways by ``R (1 - cos(s / R)) ~ s^2 / 2R`` (0.625 mm at the end of travel); the bar is also
  twisted, ``ROLL_PER_M`` rad per metre of travel;
* (b) an eccentric bearing and gear on joint 1: transmission error ``GEAR_ERROR sin(q - 0.4)``,
  tilt wobble ``WOBBLE cos q`` about the joint frame's x axis and radial runout
  ``RUNOUT cos q`` along it, all fixed in the joint frame (a first harmonic that does not turn
  with the joint, so no lower pair can absorb it).

The true motions are simulated exactly (the arc, not its quadratic), independently of the
model's product code. Poses are measured with Gaussian noise: ``noise = (position m, rotation
rad)`` per axis, default (10 um, 20 urad). Two models are fitted by Levenberg-Marquardt
(``fit_parameters``) to ``train`` configurations and scored on ``test`` held-out ones:

(i)  the best lower-pair fit: ``mdh``, every identifiable parameter free (the columns that
     ``dependent_columns`` finds dependent are fixed at nominal);
(ii) the higher-pair model: ``mdh`` with a first-order harmonic on joint 1 and the seed's
     quadratic (eq. 11) on joint 2, all six terms; free: the mask
     ``dependent_corrections`` recommends (constant terms and the coefficients that duplicate
     the base's axis parameters fixed, the base's identifiable parameters free).

Run ``python docs/examples/higher_pair_identification.py --plot docs/higher_pairs.png``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from kinmodels.plugins.higher_pair import CorrectedModel, JointCorrection
from kinmodels.plugins.mdh import MDH

from kinmodels.calibration.dependence import dependent_corrections
from kinmodels.calibration.identification import (
    dependent_columns,
    fit_parameters,
    identification_jacobian,
    numerical_rank,
)
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.kinematics.screw import exp_twist, rot_z, rotation_from_vector, transform

STRUCTURE = "RPR"
TRAVEL = (0.0, 0.5)  # joint 2, m
BAR_RADIUS = 200.0  # m
BAR_PLANE = 0.6  # rad, plane of the bend about the bar, from the joint frame's x axis
ROLL_PER_M = 1e-3  # rad per metre of travel
GEAR_ERROR = 200e-6  # rad
WOBBLE = 80e-6  # rad
RUNOUT = 30e-6  # m
LINK_ERROR = (1e-3, 1e-3)  # m, rad (standard deviation of each base-model parameter error)


def nominal_chain() -> Chain:
    joints = (Joint("R", [0, 0, 1], [0, 0, 0], "column"),
              Joint("P", [1, 0, 0], [0, 0, 0], "boom"),
              Joint("R", [0, 0, -1], [0.2, 0, 0.4], "wrist"))
    tool = transform(np.eye(3), [0.2, 0.05, 0.2])
    return Chain(joints, tool)


def _bent_bar(s):
    """True motion of the carriage in joint 2's frame: the arc, turned into the bend plane,
    then the bar's twist. ``(N,) -> (N, 4, 4)``."""
    phi = s / BAR_RADIUS
    arc = np.zeros(s.shape + (4, 4))
    c, si = np.cos(phi), np.sin(phi)
    arc[:, 0, 0], arc[:, 0, 2], arc[:, 1, 1] = c, si, 1  # rot_y(phi)
    arc[:, 2, 0], arc[:, 2, 2], arc[:, 3, 3] = -si, c, 1
    arc[:, 0, 3], arc[:, 2, 3] = BAR_RADIUS * (1 - c), BAR_RADIUS * si
    plane = rot_z(BAR_PLANE)
    return plane @ arc @ rot_z(-BAR_PLANE) @ rot_z(ROLL_PER_M * s)


def _eccentric(q):
    """True motion of joint 1 in its frame: eccentric bearing and gear. ``(N,) -> (N, 4, 4)``."""
    xi = np.zeros(q.shape + (6,))
    xi[:, 0] = RUNOUT * np.cos(q)
    xi[:, 3] = WOBBLE * np.cos(q)
    xi[:, 5] = GEAR_ERROR * np.sin(q - 0.4)
    return exp_twist(xi, np.ones_like(q)) @ rot_z(q)


def true_poses(base_params, q):
    """The simulated robot: MDH link transforms of ``base_params`` and the true joint motions
    (the model's product code is not used)."""
    consts = MDH().link_constants(base_params, STRUCTURE)
    motions = (_eccentric(q[:, 0]), _bent_bar(q[:, 1]), rot_z(q[:, 2]))
    out = np.broadcast_to(consts[0], (q.shape[0], 4, 4))
    for i, m in enumerate(motions):
        out = out @ m @ consts[i + 1]
    return out


def _readings(rng, count):
    q = rng.uniform(-np.pi, np.pi, size=(count, 3))
    q[:, 1] = rng.uniform(*TRAVEL, size=count)
    return q


def _measure(rng, poses, noise):
    sp, sr = noise
    out = poses.copy()
    out[:, :3, 3] += rng.normal(0, sp, size=(len(poses), 3))
    tilt = rotation_from_vector(rng.normal(0, sr, size=(len(poses), 3)))
    out[:, :3, :3] = tilt @ poses[:, :3, :3]
    return out


def _errors(pred, ref):
    """Per-axis RMS of the position difference (m) and of the small rotation (rad)."""
    dp = pred[:, :3, 3] - ref[:, :3, 3]
    rel = ref[:, :3, :3] @ np.swapaxes(pred[:, :3, :3], -1, -2)
    dr = 0.5 * np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                         rel[:, 1, 0] - rel[:, 0, 1]], axis=-1)
    return (float(np.sqrt(np.mean(dp**2))), float(np.sqrt(np.mean(dr**2))),
            np.linalg.norm(dp, axis=1))


def higher_pair_model() -> CorrectedModel:
    return CorrectedModel(MDH(), {1: JointCorrection("harmonic", order=1),
                                  2: JointCorrection("polynomial", degree=2, joint_range=TRAVEL)},
                          name="mdh+rpr-example")


def run_example(seed: int = 0, noise=(10e-6, 20e-6), plot_path=None, *, train: int = 60,
                test: int = 40) -> dict:
    """Simulate, identify both models, score them on held-out configurations. Returns the
    figures (SI units); writes the plot to ``plot_path`` if given."""
    rng = np.random.default_rng(seed)
    mdh = MDH()
    nominal = mdh.from_screw(nominal_chain())
    scale = np.array([LINK_ERROR[0] if u == "m" else LINK_ERROR[1]
                      for u in mdh.parameter_units(STRUCTURE)])
    true_base = nominal + rng.normal(size=nominal.size) * scale
    q_train, q_test = _readings(rng, train), _readings(rng, test)
    truth_train, truth_test = true_poses(true_base, q_train), true_poses(true_base, q_test)
    meas_train, meas_test = _measure(rng, truth_train, noise), _measure(rng, truth_test, noise)
    length = noise[0] / noise[1]  # position rows / L weigh like rotation rows: whitened

    # (i) lower pair: every identifiable mdh parameter
    jac = identification_jacobian(mdh, nominal, q_train, STRUCTURE, length=length)
    rank, _ = numerical_rank(jac)
    free_lp = np.ones(nominal.size, bool)
    free_lp[dependent_columns(jac, rank)] = False
    p_lp, _ = fit_parameters(mdh, STRUCTURE, q_train, meas_train, nominal, length=length,
                             free=free_lp)

    # (ii) higher pair: the mask dependent_corrections recommends
    model = higher_pair_model()
    p0 = np.concatenate([nominal, np.zeros(len(model.coefficient_indices(STRUCTURE)))])
    dep = dependent_corrections(model, p0, STRUCTURE, q_train, length)
    free_hp = np.array(dep["recommended"]["free"])
    p_hp, _ = fit_parameters(model, STRUCTURE, q_train, meas_train, p0, length=length,
                             free=free_hp)

    lp_meas = _errors(mdh.forward(p_lp, q_test, STRUCTURE), meas_test)
    hp_meas = _errors(model.forward(p_hp, q_test, STRUCTURE), meas_test)
    lp_true = _errors(mdh.forward(p_lp, q_test, STRUCTURE), truth_test)
    hp_true = _errors(model.forward(p_hp, q_test, STRUCTURE), truth_test)
    figures = {
        "noise_position_m": noise[0], "noise_rotation_rad": noise[1],
        "train": train, "test": test, "seed": seed,
        "lower_pair_free": int(free_lp.sum()), "lower_pair_parameters": int(nominal.size),
        "higher_pair_free": int(free_hp.sum()), "higher_pair_parameters": int(p0.size),
        "higher_pair_rank_all_free": dep["rank"],
        "higher_pair_fixed": dep["recommended"]["fix"],
        "lower_pair_rms_position_m": lp_meas[0], "lower_pair_rms_rotation_rad": lp_meas[1],
        "higher_pair_rms_position_m": hp_meas[0], "higher_pair_rms_rotation_rad": hp_meas[1],
        "lower_pair_rms_position_vs_truth_m": lp_true[0],
        "higher_pair_rms_position_vs_truth_m": hp_true[0],
        "lower_pair_max_position_m": float(np.max(lp_meas[2])),
        "higher_pair_max_position_m": float(np.max(hp_meas[2])),
    }
    if plot_path is not None:
        _plot(plot_path, q_test, lp_meas[2], hp_meas[2], figures)
    return figures


def _plot(path, q, lp, hp, fig_data):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    noise3 = np.sqrt(3) * fig_data["noise_position_m"] * 1e6
    lp_rms = fig_data["lower_pair_rms_position_m"] * 1e6
    hp_rms = fig_data["higher_pair_rms_position_m"] * 1e6
    for ax, col, label in ((axes[0], 1, "joint 2 (bent bar) travel s [m]"),
                           (axes[1], 0, "joint 1 (eccentric gear) angle q [rad]")):
        ax.semilogy(q[:, col], lp * 1e6, "o", color="tab:red", ms=4,
                    label=f"lower pair (mdh), RMS {lp_rms:.0f} um/axis")
        ax.semilogy(q[:, col], hp * 1e6, "s", color="tab:blue", ms=4,
                    label=f"higher pair, RMS {hp_rms:.1f} um/axis")
        ax.axhline(noise3, color="k", ls="--", lw=1,
                   label=f"noise level: sqrt(3) x {fig_data['noise_position_m'] * 1e6:g} um")
        ax.set_xlabel(label)
    axes[0].set_ylabel("held-out position residual |dp| [um]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(f"RPR arm, {fig_data['train']} training / {fig_data['test']} held-out poses, "
                 f"noise {fig_data['noise_position_m'] * 1e6:g} um, "
                 f"{fig_data['noise_rotation_rad'] * 1e6:g} urad per axis", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary(f: dict) -> str:
    """The figures of docs/higher-pairs.md's table, one line per model (3 significant digits)."""
    def um(x):
        return f"{x * 1e6:.3g}"
    return (f"(i) lower pair (mdh), {f['lower_pair_free']} of {f['lower_pair_parameters']} "
            f"parameters free: held out {um(f['lower_pair_rms_position_m'])} um position, "
            f"{um(f['lower_pair_rms_rotation_rad'])} urad rotation per axis, "
            f"{um(f['lower_pair_rms_position_vs_truth_m'])} um against the noise-free truth, "
            f"largest {um(f['lower_pair_max_position_m'])} um\n"
            f"(ii) higher pair, {f['higher_pair_free']} of {f['higher_pair_parameters']} "
            f"parameters free (rank {f['higher_pair_rank_all_free']} with every one free): held "
            f"out {um(f['higher_pair_rms_position_m'])} um position, "
            f"{um(f['higher_pair_rms_rotation_rad'])} urad rotation per axis, "
            f"{um(f['higher_pair_rms_position_vs_truth_m'])} um against the noise-free truth, "
            f"largest {um(f['higher_pair_max_position_m'])} um")


def seed_ranges(first: int, last: int, train: int, test: int) -> str:
    """The range of both models' held-out position RMS per axis over seeds first..last."""
    runs = [run_example(seed=s, train=train, test=test) for s in range(first, last + 1)]
    hp = [r["higher_pair_rms_position_m"] * 1e6 for r in runs]
    lp = [r["lower_pair_rms_position_m"] * 1e6 for r in runs]
    return (f"seeds {first}-{last}, held-out position RMS per axis: higher pair "
            f"{min(hp):.1f}-{max(hp):.1f} um, lower pair {min(lp):.1f}-{max(lp):.1f} um")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train", type=int, default=60)
    ap.add_argument("--test", type=int, default=40)
    ap.add_argument("--plot", help="write the residual plot here (PNG)")
    ap.add_argument("--summary", action="store_true",
                    help="print the figures of docs/higher-pairs.md's table instead of JSON")
    ap.add_argument("--seeds", metavar="FIRST-LAST",
                    help="print the range of the held-out position RMS over these seeds")
    args = ap.parse_args(argv)
    if args.seeds:
        first, _, last = args.seeds.partition("-")
        print(seed_ranges(int(first), int(last or first), args.train, args.test))
        return
    figures = run_example(seed=args.seed, plot_path=args.plot, train=args.train, test=args.test)
    print(summary(figures) if args.summary else json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
