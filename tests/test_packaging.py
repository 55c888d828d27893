"""The built wheel installs the package under ``kinmodels`` only, and every built-in plugin
imports from it in a fresh virtual environment."""

import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    # a copy of the sources: setuptools keeps a build/ folder in the tree it builds, and a
    # module deleted since the last build would stay in the wheel
    source = tmp_path_factory.mktemp("source") / "kinmodels"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".hypothesis",
        ".pytest_cache"))
    # --no-isolation: the test extras hold the build backend (an isolated build would first
    # install it into a fresh folder); the wheel is the same
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir",
                    str(out), str(source)], check=True, capture_output=True, text=True, timeout=600)
    (whl,) = out.glob("kinmodels-*.whl")
    return whl


def test_wheel_holds_only_the_kinmodels_package(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names}
    assert {t for t in top if not t.endswith(".dist-info")} == {"kinmodels"}
    # every subpackage, as the source tree lays it out (a subpackage missing from
    # pyproject.toml's package list would install without its modules)
    folders = {sub: ROOT / sub for sub in ("plugins", "conformance")}
    folders.update({d.name: d for d in (ROOT / "kinmodels").iterdir()
                    if (d / "__init__.py").is_file()})
    for sub, folder in folders.items():
        sources = sorted(p.name for p in folder.glob("*.py"))
        packaged = sorted(n.split("/")[-1] for n in names if n.startswith(f"kinmodels/{sub}/"))
        assert packaged == sources, sub
    meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("METADATA")))
    requires = {line.split(":", 1)[1].split(";")[0].strip().split(">")[0].split("=")[0]
                for line in meta.decode().splitlines() if line.startswith("Requires-Dist:")}
    assert {"numpy", "scipy", "pluggy", "pin", "example-robot-data", "click", "rich",
            "pytest", "hypothesis"} <= requires
    eps = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(eps).decode()
    assert "[kinmodels]" in text and "dh = kinmodels.plugins.dh" in text


def test_wheel_imports_every_builtin_plugin_in_a_fresh_venv(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
                    "--quiet", str(wheel)], check=True, capture_output=True, text=True, timeout=600)
    # dependencies (numpy, pinocchio, ...) come from this environment, after the venv's own
    # site-packages, so kinmodels itself is imported from the wheel (checked below); the
    # wheel's declared dependencies are checked in its METADATA above (resolving them here
    # would download some 200 MB on every run)
    child_site = next(env_dir.glob("lib/python*/site-packages"))
    parent = [p for p in sys.path if p.endswith("site-packages") and Path(p).is_dir()]
    (child_site / "zz_parent_env.pth").write_text(
        "".join(f"import site; site.addsitedir({p!r})\n" for p in parent))
    script = (
        "import importlib.metadata as md, importlib, kinmodels\n"
        "from kinmodels.model.registry import load_registry\n"
        "mods = [importlib.import_module(ep.value) for ep in md.entry_points(group='kinmodels')]\n"
        "print(kinmodels.__file__)\n"
        "print(*sorted(m.__name__ for m in mods))\n"
        "reg = load_registry(strict=True)\n"
        "print(*sorted(reg.models))\n"
    )
    out = subprocess.run([str(python), "-c", script], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    file_line, modules, models = out.stdout.splitlines()
    assert file_line.startswith(str(child_site))  # the wheel, not the source tree
    assert "kinmodels.plugins.dh" in modules.split() and "kinmodels.robots" in modules.split()
    lower_pair = {"dh", "mdh", "hayati", "hsu_everett", "dh5", "stone", "mooring", "poe", "cpc",
                  "sheth_uicker"}
    assert lower_pair <= set(models.split()) and "mdh+poly2" in models.split()
    bare = subprocess.run([str(python), "-c", "import plugins"], capture_output=True,
                          cwd=tmp_path)
    assert bare.returncode != 0  # no bare `plugins` module was installed
