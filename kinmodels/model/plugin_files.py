"""Loose plugin files (``kinmodels --plugin my_model.py``): which targets name one, and
their import, each file its own module."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from kinmodels.errors import InputFileError, PluginError

__all__ = ["is_file_target", "import_plugin_file"]


def is_file_target(target: str) -> bool:
    """Whether a plugin target names a ``.py`` file (it ends in ``.py`` or contains a path
    separator) rather than a module."""
    seps = {os.sep, "/"} | ({os.altsep} if os.altsep else set())
    return target.endswith(".py") or any(sep in target for sep in seps)


def _check_plugin_file(path: Path) -> None:
    """A :class:`PluginError` unless ``path`` is a regular file of a small input's size: Python's
    import would block on a FIFO and read ``/dev/zero`` without end."""
    from kinmodels.io.input_files import check_input_file

    try:
        check_input_file(path, "plugin file")
    except InputFileError as exc:
        raise PluginError(f"{exc.reason}: {path}") from None


def import_plugin_file(path: Path):
    """Import the loose ``.py`` file ``path`` under a private module name, once per file
    (:class:`PluginError` for a path that is no plugin file); what its code raises at import
    propagates, for the registry to charge to the plugin."""
    _check_plugin_file(path)
    # one module per file, told apart by the whole path (foo-x.py and foo_x.py both read as
    # foo_x once made an identifier; the digest keeps them two)
    import hashlib
    import importlib.util

    resolved = str(path.resolve())
    digest = hashlib.sha256(resolved.encode("utf-8", "surrogatepass")).hexdigest()[:16]
    stem = re.sub(r"\W", "_", path.stem)
    mod_name = f"kinmodels_user_{stem}_{digest}"
    if mod_name in sys.modules:
        return sys.modules[mod_name]
    spec = importlib.util.spec_from_file_location(mod_name, path)
    if spec is None:  # no loader for the name: Python imports .py files only from a path
        raise PluginError(f"plugin file {path}: not a Python source file (name it *.py)")
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[mod_name]
        raise
    return module
