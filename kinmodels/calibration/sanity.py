"""Checks of the readings against the robot, before anything is fitted.

A measurement file can be valid (every cell a finite number in a known unit) and still be
nonsense for this robot: positions in millimetres under a column without ``[mm]``, joint
readings in degrees, a length unit on a revolute joint, a row copied twice, a column that never
changes. The robot's joint kinds, its joint limits and the nominal robot's predictions at the
same joint readings are known, so each of these is found and named, with the likely unit,
before the fit (a :class:`ImplausibleReadingsError`, exit code 2 from the command line):

* ``units``: a length unit on a revolute joint's column, an angle unit on a prismatic one;
  joint readings beyond the joint's limits (by :data:`LIMIT_MARGIN`) that a unit explains;
  positions whose spread differs from the nominal robot's by more than :data:`SPREAD_RATIO`,
  with the unit that explains the ratio;
* ``duplicates``: two rows with the same joint readings, marker and measurement;
* ``constant``: a joint or coordinate column with one value in every row;
* ``misfit``: readings that the nominal robot, with its instrument frame and markers fitted,
  misses by more than :data:`MISFIT_LIMIT` of its size, or turns by more than
  :data:`MISFIT_ANGLE` (:func:`check_misfit`), with the column whose unit explains it where
  one does, or the lines of the few readings that alone miss.

``accept`` names the checks a caller knows to be wrong for its readings (a joint locked on
purpose: ``accept=("constant",)``); the others still run.
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.quantiles import sample_median
from kinmodels.errors import ImplausibleReadingsError
from kinmodels.io.measurement_table import ANGLE_UNITS, LENGTH_UNITS, POSITION_COLUMNS
from kinmodels.kinematics.geometry import rms_spread

CHECKS = ("units", "duplicates", "constant", "misfit")
#: Readings beyond a joint's stated limits by more than this (rad; for a prismatic joint this
#: fraction of L) are no readings of it: controllers keep joints within their limits, and
#: encoders err by micro-radians.
LIMIT_MARGIN = 0.1
#: Bound on the magnitude of a revolute reading where no limit is stated (rad): a joint
#: wrapped by its encoder reads within one turn either way.
REVOLUTE_BOUND = 2 * np.pi
#: The measured positions' spread (RMS distance from their centre) and the nominal robot's at
#: the same readings agree within this factor for any real job: the instrument frame does not
#: change a spread, and a tool or marker offset of a tenth of the robot's size changes it by
#: far less. A unit mistake changes it by 25 (in), 100 (cm), 1000 (mm) or more.
SPREAD_RATIO = 3.0
#: The nominal robot with its frames fitted misses real readings by manufacturing errors
#: (millimetres, ~1% of its size): more than this fraction of its size is no such error.
MISFIT_LIMIT = 0.1
#: The same for orientations (rad): manufacturing errors tilt each axis by ~1e-3 rad, a tool
#: by ~1e-2 rad after six joints, and the instrument's and the markers' rotations are fitted;
#: a joint in degrees read as radians, or angles of another convention, turn it by radians.
MISFIT_ANGLE = 0.1
#: Unit names in the messages.
UNIT_WORDS = {"m": "metres", "cm": "centimetres", "mm": "millimetres", "um": "micrometres",
              "in": "inches", "rad": "radians", "deg": "degrees", "mrad": "milliradians"}


def _explaining_unit(ratio: float, current: float, units: dict) -> str | None:
    """The unit (of ``units``) whose factor is the current one over ``ratio`` within a
    factor of 2: what the column's values were written in."""
    wanted = current / ratio
    best = min(units, key=lambda u: abs(np.log(units[u] / wanted)))
    return best if abs(np.log(units[best] / wanted)) < np.log(2) else None


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def check_joint_columns(meas, kinds: str, limits, length: float, accept=()) -> None:
    """Units of the joint columns against the joint kinds and readings against the limits
    ``(n, 2)`` (NaN where none is stated); :class:`ImplausibleReadingsError` naming the
    column."""
    if "units" in accept:
        return
    units = meas.column_units
    lim = np.full((len(kinds), 2), np.nan) if limits is None else np.asarray(limits, float)
    for j, kind in enumerate(kinds):
        col = f"q{j + 1}"
        unit = units.get(col)
        wrong = LENGTH_UNITS if kind == "R" else ANGLE_UNITS
        if unit in wrong:
            joint = "revolute" if kind == "R" else "prismatic"
            right = "q{0}[deg] or q{0}[rad]" if kind == "R" else "q{0}[mm] or q{0}[m]"
            raise ImplausibleReadingsError(
                f"column {col}[{unit}]: joint {j + 1} is {joint}, and [{unit}] is "
                f"{'a length' if kind == 'R' else 'an angle'}: write {right.format(j + 1)}",
                file=meas.source, check="units", column_name=col)
        values = meas.q[:, j]
        lo, hi = lim[j]
        margin = LIMIT_MARGIN * (1 if kind == "R" else length)
        if np.isnan(lo) or np.isnan(hi):
            if kind != "R":
                continue
            lo, hi, stated = -REVOLUTE_BOUND, REVOLUTE_BOUND, "one turn either way"
        else:
            stated = f"its limits are [{_fmt(lo)}, {_fmt(hi)}] {'rad' if kind == 'R' else 'm'}"
        if values.min() >= lo - margin and values.max() <= hi + margin:
            continue
        factor = {None: 1.0, "": 1.0}.get(unit, (LENGTH_UNITS | ANGLE_UNITS).get(unit, 1.0))
        raw = values / factor
        candidates = ({"deg": ANGLE_UNITS["deg"], "mrad": ANGLE_UNITS["mrad"]} if kind == "R"
                      else {"mm": LENGTH_UNITS["mm"], "cm": LENGTH_UNITS["cm"]})
        # a unit is the likely reason only where the readings cannot be this joint's in any
        # unit of its kind that size: beyond a turn for radians, beyond ten times the travel
        # for metres (readings slightly past a limit are a wrong limit or column instead)
        impossible = (np.max(np.abs(values)) > REVOLUTE_BOUND if kind == "R"
                      else np.ptp(values) > 10 * max(hi - lo, margin))
        fits = [u for u, f in candidates.items() if impossible
                and raw.min() * f >= lo - margin and raw.max() * f <= hi + margin]
        hint = (f": {UNIT_WORDS[fits[0]]}? write {col}[{fits[0]}]" if fits else
                ": a wrong unit or column, or limits other than this robot's")
        shown = f"[{unit}]" if unit else ""
        raise ImplausibleReadingsError(
            f"column {col}{shown} spans {_fmt(values.min())} to {_fmt(values.max())} "
            f"{'rad' if kind == 'R' else 'm'}, and {stated}{hint}", file=meas.source,
            check="units", column_name=col)


def check_position_spread(meas, predicted: np.ndarray, length: float, accept=()) -> None:
    """The measured positions' spread against the nominal robot's ``predicted`` positions
    ``(N, 3)`` at the same readings: a column (or all three) in another unit than stated."""
    if "units" in accept or meas.kind not in ("point", "pose"):
        return
    mask = meas.position_measured()
    full = mask.all(axis=1)
    ref = predicted[full] if full.sum() >= 3 else predicted
    spread_ref = rms_spread(ref)
    if spread_ref < 1e-3 * length:  # the robot hardly moved: no scale to compare against
        return
    units = meas.column_units
    current = {c: LENGTH_UNITS.get(units.get(c) or "m", 1.0) for c in POSITION_COLUMNS}
    # one column at a time first: a coordinate in another unit than its neighbours spreads
    # far more than the whole robot's positions in all three coordinates
    for a, col in enumerate(POSITION_COLUMNS):
        values = meas.positions[mask[:, a], a]
        if len(values) < 3:
            continue
        std = float(np.std(values))
        others = [b for b in range(3) if b != a and mask[:, b].any()]
        if std > SPREAD_RATIO * spread_ref and not all(
                np.std(meas.positions[mask[:, b], b]) > SPREAD_RATIO * spread_ref
                for b in others):
            unit = _explaining_unit(std / (spread_ref / np.sqrt(3)), current[col],
                                    LENGTH_UNITS)
            hint = (f": {UNIT_WORDS[unit]}? write {col}[{unit}]" if unit
                    else ": a wrong unit or column")
            raise ImplausibleReadingsError(
                f"column {col} spreads {_fmt(std)} m (standard deviation), more than the "
                f"nominal robot's positions at the same readings in all three coordinates "
                f"({_fmt(spread_ref)} m){hint}", file=meas.source, check="units",
                column_name=col)
    if full.sum() >= 3:
        pts = meas.positions[full]
        spread = rms_spread(pts)
        ratio = spread / spread_ref
        cols = [c for c, a in zip(POSITION_COLUMNS, range(3)) if mask[:, a].any()]
        if ratio > SPREAD_RATIO or ratio < 1 / SPREAD_RATIO:
            unit = _explaining_unit(ratio, current[cols[0]], LENGTH_UNITS) \
                if len({current[c] for c in cols}) == 1 else None
            hint = (f": {UNIT_WORDS[unit]}? write " + ", ".join(f"{c}[{unit}]" for c in cols)
                    if unit else ": a wrong unit, or readings of another robot")
            far = float(np.max(np.linalg.norm(pts, axis=1)))
            raise ImplausibleReadingsError(
                f"positions lie up to {_fmt(far)} m from the instrument's origin and spread "
                f"{_fmt(spread)} m (RMS about their centre), where the nominal robot's, at "
                f"the same joint readings, spread {_fmt(spread_ref)} m (a robot of "
                f"{_fmt(length)} m){hint}", file=meas.source, check="units")


def _repeated_exactly(keys: np.ndarray) -> tuple[int, int] | None:
    order = np.lexsort(keys.T[::-1])
    ordered = keys[order]
    repeats = np.flatnonzero(np.all(ordered[1:] == ordered[:-1], axis=1)) + 1
    if not repeats.size:
        return None
    seconds = repeats[~np.isin(repeats - 1, repeats)]  # the second row of each run
    k = seconds[np.argmin(order[seconds])]
    return int(order[k - 1]), int(order[k])


def first_repeated_row(keys: np.ndarray) -> tuple[int, int] | None:
    """``(j, i)``: the first row ``i`` of ``keys`` ``(N, c)`` (integers) equal to an earlier
    one, and the first such ``j``; ``None`` when all rows differ. Equal rows have equal
    hashes (a sum of the columns times fixed odd numbers, wrapping), so one sort of the
    hashes finds the few rows that can repeat; a stable sort of those rows puts equal ones
    next to each other in their order, so each run's first two are its ``j`` and ``i``."""
    if len(keys) < 2:
        return None
    keys = np.asarray(keys, dtype=np.int64)
    odd = np.random.default_rng(0).integers(1, 2 ** 62, size=keys.shape[1]) | 1
    with np.errstate(over="ignore"):
        hashes = (keys * odd).sum(axis=1)
    order = np.argsort(hashes, kind="stable")
    same = np.flatnonzero(hashes[order][1:] == hashes[order][:-1])
    if not same.size:
        return None
    maybe = np.unique(np.concatenate([order[same], order[same + 1]]))  # ascending rows
    pair = _repeated_exactly(keys[maybe])
    return None if pair is None else (int(maybe[pair[0]]), int(maybe[pair[1]]))


def check_duplicates_and_constants(meas, accept=()) -> None:
    """Two identical rows (joint readings, marker and measurement), and a joint or coordinate
    column with a single value."""
    n = meas.count
    if "duplicates" not in accept and n > 1:
        parts = [meas.q, np.where(meas.position_measured(), meas.positions, np.nan)]
        if meas.quaternions is not None:
            parts.append(meas.quaternions)
        parts += [np.asarray(v, float)[:, None] for v in meas.extra.values()
                  if np.asarray(v).dtype != object]
        table = np.concatenate(parts, axis=1)
        named = [np.asarray(v) for v in meas.extra.values() if np.asarray(v).dtype == object]
        labels = meas.markers.tolist() if not named else list(zip(
            *[list(map(str, a.tolist())) for a in [meas.markers, *named]]))
        codes: dict = {}
        label_codes = np.fromiter((codes.setdefault(label, len(codes)) for label in labels),
                                  dtype=np.int64, count=n)
        pair = first_repeated_row(np.column_stack([
            label_codes, np.nan_to_num(table, nan=np.inf).view(np.int64)]))
        if pair is not None:
            j, i = pair
            raise ImplausibleReadingsError(
                f"lines {meas.lines[j]} and {meas.lines[i]} are the same reading (the same "
                "joint readings, marker and measurement): a row written twice?",
                file=meas.source, check="duplicates", line=int(meas.lines[i]) or None)
    if "constant" in accept or n < 3:
        return
    for j in range(meas.joint_count):
        if np.ptp(meas.q[:, j]) == 0:
            raise ImplausibleReadingsError(
                f"column q{j + 1} is {meas.q[0, j]:.6g} in all {n} readings: joint {j + 1} "
                "never moved, so nothing locates its axis (move it across the readings, or "
                "hold its parameters with --fix)", file=meas.source, check="constant",
                column_name=f"q{j + 1}")
    mask = meas.position_measured()
    for a, col in enumerate(POSITION_COLUMNS):
        values = meas.positions[mask[:, a], a]
        if len(values) >= 3 and np.ptp(values) == 0:
            raise ImplausibleReadingsError(
                f"column {col} is {values[0]:.6g} in all {len(values)} readings that give it: "
                "a coordinate the instrument did not measure? leave the column out (or its "
                "cells empty)", file=meas.source, check="constant", column_name=col)


def misfit_score(position_rms: float, orientation_rms: float | None, length: float) -> float:
    """How far readings are from the nominal robot, in units of the misfit limits: the larger
    of ``position_rms / (MISFIT_LIMIT L)`` and ``orientation_rms / MISFIT_ANGLE``; above 1
    :func:`check_misfit` refuses."""
    score = position_rms / (MISFIT_LIMIT * length) if np.isfinite(position_rms) else 0.0
    if orientation_rms is not None and np.isfinite(orientation_rms):
        score = max(score, orientation_rms / MISFIT_ANGLE)
    return float(score)


def check_misfit(position_rms: float, orientation_rms: float | None, length: float,
                 source: str, explained: str | None, accept=(), stray=()) -> None:
    """Refuse readings the nominal robot with its frames fitted misses by ``position_rms``
    (m) beyond :data:`MISFIT_LIMIT` of ``length``, or by ``orientation_rms`` (rad) beyond
    :data:`MISFIT_ANGLE`. ``explained`` names the column and unit that explain it (from
    :func:`misfit_candidates` tried by the caller), if any; ``stray``: ``(where, words)`` of
    the few readings that alone miss by more than the limits, while the others do not."""
    if "misfit" in accept or misfit_score(position_rms, orientation_rms, length) <= 1:
        return
    misses = []
    if np.isfinite(position_rms) and position_rms > MISFIT_LIMIT * length:
        misses.append(f"misses them by {position_rms * 1e3:.4g} mm RMS, "
                      f"{position_rms / length:.2g} of its size ({_fmt(length)} m; "
                      f"manufacturing errors are about 0.01)")
    if orientation_rms is not None and orientation_rms > MISFIT_ANGLE:
        misses.append(f"{'and' if misses else 'misses'} their orientations by "
                      f"{orientation_rms:.3g} rad RMS (manufacturing errors tilt a tool by "
                      "about 0.01 rad)")
    if explained:
        why = explained
    elif stray:
        shown = "; ".join(f"{where}: {words}" for where, words in stray[:5])
        more = f" and {len(stray) - 5} more" if len(stray) > 5 else ""
        why = (f"the other readings fit, these do not ({shown}{more}): typing errors? correct "
               "or remove them, or accept this check and let the fit leave outliers out "
               "(exclude_outliers, --exclude-outliers SIGMAS)")
    else:
        why = ("not this robot, joints in another order or sense, a marker far from where it "
               "is stated, a unit, or an orientation convention (quaternions scalar first, "
               "qw,qx,qy,qz; roll, pitch, yaw about fixed x, y, z)")
    raise ImplausibleReadingsError(
        f"the nominal robot, with the instrument frame and markers fitted to the readings, "
        f"{' '.join(misses)}: {why}", file=source, check="misfit")


def stray_readings(position: np.ndarray, orientation: np.ndarray | None, lines, length: float
                   ) -> list[tuple[int, str]]:
    """The readings that alone miss the nominal robot beyond the misfit limits while most
    (the median) do not: ``(where, words)`` (``"line 7"``, or ``"reading 6"`` for readings
    not from a file), worst first; empty when the median misses too.
    ``position`` ``(N,)`` m and ``orientation`` ``(N,)`` rad per-reading errors (``nan``
    where not measured), ``lines`` ``(N,)``."""
    score = np.where(np.isfinite(position), position / (MISFIT_LIMIT * length), 0.0)
    if orientation is not None:
        score = np.maximum(score, np.where(np.isfinite(orientation),
                                           orientation / MISFIT_ANGLE, 0.0))
    if not score.size or sample_median(score) > 0.5:
        return []
    out = []
    for i in np.argsort(-score):
        if score[i] <= 1:
            break
        words = (f"{position[i] * 1e3:.4g} mm off" if np.isfinite(position[i]) else "")
        if orientation is not None and np.isfinite(orientation[i]) \
                and orientation[i] > MISFIT_ANGLE:
            words = ", ".join(w for w in (words, f"turned {orientation[i]:.3g} rad") if w)
        where = f"line {int(lines[i])}" if lines[i] else f"reading {int(i)}"
        out.append((where, words))
    return out


def misfit_candidates(meas, kinds: str):
    """Unit fixes to try when the nominal robot misses the readings: ``(description,
    readings)`` with one joint column rescaled (degrees for radians and back; millimetres for
    metres on a prismatic joint)."""
    from dataclasses import replace

    units = meas.column_units
    for j, kind in enumerate(kinds):
        col = f"q{j + 1}"
        unit = units.get(col) or ("rad" if kind == "R" else "m")
        tries = ({"rad": ("deg", ANGLE_UNITS["deg"]), "deg": ("rad", 1 / ANGLE_UNITS["deg"])}
                 if kind == "R" else {"m": ("mm", 1e-3), "mm": ("m", 1e3)})
        if unit not in tries:
            continue
        new, factor = tries[unit]
        q = meas.q.copy()
        q[:, j] *= factor
        yield (f"column {col} in {UNIT_WORDS[new]}? write {col}[{new}]", replace(meas, q=q))
