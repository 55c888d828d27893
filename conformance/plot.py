"""The picture of proportionality: each model's largest parameter against the misalignment of
two nearly parallel axes, on log axes (matplotlib, written to a file on request)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from kinmodels.errors import KinmodelsError
from kinmodels.io.chain_io import write_atomic
from kinmodels.kinematics.chain import Chain
from kinmodels.kinematics.screw import rotation_about_axis
from kinmodels.model.checked import checked

#: Misalignment angles of the sweep (rad).
MISALIGNMENTS = np.logspace(-10, -2, 33)
#: Resolution of a raster plot (dots per inch).
PLOT_DPI = 120


def near_parallel_chain(angle: float, *, offset: float = 0.3, length: float = 1.0) -> Chain:
    """A 3R arm whose joints 2 and 3 are parallel but for ``angle`` (rad), their lines
    ``offset * length`` apart; joint 1 perpendicular to them."""
    u2 = np.array([0.0, 1.0, 0.0])
    u3 = rotation_about_axis(np.array([0.0, 0.0, 1.0]), angle) @ u2
    axes = [[0, 0, 1], u2, u3]
    points = np.array([[0, 0, 0], [0, 0, 0.4], [offset, 0, 0.4]]) * length
    tool = np.eye(4)
    tool[:3, 3] = np.array([0.8, 0.1, 0.4]) * length
    return Chain.from_arrays("RRR", axes, points, tool)


def largest_parameter(model, chain: Chain) -> float:
    """Largest |parameter|, lengths in units of L; ``nan`` if the model cannot express it."""
    model = checked(model)  # a plugin's failure is a ModelContractError: no point on the curve
    try:
        structure = model.structure_for(chain)
        p = model.from_screw(chain)
    except KinmodelsError:
        return float("nan")
    length = chain.characteristic_length()
    units = model.parameter_units(structure)
    return float(max(abs(v) / (length if u == "m" else 1.0) for v, u in zip(p, units)))


def proportionality_curves(models: dict, angles=MISALIGNMENTS) -> dict[str, np.ndarray]:
    return {name: np.array([largest_parameter(m, near_parallel_chain(a)) for a in angles])
            for name, m in models.items()}


def write_plot(path, models: dict, angles=MISALIGNMENTS) -> dict[str, np.ndarray]:
    """Plot the curves of ``models`` (name -> Model) to ``path`` (format from its suffix),
    atomically; returns the curves."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    curves = proportionality_curves(models, angles)
    # a figure of its own (not pyplot's: no backend to switch, no figure manager), at the dpi
    # it is saved with, so that the layout measures the texts the drawing draws: matplotlib
    # keeps the parsed tick labels (mathtext of the log axis) by dpi
    fig = Figure(figsize=(7, 4.5), dpi=PLOT_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    styles = [("-", "o"), ("--", "s"), (":", "^"), ("-.", "v"), ("-", "x"), ("--", "+"),
              (":", "d"), ("-.", "*"), ("-", "."), ("--", "1")]
    for k, (name, values) in enumerate(curves.items()):
        line, marker = styles[k % len(styles)]
        # overlapping curves (conventions that extract alike) stay visible by their styles
        ax.loglog(angles, values, linestyle=line, marker=marker, markersize=4, alpha=0.8,
                  markevery=(k % 4, 4), label=name)
    ax.set_xlabel("misalignment of joints 2 and 3 (rad)")
    ax.set_ylabel("largest |parameter| (lengths in L, angles in rad)")
    ax.set_title("Proportionality: parameters of a 3R arm with nearly parallel axes")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    picture = io.BytesIO()
    fig.savefig(picture, dpi=PLOT_DPI, format=Path(path).suffix.lstrip(".").lower())
    write_atomic(path, picture.getvalue())
    return curves
