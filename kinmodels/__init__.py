"""kinmodels: kinematic conventions for robot calibration as plugins, judged by a harness.

The numeric core (:mod:`kinmodels.kinematics`) knows nothing of plugins; conventions implement
:class:`kinmodels.Model` and register through :data:`hookimpl`. docs/architecture.md lays out
the packages.

The names below are imported on first use, so that importing a submodule (the pytest plugin
that every pytest session in the environment loads, for one) costs nothing.
"""

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "Chain": "kinematics.chain", "Joint": "kinematics.chain",
    "forward_kinematics": "kinematics.chain", "spatial_jacobian": "kinematics.chain",
    "body_jacobian": "kinematics.chain", "same_robot": "kinematics.chain",
    "chain_from_json": "io.chain_io", "chain_to_json": "io.chain_io",
    "load_chain": "io.chain_io", "save_chain": "io.chain_io", "KinmodelsError": "errors",
    "hookimpl": "hookspecs", "Model": "model", "Parameter": "model",
    "SerialLinkModel": "model", "JointErrorModel": "model",
    "complete_parameter_count": "kinematics.structure", "Structure": "kinematics.structure",
    "JointChoice": "kinematics.structure",
}

__all__ = sorted(_EXPORTS)


def _lazy_exports(package: str, exports: dict, namespace: dict):
    """``(__getattr__, __dir__)`` of a package whose names ``exports`` (name -> submodule,
    relative to ``package``) are imported on first use and kept in ``namespace``."""

    def __getattr__(name: str):
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(namespace) | set(exports))

    return __getattr__, __dir__


__getattr__, __dir__ = _lazy_exports(__name__, _EXPORTS, globals())
