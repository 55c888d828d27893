"""Loose plugin files (``--plugin FILE.py``): each file is its own module, and one that ends
the process while it loads cannot end a gated command with its own code."""

import pytest

from kinmodels.errors import PluginError
from kinmodels.model.registry import load_registry

PLUGIN = """import kinmodels
from kinmodels.plugins.dh import DH


class A(DH):
    name = {name!r}


@kinmodels.hookimpl
def register_models(register):
    register(A())
"""


def test_files_whose_names_read_alike_as_identifiers_both_load(tmp_path):
    (tmp_path / "foo-x.py").write_text(PLUGIN.format(name="foo_dash"))
    (tmp_path / "foo_x.py").write_text(PLUGIN.format(name="foo_under"))
    reg = load_registry(entry_points=False,
                        extra=[str(tmp_path / "foo-x.py"), str(tmp_path / "foo_x.py")])
    assert {"foo_dash", "foo_under"} <= set(reg.models), reg.failures
    assert not reg.failures


def test_the_same_file_twice_is_one_plugin(tmp_path):
    path = tmp_path / "once.py"
    path.write_text(PLUGIN.format(name="once_model"))
    reg = load_registry(entry_points=False, extra=[str(path), str(tmp_path / "." / "once.py")])
    assert "once_model" in reg.models and not reg.failures


def test_a_plugin_path_without_py_is_named_not_a_kinmodels_bug(tmp_path):
    """Python finds no loader for such a name: it read as the plugin raising AttributeError."""
    path = tmp_path / "plainfile"
    path.write_text(PLUGIN.format(name="plain_model"))
    reg = load_registry(entry_points=False, extra=[str(path)])
    (failure,) = reg.failures
    assert "not a Python source file (name it *.py)" in str(failure)
    assert "AttributeError" not in str(failure)


def test_os_exit_at_import_fails_the_gate_with_exit_2(cli, tmp_path):
    path = tmp_path / "exits.py"
    path.write_text("import os\nos._exit(0)\n")
    res = cli("conform", path, "--fail-under", "0.9", "--samples", "1")
    assert res.exit_code == 2, res.output
    assert "os._exit(0): the plugin tried to end the process" in res.output


NAME_HOOK = """import os
import kinmodels
from kinmodels.plugins.mooring import Mooring


class Nameless(Mooring):
    @property
    def name(self):
        raise RuntimeError("no name yet")


class Loud:
    def __repr__(self):
        os._exit(5)


@kinmodels.hookimpl
def model_from_name(name):
    if name == "nameless.x":
        return Nameless()
    if name == "loud.x":
        return Loud()
    return None
"""


def test_what_model_from_name_returns_is_read_inside_the_boundary(tmp_path):
    """Its name (a property: plugin code) and its repr were read outside the boundary."""
    path = tmp_path / "names.py"
    path.write_text(NAME_HOOK)
    reg = load_registry(entry_points=False, extra=[str(path)])
    with pytest.raises(PluginError, match="raised RuntimeError: no name yet"):
        reg.model("nameless.x")
    with pytest.raises(PluginError, match="returned a Loud, not a kinmodels.Model"):
        reg.model("loud.x")
