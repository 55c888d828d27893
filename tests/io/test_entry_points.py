"""The registry's reading of entry points gives what importlib.metadata gives, on the
installed distributions and on made-up ones: the first of a name along ``sys.path`` winning,
names and versions from METADATA, and importlib.metadata itself for anything unusual."""

from __future__ import annotations

import importlib.metadata as md
import sys
import zipfile
from importlib.machinery import BuiltinImporter, FrozenImporter, PathFinder

import pytest

from kinmodels.io import entry_points as ep


@pytest.fixture
def standard_finders(monkeypatch):
    """``sys.meta_path`` as a bare interpreter has it, for both readings: another test may have
    imported the importlib_metadata backport (dask does), which adds its own finder of
    distributions there (this reading then asks importlib.metadata) and takes
    ``find_distributions`` off the standard PathFinder (put back here as the standard
    library defines it)."""
    monkeypatch.setattr(sys, "meta_path", [BuiltinImporter, FrozenImporter, PathFinder])
    if not hasattr(PathFinder, "find_distributions"):
        monkeypatch.setattr(PathFinder, "find_distributions", staticmethod(
            lambda *a, **k: md.MetadataPathFinder.find_distributions(*a, **k)), raising=False)


def _listed(found):
    return sorted((e.name, e.value, e.group, e.dist.name, e.dist.version) for e in found)


def _dist(root, folder, name, version, entry_points):
    info = root / folder
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n"
                                   "\nA description: not a header.\n")
    (info / "entry_points.txt").write_text(entry_points)


@pytest.fixture
def made_up(tmp_path, monkeypatch):
    """Two folders on the path: a plugin, and a later copy of it (shadowed) beside another."""
    first, second = tmp_path / "a", tmp_path / "b"
    _dist(first, "My_Plugin-1.2.dist-info", "My-Plugin", "1.2",
          "# a comment\n[kinmodels]\nmy_model = my_plugin.model:Model [fast]\n"
          "[console_scripts]\nmy-tool = my_plugin:main\n")
    _dist(second, "my_plugin-0.9.dist-info", "my-plugin", "0.9", "[kinmodels]\nold = my_plugin\n")
    _dist(second, "other-3.0.dist-info", "other", "3.0", "[kinmodels]\nother = other.mod\n")
    monkeypatch.setattr(sys, "path", [str(first), str(second), str(tmp_path / "missing")])
    return tmp_path


@pytest.mark.parametrize("group", ["kinmodels", "console_scripts", "pytest11"])
def test_the_installed_entry_points_are_importlib_metadata_s(group):
    assert _listed(ep.entry_points(group)) == _listed(md.entry_points(group=group))


def test_the_installed_version_is_importlib_metadata_s():
    assert ep.version("kinmodels") == md.version("kinmodels")
    assert ep.version("example-robot-data") == md.version("example-robot-data")
    assert ep.version("no-such-distribution") is None


def test_made_up_distributions_read_alike(made_up, standard_finders, monkeypatch):
    with monkeypatch.context() as patched:  # read here, without importlib.metadata
        patched.setattr(md, "entry_points", None)
        patched.setattr(md, "version", None)
        ours = _listed(ep.entry_points("kinmodels"))
        version = ep.version("my-plugin")
    assert ours == _listed(md.entry_points(group="kinmodels"))
    # the shadowed 0.9 copy is left out; the name and version are METADATA's
    assert ours == [("my_model", "my_plugin.model:Model [fast]", "kinmodels", "My-Plugin", "1.2"),
                    ("other", "other.mod", "kinmodels", "other", "3.0")]
    assert version == md.version("my-plugin") == "1.2"


def test_anything_unusual_is_importlib_metadata_s_to_answer(made_up, monkeypatch):
    old = made_up / "c"
    (old / "legacy.egg-info").mkdir(parents=True)
    (old / "legacy.egg-info" / "entry_points.txt").write_text("[kinmodels]\nlegacy = legacy\n")
    (old / "legacy.egg-info" / "PKG-INFO").write_text("Name: legacy\nVersion: 0.1\n")
    archive = made_up / "zipped.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("zipped-1.0.dist-info/METADATA", "Name: zipped\nVersion: 1.0\n")
        z.writestr("zipped-1.0.dist-info/entry_points.txt", "[kinmodels]\nzipped = zipped\n")
    monkeypatch.setattr(sys, "path", sys.path + [str(old), str(archive)])
    ours = _listed(ep.entry_points("kinmodels"))
    assert ours == _listed(md.entry_points(group="kinmodels"))
    assert {"legacy", "zipped"} <= {name for name, *_ in ours}


def _odd_case(root, case):
    """A folder on the path laid out as ``case``: legal, but not as the plain reading takes."""
    plain = ("Metadata-Version: 2.1\nName: foo\nVersion: 1.0\n\n", "[kinmodels]\na = b\n")
    metadata, entry = {
        "section with spaces": (plain[0], "[ kinmodels ]\na = b\n[kinmodels]\nc = d\n"),
        "semicolon line": (plain[0], "[kinmodels]\n;x = y\na = b\n"),
        "no metadata": (None, plain[1]),
        "blank first line": ("\n" + plain[0], plain[1]),
        "folded version": ("Name: foo\nVersion: 1.0\n .post1\n\n", plain[1]),
        "spaced header": ("Name : foo\nVersion: 1.0\n\n", plain[1]),
        "upper-case suffix": plain,
    }[case]
    info = root / ("foo-1.0.DIST-INFO" if case == "upper-case suffix" else "foo-1.0.dist-info")
    info.mkdir(parents=True)
    if metadata is not None:
        (info / "METADATA").write_text(metadata)
    (info / "entry_points.txt").write_text(entry)


@pytest.mark.parametrize("case", ["section with spaces", "semicolon line", "no metadata",
                                  "blank first line", "folded version", "spaced header",
                                  "upper-case suffix"])
def test_odd_but_legal_folders_read_as_importlib_metadata_reads_them(
        tmp_path, monkeypatch, standard_finders, case):
    _odd_case(tmp_path, case)
    monkeypatch.setattr(sys, "path", [str(tmp_path)])
    assert _listed(ep.entry_points("kinmodels")) == _listed(md.entry_points(group="kinmodels"))
    try:
        expected = md.version("foo")
    except md.PackageNotFoundError:
        expected = None
    assert ep.version("foo") == expected


def test_an_egg_s_own_folder_is_importlib_metadata_s_to_read(tmp_path, monkeypatch):
    egg = tmp_path / "foo-1.0-py3.11.egg"
    (egg / "EGG-INFO").mkdir(parents=True)
    (egg / "EGG-INFO" / "PKG-INFO").write_text("Metadata-Version: 1.1\nName: foo\nVersion: 1.0\n")
    (egg / "EGG-INFO" / "entry_points.txt").write_text("[kinmodels]\na = b\n")
    monkeypatch.setattr(sys, "path", [str(egg)])
    found = _listed(ep.entry_points("kinmodels"))
    assert found == _listed(md.entry_points(group="kinmodels")) and found


def test_an_entry_point_loads_its_attribute():
    found = ep.EntryPoint("x", "kinmodels.io.entry_points:EntryPoint.load [extra]",
                          "kinmodels", ep.Distribution("kinmodels", "0"))
    assert found.load() is ep.EntryPoint.load
    assert ep.EntryPoint("y", "kinmodels.model", "g", found.dist).load().__name__ == \
        "kinmodels.model"
