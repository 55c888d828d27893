"""The pieces of a calibration problem (:mod:`.setup`) taken from the options and readings:
unknowns named by the user, the stated markers and priors, the held-out readings, the
robot's length scale where no chain gives one, and the calibrated chain."""

from __future__ import annotations

import difflib
import re

import numpy as np

from kinmodels.errors import (
    CalibrationError,
    KinmodelsError,
    MeasurementFileError,
    ModelContractError,
)
from kinmodels.io.measurements import Measurements
from kinmodels.kinematics.chain import SAME_ROBOT_TOLERANCE, forward_kinematics

#: A stated marker farther from the flange than this many times the robot's size is no
#: marker of it (tools and probes are shorter than the arm): a unit mistake.
MARKER_REACH = 2.0


#: A marker's or plane's unknowns as named before the id had its separator (``marker1_x``,
#: ``markert_x`` of a marker ``t``): still read, for one release.
_FORMER_GROUP = re.compile(r"^(marker|plane)(?!_|s$)(.+)$")


def resolved_unknowns(names, wanted, what: str) -> list[int]:
    """Indices of the unknowns ``wanted`` among ``names``; a group name (``frame``,
    ``marker_{id}``, ``plane_{id}``, ``markers``) names all of its unknowns. ``what`` the user
    does with them, for the message of a name that is none (with the close ones). The former
    spellings without the separator (``marker1``, ``marker1_x``) name the same unknowns."""
    out = []
    for w in wanted:
        former = _FORMER_GROUP.match(w)
        if former and w not in names:
            w = f"{former.group(1)}_{former.group(2)}"
        group = [i for i, n in enumerate(names) if n.startswith(f"{w}_")
                 and w.startswith(("frame", "marker", "plane"))]
        if w == "markers":
            group = [i for i, n in enumerate(names) if n.startswith("marker")]
        if w in names:
            out.append(names.index(w))
        elif group:
            out += group
        else:
            close = difflib.get_close_matches(w, list(names), n=3)
            hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
            raise CalibrationError(f"cannot {what} {w!r}: no such unknown{hint} (unknowns: "
                                   f"{', '.join(names)}; groups: frame, markers, marker_{{id}}, "
                                   f"plane_{{id}})")
    return out


def stated_priors(names, priors: dict) -> dict[int, tuple[float, float]]:
    """``{name: (mean, std)}`` as ``{index of the unknown: (mean, std)}``; a prior names one
    unknown, not a group (one mean and deviation cannot fit metres and radians)."""
    out = {}
    for n, (m, sd) in priors.items():
        where = resolved_unknowns(names, [n], "set a prior on")
        if n not in names:
            raise CalibrationError(f"a prior is set on one unknown, not on the group {n!r} "
                                   f"(its unknowns: {', '.join(names[i] for i in where)})")
        out[names.index(n)] = (float(m), float(sd))
    return out


def stated_markers(markers: dict, ids, length: float) -> dict:
    """The stated marker poses by id (as text), each of the training readings' ``ids`` and
    within :data:`MARKER_REACH` robot sizes ``length`` of the flange."""
    known = {str(k): v for k, v in markers.items()}
    stray = sorted(set(known) - set(ids))
    if stray:  # a typo would otherwise leave the marker's offset at zero without a word
        raise CalibrationError(f"markers {stray} given, but the training readings measure "
                               f"marker(s) {list(ids)} only")
    for mid, value in known.items():
        offset = float(np.linalg.norm(np.asarray(value, dtype=float)[:3]))
        if offset > MARKER_REACH * length:
            raise CalibrationError(
                f"marker {mid!r} is stated {offset:.4g} m from the flange, "
                f"{offset / length:.3g} times the robot's size ({length:.3g} m): no tool "
                "reaches that far; a unit mistake? (bare numbers are metres: write 60mm)")
    return known


def marker_vector(value, width: int, name: str) -> np.ndarray:
    """A stated marker pose ``(3,)`` or ``(6,)`` as the ``(width,)`` unknowns of a marker
    (its rotation zero where not stated)."""
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape not in ((3,), (6,)) or not np.all(np.isfinite(v)):
        raise CalibrationError(f"marker {name!r}: a nominal pose is (3,) offset or (6,) offset "
                               f"and rotation vector, finite, got {value!r}")
    if v.size == 6 and width == 3:
        raise CalibrationError(f"marker {name!r}: a rotation is given, but these readings do "
                               "not measure orientation")
    return np.concatenate([v, np.zeros(width - v.size)])


def _stack(parts: list[Measurements], source: str) -> Measurements:
    """Held-out readings of several sources as one set."""
    if len(parts) == 1:
        return parts[0]
    cat = np.concatenate

    def joined(name):
        values = [getattr(p, name) for p in parts]
        if all(v is None for v in values):
            return None
        return cat([v if v is not None else fill(p, name) for v, p in zip(values, parts)])

    def fill(p, name):
        return (p.position_measured() if name == "position_mask" else
                p.orientation_measured() if name == "orientation_mask" else None)

    return Measurements(
        q=cat([p.q for p in parts]), kind=parts[0].kind,
        positions=cat([p.positions for p in parts]), quaternions=joined("quaternions"),
        markers=cat([p.markers for p in parts]), weights=cat([p.weights for p in parts]),
        sets=cat([p.sets for p in parts]), lines=cat([p.lines for p in parts]), source=source,
        inputs={k: cat([p.inputs[k] for p in parts]) for k in parts[0].inputs
                if all(k in p.inputs for p in parts)},
        position_mask=joined("position_mask"), orientation_mask=joined("orientation_mask"),
        extra={k: cat([p.extra[k] for p in parts]) for k in parts[0].extra
               if all(k in p.extra for p in parts)})


def held_out_readings(measurements: Measurements, validation: Measurements | None, ids
                      ) -> tuple[Measurements | None, str | None]:
    """The readings held out (the ``test`` rows of ``measurements`` and the ``validation``
    readings, as one set) and where they come from in words; ``(None, None)`` without. Each
    marker they measure must be one of the training readings' ``ids``."""
    held = [measurements.subset(measurements.sets == "test")] if np.any(
        measurements.sets == "test") else []
    if validation is not None:
        held.append(validation)
    if not held:
        return None, None
    out = _stack(held, " + ".join(h.source for h in held))
    unknown_ids = set(out.marker_ids) - set(ids)
    if unknown_ids:
        raise MeasurementFileError(f"held-out readings of marker(s) {sorted(unknown_ids)} "
                                   "that no training reading measures", file=out.source)
    source = ("test rows and file" if validation is not None and len(held) > 1 else
              "validation file" if validation is not None else "set column")
    return out, source


def reach(model, params, structure, n_joints: int) -> float:
    """The tool's distance from the base at zero readings (1 if below 1e-12 or if the model
    needs per-reading inputs there): the length scale where no chain gives one."""
    try:
        pose = model.forward(params, np.zeros((1, n_joints)), structure)
    except ModelContractError:  # a broken model is no geometry to step around
        raise
    except KinmodelsError:
        return 1.0
    out = float(np.linalg.norm(pose[0, :3, 3]))
    return out if out > 1e-12 else 1.0


def calibrated_chain(model, params, structure, q, length):
    """The calibrated canonical chain, or None where no chain is the calibrated robot: a
    higher-pair model's corrections vary with the readings ``q`` ``(N, n)``, and its
    ``to_screw`` keeps only the chain at zero correction. A model of per-reading inputs keeps
    its geometric chain (the robot unloaded, at the reference temperature, approached from
    the middle of the dead band)."""
    try:
        chain = model.to_screw(params, structure)
    except ModelContractError:  # a broken model is no geometry to step around
        raise
    except KinmodelsError:
        return None
    if model.required_inputs(structure):
        return chain
    own = model.forward(params, q, structure)
    theirs = forward_kinematics(chain, q)
    gap = max(float(np.max(np.abs(own[:, :3, 3] - theirs[:, :3, 3]))) / length,
              float(np.max(np.abs(own[:, :3, :3] - theirs[:, :3, :3]))))
    return chain if gap <= SAME_ROBOT_TOLERANCE else None
