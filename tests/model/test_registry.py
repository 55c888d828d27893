"""Discovery: built-ins through entry points, third-party plugins, and faulty plugins that are
reported without breaking the others."""

import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from kinmodels.cli.main import main
from kinmodels.errors import PluginError, UnknownModelError, UnknownRobotError
from kinmodels.model import Model
from kinmodels.model import registry as registry_module
from kinmodels.model.registry import load_registry

BUILTIN_MODELS = {"dh", "mdh", "hayati", "hsu_everett", "dh5", "stone", "mooring", "poe", "cpc",
                  "sheth_uicker"}


def test_builtins_register_through_entry_points(registry):
    assert BUILTIN_MODELS <= set(registry.models)
    assert not registry.failures, [str(f) for f in registry.failures]
    for name in BUILTIN_MODELS:
        info = registry.plugins[registry.model_plugin[name]]
        assert info.source == "entry point" and info.distribution == "kinmodels"
        assert info.target.startswith("kinmodels.plugins.")
    assert {"ur5", "puma560"} <= set(registry.robots)


def test_unknown_names_suggest_close_matches(registry):
    with pytest.raises(UnknownModelError, match="did you mean 'mdh'"):
        registry.model("mdhh")
    with pytest.raises(UnknownRobotError, match="ur5"):
        registry.robot("ur55")


@pytest.mark.parametrize("fixture,stage,text", [
    ("broken_import.py", "import", "kinmodels_no_such_dependency"),
    ("misspelled_hook.py", "validate", "register_model"),
    ("raises_in_register.py", "register_models", "registry exploded"),
    ("clashing_name.py", "register_models", "already registered"),
    ("not_a_model.py", "register_models", "not a kinmodels.Model"),
    ("exits_at_import.py", "import", "SystemExit(0)"),
    ("exits_in_register.py", "register_models", "SystemExit(0)"),
])
def test_faulty_plugin_is_reported_and_others_load(fixture, stage, text, fixtures_dir):
    reg = load_registry(extra=[str(fixtures_dir / fixture)], strict=False)
    assert BUILTIN_MODELS <= set(reg.models)
    (failure,) = reg.failures
    assert failure.stage == stage and text in failure.error
    assert failure.name == fixture[:-3] and failure.source == "file"
    assert "partial_model" not in reg.models  # partial registrations are withdrawn
    assert type(reg.models["dh"].convention).__module__ == "kinmodels.plugins.dh"


def test_an_interrupt_while_loading_is_the_user_s_and_ends_the_loading(fixtures_dir):
    """As in pluggy and pytest: a KeyboardInterrupt is never recorded as a plugin's failure
    (kinmodels cannot tell the user's Ctrl-C from a plugin raising one)."""
    with pytest.raises(KeyboardInterrupt):
        load_registry(extra=[str(fixtures_dir / "interrupts_at_import.py")], strict=False)


def test_derived_models_find_their_base_through_lookup(fixtures_dir):
    """A plugin loaded after start-up still sees every registered model through lookup; the
    built-in corrected models are registered the same way, without importing dh or mdh."""
    reg = load_registry(extra=[str(fixtures_dir / "derived_models.py")], strict=False)
    assert not reg.failures, [str(f) for f in reg.failures]
    assert reg.model_plugin["mdh_again"] == "derived_models"
    assert reg.models["mdh_again"].parameter_count("RR") == reg.models["mdh"].parameter_count("RR")
    assert reg.model_plugin["mdh+poly2"] == "higher_pair"
    assert reg.models["mdh+poly2"].base.convention is reg.models["mdh"].convention


def test_failing_derived_hook_withdraws_the_whole_plugin(fixtures_dir):
    reg = load_registry(extra=[str(fixtures_dir / "derived_raises.py")], strict=False)
    (failure,) = reg.failures
    assert failure.stage == "register_derived_models" and "no_such_base" in failure.error
    assert "partial_model" not in reg.models and "derived_raises" not in reg.plugins
    assert "dh" in reg.models


def test_strict_mode_raises_with_plugin_name(monkeypatch, fixtures_dir):
    monkeypatch.setenv("KINMODELS_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="broken_import"):
        load_registry(extra=[str(fixtures_dir / "broken_import.py")])


def test_loose_file_and_module_plugins(monkeypatch, fixtures_dir, forget_modules):
    reg = load_registry(extra=[str(fixtures_dir / "demo_third_party.py")], strict=False)
    assert "demo_zero_reference" in reg.models and "demo_planar_2r" in reg.robots
    assert reg.plugins["demo_third_party"].source == "file"
    monkeypatch.syspath_prepend(str(fixtures_dir))
    forget_modules("demo_third_party")
    reg2 = load_registry(extra=["demo_third_party"], strict=False)
    assert reg2.plugins["demo_third_party"].source == "module"
    assert reg2.robot("demo_planar_2r").chain().structure == "RR"


def test_missing_file_plugin_is_a_failure(tmp_path):
    reg = load_registry(extra=[str(tmp_path / "nope.py")], strict=False)
    assert reg.failures[0].stage == "import" and "nope.py" in reg.failures[0].error


def test_each_registry_is_fresh():
    a = load_registry(strict=False)
    b = load_registry(strict=False)
    assert a.pm is not b.pm and a.models["dh"] is not b.models["dh"]


@pytest.fixture
def forget_modules():
    """Remove the named modules from ``sys.modules`` after the test (plugins imported by name
    must not leak into other tests)."""
    names: list[str] = []
    yield names.append
    for name in names:
        sys.modules.pop(name, None)


def test_installed_third_party_distribution_is_discovered(tmp_path, monkeypatch, fixtures_dir,
                                                         install_distribution, forget_modules):
    site = tmp_path / "site"
    site.mkdir()
    install_distribution(site, "kinmodels-demo", "1.2.3", "demo_third_party",
                         (fixtures_dir / "demo_third_party.py").read_text(), "demo")
    install_distribution(site, "kinmodels-broken", "0.0.1", "broken_import",
                         (fixtures_dir / "broken_import.py").read_text(), "broken")
    forget_modules("demo_third_party")
    forget_modules("broken_import")
    monkeypatch.syspath_prepend(str(site))
    runner = CliRunner()
    out = runner.invoke(main, ["plugins"], env={"COLUMNS": "250"}, catch_exceptions=False)
    assert out.exit_code == 0, out.output
    assert "demo" in out.stdout and "kinmodels-demo" in out.stdout and "1.2.3" in out.stdout
    assert "demo_zero_reference" in out.stdout
    assert "broken" in out.stdout and "failed at import" in out.stdout
    assert "kinmodels-broken" in out.stdout
    # the other commands still work with the broken plugin installed, and say it failed
    models = runner.invoke(main, ["models"], env={"COLUMNS": "250"}, catch_exceptions=False)
    assert models.exit_code == 0 and "demo_zero_reference" in models.stdout
    assert "warning: plugin 'broken'" in models.stderr and "kinmodels-broken" in models.stderr
    strict = runner.invoke(main, ["plugins", "--strict"], catch_exceptions=False)
    assert strict.exit_code == 2 and "broken" in strict.stderr


def test_plugin_output_while_loading_goes_to_stderr(fixtures_dir, tmp_path, capsys):
    plugin = tmp_path / "prints_at_import.py"  # a path of its own: imported afresh, so it prints
    plugin.write_text((fixtures_dir / "prints_at_import.py").read_text())
    reg = load_registry(extra=[str(plugin)], strict=False)
    assert not reg.failures and "printing_demo" in reg.models
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "hello from prints_at_import" in captured.err
    assert "prints_at_import: registering" in captured.err


def test_strict_mode_raises_for_a_plugin_that_exits(monkeypatch, fixtures_dir):
    monkeypatch.setenv("KINMODELS_STRICT_PLUGINS", "1")
    with pytest.raises(PluginError, match="exits_in_register.*SystemExit"):
        load_registry(extra=[str(fixtures_dir / "exits_in_register.py")])


def test_hooks_declaring_fewer_arguments_are_called_through_pluggy(fixtures_dir):
    reg = load_registry(extra=[str(fixtures_dir / "name_hooks.py")], strict=False)
    assert not reg.failures, [str(f) for f in reg.failures]  # register_robots() takes none
    model = reg.model("echo.anything")  # model_from_name(name) takes no lookup
    assert isinstance(model.convention, Model) and model.name == "echo.anything"
    assert reg.model_plugin["echo.anything"] == "name_hooks"
    assert reg.model("echo.anything") is model  # cached
    with pytest.raises(PluginError, match=r"'name_hooks'.*RuntimeError: grammar table missing"):
        reg.model("boom.name")
    with pytest.raises(UnknownModelError, match="unknown model 'echo_not'"):
        reg.model("echo_not")


def test_compound_names_come_from_the_higher_pair_plugins_hook(registry):
    model = registry.model("mdh+poly:2")
    assert model.name == "mdh+poly:2" and registry.model_plugin["mdh+poly:2"] == "higher_pair"
    with pytest.raises(UnknownModelError, match="'mdhh'"):
        registry.model("mdhh+poly:2")


def test_the_registry_knows_no_plugin():
    source = Path(registry_module.__file__).read_text()
    assert "import" not in " ".join(line for line in source.splitlines() if "plugins" in line)
    assert "higher_pair" not in source and "corrected_model" not in source


def test_a_file_named_like_a_module_does_not_shadow_it(tmp_path, monkeypatch, fixtures_dir,
                                                      forget_modules):
    (tmp_path / "demo_third_party").write_text("this is not python\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(fixtures_dir))
    forget_modules("demo_third_party")
    reg = load_registry(extra=["demo_third_party"], strict=False)
    assert not reg.failures, [str(f) for f in reg.failures]
    assert reg.plugins["demo_third_party"].source == "module"
    assert registry_module.is_file_target("sub/plugin") and registry_module.is_file_target("a.py")
    assert not registry_module.is_file_target("dh")


def test_a_name_hook_asking_for_its_own_name_gets_unknown_model(fixtures_dir):
    reg = load_registry(extra=[str(fixtures_dir / "recursive_name_hook.py")], strict=False)
    with pytest.raises(UnknownModelError, match="unknown model 'loop.x'"):
        reg.model("loop.x")
    assert reg.model("mdh").name == "mdh"  # the registry is still usable


@pytest.mark.parametrize("text", [
    "import numpy\n",  # a module that is no plugin at all
    "def register_models(register):\n    raise AssertionError('never called')\n",  # no decorator
])
def test_a_named_plugin_implementing_no_hook_is_a_failure(tmp_path, text):
    path = tmp_path / "no_hooks.py"
    path.write_text(text)
    reg = load_registry(strict=False, extra=[str(path)])
    (failure,) = [f for f in reg.failures if f.name == "no_hooks"]
    assert failure.stage == "validate" and "implements no kinmodels hook" in str(failure)
    assert "no_hooks" not in reg.plugins


def test_a_huge_plugin_name_gives_a_short_failure():
    reg = load_registry(strict=False, extra=["q" * 10**5])
    (failure,) = [f for f in reg.failures if f.source == "module"]
    assert len(str(failure)) < 1000 and "(100000 characters)" in str(failure)
    assert "q" * 10**5 in failure.detail


@pytest.mark.parametrize("column", ["tau1", "qw", "roll", "weight", "Range", "q7"])
def test_a_reading_kind_cannot_take_a_column_that_is_read_already(tmp_path, column):
    plugin = tmp_path / "clash_kind.py"
    plugin.write_text(
        "import kinmodels\nfrom kinmodels.model.kinds import ReadingKind\n\n"
        "class Clash(ReadingKind):\n    name = 'clash'\n    rows = ('d',)\n"
        "    row_units = ('m',)\n"
        f"    columns = {{{column!r}: 'length'}}\n\n"
        "    def errors(self, meas, p, rot, own):\n        return p[:, :1]\n\n"
        "    def jacobian(self, meas, p, rot, dp, w, own, errors):\n"
        "        return dp[:, :1], dp[:, :1, :0]\n\n"
        "@kinmodels.hookimpl\ndef register_reading_kinds(register):\n"
        "    register(Clash())\n")
    reg = load_registry(extra=[str(plugin)], strict=False)
    (failure,) = reg.failures
    assert failure.name == "clash_kind" and failure.stage == "register_reading_kinds"
    assert f"column(s) [{column!r}] are taken" in failure.error
    assert "clash" not in reg.reading_kinds and "dh" in reg.models


def test_the_model_names_tests_run_over_are_the_builtin_ones(registry, model_names):
    """Tests are parametrized over names fixed in tests/conftest.py, not over a registry
    built at import: a built-in model added or renamed must be named there too."""
    builtin = {name: model for name, model in registry.models.items()
               if registry.plugins[registry.model_plugin[name]].distribution == "kinmodels"}
    assert set(model_names["registered_name"]) == set(builtin)
    assert set(model_names["lower_pair_name"]) == {
        name for name, m in builtin.items() if m.category == "lower-pair"} == {
        name for name, m in builtin.items() if not m.inapplicable_properties()}
    assert set(model_names["not_higher_pair_name"]) == {
        name for name, m in builtin.items() if not m.higher_pair}
    assert set(model_names["higher_pair_name"]) == {
        name for name, m in builtin.items() if m.higher_pair}
