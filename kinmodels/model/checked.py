"""The checked facade that the registry wraps around every registered model.

A plugin implements a convention: a :class:`~kinmodels.model.Model` subclass whose hooks
(:data:`~kinmodels.model.contract.HOOKS`) kinmodels calls. The rest of kinmodels (the
harness, calibration, the command line) sees it only through :class:`CheckedModel`: each
public method runs the convention's code through :func:`kinmodels.boundary.call_plugin` (the
one plugin boundary) and checks what comes back, so a plugin's exception or malformed output
is a :class:`~kinmodels.errors.ModelContractError` with the model and the method as fields,
wherever it is called from. The checks of ``forward``, ``to_screw``, ``from_screw`` and the
parameter table are those of :class:`~kinmodels.model.Model`'s final methods (a convention
may not override them: :func:`checked_model` refuses it); the facade adds those of the hooks
callers reach directly (``pose_jacobian``, ``required_inputs``, ``error_parameters``,
``inapplicable_properties``, a joint-error model's indices).
"""

from __future__ import annotations

import numbers

import numpy as np

from kinmodels.boundary import call_plugin
from kinmodels.errors import ModelContractError, PluginError
from kinmodels.model.contract import FINAL, Model
from kinmodels.model.inputs import check_inputs
from kinmodels.model.joint_error import JointErrorModel


class CheckedModel:
    """A convention behind the plugin boundary (module docstring). ``convention`` is the
    plugin's own object, for code that composes conventions (a derived model's base) or
    asks what class it is."""

    __slots__ = ("convention", "name", "summary", "reference", "category", "joint_choice",
                 "_base")

    def __init__(self, convention: Model):
        self.convention = convention
        for attribute in ("name", "summary", "reference", "category", "joint_choice"):
            setattr(self, attribute, getattr(convention, attribute))
        self._base = None

    def _call(self, method: str, *args, convert=None, **kwargs):
        """The convention's ``method``, run in the boundary; ``convert`` (such as
        ``np.asarray``) applied to its result there too, as reading it runs plugin code."""
        function = getattr(self.convention, method)

        def run():
            out = function(*args, **kwargs)
            return out if convert is None or out is None else convert(out)

        return call_plugin(self.name, method, run)

    def _fail(self, method: str, message: str) -> ModelContractError:
        return ModelContractError(message, model=self.name, method=method)

    # ------------------------------------------------------------------ structure
    def structure_for(self, chain):
        return self._call("structure_for", chain)

    def check_model_structure(self, structure):
        return self._call("check_model_structure", structure)

    def make_structure(self, kinds: str, chosen=None):
        return self._call("make_structure", kinds, chosen)

    def joint_kinds(self, structure) -> str:
        return self._call("joint_kinds", structure)

    # ------------------------------------------------------------------ parameters
    def parameter_info(self, structure):
        return self._call("parameter_info", structure)

    def parameter_names(self, structure) -> tuple[str, ...]:
        return self._call("parameter_names", structure)

    def parameter_units(self, structure) -> tuple[str, ...]:
        return self._call("parameter_units", structure)

    def parameter_count(self, structure) -> int:
        return self._call("parameter_count", structure)

    def check_params(self, params, structure) -> np.ndarray:
        return self._call("check_params", params, structure)

    # ------------------------------------------------------------------ kinematics
    def forward(self, params, q, structure, inputs=None) -> np.ndarray:
        return self._call("forward", params, q, structure, inputs)

    def to_screw(self, params, structure):
        return self._call("to_screw", params, structure)

    def from_screw(self, chain) -> np.ndarray:
        return self._call("from_screw", chain)

    def pose_jacobian(self, params, q, structure, inputs=None) -> np.ndarray | None:
        """The convention's exact pose Jacobian ``(N, 6, k)`` at float ``params`` ``(k,)``
        and readings ``q`` ``(N, n)`` (with ``inputs`` for a model that requires them, its
        ``pose_jacobian_with_inputs``), checked; ``None`` if it offers none."""
        params = np.array(params, dtype=float)
        q = np.array(np.atleast_2d(q), dtype=float)  # a copy: the plugin never gets the caller's
        if CheckedModel.required_inputs(self, structure):  # the convention's, even if bound
            given = call_plugin(self.name, "required_inputs", check_inputs, self.convention,
                                structure, inputs, q.shape[0])
            method = "pose_jacobian_with_inputs"
            jac = self._call(method, params, q, structure, given, convert=_real_array)
        else:
            method = "pose_jacobian"
            jac = self._call(method, params, q, structure, convert=_real_array)
        if jac is None:
            return None
        expected = (q.shape[0], 6, params.size)
        if jac.shape != expected:
            raise self._fail(method, f"returned shape {jac.shape}, expected {expected}")
        if not np.all(np.isfinite(jac)):
            raise self._fail(method, "returned non-finite values")
        return jac

    # ------------------------------------------------------------------ declarations
    def required_inputs(self, structure) -> tuple[str, ...]:
        names = self._call("required_inputs", structure, convert=tuple)
        if names is None or not all(isinstance(n, str) for n in names):
            raise self._fail("required_inputs", "expected a tuple of input names")
        return names

    def error_parameters(self, structure, errors: dict) -> dict[str, float]:
        out = self._call("error_parameters", structure, errors)
        if not isinstance(out, dict) or not all(
                isinstance(k, str) and isinstance(v, numbers.Real) and np.isfinite(v)
                for k, v in out.items()):
            raise self._fail("error_parameters", "expected {parameter name: finite number}")
        return {k: float(v) for k, v in out.items()}

    def inapplicable_properties(self) -> dict[str, str]:
        out = self._call("inapplicable_properties")
        if not isinstance(out, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in out.items()):
            raise self._fail("inapplicable_properties", "expected {property: reason}")
        return dict(out)

    # ------------------------------------------------------------------ joint-error models
    @property
    def higher_pair(self) -> bool:
        """Whether the convention is a joint-error (higher-pair) model: a lower-pair base
        whose joints carry corrections (:class:`~kinmodels.model.JointErrorModel`)."""
        return isinstance(self.convention, JointErrorModel)

    @property
    def base(self) -> "CheckedModel | None":
        """A joint-error model's lower-pair base, checked in turn; ``None`` for a model that
        is none."""
        if not self.higher_pair:
            return None
        if self._base is None:
            self._base = checked(self.convention.base)
        return self._base

    def base_parameter_count(self, structure) -> int:
        count = self._call("base_parameter_count", structure)
        if not isinstance(count, numbers.Integral) or not 0 <= count <= self.parameter_count(
                structure):
            raise self._fail("base_parameter_count", f"returned {count!r}, not a count of "
                                                     "leading parameters")
        return int(count)

    def coefficient_indices(self, structure) -> np.ndarray:
        return self._indices("coefficient_indices", structure)

    def constant_term_indices(self, structure) -> np.ndarray:
        return self._indices("constant_term_indices", structure)

    def _indices(self, method: str, structure) -> np.ndarray:
        out = self._call(method, structure, convert=np.asarray)
        k = self.parameter_count(structure)
        if out.ndim != 1 or out.dtype.kind not in "iu" or np.any((out < 0) | (out >= k)):
            raise self._fail(method, f"expected indices (m,) of the {k} parameters")
        return out.astype(int)

    def __repr__(self) -> str:
        return f"<checked {self.convention!r}>"


def _real_array(value) -> np.ndarray:
    """``value`` as a float array; a complex one is refused, not truncated to its real part."""
    out = np.asarray(value)
    if out.dtype.kind == "c":
        raise ModelContractError("returned complex values where real ones are expected")
    return out.astype(float)


def checked(model) -> CheckedModel:
    """``model`` behind the facade: a :class:`CheckedModel` as is, a convention wrapped."""
    return model if isinstance(model, CheckedModel) else CheckedModel(model)


def checked_model(item) -> CheckedModel:
    """What a plugin registered, as the registry keeps it: a :class:`~kinmodels.model.Model`
    instance (or subclass, instantiated) with a name, summary and reference, overriding none
    of the final methods; :class:`~kinmodels.errors.PluginError` otherwise."""
    if isinstance(item, type) and issubclass(item, Model):
        item = item()
    if isinstance(item, CheckedModel):
        return item
    if not isinstance(item, Model):
        raise PluginError(f"register() was given {item!r}, not a kinmodels.Model")
    for attr in ("summary", "reference"):
        if not isinstance(getattr(item, attr, None), str) or not getattr(item, attr):
            raise PluginError(f"model {item.name!r} has no {attr}")
    overridden = [m for m in FINAL if getattr(type(item), m) is not getattr(Model, m)]
    if overridden:
        raise PluginError(f"model {item.name!r} overrides {', '.join(overridden)}, which "
                          "kinmodels checks and a convention may not replace (implement the "
                          "hooks: _forward, _to_screw, _from_screw, parameters)")
    return CheckedModel(item)
