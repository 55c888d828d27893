"""Higher-pair joint-error models: a lower-pair convention whose joints carry a correction
motion that is a function of the joint variable (the seed, "Joints Comprised of Higher Pairs",
eqs. 9-11).

Source: L. J. Everett, M. Driels, B. W. Mooring, "Kinematic modelling for robot calibration",
Proc. IEEE ICRA 1987: a real "prismatic" carriage on a slightly curved bar, or a revolute joint
on eccentric bearings and gears, moves as a lower pair plus a small, repeatable motion that
depends on the joint displacement only, ``p' = [dS][S][T0] p`` (eq. 9), each of the six terms of
the correction matrix ``[dS]`` a chosen function of the joint variable (eq. 11: a quadratic,
18 coefficients per joint).

**Model.** :class:`CorrectedModel` (a :class:`~kinmodels.model.JointErrorModel`) wraps a
:class:`~kinmodels.SerialLinkModel` (dh, mdh, hayati, hsu_everett, dh5, stone, sheth_uicker,
cpc), whose forward kinematics is
``M_0 J_1(q_1) M_1 ... J_n(q_n) M_n``, and replaces each corrected joint's motion by::

    J_i(q_i)  ->  dS_i(q_i) J_i(q_i),     dS_i(q) = exp([xi_i(q)]),  xi_i = (d, delta)
    d = (dx, dy, dz)(q),  delta = (rx, ry, rz)(q)

``dS`` is on the left of ``J`` and in the frame ``J`` is written in (the joint frame
``F_i = M_0 ... M_{i-1}``, z on the nominal axis), as eq. 9 puts ``[dS]`` on the left of
``[S]``. Each term is a function of ``q_i`` from ``plugins/_corrections.py`` (polynomial,
harmonic, piecewise), linear in its coefficients; the user frees any subset of the six terms
per joint. ``exp`` is the exact exponential of the twist ``(d, delta)`` (linear part first, as
:func:`kinmodels.kinematics.screw.exp_twist` and Pinocchio's ``exp6``), so ``dS`` is a rigid motion
however large the coefficients, and zero coefficients give exactly the identity, so exactly the
base's forward kinematics.

**The seed's eq. 10 as printed is garbled.** The printed matrix has rows
``(0, -dx, dy, dx), (dx, 0, -dy, dy), (-dy, dx, 0, dz)``: the rotation labels are wrong
(``delta_z`` is missing, ``delta_y`` appears twice, the signs do not form a skew matrix of one
vector) and its diagonal is 0, so it is not a transform at all. The intended small-motion
matrix is ``I + [xi]`` with the twist matrix::

    [xi] = [[ 0,  -rz,  ry, dx],
            [ rz,  0,  -rx, dy],
            [-ry,  rx,  0,  dz],
            [ 0,   0,   0,   0]]

what is printed is (a scrambled) ``[xi]``, the part added to ``I``. We build ``exp([xi])``:
it equals ``I + [xi]`` to first order (so the seed's small corrections mean the same), but it is
orthonormal at any size, so an identified model stays a rigid-body model and the fit is not
biased by the second-order error of ``I + [xi]`` (a 5 mrad pitch makes ``I + [xi]`` stretch
lengths by 12 ppm, 12 um per metre, comparable to a calibration's measurement noise).

**Parameters.** The base's parameters, then per corrected joint (ascending), per free term (in
the order ``dx dy dz rx ry rz``), its coefficients: ``j2_dx_c0, j2_dx_c1, ...`` (polynomial),
``j1_rz_c0, j1_rz_cos1, j1_rz_sin1`` (harmonic), ``j3_dy_p0_c0, ..., j3_dy_p1_c0, ...``
(piecewise). Role ``"correction"``, ``joint`` the joint, unit the term's (``"m"``/``"rad"``).
``to_screw`` is the base's (the nominal lower-pair geometry), ``from_screw`` the base's
extraction with zero coefficients: a lower-pair chain is the higher-pair model with no error.

**Dependence** (the seed's warning): a constant correction (``c0``) before ``J_i`` is a
constant transform that the base's link parameters already describe, and a correction linear in
a prismatic joint's travel (``dx_c1``, ``dy_c1``) tilts its axis; for a revolute joint the
first-harmonic translations/rotations that turn with the joint, ``d(q) = Rz(q) e``, equal a
constant transform after ``J_i`` (the next link). :func:`dependent_corrections` (of
:mod:`kinmodels.calibration.dependence`, for any joint-error model) finds these from the
identification Jacobian and says what to fix.

**Jacobian.** :meth:`CorrectedModel.pose_jacobian` is exact (the base's link twists and each
coefficient's twist through the SE(3) left Jacobian of ``xi_i``, carried to the tool by
:func:`kinmodels.kinematics.twists.corrected_pose_jacobian`), on any base with exact link
derivatives.

**Names.** ``corrected_model_from_name`` builds ``BASE+poly:D``, ``BASE+harmonic:K`` and
``BASE+piecewise:D:b1,b2,...`` (every joint, all six terms), within the bounds of
``plugins/_corrections.py`` (:data:`MAX_DEGREE`, :data:`MAX_ORDER`, :data:`MAX_BREAKPOINTS`);
the plugin's ``model_from_name`` hook gives it to the registry for an unregistered name.
Registered: ``mdh+poly2`` (eq. 11 on every joint),
``mdh+harmonic1`` (first harmonic on every revolute joint), ``dh+poly2``.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from kinmodels.errors import CorrectionError, UnknownModelError
from kinmodels.hookspecs import hookimpl
from kinmodels.kinematics.chain import check_joint_readings
from kinmodels.kinematics.screw import exp_twist
from kinmodels.kinematics.twists import corrected_pose_jacobian, se3_left_jacobian
from kinmodels.model import JointErrorModel, Model, Parameter, SerialLinkModel, link_product
from kinmodels.model.serial_link import defined_below

from ._corrections import (
    FAMILY_WORDS,
    NAME_GRAMMAR,
    TERM_UNITS,
    TERMS,
    BaseExtension,
    BoundCorrection,
    JointCorrection,
    correction_from_name,
    corrections_name,
    describe_corrections,
)

__all__ = ["CorrectedModel", "JointCorrection", "TERMS", "corrected_model_from_name"]

SEED = ("L. J. Everett, M. Driels, B. W. Mooring, Kinematic modelling for robot calibration, "
        "Proc. IEEE ICRA 1987, section 'Joints Comprised of Higher Pairs' (eqs. 9-11)")
#: Keys of a corrections mapping besides joint numbers: every joint, every revolute joint,
#: every prismatic joint. A joint number overrides "R"/"P", which override "*".
SELECTORS = ("*", "R", "P")


@dataclass(frozen=True)
class _JointPlan:
    joint: int  # 1-based
    bound: BoundCorrection
    starts: tuple[tuple[int, int], ...]  # (term column 0-5, first parameter index)


@dataclass(frozen=True)
class _Plan:
    kinds: str
    nb: int
    params: tuple[Parameter, ...]
    joints: dict  # joint index (0-based) -> _JointPlan
    constants: tuple[int, ...]


class CorrectedModel(BaseExtension, JointErrorModel):
    """A lower-pair :class:`~kinmodels.SerialLinkModel` with higher-pair joint corrections.

    ``corrections`` maps a 1-based joint number, or a selector (``"*"`` every joint, ``"R"``
    every revolute, ``"P"`` every prismatic joint), to a :class:`JointCorrection`. A joint
    number beyond the structure raises :class:`~kinmodels.errors.CorrectionError` when the
    structure is known (``parameters``, ``forward``, ...).
    """

    def __init__(self, base: Model, corrections: Mapping, name: str | None = None):
        if not isinstance(base, Model):
            raise CorrectionError(f"the base of a corrected model is a kinmodels Model, got "
                                  f"{type(base).__name__}")
        if isinstance(base, JointErrorModel) or not isinstance(base, SerialLinkModel):
            raise CorrectionError(
                f"base {base.name!r} ({type(base).__name__}) has no link frames of a "
                "lower-pair product: joint corrections act in the frame of each joint, so the "
                "base must be a lower-pair SerialLinkModel (M_0 J_1 M_1 ... J_n M_n), such as "
                "dh, mdh, hayati, hsu_everett, dh5, stone, sheth_uicker or cpc",
                model=base.name)
        if not isinstance(corrections, Mapping) or not corrections:
            raise CorrectionError("corrections must be a non-empty mapping of joint number (or "
                                  f"'*', 'R', 'P') to JointCorrection, got {corrections!r}")
        table = {}
        for key, spec in corrections.items():
            if isinstance(key, bool) or not (isinstance(key, numbers.Integral)
                                              or key in SELECTORS):
                raise CorrectionError(f"correction key {key!r}: a joint number (1-based) or "
                                      f"one of {', '.join(map(repr, SELECTORS))}")
            if isinstance(key, numbers.Integral) and key < 1:
                raise CorrectionError(f"correction on joint {key}: joints are numbered from 1")
            if not isinstance(spec, JointCorrection):
                raise CorrectionError(f"correction for joint {key!r} is a JointCorrection, got "
                                      f"{type(spec).__name__}")
            table[int(key) if isinstance(key, numbers.Integral) else key] = spec
        self.base = base
        self.joint_choice = base.joint_choice  # the base's per-joint choice, and structures
        self.corrections = table
        desc = describe_corrections(table)
        self.name = name or corrections_name(base.name, table)
        self.summary = (f"{base.name} with higher-pair joint corrections dS(q) J(q), "
                        f"dS = exp of a twist whose terms are functions of q: {desc}")
        self.reference = f"{SEED}; base: {base.reference}"
        self._plans: dict[str, _Plan] = {}

    # ----------------------------------------------------------------- structure
    # (structure_for, check_model_structure, joint_kinds: the base's, from BaseExtension)
    def _plan(self, structure: str) -> _Plan:
        plan = self._plans.get(structure)
        if plan is not None:
            return plan
        structure = self.check_model_structure(structure)
        kinds = self.joint_kinds(structure)
        n = len(kinds)
        beyond = sorted(k for k in self.corrections if isinstance(k, int) and k > n)
        if beyond:
            raise CorrectionError(f"correction on joint {beyond[0]}, but structure "
                                  f"{structure!r} has {n} joint{'s' * (n != 1)}",
                                  model=self.name)
        params = list(self.base.parameter_info(structure))
        nb = len(params)
        joints, constants = {}, []
        for i, kind in enumerate(kinds, start=1):
            spec = (self.corrections.get(i) or self.corrections.get(kind)
                    or self.corrections.get("*"))
            if spec is None:
                continue
            try:
                bound = spec.bind(kind, i)
            except CorrectionError as exc:
                raise CorrectionError(str(exc), model=self.name) from None
            starts = []
            for term in spec.terms:
                starts.append((TERMS.index(term), len(params)))
                constants += [len(params) + c for c in bound.constant_positions]
                params += [Parameter(f"j{i}_{term}_{c}", TERM_UNITS[term], i, "correction")
                           for c in bound.coefficient_names]
            joints[i - 1] = _JointPlan(i, bound, tuple(starts))
        plan = _Plan(kinds, nb, tuple(params), joints, tuple(constants))
        self._plans[structure] = plan
        return plan

    # ----------------------------------------------------------------- the harness's API
    def parameters(self, structure):
        return self._plan(structure).params

    def base_parameter_count(self, structure: str) -> int:
        """Number of leading entries that are the base's parameters."""
        return self._plan(structure).nb

    def coefficient_indices(self, structure) -> np.ndarray:
        """Indices ``(m,)`` of the correction coefficients (all entries after the base's)."""
        plan = self._plan(structure)
        return np.arange(plan.nb, len(plan.params))

    def constant_term_indices(self, structure: str) -> list[int]:
        """Indices of the coefficients constant in ``q`` (``c0``; each piece's ``p*_c0``)."""
        return list(self._plan(structure).constants)

    def corrected_joints(self, structure: str) -> list[int]:
        """The 1-based joints that carry a correction."""
        return [jp.joint for jp in self._plan(structure).joints.values()]

    # ----------------------------------------------------------------- kinematics
    def _twists(self, params, q, plan: _Plan, bases: dict | None = None) -> np.ndarray:
        """Correction twists ``(N, n, 6)`` (zero on uncorrected joints); ``bases`` the basis
        values of each corrected joint (:meth:`_bases`) if already known."""
        bases = self._bases(q, plan) if bases is None else bases
        dtype = np.result_type(params, float)
        out = np.zeros((q.shape[0], len(plan.kinds), 6), dtype=dtype)
        for i, jp in plan.joints.items():
            basis, size = bases[i], jp.bound.size
            for col, start in jp.starts:
                out[:, i, col] = basis @ params[start:start + size]
        return out

    def _bases(self, q, plan: _Plan) -> dict:
        """Basis values ``(N, size)`` of each corrected joint (0-based) at readings ``q``
        (read-only). Those of the last readings are kept: a fit evaluates the model again and
        again at the same readings, and so does a complex step over the parameters."""
        q = np.asarray(q)
        key = (q.dtype.str, q.shape, q.tobytes())
        last = getattr(self, "_last_bases", None)
        if last is not None and last[0] is plan and last[1] == key:
            return last[2]
        bases = {i: jp.bound.basis(q[:, i]) for i, jp in plan.joints.items()}
        for values in bases.values():
            values.setflags(write=False)
        self._last_bases = (plan, key, bases)
        return bases

    def correction_twists(self, params, q, structure: str) -> np.ndarray:
        """The correction twists ``(d, delta)`` of every joint in its joint frame: ``(n, 6)``
        for readings ``(n,)``, ``(N, n, 6)`` for ``(N, n)`` (zero on uncorrected joints)."""
        p = self.check_params(params, structure)
        qq, single = check_joint_readings(q, len(self.joint_kinds(structure)),
                                          f"model {self.name!r}: joint readings")
        out = self._twists(p, qq, self._plan(structure))
        return out[0] if single else out

    def _forward(self, params, q, structure):
        plan = self._plan(structure)
        consts = self.base.link_constants(params[:plan.nb], structure)
        twists = self._twists(params, q, plan)
        ones = np.ones(q.shape[0])
        corrections = {i: exp_twist(twists[:, i], ones) for i in plan.joints}  # eq. 9: [dS][S]
        return link_product(consts, plan.kinds, q, corrections, self.base.joint_signs(structure))

    def pose_jacobian(self, params, q, structure):
        """Exact ``(N, 6, k)`` (see :meth:`kinmodels.Model.pose_jacobian`), or ``None`` when
        the base offers no exact link derivatives (complex step then).

        The base's parameters keep their link twists, carried from the corrected frames
        ``G_i = F_i dS_i J_i``. A coefficient ``c`` of term ``t`` moves ``xi_i`` by
        ``B_c(q_i) e_t``, and ``d exp(xi) = hat(J_l(xi) dxi) exp(xi)`` with the SE(3) left
        Jacobian ``J_l``: the left twist ``B_c(q_i) J_l(xi_i) e_t`` in the joint frame
        ``F_i`` where ``dS_i`` starts."""
        if not defined_below(type(self), "pose_jacobian", "_forward", "_twists", "_bases",
                              "parameters"):
            return None  # a subclass changed the product these derivatives describe
        plan = self._plan(self.check_model_structure(structure))
        params = np.asarray(params, dtype=float)
        q = np.asarray(q, dtype=float)
        base_params = params[:plan.nb]
        derivs = _base_link_derivatives(self.base, base_params, structure)
        if derivs is None:
            return None
        consts = np.asarray(self.base.link_constants(base_params, structure), dtype=float)
        bases = self._bases(q, plan)
        twists = self._twists(params, q, plan, bases)
        joints = list(plan.joints)
        xi = twists[:, joints]  # (N, j, 6)
        moves = exp_twist(xi, np.ones(xi.shape[:2]))
        left = se3_left_jacobian(xi)  # (N, j, 6, 6)
        corrections = {}
        for a, i in enumerate(joints):
            jp = plan.joints[i]
            cols = [col for col, _ in jp.starts]
            idx = np.concatenate([start + np.arange(jp.bound.size) for _, start in jp.starts])
            # twist of (term, coefficient): basis value times the term's column of J_l
            zeta = (np.swapaxes(left[:, a][:, :, cols], 1, 2)[:, :, None, :]
                    * bases[i][:, None, :, None])  # (N, terms, coefficients, 6)
            corrections[i] = (moves[:, a], idx, zeta.reshape(q.shape[0], idx.size, 6))
        return corrected_pose_jacobian(consts, plan.kinds, q, derivs, len(plan.params),
                                       corrections, self.base.joint_signs(structure))

    def _check_extraction(self, params, chain, structure):
        """Nothing to add: the base's ``from_screw`` checked its part, and zero coefficients
        give exactly the base's forward kinematics (the identity correction)."""


def _base_link_derivatives(base, params, structure):
    """The base's exact link derivatives (:meth:`~kinmodels.SerialLinkModel.link_derivatives`)
    under the rule :meth:`~kinmodels.SerialLinkModel.pose_jacobian` applies: ``None`` if the
    base offers none, offers only the older ``parameter_jacobian`` hook (whole poses, not
    link twists), or a subclass of the class defining them changed its link product."""
    if type(base).parameter_jacobian is not Model.parameter_jacobian:
        return None
    return base.checked_link_derivatives(params, structure)


# --------------------------------------------------------------------------- names
def corrected_model_from_name(name: str, lookup) -> CorrectedModel:
    """The model a name ``BASE+FAMILY`` describes: ``BASE`` a registered lower-pair
    SerialLinkModel (``lookup(base_name)`` gives it; a registry, whose ``convention`` is
    used, is accepted too); ``FAMILY`` ``poly:D`` (or ``polyD``), ``harmonic:K`` (or ``harmonicK``)
    or ``piecewise:D:b1,b2,...``, applied to every joint with all six terms. Raises
    :class:`~kinmodels.errors.UnknownModelError` for an unknown base and
    :class:`~kinmodels.errors.CorrectionError` for a malformed family or one beyond the bounds
    (:data:`MAX_DEGREE`, :data:`MAX_ORDER`, :data:`MAX_BREAKPOINTS`)."""
    lookup = getattr(lookup, "convention", lookup)
    if not isinstance(name, str) or "+" not in name:
        raise CorrectionError(f"{name!r} is not a corrected-model name: {NAME_GRAMMAR}")
    base_name, _, spec = name.partition("+")
    corr = correction_from_name(spec, name)
    base = lookup(base_name)  # UnknownModelError with close matches
    return CorrectedModel(base, {"*": corr}, name=name)


@hookimpl
def model_from_name(name, lookup):
    """A :class:`CorrectedModel` for a name of this plugin's grammar (``BASE+poly:2``, ...);
    ``None`` for any other name. A name of the grammar that is malformed or beyond the bounds
    raises :class:`~kinmodels.errors.CorrectionError`."""
    if not isinstance(name, str) or "+" not in name:
        return None
    spec = name.partition("+")[2]
    if not spec.startswith(FAMILY_WORDS):
        return None
    return corrected_model_from_name(name, lookup)


@hookimpl
def register_derived_models(register, lookup):
    """The named corrected models, on the registered ``dh`` and ``mdh`` (skipped if a base is
    not registered)."""
    for name, base, corrections in (
            ("mdh+poly2", "mdh", {"*": JointCorrection("polynomial", degree=2)}),
            ("mdh+harmonic1", "mdh", {"R": JointCorrection("harmonic", order=1)}),
            ("dh+poly2", "dh", {"*": JointCorrection("polynomial", degree=2)})):
        try:
            register(CorrectedModel(lookup(base), corrections, name=name))
        except UnknownModelError:
            continue
