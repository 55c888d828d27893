"""Non-geometric errors over any lower-pair serial-link convention: joint transducer errors,
backlash, joint compliance and thermal expansion.

Source: D. E. Whitney, C. A. Lozinski, J. M. Rourke, "Industrial robot forward calibration
method and results", ASME J. Dyn. Syst. Meas. Control 108(1), 1986, 1-8: on a PUMA 560 the
errors left after a geometric calibration are dominated by joint compliance under gravity,
gear transmission errors (eccentricity, a harmonic of the joint angle) and backlash; the seed
(Everett, Driels and Mooring, ICRA 1987) calls the joint transducer (offset and scale) its
Level 1 calibration. Thermal expansion: a uniform linear expansion of the arm's structure
(lengths times ``1 + alpha (T - 20 degC)``, ISO 1's reference temperature).

**Model.** :class:`NonGeometricModel` wraps a lower-pair
:class:`~kinmodels.model.SerialLinkModel` ``M_0 J_1(q_1) M_1 ... J_n(q_n) M_n`` (dh, mdh,
hayati, cpc, ...) and replaces each joint reading ``q_i`` by the joint's true position::

    q_i' = q_i + s_i q_i + e_ci cos q_i + e_si sin q_i      (transducer: scale, eccentricity)
           - (b_i / 2) d_i                                   (backlash: width b_i)
           - 1e-6 c_i tau_i                                  (compliance: c_i in urad / N m)

``d_i`` is the direction from which joint ``i`` reached its reading (+1 moving positively:
the driven side lags by half the dead band), ``tau_i`` the torque the joint transmits holding
the arm and payload (the spring ``tau = k (q_motor - q_link)``, so the link lags by
``tau / k``). Then the pose of that product, its positions scaled about the base by
``1 + 1e-6 alpha (T - 20)`` (thermal, ``alpha`` in ppm/K): every length of the chain, link
constants and prismatic travel alike, grows by that factor and no angle changes.

The transducer's offset is the base convention's own joint offset (``theta_i`` of DH/MDH,
``J_i(q + o) = J_i(q)`` with ``rot_z(o)`` moved into ``M_{i-1}``): it is not a second
parameter, which no data could separate. Eccentricity applies to revolute joints only.

**Higher pairs compared.** ``mdh+harmonic1`` (plugins/higher_pair.py) puts a correction
``dS(q) = exp(xi(q))`` with six harmonic terms on the left of ``J_i``. Its ``rz`` term alone
gives ``rot_z(f(q)) rot_z(q) = rot_z(q + f(q))``: exactly the eccentricity of this model, so
that one term of the higher-pair family is the right tool for gear eccentricity. The other
five terms move the joint's axis (wobble, run-out: a higher pair), which a transducer error
does not; the higher-pair family has no joint scale (a ``poly1`` ``rz`` term does, but a term
takes one family); and a higher-pair correction is a motion added to the joint, while a
transducer error is an error of the reading: it adds to backlash and compliance in the same
joint variable, as here.

**Parameters.** The base's, then per effect in the order of :data:`EFFECTS`:
``scale{i}`` (1), ``ecc{i}_cos``, ``ecc{i}_sin`` (rad; revolute joints);
``backlash{i}`` (rad, m for a prismatic joint); ``compliance{i}`` (urad per N m, um per N for
a prismatic joint; unit ``"1"``, scaled so values are of order one); ``expansion`` (ppm per K,
unit ``"1"``). Zero parameters with neutral inputs (no torque, direction 0, 20 degC) give
exactly the base's forward kinematics; ``to_screw`` and ``from_screw`` are the base's (the
nominal geometry, zero non-geometric parameters).

**Inputs** (:mod:`kinmodels.model.inputs`): compliance needs ``torque`` ``(N, n)``, backlash
``direction`` ``(N, n)``, thermal ``temperature`` ``(N,)``; the transducer none.

**Names.** ``BASE+EFFECT[+EFFECT...]`` with effects from :data:`EFFECTS`, each at most once
(``mdh+compliance+backlash``); registered: ``mdh+compliance``, ``mdh+backlash``,
``mdh+compliance+backlash``, ``dh+transducer``, ``mdh+thermal``.
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ParameterError, UnknownModelError
from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics import serial as _serial
from kinmodels.model import JointErrorModel, Model, Parameter, SerialLinkModel, link_product
from kinmodels.model.inputs import REFERENCE_TEMPERATURE, check_inputs

from ._corrections import BaseExtension

SOURCE = ("D. E. Whitney, C. A. Lozinski, J. M. Rourke, Industrial robot forward calibration "
          "method and results, ASME J. Dyn. Syst. Meas. Control 108(1), 1986; Everett, Driels "
          "and Mooring, ICRA 1987 (Level 1: the joint transducer)")
#: The effects, in the order their parameters follow the base's.
EFFECTS = ("transducer", "backlash", "compliance", "thermal")
#: Input each effect needs.
EFFECT_INPUTS = {"transducer": None, "backlash": "direction", "compliance": "torque",
                 "thermal": "temperature"}
#: Compliance parameters are in micro-units (urad per N m) and expansion in ppm per K, so
#: that identified values are of order one like the other unknowns.
MICRO = 1e-6

#: Why completeness and equivalence do not apply (the harness reports this): the start,
#: then the reason of a model with per-reading inputs and of one with a transducer.
NOT_APPLICABLE = (
    "not applicable to models of non-geometric errors: the seed defines completeness and "
    "equivalence for models mapping joint readings to the poses of a lower-pair chain (as "
    "many independent parameters as the geometry has, 4R + 2P + 6, and the same set of "
    "robots as another convention); ")
INPUTS_REASON = (
    "this model's pose also depends on per-reading inputs ({inputs}) and those parameters "
    "describe no geometry: at neutral inputs they have no effect at all")
TRANSDUCER_REASON = (
    "a transducer's scale and eccentricity make the joint variable a function of the "
    "reading that no lower-pair joint has (the parameter count depends on the function "
    "chosen, as for higher pairs)")
GEOMETRY_NOTE = ". Its geometry is its base's, judged there"


class NonGeometricModel(BaseExtension, Model):
    """A lower-pair :class:`~kinmodels.model.SerialLinkModel` ``base`` with the non-geometric
    ``effects`` (a tuple of names of :data:`EFFECTS`; see the module docstring)."""

    category = "non-geometric"

    def __init__(self, base: Model, effects, name: str | None = None):
        if isinstance(base, JointErrorModel) or not isinstance(base, SerialLinkModel):
            raise ParameterError(
                f"base {getattr(base, 'name', base)!r} is not a lower-pair serial-link "
                "convention (M_0 J_1 M_1 ... J_n M_n), such as dh, mdh, hayati or cpc: joint "
                "errors act on its joint variables", model=name)
        effects = tuple(effects)
        unknown = [e for e in effects if e not in EFFECTS]
        if not effects or unknown or len(set(effects)) != len(effects):
            raise ParameterError(f"effects are distinct names of {', '.join(EFFECTS)}, got "
                                 f"{effects!r}", model=name)
        self.base = base
        self.effects = tuple(e for e in EFFECTS if e in effects)
        self.joint_choice = base.joint_choice
        self.name = name or "+".join((base.name,) + effects)
        self.summary = (f"{base.name} with non-geometric joint errors: "
                        f"{', '.join(self.effects)}")
        self.reference = f"{SOURCE}; base: {base.reference}"

    # ----------------------------------------------------------------- parameters and inputs
    def inapplicable_properties(self) -> dict[str, str]:
        inputs = [EFFECT_INPUTS[e] for e in self.effects if EFFECT_INPUTS[e]]
        reasons = ([INPUTS_REASON.format(inputs=", ".join(inputs))] if inputs else []) + (
            [TRANSDUCER_REASON] if "transducer" in self.effects else [])
        reason = NOT_APPLICABLE + "; ".join(reasons) + GEOMETRY_NOTE
        return {"completeness": reason, "equivalence": reason}

    def required_inputs(self, structure) -> tuple[str, ...]:
        return tuple(EFFECT_INPUTS[e] for e in self.effects if EFFECT_INPUTS[e])

    def base_parameter_count(self, structure) -> int:
        """Number of leading entries that are the base's parameters."""
        return self.base.parameter_count(structure)

    def parameters(self, structure):
        kinds = self.joint_kinds(structure)
        out = list(self.base.parameter_info(structure))
        joints = list(enumerate(kinds, start=1))
        for effect in self.effects:
            if effect == "transducer":
                for i, k in joints:
                    out.append(Parameter(f"scale{i}", "1", i, "transducer"))
                    if k == "R":
                        out += [Parameter(f"ecc{i}_cos", "rad", i, "transducer"),
                                Parameter(f"ecc{i}_sin", "rad", i, "transducer")]
            elif effect == "backlash":
                out += [Parameter(f"backlash{i}", "rad" if k == "R" else "m", i, "backlash")
                        for i, k in joints]
            elif effect == "compliance":
                out += [Parameter(f"compliance{i}", "1", i, "compliance",
                                  label="urad/(N*m)" if k == "R" else "um/N")
                        for i, k in joints]
            else:
                out.append(Parameter("expansion", "1", None, "thermal", label="ppm/K"))
        return tuple(out)

    def error_parameters(self, structure, errors: dict) -> dict[str, float]:
        """Compliance (rad/(N m) in ``errors``, urad/(N m) here), backlash (rad) and expansion
        (1/K; ppm/K here) of a simulated robot as this model's parameters; the transducer's
        none (a simulation draws no transducer error)."""
        out = {}
        if "compliance" in self.effects and "compliance" in errors:
            out.update({f"compliance{i}": float(c) / MICRO
                        for i, c in enumerate(np.asarray(errors["compliance"]), start=1)})
        if "backlash" in self.effects and "backlash" in errors:
            out.update({f"backlash{i}": float(b)
                        for i, b in enumerate(np.asarray(errors["backlash"]), start=1)})
        if "thermal" in self.effects and "expansion" in errors:
            out["expansion"] = float(errors["expansion"]) / MICRO
        names = set(self.parameter_names(structure))
        return {k: v for k, v in out.items() if k in names}

    def _slices(self, structure) -> dict:
        """Per effect the slice of its parameters in the vector."""
        kinds = self.joint_kinds(structure)
        n, nr = len(kinds), kinds.count("R")
        sizes = {"transducer": n + 2 * nr, "backlash": n, "compliance": n, "thermal": 1}
        out, start = {}, self.base_parameter_count(structure)
        for effect in self.effects:
            out[effect] = slice(start, start + sizes[effect])
            start += sizes[effect]
        return out

    # ----------------------------------------------------------------- kinematics
    def joint_positions(self, params, q, structure, inputs) -> np.ndarray:
        """The joints' true positions ``q'`` ``(N, n)`` for readings ``q`` ``(N, n)`` (the
        module docstring's formula); complex-step safe in ``params``."""
        kinds = self.joint_kinds(structure)
        revolute = np.array([k == "R" for k in kinds])
        cuts = self._slices(structure)
        out = q + 0 * params[0]  # the parameters' dtype (complex step)
        if "transducer" in cuts:
            p = params[cuts["transducer"]]
            scale = np.empty(len(kinds), dtype=p.dtype)
            ecc_c = np.zeros(len(kinds), dtype=p.dtype)
            ecc_s = np.zeros(len(kinds), dtype=p.dtype)
            pos = 0
            for i, r in enumerate(revolute):
                scale[i] = p[pos]
                if r:
                    ecc_c[i], ecc_s[i] = p[pos + 1], p[pos + 2]
                pos += 3 if r else 1
            out = out + scale * q + ecc_c * np.cos(q) * revolute + ecc_s * np.sin(q) * revolute
        if "backlash" in cuts:
            out = out - 0.5 * params[cuts["backlash"]] * inputs["direction"]
        if "compliance" in cuts:
            out = out - MICRO * params[cuts["compliance"]] * inputs["torque"]
        return out

    def _forward_with_inputs(self, params, q, structure, inputs):
        nb = self.base_parameter_count(structure)
        consts = self.base.link_constants(params[:nb], structure)
        qq = self.joint_positions(params, q, structure, inputs)
        poses = link_product(consts, self.joint_kinds(structure), qq, None,
                             self.base.joint_signs(structure))
        if "thermal" in self.effects:
            alpha = params[self._slices(structure)["thermal"]][0]
            grow = 1 + MICRO * alpha * (inputs["temperature"] - REFERENCE_TEMPERATURE)
            poses = poses.astype(np.result_type(poses, grow))
            poses[:, :3, 3] *= grow[:, None]
        return poses

    def pose_jacobian_with_inputs(self, params, q, structure, inputs) -> np.ndarray | None:
        """Exact ``(N, 6, k)`` (rows as :meth:`Model.pose_jacobian`) for validated ``inputs``,
        or ``None`` when the base has no exact Jacobian. Base columns: the base's at the true
        joint positions ``q'``; a non-geometric parameter moves ``q'_i`` by ``dq'_i/dp``,
        which moves the tool by joint ``i``'s twist ``s_i (w x (p_tool - p_i), w)`` (axis
        ``w`` through ``p_i``; ``(s_i w, 0)`` for a prismatic joint); thermal growth ``g``
        scales every position row, and its own column is ``1e-6 (T - 20) p_tool``."""
        params = np.asarray(params, dtype=float)
        nb = self.base_parameter_count(structure)
        qq = self.joint_positions(params, q, structure, inputs)
        base = self.base.pose_jacobian(params[:nb], qq, structure)
        if base is None:
            return None
        kinds = self.joint_kinds(structure)
        n, count = len(kinds), q.shape[0]
        signs = self.base.joint_signs(structure)
        signs = np.ones(n) if signs is None else np.asarray(signs, dtype=float)
        rots, origins = np.empty((n, 3, 3, count)), np.empty((n, 3, count))
        poses = _serial.link_product(self.base.link_constants(params[:nb], structure), kinds,
                                     qq, None, signs, (rots, origins))
        tool = poses[:, :3, 3]
        twists = np.zeros((count, 6, n))
        for i, (rot, origin) in enumerate(zip(rots, origins)):
            w = rot[:, 2, :].T  # (N, 3): joint i's axis, z of the frame its motion leaves
            if kinds[i] == "R":
                twists[:, :3, i] = signs[i] * np.cross(w, tool - origin.T)
                twists[:, 3:, i] = signs[i] * w
            else:
                twists[:, :3, i] = signs[i] * w
        out = np.zeros((count, 6, self.parameter_count(structure)))
        out[:, :, :nb] = base
        cuts = self._slices(structure)
        for effect, cut in cuts.items():
            cols = np.arange(cut.start, cut.stop)
            if effect == "thermal":
                dt = MICRO * (inputs["temperature"] - REFERENCE_TEMPERATURE)
                out[:, :3, cols[0]] = dt[:, None] * tool
                continue
            if effect == "transducer":
                rates, pos = [], 0
                for i, k in enumerate(kinds):  # dq'_i / d(scale_i, ecc_cos, ecc_sin)
                    rates.append((i, cols[pos], q[:, i]))
                    if k == "R":
                        rates += [(i, cols[pos + 1], np.cos(q[:, i])),
                                  (i, cols[pos + 2], np.sin(q[:, i]))]
                    pos += 3 if k == "R" else 1
            elif effect == "backlash":
                rates = [(i, cols[i], -0.5 * inputs["direction"][:, i]) for i in range(n)]
            else:
                rates = [(i, cols[i], -MICRO * inputs["torque"][:, i]) for i in range(n)]
            for i, col, rate in rates:
                out[:, :, col] = twists[:, :, i] * rate[:, None]
        if "thermal" in cuts:
            alpha = params[cuts["thermal"]][0]
            grow = 1 + MICRO * alpha * (inputs["temperature"] - REFERENCE_TEMPERATURE)
            keep = cuts["thermal"].start
            out[:, :3, :keep] *= grow[:, None, None]
            out[:, :3, keep + 1:] *= grow[:, None, None]
        return out

    def pose_jacobian(self, params, q, structure) -> np.ndarray | None:
        """The exact Jacobian on the readings alone: only a model needing no inputs (a
        transducer) can answer; others raise ReadingInputError (use
        :func:`kinmodels.model.bound.bind_inputs`)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        return self.pose_jacobian_with_inputs(params, q, structure,
                                              check_inputs(self, structure, None, q.shape[0]))

    def _forward(self, params, q, structure):
        # the readings alone: only a model needing no inputs (a transducer) can answer
        return self._forward_with_inputs(params, q, structure,
                                         check_inputs(self, structure, None, q.shape[0]))

    def _check_extraction(self, params, chain, structure):
        """Nothing to add: the base's ``from_screw`` checked the geometry, and the other
        parameters are zero (no non-geometric error)."""


# --------------------------------------------------------------------------- names
#: The registered combinations: (name, base, effects).
REGISTERED = (("mdh+compliance", "mdh", ("compliance",)),
              ("mdh+backlash", "mdh", ("backlash",)),
              ("mdh+compliance+backlash", "mdh", ("compliance", "backlash")),
              ("dh+transducer", "dh", ("transducer",)),
              ("mdh+thermal", "mdh", ("thermal",)))


@hookimpl
def model_from_name(name, lookup):
    """A :class:`NonGeometricModel` for ``BASE+EFFECT[+EFFECT...]`` (effects of
    :data:`EFFECTS`); ``None`` for a name of another grammar."""
    if not isinstance(name, str) or "+" not in name:
        return None
    base_name, *effects = name.split("+")
    if not all(e in EFFECTS for e in effects):
        return None
    return NonGeometricModel(lookup(base_name), effects, name=name)


@hookimpl
def register_derived_models(register, lookup):
    """The combinations of :data:`REGISTERED` (skipped if a base is not registered)."""
    for name, base, effects in REGISTERED:
        try:
            register(NonGeometricModel(lookup(base), effects, name=name))
        except UnknownModelError:
            continue
