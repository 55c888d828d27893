"""The contract of a kinematic convention: the hooks a plugin implements.

A convention (DH, POE, CPC, ...) is a :class:`Model` subclass. It is independent of any one
robot: every method takes the joint *structure* (:data:`~kinmodels.kinematics.structure.
StructureLike`), a string such as ``"RRPRRR"``, because a flat parameter vector alone does not
say which joints slide. A model that makes a documented choice per joint for a given chain
(Hayati-Mirmirani's beta links between nearly parallel axes, CPC's reversed link frames)
declares it as :attr:`Model.joint_choice` and takes a
:class:`~kinmodels.kinematics.structure.Structure` (kinds plus one choice per joint);
:meth:`Model.structure_for` gives the structure it uses for a chain.

What a convention implements is declared in :data:`HOOKS`: four required ones
(``parameters``, ``_forward``, ``_to_screw``, ``_from_screw``) and optional ones whose
defaults here say what "not offered" means (no per-joint choice, no inputs, no analytic
Jacobian). The methods of :data:`FINAL` validate the input and the hooks' output and raise
typed errors naming the model and the parameter; a convention may not replace them. The
registry wraps every registered model in :class:`kinmodels.model.checked.CheckedModel`, which
runs each of them inside the one plugin boundary (:mod:`kinmodels.boundary`). Conventions whose
forward kinematics is a product ``M_0 J_1(q_1) M_1 ... J_n(q_n) M_n`` of constant transforms
and joint motions about/along a local z axis subclass
:class:`~kinmodels.model.serial_link.SerialLinkModel` and get ``_forward`` and ``_to_screw``
from their link constants.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from kinmodels.errors import (
    ChainError,
    ExtractionError,
    ModelContractError,
    ParameterError,
    StructureError,
)
from kinmodels.kinematics.chain import Chain, check_joint_readings, forward_kinematics
from kinmodels.kinematics.screw import vee
from kinmodels.kinematics.structure import (
    JointChoice,
    Structure,
    StructureLike,
    check_structure,
    kinds_of,
)
from kinmodels.model.contract_faults import count_disagreement
from kinmodels.model.inputs import check_inputs

UNITS = ("m", "rad", "1")
#: ``from_screw`` refuses parameters whose forward kinematics misses the chain by more than
#: this fraction of L (and rad). Exact extraction leaves round-off of ~1e-15 for unit-scale
#: chains; near-singular geometries amplify it (DH's offset d ~ L/misalignment: 1e-4 rad costs
#: ~4 digits), so 1e-9 allows 1e6 of it, the harness's own tolerance for "expresses".
EXTRACTION_TOL = 1e-9
#: An extraction that misses by more than this many times ``eps * P`` (``P`` the largest
#: parameter, lengths over L, at least 1) is biased, not ill-conditioned: round-off in
#: parameters of size P moves the pose by about ``eps * P``. DH and MDH on a UR10 whose axis 3
#: is tilted by 1e-3 ... 1e-12 rad (P from 1e3 to 5e11) miss by 0.12 ... 0.9 times it; 1e3
#: leaves room for longer chains' accumulated round-off.
ROUNDOFF_ALLOWANCE = 1e3


def extraction_check_readings(kinds: str, length: float) -> np.ndarray:
    """The readings ``(3, n)`` at which ``from_screw`` checks its result: zero and two fixed
    spreads away from special values (rad; for a prismatic joint in units of ``0.3 L``)."""
    i = np.arange(len(kinds))
    q = np.array([np.zeros(len(kinds)), 0.7 + 0.31 * i, -1.3 + 0.53 * i])
    prismatic = np.array([k == "P" for k in kinds])
    q[:, prismatic] *= 0.3 * length
    return q


#: The hooks of a convention: name -> whether a convention must implement it (the others
#: have defaults in :class:`Model`, :class:`JointErrorModel` or
#: :class:`~kinmodels.model.serial_link.SerialLinkModel`).
HOOKS = {
    "parameters": True, "_forward": True, "_to_screw": True, "_from_screw": True,
    "structure_for": False, "check_model_structure": False, "joint_kinds": False,
    "required_inputs": False, "_forward_with_inputs": False, "error_parameters": False,
    "parameter_jacobian": False, "pose_jacobian": False, "pose_jacobian_with_inputs": False,
    "inapplicable_properties": False,
    # a joint-error model's
    "base_parameter_count": True, "coefficient_indices": True, "constant_term_indices": False,
    # a serial-link convention's
    "link_constants": True, "joint_signs": False, "link_derivatives": False,
}
#: The methods kinmodels calls that check a convention's hooks: a convention may not replace
#: them (:func:`kinmodels.model.checked.checked_model` refuses a model that does).
FINAL = ("parameter_info", "parameter_names", "parameter_units", "parameter_count",
         "check_params", "forward", "to_screw", "from_screw", "make_structure")


@dataclass(frozen=True)
class Parameter:
    """One entry of a model's parameter vector.

    ``unit`` is ``"m"`` (a length, in the chain's length unit), ``"rad"`` or ``"1"``
    (dimensionless, such as a direction-vector component). ``joint`` is the 1-based joint the
    parameter belongs to, or ``None`` for base and tool parameters. ``role`` groups parameters
    (``"base"``, ``"tool"``, ``"offset"``, ``"link"``). Three ``"rad"`` parameters sharing a
    ``rotation`` group name are the components of one rotation vector: the harness compares
    them as a rotation (a rotation vector flips at a half turn; the rotation does not).
    ``label`` is the unit shown to people for a parameter in a scaled unit of its own (a
    compliance in ``"urad/(N*m)"`` whose ``unit`` is ``"1"``); ``None`` when ``unit`` says it.
    Calibration judges how far a parameter moved ("far beyond any plausible error") only for
    lengths and angles without such a label.
    """

    name: str
    unit: str
    joint: int | None = None
    role: str = "link"
    rotation: str | None = None
    label: str | None = None


class Model(abc.ABC):
    """A kinematic convention. Subclasses set ``name``, ``summary`` and ``reference``."""

    #: Registry name, lower case (``"dh"``).
    name: ClassVar[str] = ""
    #: One line saying what the convention is.
    summary: ClassVar[str] = ""
    #: The literature reference the implementation follows.
    reference: ClassVar[str] = ""
    #: What the model is: ``"lower-pair"`` for a convention of ideal revolute and prismatic
    #: joints (complete ones all describe the same robots: calibration certifies a fit
    #: against another), ``"higher-pair"`` for a :class:`~kinmodels.model.JointErrorModel`,
    #: ``"non-geometric"`` for one of compliance, backlash or temperature. Shown in listings;
    #: the harness decides what it checks from :meth:`inapplicable_properties`.
    category: ClassVar[str] = "lower-pair"
    #: The model's documented per-joint choice, or ``None`` if it takes plain structures only.
    joint_choice: ClassVar[JointChoice | None] = None

    # ----------------------------------------------------------------- to implement
    @abc.abstractmethod
    def parameters(self, structure: StructureLike) -> tuple[Parameter, ...]:
        """The parameter vector's entries, in order, for a (validated) structure."""

    @abc.abstractmethod
    def _forward(self, params: np.ndarray, q: np.ndarray, structure: StructureLike) -> np.ndarray:
        """Tool poses ``(N, 4, 4)`` for params ``(k,)`` and joint readings ``(N, n)``.

        Must accept complex ``params`` (complex-step differentiation)."""

    @abc.abstractmethod
    def _to_screw(self, params: np.ndarray, structure: StructureLike) -> Chain:
        """The canonical chain the parameters describe."""

    @abc.abstractmethod
    def _from_screw(self, chain: Chain, structure: StructureLike) -> np.ndarray:
        """Exact parameters ``(k,)`` of ``chain`` by the convention's own rules."""

    def structure_for(self, chain: Chain):
        """The structure this model uses for ``chain``: its joint kinds, or for a model with a
        :attr:`joint_choice` a :class:`~kinmodels.kinematics.structure.Structure`."""
        return chain.structure

    def check_model_structure(self, structure):
        """Validate a structure for this model and return it in the form the model uses.

        A model without :attr:`joint_choice` takes a plain string (``"RRPRRR"``); a model with
        one takes a :class:`~kinmodels.kinematics.structure.Structure` of that choice, or a plain
        string meaning the default option on every joint (returned as a Structure)."""
        choice = self.joint_choice
        if isinstance(structure, Structure):
            if choice is None or structure.choice != choice:
                expected = ("a plain structure string such as 'RRPRRR'" if choice is None
                            else f"a Structure of {choice.label} choices {choice.options}")
                raise StructureError(f"model {self.name!r} takes {expected}, not the Structure "
                                     f"{str(structure)!r} of {structure.choice.label} choices "
                                     f"{structure.choice.options}")
            return structure
        check_structure(structure)
        return structure if choice is None else Structure.of(structure, choice)

    def make_structure(self, kinds: str, chosen=None):
        """The structure of joint kinds ``kinds`` with the options ``chosen`` (a mapping 1-based
        joint -> option of :attr:`joint_choice`), the default elsewhere; validated."""
        if self.joint_choice is None:
            if chosen:
                raise StructureError(f"model {self.name!r} makes no per-joint choice; got "
                                     f"{chosen!r}")
            return self.check_model_structure(kinds)
        return self.check_model_structure(Structure.of(kinds, self.joint_choice, chosen))

    def joint_kinds(self, structure) -> str:
        """``"R"``/``"P"`` per joint of a structure (plain or
        :class:`~kinmodels.kinematics.structure.Structure`)."""
        return kinds_of(structure)

    def inapplicable_properties(self) -> dict[str, str]:
        """Conformance properties that do not apply to this model, each with the reason (the
        harness skips them and reports the reason); ``{}`` for a lower-pair convention."""
        return {}

    def required_inputs(self, structure) -> tuple[str, ...]:
        """Names of the per-reading inputs besides the joint readings that this model's pose
        depends on (``"torque"``, ``"direction"``, ``"temperature"``; their shapes and units
        in :data:`kinmodels.model.inputs.INPUTS`); ``()`` (the default) for a model of the
        readings alone, such as every lower-pair convention."""
        return ()

    def error_parameters(self, structure, errors: dict) -> dict[str, float]:
        """This model's own parameters for the non-geometric errors of a robot, ``{name:
        value}`` in the model's units: ``errors`` as
        :attr:`kinmodels.calibration.simulate.Simulation.nongeometric` holds them in SI
        (``compliance`` ``(n,)`` rad/(N m), ``backlash`` ``(n,)`` rad, ``expansion`` 1/K). ``{}``
        (the default) for a model without such parameters; what a simulation's truth file writes
        beside the geometric ones of :meth:`from_screw`."""
        return {}

    def _forward_with_inputs(self, params, q, structure, inputs: dict) -> np.ndarray:
        """Tool poses ``(N, 4, 4)`` given validated per-reading ``inputs`` (name -> array of
        ``N`` rows); called by :meth:`forward` for a model with :meth:`required_inputs`.
        Must accept complex ``params``. Default: the readings alone (:meth:`_forward`)."""
        return self._forward(params, q, structure)

    def parameter_jacobian(self, params, q, structure) -> np.ndarray | None:
        """Optional analytic derivative of the tool poses with respect to the parameters,
        ``dT/dp`` of shape ``(N, 4, 4, k)`` for readings ``(N, n)``; ``None`` if not offered.
        :meth:`pose_jacobian` is the cheaper form of the same; identification uses either,
        else a complex step checked against central differences."""
        return None

    def pose_jacobian(self, params, q, structure) -> np.ndarray | None:
        """Optional exact derivative of the tool pose with respect to the parameters:
        ``(N, 6, k)`` for float params ``(k,)`` and readings ``q`` ``(N, n)``; column ``j`` is
        ``(d p_tool / d p_j, vee(dR/dp_j R^T))``, position derivative and rotation rate in the
        base frame. By default converted from :meth:`parameter_jacobian`; ``None`` if the
        model offers neither (identification then uses a checked complex step)."""
        jac = self.parameter_jacobian(params, q, structure)
        if jac is None:
            return None
        jac = np.asarray(jac, dtype=float)
        poses = self._forward(np.asarray(params, dtype=float), q, structure)
        rot_t = np.swapaxes(poses[:, :3, :3], -1, -2)[..., None, :, :]
        drot = np.moveaxis(jac[:, :3, :3], -1, 1) @ rot_t  # (N, k, 3, 3)
        return np.concatenate([jac[:, :3, 3], np.moveaxis(vee(drot), 1, -1)], axis=1)

    def pose_jacobian_with_inputs(self, params, q, structure, inputs: dict
                                  ) -> np.ndarray | None:
        """Optional exact pose Jacobian ``(N, 6, k)`` of a model with
        :meth:`required_inputs`, given the validated per-reading ``inputs`` (as for
        :meth:`_forward_with_inputs`); ``None`` (the default): not offered, and identification
        uses a checked complex step of :meth:`forward` with the inputs."""
        return None

    # ----------------------------------------------------------------- public API
    def parameter_info(self, structure: StructureLike) -> tuple[Parameter, ...]:
        """The validated :class:`Parameter` entries for ``structure``."""
        return self._parameters(structure)

    def parameter_names(self, structure: StructureLike) -> tuple[str, ...]:
        return self._parameter_table(structure)[1]

    def parameter_units(self, structure: StructureLike) -> tuple[str, ...]:
        return self._parameter_table(structure)[2]

    def parameter_count(self, structure: StructureLike) -> int:
        return len(self._parameters(structure))

    def check_params(self, params, structure: StructureLike) -> np.ndarray:
        """Validate a parameter vector for ``structure``; returns it as a float/complex array."""
        structure = self.check_model_structure(structure)
        names = self.parameter_names(structure)
        arr = np.asarray(params)
        if arr.dtype.kind not in "fiuc":
            raise ParameterError(f"expected numbers, got dtype {arr.dtype}", model=self.name)
        if arr.shape != (len(names),):
            raise ParameterError(
                f"structure {structure!r} takes {len(names)} parameters, got shape {arr.shape}",
                model=self.name,
            )
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ParameterError(f"non-finite value {arr[bad[0]].item()!r}", model=self.name,
                                 parameter=names[bad[0]])
        # always a copy in float64 (complex128): a plugin never sees the caller's array
        return np.array(arr, dtype=complex if arr.dtype.kind == "c" else float)

    def forward(self, params, q, structure: StructureLike, inputs=None) -> np.ndarray:
        """Tool pose: ``q`` of shape ``(n,)`` gives ``(4, 4)``, ``(N, n)`` gives ``(N, 4, 4)``.

        Readings of any real dtype (float16, int8, ...) are computed in float64; the plugin
        gets copies of ``params`` and ``q``, never the caller's arrays. ``inputs``: the
        per-reading inputs of a model whose pose depends on more than the readings (see
        :meth:`required_inputs`); validated by :func:`kinmodels.model.inputs.check_inputs`,
        ignored by a model that requires none."""
        structure = self.check_model_structure(structure)
        p = self.check_params(params, structure)
        qq, single = check_joint_readings(q, len(self.joint_kinds(structure)),
                                          f"model {self.name!r}: joint readings")
        qq = np.array(qq, dtype=complex if qq.dtype.kind == "c" else float)
        if self.required_inputs(structure):
            checked = check_inputs(self, structure, inputs, qq.shape[0], single=single)
            out = np.asarray(self._forward_with_inputs(p, qq, structure, checked))
        else:
            out = np.asarray(self._forward(p, qq, structure))
        if out.shape != (qq.shape[0], 4, 4):
            raise ModelContractError(f"returned shape {out.shape}, expected "
                                     f"{(qq.shape[0], 4, 4)}", model=self.name,
                                     method="forward")
        if p.dtype.kind != "c" and not np.all(np.isfinite(out)):
            raise ModelContractError("returned non-finite values", model=self.name,
                                     method="forward")
        return out[0] if single else out

    def to_screw(self, params, structure) -> Chain:
        """The canonical chain of these parameters."""
        structure = self.check_model_structure(structure)
        p = self.check_params(params, structure)
        chain = self._to_screw(p, structure)
        if not isinstance(chain, Chain) or chain.structure != self.joint_kinds(structure):
            raise ModelContractError(f"did not return a chain of structure "
                                     f"{self.joint_kinds(structure)!r}", model=self.name,
                                     method="to_screw")
        return chain

    def from_screw(self, chain: Chain) -> np.ndarray:
        """Exact parameters of ``chain`` in this convention (structure: :meth:`structure_for`).

        The result is checked: its forward kinematics must reproduce the chain's within
        :data:`EXTRACTION_TOL` of L (and rad) at :func:`extraction_check_readings`, else
        :class:`~kinmodels.errors.ExtractionError` says by how much it misses (a geometry the
        convention cannot express exactly in floating point, such as DH near parallel axes)."""
        if not isinstance(chain, Chain):
            raise ChainError(f"from_screw takes a Chain, got {type(chain).__name__}")
        structure = self.check_model_structure(self.structure_for(chain))
        params = np.asarray(self._from_screw(chain, structure))
        k = self.parameter_count(structure)
        if params.shape != (k,):
            raise count_disagreement(self, params, structure)
        if not np.all(np.isfinite(params)):
            names = self.parameter_names(structure)
            bad = int(np.flatnonzero(~np.isfinite(params))[0])
            raise ExtractionError(f"model {self.name!r}: cannot express this geometry: "
                                  f"parameter {names[bad]!r} is {params[bad]}")
        params = params.astype(float)
        self._check_extraction(params, chain, structure)
        return params

    def _check_extraction(self, params: np.ndarray, chain: Chain, structure) -> None:
        """Raise ExtractionError if ``params`` miss ``chain`` by more than EXTRACTION_TOL."""
        length = chain.characteristic_length()
        q = extraction_check_readings(chain.structure, length)
        # largest entry difference of the poses (positions over L): within a factor 2 of the
        # position error and rotation angle, at a fraction of their cost
        diff = np.abs(self.forward(params, q, structure) - forward_kinematics(chain, q))
        misfit = max(float(np.max(diff[:, :3, 3])) / length, float(np.max(diff[:, :3, :3])))
        if not misfit <= EXTRACTION_TOL:
            names = self.parameter_names(structure)
            units = self.parameter_units(structure)
            scale = np.array([1 / length if u == "m" else 1.0 for u in units])
            big = int(np.argmax(np.abs(params) * scale))
            size = max(1.0, float(np.abs(params[big]) * scale[big]))
            roundoff = float(np.finfo(float).eps) * size
            largest = f"largest parameter {names[big]!r} = {params[big]:.3g}, L = {length:.3g}"
            if misfit > ROUNDOFF_ALLOWANCE * roundoff:
                why = (f"{misfit / roundoff:.3g} times the round-off of parameters this size "
                       f"({largest}): the extraction is biased, its formulas miss the chain "
                       "(a defect of the convention's from_screw, not this geometry's "
                       "conditioning)")
            else:
                why = (f"the extraction is ill-conditioned here ({largest}: round-off of "
                       f"parameters this size moves the pose by ~{roundoff:.1g} L)")
            raise ExtractionError(
                f"model {self.name!r}: cannot express this geometry exactly: the extracted "
                f"parameters reproduce the chain only to {misfit:.3g} L (tolerance "
                f"{EXTRACTION_TOL:g} L); {why}")

    def _parameters(self, structure: StructureLike) -> tuple[Parameter, ...]:
        return self._parameter_table(structure)[0]

    def _parameter_table(self, structure):
        """``(parameters, names, units)`` of a structure, validated once per model instance
        and structure (a model's parameters are a function of its structure)."""
        structure = self.check_model_structure(structure)
        cache = self.__dict__.setdefault("_parameter_cache", {})
        try:
            hit = cache.get(structure)
        except TypeError:  # an unhashable structure: no caching
            hit, cache = None, {}
        if hit is not None:
            return hit
        params = tuple(self.parameters(structure))
        for p in params:
            if not isinstance(p, Parameter):
                raise ModelContractError(f"returned {p!r}, expected kinmodels.Parameter "
                                         "entries", model=self.name, method="parameters")
            if p.unit not in UNITS:
                raise ModelContractError(f"parameter {p.name!r} has unit "
                                         f"{p.unit!r}, expected one of {UNITS}",
                                         model=self.name, method="parameters")
        table = (params, tuple(p.name for p in params), tuple(p.unit for p in params))
        if len(cache) < 64:  # a model sees few structures; bound the memory anyway
            cache[structure] = table
        return table

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}>"
