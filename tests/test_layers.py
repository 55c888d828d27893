"""The one-way layers of pyproject.toml's [tool.importlinter] contracts, checked by import-linter.

The installed package maps the folders ``plugins/`` and ``conformance/`` to
``kinmodels.plugins`` and ``kinmodels.conformance``; import-linter reads a package from one
folder, so the check runs on a staging tree of symbolic links with that layout. Run it alone
with ``python tests/test_layers.py``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def contracts() -> list[dict]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return config["contracts"]


def stage(target: Path, *, copy: tuple[str, ...] = ()) -> Path:
    """``target/kinmodels`` laid out as installed: links to kinmodels/*, plugins/ and
    conformance/ (the subpackages in ``copy`` copied instead, to be altered)."""
    pkg = target / "kinmodels"
    pkg.mkdir(parents=True)
    sources = {entry.name: entry for entry in (ROOT / "kinmodels").iterdir()
               if entry.suffix == ".py" or (entry / "__init__.py").is_file()}
    sources.update(plugins=ROOT / "plugins", conformance=ROOT / "conformance")
    for name, source in sources.items():
        if name in copy:
            shutil.copytree(source, pkg / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            (pkg / name).symlink_to(source, target_is_directory=source.is_dir())
    return target


def lint_imports(staged: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(staged))
    script = ("import sys; from importlinter.cli import lint_imports; "
              f"sys.exit(lint_imports(config_filename={str(ROOT / 'pyproject.toml')!r}, "
              "no_cache=True))")
    return subprocess.run([sys.executable, "-c", script], cwd=staged, env=env,
                          capture_output=True, text=True, timeout=120)


def test_layer_contracts_are_kept(tmp_path):
    proc = lint_imports(stage(tmp_path))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"Contracts: {len(contracts())} kept, 0 broken" in proc.stdout, proc.stdout


#: Imports that break a contract: (folder copied to be altered, module, line appended,
#: what the report must say). The core contract covers a new core module without listing it.
BREAKING_IMPORTS = {
    "harness imports a plugin": ("conformance", "conformance/_uses_a_plugin.py",
                                 "from kinmodels.plugins.dh import DH\n",
                                 "kinmodels.conformance is not allowed to import "
                                 "kinmodels.plugins"),
    "plugin imports another": ("plugins", "plugins/stone.py", "\nfrom .poe import POE  # noqa\n",
                               "kinmodels.plugins.stone is not allowed to import "
                               "kinmodels.plugins.poe"),
    "new core module imports a plugin": ("kinematics", "kinematics/_new_module.py",
                                         "import kinmodels.plugins.dh\n",
                                         "kinmodels.kinematics is not allowed to import "
                                         "kinmodels.plugins"),
    "kinematics imports calibration": ("kinematics", "kinematics/_uses_calibration.py",
                                       "from kinmodels.calibration import fit\n",
                                       "kinmodels.kinematics is not allowed to import "
                                       "kinmodels.calibration"),
    "io imports the command line": ("io", "io/_uses_cli.py", "from kinmodels.cli import common\n",
                                    "kinmodels.io is not allowed to import kinmodels.cli"),
    "new top-level module outside the layers": (None, "_loose.py", "import numpy\n",
                                                "_loose"),
    "plugin imports the harness": ("plugins", "plugins/dh.py",
                                   "\nfrom kinmodels.conformance import cells  # noqa\n",
                                   "kinmodels.plugins is not allowed to import "
                                   "kinmodels.conformance"),
}


@pytest.fixture(scope="module")
def broken_lint(tmp_path_factory) -> subprocess.CompletedProcess:
    """import-linter on one staged tree carrying every import of :data:`BREAKING_IMPORTS`:
    each breaks its own contract or layer, and the report lists every broken one with its
    import, so each case's words appear only if that case is caught."""
    folders = tuple(sorted({f for f, _, _, _ in BREAKING_IMPORTS.values() if f}))
    staged = stage(tmp_path_factory.mktemp("broken"), copy=folders)
    for _, module, line, _ in BREAKING_IMPORTS.values():
        path = staged / "kinmodels" / module
        path.write_text((path.read_text() if path.exists() else "") + line)
    return lint_imports(staged)


@pytest.mark.parametrize("case", BREAKING_IMPORTS)
def test_an_import_against_the_layers_is_caught(broken_lint, case):
    report = BREAKING_IMPORTS[case][3]
    assert broken_lint.returncode != 0
    assert report in broken_lint.stdout, broken_lint.stdout


def test_the_layers_name_every_top_level_part_and_ignore_nothing():
    (layers,) = [c for c in contracts() if c["type"] == "layers"]
    named = {part.strip() for layer in layers["layers"] for part in layer.replace(":", "|").split("|")}
    parts = {entry.stem for entry in (ROOT / "kinmodels").iterdir()
             if (entry.suffix == ".py" and entry.stem not in ("__init__", "__main__"))
             or (entry / "__init__.py").is_file()} | {"plugins", "conformance"}
    assert named == parts
    assert "ignored_imports" not in layers and "ignore_imports" not in layers


def import_cycles(staged: Path) -> list[list[str]]:
    """The import cycles among the modules of the staged package (strongly connected components
    of more than one module, or a module importing itself), imports for type checkers only
    left out as in the contracts."""
    script = (
        "import json, grimp; "
        "g = grimp.build_graph('kinmodels', exclude_type_checking_imports=True, cache_dir=None); "
        "print(json.dumps({m: sorted(g.find_modules_directly_imported_by(m)) "
        "for m in g.modules}))")
    env = dict(os.environ, PYTHONPATH=str(staged))
    proc = subprocess.run([sys.executable, "-c", script], cwd=staged, env=env,
                          capture_output=True, text=True, timeout=120, check=True)
    graph = json.loads(proc.stdout)
    return strongly_connected(graph)


def strongly_connected(graph: dict[str, list[str]]) -> list[list[str]]:
    """Tarjan's components of ``graph`` (module -> imported modules) that are cycles."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph.get(v, ()):
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_package_has_no_import_cycle(tmp_path):
    assert import_cycles(stage(tmp_path)) == []


def test_an_import_cycle_is_found(tmp_path):
    staged = stage(tmp_path, copy=("cli",))
    common = staged / "kinmodels" / "cli" / "common.py"
    common.write_text(common.read_text() + "\nfrom kinmodels.cli import main  # noqa\n")
    cycles = import_cycles(staged)
    assert any({"kinmodels.cli.common", "kinmodels.cli.main"} <= set(c) for c in cycles), cycles


def test_every_shared_helper_is_allowed_and_nothing_else():
    """The independence contract lets plugins use exactly the shared helpers (plugins/_*.py)
    and no plugin-to-plugin exception: models built on other plugins' models come through
    register_derived_models' lookup, not an import."""
    (independence,) = [c for c in contracts() if c["type"] == "independence"]
    helpers = {p.stem for p in (ROOT / "plugins").glob("_*.py") if p.stem != "__init__"}
    allowed = {rule.split(" -> ")[1] for rule in independence["ignored_imports"]
               if rule.startswith("kinmodels.plugins.* -> ")}
    assert allowed == {f"kinmodels.plugins.{h}" for h in helpers}
    others = [rule for rule in independence["ignored_imports"]
              if not rule.startswith("kinmodels.plugins.* -> ")]
    assert others == []


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        result = lint_imports(stage(Path(tmp)))
        print(result.stdout, result.stderr)
        sys.exit(result.returncode)
