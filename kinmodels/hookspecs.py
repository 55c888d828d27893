"""Hook specifications of the ``kinmodels`` pluggy project.

A plugin is a module (or object) with functions marked ``@kinmodels.hookimpl``. It is found
through the entry-point group ``kinmodels`` (the built-in conventions register exactly so) or
named on the command line as a module or ``.py`` file::

    # my_model.py
    import kinmodels

    class MyModel(kinmodels.SerialLinkModel):
        name = "my_model"
        ...

    @kinmodels.hookimpl
    def register_models(register):
        register(MyModel())

**Loading a plugin runs its code**, with the rights of the user: importing it, then its hooks.
Load only plugins you trust. What the registry guards against is a plugin that is *broken*:
one that raises anything while importing or registering (``SystemExit`` included) is
recorded as a failed plugin, its partial registrations are withdrawn and the other plugins load
on; what it prints while loading goes to standard error, so it cannot corrupt a command's
output. A ``KeyboardInterrupt`` is the user's Ctrl-C, whoever raised it: it ends the loading
and the command (exit 130), as in pluggy and pytest. Every call into a plugin's code runs
through the one boundary of :mod:`kinmodels.boundary`.

Hooks are called through pluggy, by keyword: an implementation may declare only the arguments
it uses (``def register_models(): ...`` is valid), in any order, under the names below. The
registry calls the registration hooks of each plugin on their own, so a failure is charged to
the plugin that raised it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import pluggy

if TYPE_CHECKING:  # pragma: no cover
    from kinmodels.model import Model
    from kinmodels.model.kinds import ReadingKind
    from kinmodels.robots import Robot

PROJECT = "kinmodels"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def register_models(register: "Callable[[Model], None]") -> None:
    """Register the plugin's models. Called once per plugin, when the plugin is loaded.

    :param register: a function taking one model; call it once per model the plugin provides.
        Its argument is a :class:`kinmodels.Model` instance, or a ``Model`` subclass with a
        no-argument constructor (which is instantiated). Each model needs a ``name`` that is a
        lower-case identifier (letters, digits, ``_ . + -``) unique among all plugins, and a
        non-empty ``summary`` and ``reference``. The implementation may call ``register`` any
        number of times (zero included) and must not keep it for later: calls after the hook
        returns are not collected.

    :return: nothing (a returned value is ignored).

    If the implementation raises (any exception, ``SystemExit`` included), or one of its models
    is invalid or its name already taken, the plugin is recorded as failed at
    ``register_models`` and every model and robot it registered is withdrawn; the other
    plugins are unaffected.
    """


@hookspec
def register_robots(register: "Callable[[Robot], None]") -> None:
    """Register robots for the catalogue. Called once per plugin, when the plugin is loaded.

    :param register: a function taking one :class:`kinmodels.robots.Robot` (a name, a one-line
        summary, its source and a loader returning its :class:`kinmodels.Chain`, called lazily,
        when the robot is first used). Call it once per robot; the name must be a lower-case
        identifier unique among all plugins. As for :func:`register_models`, calls after the
        hook returns are not collected.

    :return: nothing (a returned value is ignored).

    Failures are handled as for :func:`register_models` (stage ``register_robots``).
    """


@hookspec
def register_reading_kinds(register: "Callable[[ReadingKind], None]") -> None:
    """Register kinds of calibration readings besides the built-in ones (a measured point or
    pose, plane contacts): a distance between two readings, a camera's image coordinates.
    Called once per plugin, when the plugin is loaded.

    :param register: a function taking one :class:`kinmodels.model.kinds.ReadingKind`
        instance. Its ``name`` (a lower-case identifier, unique among all kinds, the built-in
        ``point``, ``pose`` and ``plane`` included) is the ``kind`` of the readings it
        handles; its ``columns`` (``{name: "length" | "angle" | "number" | "label"}``) are
        the measurement-file columns that make a file one of its readings, each unique among
        all kinds. As for :func:`register_models`, calls after the hook returns are not
        collected.

    :return: nothing (a returned value is ignored).

    Failures are handled as for :func:`register_models` (stage ``register_reading_kinds``).
    """


@hookspec
def register_derived_models(register: "Callable[[Model], None]",
                            lookup: "Callable[[str], Model]") -> None:
    """Register models built on other plugins' models (``mdh+poly2`` on ``mdh``). Called once
    per plugin, after every plugin found at start-up has run :func:`register_models` (for a
    plugin loaded later, right after its own registration), so that ``lookup`` sees them all.

    :param register: as for :func:`register_models`.
    :param lookup: ``lookup(name)`` returns a registered model and raises
        :class:`~kinmodels.errors.UnknownModelError` if there is none; the implementation
        uses it instead of importing another plugin.

    :return: nothing (a returned value is ignored).

    Failures are handled as for :func:`register_models` (stage ``register_derived_models``).
    """


@hookspec(firstresult=True)
def model_from_name(name: str, lookup: "Callable[[str], Model]") -> "Model | None":
    """Build a model from a name that no plugin registered, such as ``"mdh+poly:2"``.

    Called by :meth:`kinmodels.model.registry.Registry.model` when ``name`` is not registered, each
    plugin in turn (pluggy's order: the last loaded first) until one returns a model. The model
    is then cached under ``name`` and charged to the plugin that built it.

    :param name: the requested model name, exactly as the user gave it. The implementation
        decides from it alone whether the name is of its grammar.
    :param lookup: ``lookup(other_name)`` returns the model ``other_name`` (registered, or built
        by this hook) and raises :class:`~kinmodels.errors.UnknownModelError`, with close
        matches, if there is none. Use it for the parts of a compound name (the base ``mdh`` of
        ``mdh+poly:2``); asking it for ``name`` itself raises ``UnknownModelError``.

    :return: a :class:`kinmodels.Model` whose ``name`` is ``name``, or ``None`` if ``name`` is
        not of this plugin's grammar (then the next plugin is asked; if none answers, the user
        gets ``UnknownModelError``). ``firstresult``: the first model returned ends the call.

    A name that *is* of the plugin's grammar but malformed or out of range should raise a
    :class:`~kinmodels.errors.KinmodelsError` subclass saying what is wrong (it reaches the
    user as is). Any other exception is reported as a :class:`~kinmodels.errors.PluginError`
    naming the plugin.
    """
