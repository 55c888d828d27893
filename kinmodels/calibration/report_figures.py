"""The figures of the calibration report (:mod:`kinmodels.calibration.report`), as PNG
bytes: error histograms before and after, error against reading and against each joint, the
correlation matrix. Positions in mm; readings whose error no figure can show (NaN, infinite,
past a float in mm) are left out and listed by :func:`unplottable`."""

from __future__ import annotations

import io

import numpy as np

#: Resolution of the figures: legible tick labels at a page's width.
PNG_DPI = 110
__all__ = ["unplottable", "histogram_png", "against_reading_png", "against_joints_png",
           "correlation_png"]


def finite(values: np.ndarray) -> np.ndarray:
    """The finite entries (readings without a position row are NaN; a diverged one may be
    infinite, which no histogram can bin)."""
    values = np.asarray(values, float)
    return values[np.isfinite(values)]


def in_mm(errors) -> np.ndarray:
    """Errors (m) in mm; one too large for a float in mm (past 1.8e305 m) becomes infinite."""
    with np.errstate(over="ignore"):
        return np.asarray(errors, float) * 1e3


def unplottable(sets: dict) -> list[str]:
    """By set and stage, the readings (from 1) whose position error no figure can show:
    infinite, or too large in mm. A NaN error (a reading with no position row) is not one."""
    items = []
    for label, pair in sets.items():
        for when, errors in zip(("before", "after"), pair):
            bad = np.flatnonzero(np.isinf(in_mm(errors)))
            if bad.size:
                shown = ", ".join(str(i + 1) for i in bad[:10]) + ", ..." * (bad.size > 10)
                items.append(f"{label}, {when}: {bad.size} reading(s) with a non-finite "
                             f"position error (readings {shown}), left out of the figures")
    return items


# --------------------------------------------------------------------------- figures
def png(fig) -> bytes:
    """The figure as PNG at :data:`PNG_DPI`. Every figure is laid out by its constrained
    layout (which makes room for tick labels, titles, a legend or colorbar outside the axes);
    the layout runs once here and is then fixed, so that saving draws the figure once: with a
    layout engine or ``bbox_inches="tight"`` savefig first draws it without output to place
    things, and each draw of a report's four figures costs ~0.1 s."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.set_dpi(PNG_DPI)
    fig.get_layout_engine().execute(fig)
    fig.set_layout_engine(None)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=PNG_DPI)
    return buf.getvalue()


def histogram_png(sets: dict) -> bytes:
    """``sets``: label -> (before (N,), after (N,)) position errors in m. One row per set,
    before and after side by side, each on its own scale (after is often 100x smaller)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.4, 2.8 * len(sets)), layout="constrained")
    for i, (label, pair) in enumerate(sets.items()):
        for j, (when, errors) in enumerate(zip(("before", "after"), pair)):
            mm = finite(in_mm(errors))
            ax = fig.add_subplot(len(sets), 2, 2 * i + j + 1)
            # one filled outline, not 30 bars: the same picture (the bars have no edges),
            # 120 patches fewer to lay out and draw
            ax.hist(mm, bins=30, color="C1" if j else "C0", histtype="stepfilled")
            ax.set_xlabel("position error (mm)")
            ax.set_ylabel("readings")
            with np.errstate(over="ignore"):
                rms = np.sqrt(np.mean(mm ** 2)) if mm.size else np.nan
            ax.set_title(f"{label}, {when} (RMS {rms:.3g} mm)")
    return png(fig)


def against_reading_png(sets: dict) -> bytes:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.4, 3.2), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    start = 0
    for label, (before, after) in sets.items():
        idx = np.arange(start, start + before.size)
        for when, errors in (("before", before), ("after", after)):
            mm = in_mm(errors)
            ok = np.isfinite(mm)
            ax.semilogy(idx[ok], np.maximum(mm[ok], 1e-6), ".",
                        label=f"{label}, {when}")
        start += before.size
    ax.set_xlabel("reading")
    ax.set_ylabel("position error (mm)")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return png(fig)


def against_joints_png(q: np.ndarray, after: np.ndarray) -> bytes:
    """Calibrated error against each joint's reading: a pattern (a period in a joint's
    angle) is what a lower-pair model leaves of a joint that is not a lower pair."""
    from matplotlib.figure import Figure

    n = q.shape[1]
    cols = min(n, 4)
    rows = -(-n // cols)
    fig = Figure(figsize=(2.3 * cols, 2.1 * rows), layout="constrained")
    mm = in_mm(after)
    ok = np.isfinite(mm)
    for i in range(n):
        ax = fig.add_subplot(rows, cols, i + 1)
        ax.plot(q[ok, i], mm[ok], ".", markersize=3)
        ax.set_xlabel(f"q{i + 1}")
        if i % cols == 0:
            ax.set_ylabel("error after (mm)")
    return png(fig)


def correlation_png(names, corr) -> bytes:
    from matplotlib.figure import Figure

    n = len(names)
    size = min(2.5 + 0.22 * n, 12)
    fig = Figure(figsize=(size + 1, size), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    image = ax.imshow(corr, cmap="RdBu_r", vmin=-1, vmax=1)
    ax.set_xticks(range(n), names, rotation=90, fontsize=7)
    ax.set_yticks(range(n), names, fontsize=7)
    fig.colorbar(image, ax=ax, label="correlation")
    return png(fig)


# --------------------------------------------------------------------------- content
