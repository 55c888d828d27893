"""Per-reading inputs: what a model's pose depends on besides the joint readings.

A model declares the inputs it needs with :meth:`kinmodels.model.contract.Model.required_inputs`
and receives them in :meth:`~kinmodels.model.contract.Model.forward` as ``inputs``, a mapping of
names to arrays with one row per reading (:data:`INPUTS`). Lower-pair conventions need none and
ignore the mapping. :func:`check_inputs` validates a mapping for a model; :func:`bind_inputs` fixes
the inputs of a set of readings so that code written for ``forward(params, q, structure)``
(identification Jacobians, complex step) evaluates the model on those readings;
:func:`neutral_inputs` are the inputs under which such a model reduces to its geometry.

Joint torques come from the robot's URDF through Pinocchio
(:func:`kinmodels.io.pinocchio_bridge.urdf_joint_torques`); a measurement file's missing inputs
are completed by :func:`kinmodels.calibration.inputs.complete_inputs`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from kinmodels.errors import ReadingInputError

#: Name -> (shape per reading, unit, what it is). ``n`` is the number of joints.
INPUTS = {
    "torque": ("(n,)", "N m (N for a prismatic joint)",
               "the torque (force) each joint transmits to hold its load"),
    "direction": ("(n,)", "-1, 0 or +1",
                  "the direction from which each joint reached its reading: +1 moving "
                  "positively, -1 negatively, 0 unknown (the middle of the dead band)"),
    "temperature": ("()", "degC", "the temperature of the arm's structure"),
}
#: Reference temperature of dimensional metrology (ISO 1: 20 degC): nominal lengths hold here.
REFERENCE_TEMPERATURE = 20.0


def check_inputs(model, structure, inputs, count: int, *, single: bool = False) -> dict:
    """The inputs ``model`` requires for ``structure``, validated for ``count`` readings:
    ``{name: float array (count, ...)}``. ``single``: the readings were one ``(n,)`` row, and
    each input may be given without its reading axis. Inputs the model does not require are
    dropped. Raises :class:`~kinmodels.errors.ReadingInputError` naming the model and the
    input (missing, unknown to :data:`INPUTS`, wrong shape, not finite, a direction not in
    -1/0/+1)."""
    required = tuple(model.required_inputs(structure))
    if not required:
        return {}
    if inputs is None:
        inputs = {}
    if not isinstance(inputs, Mapping):
        raise ReadingInputError(f"inputs must be a mapping of names to arrays, got "
                                f"{type(inputs).__name__}", model=model.name)
    n = len(model.joint_kinds(structure))
    out = {}
    for name in required:
        if name not in INPUTS:
            raise ReadingInputError(f"requires an input unknown to kinmodels (known: "
                                    f"{', '.join(INPUTS)})", model=model.name, input=name)
        if name not in inputs:
            raise ReadingInputError(f"missing ({INPUTS[name][2]}, {INPUTS[name][1]}); this "
                                    f"model requires {', '.join(required)}", model=model.name,
                                    input=name)
        arr = np.asarray(inputs[name])
        if arr.dtype.kind not in "fiu":
            raise ReadingInputError(f"expected real numbers, got dtype {arr.dtype}",
                                    model=model.name, input=name)
        arr = np.array(arr, dtype=float)
        per_row = (n,) if INPUTS[name][0] == "(n,)" else ()
        if single and arr.shape == per_row:
            arr = arr[None]
        if arr.shape != (count,) + per_row:
            raise ReadingInputError(f"expected shape {(count,) + per_row} for {count} "
                                    f"reading(s), got {arr.shape}", model=model.name, input=name)
        if not np.all(np.isfinite(arr)):
            raise ReadingInputError("non-finite value", model=model.name, input=name)
        if name == "direction" and not np.all(np.isin(arr, (-1.0, 0.0, 1.0))):
            bad = float(arr[~np.isin(arr, (-1.0, 0.0, 1.0))][0])
            raise ReadingInputError(f"a direction is -1, 0 or +1, got {bad!r}",
                                    model=model.name, input=name)
        out[name] = arr
    return out


def neutral_inputs(model, structure, count: int) -> dict:
    """Inputs under which a model of this module's inputs reduces to its geometry: no torque,
    the middle of every dead band, the reference temperature. ``{name: (count, ...)}``."""
    n = len(model.joint_kinds(structure))
    values = {"torque": np.zeros((count, n)), "direction": np.zeros((count, n)),
              "temperature": np.full(count, REFERENCE_TEMPERATURE)}
    return {name: values[name] for name in model.required_inputs(structure) if name in values}


def directions_from_sequence(q: np.ndarray, order=None) -> np.ndarray:
    """Approach directions ``(N, n)`` of readings ``q`` ``(N, n)`` taken one after the other
    in ``order`` (indices ``(N,)`` of the readings in the order they were taken; default the
    rows' order): the sign of the change from the previous reading of the sequence. A joint
    that did not move keeps its previous direction; the first reading of the sequence is taken
    as reached moving positively (+1) on every joint, as after homing from below."""
    q = np.asarray(q, dtype=float)
    order = np.arange(len(q)) if order is None else np.asarray(order, dtype=int)
    taken = q[order]
    steps = np.sign(np.diff(taken, axis=0))
    dirs = np.ones_like(taken)
    for r in range(1, len(taken)):
        dirs[r] = np.where(steps[r - 1] != 0, steps[r - 1], dirs[r - 1])
    out = np.empty_like(dirs)
    out[order] = dirs
    return out
