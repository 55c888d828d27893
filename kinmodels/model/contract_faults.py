"""What is wrong when a convention's declared parameters and its vector disagree: which
side is the model's (the length its ``_forward`` takes) and which entries are missing.

Kept apart from :mod:`kinmodels.model.contract`, whose ``from_screw`` check raises it."""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ModelContractError

__all__ = ["FRAME_ENTRIES", "count_disagreement"]


#: The entries of a frame pose in a parameter vector (plugins/_frames.py), by frame.
FRAME_ENTRIES = {f: tuple(f"{f}_{e}" for e in ("x", "y", "z", "rx", "ry", "rz"))
                 for f in ("base", "tool")}


def count_disagreement(model, params: np.ndarray, structure) -> ModelContractError:
    """The error of a ``from_screw`` vector ``params`` not as long as ``parameters()``: the
    one ``_forward`` takes (tried at zero readings) is the model's, the other is blamed;
    frame entries (``base_*``, ``tool_*``) ``parameters()`` lacks are named."""
    names, m = model.parameter_names(structure), params.size
    k, zero = len(names), np.zeros((1, len(model.joint_kinds(structure))))
    try:  # the plugin's own code: any failure means forward does not take m values either
        pose = np.asarray(model._forward(np.asarray(params, float), zero, structure))
        takes = params.ndim == 1 and pose.shape == (1, 4, 4) and np.isfinite(pose).all()
    except Exception:  # noqa: BLE001 - the plugin's failure is the answer, not an error
        takes = False
    if not takes:
        return ModelContractError(f"returned shape {params.shape}, but parameters() lists {k} "
                                  f"entries and forward does not take {m} values either",
                                  model=model.name, method="from_screw")
    lacks = [[n for n in FRAME_ENTRIES[f] if n not in names] for f in ("tool", "base")]
    lacks = next((a for a in lacks + [lacks[0] + lacks[1]] if len(a) == m - k), None)
    what = (f"is missing {m - k} entries" + (f" ({', '.join(lacks)})" if lacks else "")
            if m > k else f"lists {k - m} entries more than the model's vector")
    return ModelContractError(f"lists {k} entries, but from_screw returns {m} values and "
                              f"forward takes {m}: parameters() {what}, so parameter_count and "
                              "the model's vector disagree", model=model.name,
                              method="parameters")
