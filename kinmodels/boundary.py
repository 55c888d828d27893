"""The plugin boundary: the one place where kinmodels runs a plugin's code.

A plugin is third-party code: a model's hooks, a robot's loaders, a reading kind's methods, a
plugin module's import and its registration hooks. kinmodels calls each of them through
:func:`call_plugin` (the model facade of :mod:`kinmodels.model.checked`, the reading-kind
facade of :mod:`kinmodels.model.kinds`, :class:`kinmodels.robots.Robot` and the registry do),
and there the rules are one:

- what the plugin prints goes to standard error, so it cannot mix into a command's output
  (``kinmodels fk --json``);
- a :class:`~kinmodels.errors.KinmodelsError` passes as raised: the plugin said what was wrong;
- ``KeyboardInterrupt`` passes: the user's Ctrl-C ends the command (exit 130), as in pluggy
  and pytest, whoever's code was running; so do the other exceptions that are not errors
  (``GeneratorExit``, the conformance harness's time-limit alarm);
- any other exception, ``SystemExit`` included (a plugin cannot end the process with a code
  of its choice, nor have its exit read as a verdict), becomes a
  :class:`~kinmodels.errors.ModelContractError` naming the plugin's model or robot and the
  method, chained to the original.

What this guards against is a *broken* plugin. Loading a plugin runs its code with the rights
of the user: a hostile one is out of reach of any check in process.
"""

from __future__ import annotations

import contextlib
import sys

from kinmodels.errors import KinmodelsError, ModelContractError, RobotContractError


def plugin_failure(owner: str, method: str, exc: BaseException, *, robot: bool = False,
                   kind: bool = False) -> ModelContractError:
    """The error that charges ``exc``, raised by plugin code in ``owner.method``, to the
    plugin: a :class:`~kinmodels.errors.RobotContractError` if ``robot``, a
    :class:`~kinmodels.errors.ModelContractError` naming the reading kind if ``kind``, else
    one naming the model."""
    if isinstance(exc, SystemExit):
        message = f"raised SystemExit({exc.code!r}): a plugin cannot end the process"
    else:
        text = str(exc)
        message = f"raised {type(exc).__name__}" + (f": {text}" if text else "")
    if robot:
        error = RobotContractError(message, robot=owner, method=method)
    elif kind:
        error = ModelContractError(f"reading kind {owner!r}: {method}: {message}",
                                   method=method)
    else:
        error = ModelContractError(message, model=owner, method=method)
    error.raised = exc  # what the plugin raised, for a caller that records it (the registry)
    return error


def call_plugin(owner: str, method: str, function, /, *args, robot: bool = False,
                kind: bool = False, **kwargs):
    """``function(*args, **kwargs)``, plugin code of the model (or, with ``robot``, the
    robot; with ``kind``, the reading kind) ``owner``, under the rules of the module
    docstring."""
    redirect = (contextlib.redirect_stdout(sys.stderr) if sys.stdout is not sys.stderr
                else contextlib.nullcontext())
    with redirect:
        try:
            return function(*args, **kwargs)
        except KinmodelsError:
            raise
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - charged to the plugin
            raise plugin_failure(owner, method, exc, robot=robot, kind=kind) from exc
