"""Plugin discovery and the registry of models and robots.

Plugins come from the entry-point group ``kinmodels`` (the built-in conventions use it too) and
from modules or ``.py`` files named by the user. Each plugin is loaded, registered and asked for
its models on its own, through the one plugin boundary (:mod:`kinmodels.boundary`): a plugin
that fails to import, has a misspelled hook, raises while registering (any exception,
``SystemExit`` included), or registers an invalid or clashing model is recorded as a
:class:`PluginFailure` with its name and distribution, its partial registrations are
withdrawn, and the others load on. What plugins print while they load goes to standard error.
A ``KeyboardInterrupt`` is the user's and ends the loading, as everywhere. Every registered
model is kept behind its checked facade (:class:`~kinmodels.model.checked.CheckedModel`). Set
``KINMODELS_STRICT_PLUGINS=1`` to make any failure raise :class:`PluginError`.

Loading a plugin runs its code: this isolates broken plugins, not hostile ones.
"""

from __future__ import annotations

import functools
import importlib
import os
import re
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import pluggy

from kinmodels import hookspecs
from kinmodels.boundary import PluginExit, call_plugin
from kinmodels.errors import (
    MAX_SHOWN_NAME,
    KinmodelsError,
    ModelContractError,
    PluginError,
    UnknownModelError,
    UnknownRobotError,
    quoted,
)
from kinmodels.model.checked import CheckedModel, checked_model
from kinmodels.model.contract import Model
from kinmodels.model.plugin_files import import_plugin_file, is_file_target
from kinmodels.io.entry_points import entry_points as installed_entry_points

ENTRY_POINT_GROUP = "kinmodels"
STRICT_ENV = "KINMODELS_STRICT_PLUGINS"
_NAME = re.compile(r"^[a-z][a-z0-9_.+-]*$")


#: Why a plugin that implements no hook fails: most often its functions lack the decorator, or
#: ``--plugin`` names the wrong module, and either way nothing would be registered, silently.
NO_HOOKS = ("implements no kinmodels hook (register_models, register_robots, "
            "register_reading_kinds, register_derived_models or model_from_name, each "
            "decorated with @kinmodels.hookimpl)")

#: Longest failure message a listing shows; the traceback (``PluginFailure.detail``) keeps all.
MAX_FAILURE_MESSAGE = 300


@dataclass
class PluginInfo:
    """A loaded plugin: its name, where it came from and what it registered."""

    name: str
    distribution: str | None
    version: str | None
    source: str  # "entry point", "module" or "file"
    target: str  # entry-point value, module name or file path
    models: list[str] = field(default_factory=list)
    robots: list[str] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)


@dataclass
class PluginFailure:
    """A plugin that could not be used, and why."""

    name: str
    distribution: str | None
    version: str | None
    source: str
    target: str
    stage: str  # "import", "validate", "register_models", "register_robots"
    error: str
    detail: str = ""

    def __str__(self) -> str:
        dist = (f" from {self.distribution} {self.version or ''}".rstrip() if self.distribution
                else "")
        target = self.target if len(self.target) <= MAX_SHOWN_NAME else quoted(self.target)
        return (f"plugin {quoted(self.name)}{dist} ({self.source} {target}) failed at "
                f"{self.stage}: {self.error}")


class Registry:
    """Models and robots registered by plugins. Build one with :func:`load_registry`."""

    def __init__(self, strict: bool | None = None):
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        self.strict = _strict_from_env() if strict is None else strict
        self.plugins: dict[str, PluginInfo] = {}
        self.failures: list[PluginFailure] = []
        self.models: dict[str, CheckedModel] = {}
        self.robots: dict[str, object] = {}
        #: Third-party reading kinds (:mod:`kinmodels.model.kinds`) by name.
        self.reading_kinds: dict[str, object] = {}
        self.model_plugin: dict[str, str] = {}
        self.robot_plugin: dict[str, str] = {}
        self.kind_plugin: dict[str, str] = {}
        self._building: set[str] = set()  # names model_from_name is building (no recursion)
        # plugins whose register_derived_models has run; None until start-up loading is over
        self._derived: set[str] | None = None

    # ------------------------------------------------------------------ lookup
    def model(self, name: str) -> CheckedModel:
        """The model ``name``: a registered one, else the first model the plugins'
        :func:`~kinmodels.hookspecs.model_from_name` hook builds from the name (such as
        ``mdh+poly:2``), cached here; :class:`UnknownModelError` if there is none.

        A plugin's :class:`KinmodelsError` (a malformed name of its grammar) reaches the caller
        as is; any other exception it raises becomes a :class:`PluginError` naming it."""
        try:
            return self.models[name]
        except (KeyError, TypeError):
            pass
        if not isinstance(name, str) or name in self._building:
            raise UnknownModelError(str(name), list(self.models))
        self._building.add(name)
        try:
            built = self._model_from_name(name)
        finally:
            self._building.discard(name)
        if built is None:
            raise UnknownModelError(name, list(self.models))
        plugin_name, model = built
        self.models[name] = model
        self.model_plugin[name] = plugin_name
        return model

    def _model_from_name(self, name: str) -> tuple[str, CheckedModel] | None:
        hook = self.pm.hook.model_from_name
        # pluggy's call order (tryfirst/trylast, then the last registered first); each plugin
        # asked on its own, so the model and any failure are charged to the plugin that
        # answered
        for impl in reversed(hook.get_hookimpls()):
            plugin_name = self.pm.get_name(impl.plugin) or repr(impl.plugin)
            caller = self._plugin_hook(impl.plugin, "model_from_name")

            def answer(caller=caller):
                # the model's name is plugin code too (a property may raise or print)
                model = caller(name=name, lookup=self.convention)
                is_model = isinstance(model, (Model, CheckedModel))
                return model, (model.name if is_model else None), is_model

            try:
                model, model_name, is_model = call_plugin(plugin_name, "model_from_name", answer)
            except ModelContractError as exc:
                raised = getattr(exc, "raised", exc)
                raise PluginError(f"plugin {plugin_name!r}: model_from_name({name!r}) raised "
                                  f"{type(raised).__name__}: {raised}") from exc
            if model is None:
                continue
            if not is_model or model_name != name:
                got = (f"a model named {model_name!r}" if is_model
                       else f"a {type(model).__name__}")
                raise PluginError(f"plugin {plugin_name!r}: model_from_name({name!r}) returned "
                                  f"{got}, not a kinmodels.Model named {name!r} or None")
            return plugin_name, checked_model(model)
        return None

    def robot(self, name: str):
        """The registered robot ``name``; :class:`UnknownRobotError` otherwise."""
        try:
            return self.robots[name]
        except KeyError:
            raise UnknownRobotError(name, list(self.robots)) from None

    def kind_columns(self) -> dict[str, tuple[str, str]]:
        """The measurement-file columns of the registered reading kinds: ``{column: (type,
        kind name)}`` (for :func:`kinmodels.io.measurements.load_measurements`)."""
        return {col: (typ, name) for name, kind in self.reading_kinds.items()
                for col, typ in kind.columns.items()}

    # ------------------------------------------------------------------ loading
    def load_entry_points(self, group: str = ENTRY_POINT_GROUP) -> None:
        """Load every entry point of ``group``, one at a time."""
        named: dict[int, tuple] = {id(None): (None, None, None)}  # each metadata parsed once
        for ep in sorted(installed_entry_points(group), key=lambda e: e.name):
            if id(dist := getattr(ep, "dist", None)) not in named:
                named[id(dist)] = (dist, dist.name, dist.version)
            info = PluginInfo(ep.name, *named[id(dist)][1:], "entry point", ep.value)
            obj, error = self._run(info, "import", ep.load)
            if error is not None:
                self._fail(info, "import", error)
                continue
            self.add_plugin(obj, info)

    def load_target(self, target: str) -> PluginInfo | None:
        """Load a plugin named by the user: a ``.py`` file or an importable module name.

        ``target`` is a file if it ends in ``.py`` or contains a path separator, else a module
        name: a file in the working folder named like a module (or a model) does not shadow
        it."""
        if is_file_target(target):
            path = Path(target)
            info = PluginInfo(path.stem, None, None, "file", str(path))
            load = functools.partial(import_plugin_file, path)
        else:
            info = PluginInfo(target, None, None, "module", target)
            load = functools.partial(importlib.import_module, target)
        obj, error = self._run(info, "import", load)
        if error is not None:
            self._fail(info, "import", error)
            return None
        if self.pm.is_registered(obj):
            return next((p for p in self.plugins.values() if p.target == info.target), None)
        info = self.add_plugin(obj, info)
        if self._derived is not None:  # start-up is over: this plugin's derived models now
            self.finish_loading()
        return info if info is None or info.name in self.plugins else None

    def finish_loading(self) -> None:
        """Run :func:`~kinmodels.hookspecs.register_derived_models` of every loaded plugin
        that has not run it yet, in loading order; a plugin failing there is withdrawn
        whole, as at any other stage."""
        self._derived = set() if self._derived is None else self._derived
        for name, info in list(self.plugins.items()):
            if name in self._derived:
                continue
            self._derived.add(name)
            obj = self.pm.get_plugin(name)
            error = self._collect(obj, info, "register_derived_models", "model")
            if error is not None:
                self.pm.unregister(obj)
                self._withdraw(info)
                del self.plugins[name]
                self._fail(info, "register_derived_models", error)

    def add_plugin(self, obj, info: PluginInfo) -> PluginInfo | None:
        """Register one plugin object and collect its models and robots."""
        if info.name in self.plugins:
            info.name = f"{info.name}@{info.target}"
        try:
            self.pm.register(obj, name=info.name)
            self.pm.check_pending()
            if not self.pm.get_hookcallers(obj):
                raise PluginError(NO_HOOKS)
        except Exception as exc:  # noqa: BLE001 - includes pluggy.PluginValidationError
            if self.pm.is_registered(obj):
                self.pm.unregister(obj)
            self._fail(info, "validate", exc)
            return None
        for hook_name, kind in (("register_models", "model"), ("register_robots", "robot"),
                                ("register_reading_kinds", "kind")):
            error = self._collect(obj, info, hook_name, kind)
            if error is not None:
                self.pm.unregister(obj)
                self._withdraw(info)
                self._fail(info, hook_name, error)
                return None
        self.plugins[info.name] = info
        return info

    # ------------------------------------------------------------------ internals
    def _plugin_hook(self, plugin, hook_name: str):
        """The hook ``hook_name`` restricted to the implementations of ``plugin``."""
        others = [p for p in self.pm.get_plugins() if p is not plugin]
        return self.pm.subset_hook_caller(hook_name, remove_plugins=others)

    def _run(self, info: PluginInfo, stage: str, function, *args, **kwargs):
        """``(result, None)`` of plugin code run through the boundary, or ``(None, error)``:
        what the plugin raised, or the :class:`KinmodelsError` kinmodels raised about it."""
        try:
            return call_plugin(info.name, stage, function, *args, fd_level=True,
                               **kwargs), None
        except KinmodelsError as exc:
            return None, getattr(exc, "raised", exc)

    def _collect(self, obj, info: PluginInfo, hook_name: str, kind: str) -> BaseException | None:
        """Call one plugin's ``hook_name`` and accept what it registers; the exception that
        stopped it, if any (its accepted items stay in ``info``, for withdrawal)."""
        staged: list = []
        kwargs = ({"lookup": self._registered_convention}
                  if hook_name == "register_derived_models" else {})
        hook = self._plugin_hook(obj, hook_name)
        _, error = self._run(info, hook_name, hook, register=staged.append, **kwargs)
        if error is not None:
            return error
        for item in staged:
            _, error = self._run(info, hook_name, self._accept, item, info, kind)
            if error is not None:
                return error
        return None

    def _registered_convention(self, name: str) -> Model:
        """A registered model's convention (the plugin's object, for a derived model to
        build on); :class:`UnknownModelError` if there is none."""
        try:
            return self.models[name].convention
        except (KeyError, TypeError):
            raise UnknownModelError(str(name), list(self.models)) from None

    def convention(self, name: str) -> Model:
        """The plugin's own object of the model ``name`` (:meth:`model`'s convention), for
        code that builds a model on another (the ``lookup`` of ``model_from_name``)."""
        return self.model(name).convention

    def _accept(self, item, info: PluginInfo, kind: str) -> None:
        table, owner, names = {
            "model": (self.models, self.model_plugin, info.models),
            "robot": (self.robots, self.robot_plugin, info.robots),
            "kind": (self.reading_kinds, self.kind_plugin, info.kinds)}[kind]
        if kind == "kind":
            from kinmodels.model.kinds import check_reading_kind

            check_reading_kind(item, self.kind_columns())
        if kind == "model":
            item = checked_model(item)
        name = getattr(item, "name", None)
        if not isinstance(name, str) or not _NAME.match(name):
            raise PluginError(f"{kind} name {name!r} is not a lower-case identifier "
                              "(letters, digits, '_', '.', '+', '-')")
        if name in table:
            raise PluginError(f"{kind} name {name!r} is already registered by plugin "
                              f"{owner[name]!r}")
        table[name] = item
        owner[name] = info.name
        names.append(name)

    def _withdraw(self, info: PluginInfo) -> None:
        for names, table, owner in ((info.models, self.models, self.model_plugin),
                                    (info.robots, self.robots, self.robot_plugin),
                                    (info.kinds, self.reading_kinds, self.kind_plugin)):
            for name in names:
                table.pop(name, None)
                owner.pop(name, None)
            names.clear()

    def _fail(self, info: PluginInfo, stage: str, exc: BaseException) -> None:
        if isinstance(exc, SystemExit):
            call = "os._exit" if isinstance(exc, PluginExit) else "SystemExit"
            error = f"{call}({exc.code!r}): the plugin tried to end the process"
        else:
            error = f"{type(exc).__name__}: {exc}"
        if len(error) > MAX_FAILURE_MESSAGE:  # the whole text stays in ``detail``
            error = error[:MAX_FAILURE_MESSAGE] + f"... ({len(error)} characters)"
        failure = PluginFailure(info.name, info.distribution, info.version, info.source,
                                info.target, stage, error,
                                "".join(traceback.format_exception(exc)))
        self.failures.append(failure)
        if self.strict:
            raise PluginError(str(failure)) from exc


def _strict_from_env() -> bool:
    return os.environ.get(STRICT_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def load_registry(*, entry_points: bool = True, extra: tuple[str, ...] | list[str] = (),
                  strict: bool | None = None) -> Registry:
    """A fresh registry: entry-point plugins (unless ``entry_points=False``), then each of
    ``extra`` (module names or ``.py`` paths)."""
    reg = Registry(strict=strict)
    if entry_points:
        reg.load_entry_points()
    for target in extra:
        reg.load_target(target)
    reg.finish_loading()
    return reg
