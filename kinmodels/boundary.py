"""The plugin boundary: the one place where kinmodels runs a plugin's code.

A plugin is third-party code: a model's hooks, a robot's loaders, a reading kind's methods, a
plugin module's import and its registration hooks. kinmodels calls each of them through
:func:`call_plugin` (the model facade of :mod:`kinmodels.model.checked`, the reading-kind
facade of :mod:`kinmodels.model.kinds`, :class:`kinmodels.robots.Robot` and the registry do),
and there the rules are one:

- what the plugin prints goes to standard error, so it cannot mix into a command's output
  (``kinmodels fk --json``); while a plugin loads (``fd_level``) that holds at the level of the
  file descriptor too, for ``os.write(1, ...)`` and a C library's ``printf``;
- a :class:`~kinmodels.errors.KinmodelsError` passes as raised: the plugin said what was wrong
  (a ``ModelContractError`` that names no model and no method is given the plugin's);
- ``KeyboardInterrupt`` passes: the user's Ctrl-C ends the command (exit 130), as in pluggy
  and pytest, whoever's code was running; so does the conformance harness's time-limit
  alarm. (A conformance worker ignores SIGINT, the parent's to handle, so there an interrupt
  can only be the plugin's own: the worker charges it to the cell's model, like ``SystemExit``);
- any other exception, ``SystemExit`` included (a plugin cannot end the process with a code
  of its choice, nor have its exit read as a verdict; ``os._exit`` raises :class:`PluginExit`
  while plugin code runs, so it is caught the same way), becomes a
  :class:`~kinmodels.errors.ModelContractError` naming the plugin's model or robot and the
  method, chained to the original.

What this guards against is a *broken* plugin. Loading a plugin runs its code with the rights
of the user: a hostile one is out of reach of any check in process.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys

from kinmodels.errors import KinmodelsError, ModelContractError, RobotContractError


class PluginExit(SystemExit):
    """``os._exit(code)`` called by plugin code: raised in its place, so that the process goes
    on and the exit is charged to the plugin like ``sys.exit``."""


def _refusing_exit(real_exit, pid: int):
    def refused(code=0):
        if os.getpid() != pid:  # a child the plugin forked ends as it asked
            real_exit(code)
        raise PluginExit(code)
    return refused


@contextlib.contextmanager
def _no_process_exit():
    """``os._exit`` raises :class:`PluginExit` within the block (in this process)."""
    real = os._exit
    os._exit = _refusing_exit(real, os.getpid())
    try:
        yield
    finally:
        os._exit = real


@functools.lru_cache(maxsize=1)
def _c_fflush():
    """The C library's ``fflush``, or ``None`` where there is no C library to reach (then
    nothing is buffered there); looked up once (a ``dlopen`` per plugin load costs)."""
    try:
        import ctypes

        return ctypes.CDLL(None).fflush
    except (OSError, AttributeError, TypeError):
        return None


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (a plugin's ``printf`` sits there until then)."""
    fflush = _c_fflush()
    if fflush is None:
        return
    try:
        fflush(None)
    except (OSError, AttributeError, TypeError):
        pass


@contextlib.contextmanager
def _stdout_descriptor_to_stderr():
    """File descriptor 1 points at standard error within the block."""
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no standard output to protect
        yield
        return
    try:
        os.dup2(2, 1)
    except OSError:
        os.close(saved)
        yield
        return
    try:
        yield
    finally:
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(saved)


def plugin_failure(owner: str, method: str, exc: BaseException, *, robot: bool = False,
                   kind: bool = False) -> ModelContractError:
    """The error that charges ``exc``, raised by plugin code in ``owner.method``, to the
    plugin: a :class:`~kinmodels.errors.RobotContractError` if ``robot``, a
    :class:`~kinmodels.errors.ModelContractError` naming the reading kind if ``kind``, else
    one naming the model."""
    if isinstance(exc, PluginExit):
        message = f"called os._exit({exc.code!r}): a plugin cannot end the process"
    elif isinstance(exc, SystemExit):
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
                kind: bool = False, fd_level: bool = False, **kwargs):
    """``function(*args, **kwargs)``, plugin code of the model (or, with ``robot``, the
    robot; with ``kind``, the reading kind) ``owner``, under the rules of the module
    docstring. ``fd_level`` also points file descriptor 1 at standard error meanwhile (two
    system calls and a flush: for a plugin's import and registration, not per method call)."""
    redirect = (contextlib.redirect_stdout(sys.stderr) if sys.stdout is not sys.stderr
                else contextlib.nullcontext())
    descriptor = _stdout_descriptor_to_stderr() if fd_level else contextlib.nullcontext()
    with descriptor, redirect, _no_process_exit():
        try:
            return function(*args, **kwargs)
        except ModelContractError as exc:
            if type(exc) is ModelContractError and exc.model is None and exc.method is None \
                    and not (robot or kind):
                # raised by a check that does not know whose output it read (the facade's
                # conversions, the core's helpers): the model and method become its fields
                raise ModelContractError(str(exc), model=owner, method=method) from exc
            raise
        except KinmodelsError:
            raise
        # GeneratorExit too: it is thrown into a generator being closed, at its yield, and
        # so never reaches here through a frame of kinmodels; raised by a plugin, it is a fault
        except (Exception, SystemExit, GeneratorExit) as exc:  # noqa: BLE001 - the plugin's
            raise plugin_failure(owner, method, exc, robot=robot, kind=kind) from exc
