"""Report paths are checked before the run (exit 2 with a message, nothing lost), reports are
written atomically, and the Markdown section never eats a user's text."""

import os

import pytest
from click.testing import CliRunner
from kinmodels.conformance import junit, outputs, report
from kinmodels.conformance.outputs import Output, OutputPathError, check_outputs
from kinmodels.conformance.results import CellResult
from kinmodels.conformance.scoring import score_models

from kinmodels.cli.main import main

FAST = ("--samples", "2", "--family", "generic", "--property", "completeness")


def cli(*args):
    return CliRunner().invoke(main, list(map(str, args)), catch_exceptions=False,
                              env={"COLUMNS": "250"})


def assert_refused(*args, message):
    """``conform`` with these options exits 2 before measuring, saying ``message``."""
    out = cli("conform", "poe", *FAST, *args)
    assert out.exit_code == 2, out.output
    assert message in out.stderr and "Traceback" not in out.output
    return out


def test_two_reports_on_one_path_are_refused_before_the_run(tmp_path):
    target = tmp_path / "r.json"
    target.write_text("{}")
    assert_refused("--json", target, "--markdown", target, message="name the same file")
    link = tmp_path / "link.xml"
    link.symlink_to(target)
    assert_refused("--json", target, "--junitxml", link, message="name the same file")
    assert target.read_text() == "{}"  # nothing written


def test_markdown_must_be_markdown_with_paired_markers(tmp_path):
    assert_refused("--markdown", tmp_path / "table.txt", message="not a Markdown file")
    notes = tmp_path / "notes.md"
    text = f"# Mine\n{outputs.MARK_START}\nthe user's own text, after a start marker\n"
    notes.write_text(text)
    assert_refused("--markdown", notes, message="do not pair up")
    assert notes.read_text() == text
    with pytest.raises(OutputPathError, match="do not pair up"):
        outputs.update_markdown(notes, "| table |\n")  # refused at write time too
    assert notes.read_text() == text


@pytest.mark.parametrize("option,name,message", [
    ("--json", "missing/r.json", "does not exist"),
    ("--plot", "p.xyz", "unsupported picture format"),
    ("--junitxml", "", "is a directory"),
])
def test_unwritable_outputs_exit_2_before_the_run(tmp_path, option, name, message):
    assert_refused(option, tmp_path / name, message=message)


def test_a_read_only_folder_is_refused(tmp_path, monkeypatch):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    real_access = os.access
    # root may write anyway; the check asks os.access, as an unprivileged user's run would
    monkeypatch.setattr(outputs.os, "access",
                        lambda p, mode: False if str(p) == str(folder) else real_access(p, mode))
    try:
        assert_refused("--json", folder / "r.json", message="not writable")
    finally:
        folder.chmod(0o755)


def test_an_input_is_never_an_output(tmp_path, fixtures_dir):
    plugin = tmp_path / "models.py"
    plugin.write_text((fixtures_dir / "conformance_models.py").read_text())
    before = plugin.read_text()
    out = cli("conform", plugin, "--json", plugin)
    assert out.exit_code == 2 and "is an input of this run" in out.stderr
    assert plugin.read_text() == before
    with pytest.raises(OutputPathError, match="is an input"):
        check_outputs([Output("--json", str(plugin))], [str(plugin)])


def _scores():
    measured = CellResult("m", "completeness", "generic", 2, 1,
                          {"passed": False, "value": float("inf"), "limit": 0.0,
                           "message": "rank 9 is 1 short of 10", "case": "c"},
                          "worst failing geometry: c: rank 9 is 1 short of 10")
    return score_models([measured, CellResult("m", "equivalence", "generic", 2, 2)])


def test_junit_is_written_atomically(tmp_path, monkeypatch):
    """An interrupt while the XML is written leaves the previous file whole and no temporary
    file behind."""
    path = tmp_path / "j.xml"
    path.write_text("<previous/>")

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        junit.write_junit(path, _scores(), {})
    assert path.read_text() == "<previous/>" and os.listdir(tmp_path) == ["j.xml"]


def test_junit_fails_exactly_the_gated_cells():
    scores = _scores()
    gate = {("m", "completeness", "generic"): ["m: overall score 0.750 < 0.9"]}
    root = junit.junit_document(scores, gate).getroot()
    cases = {c.get("name"): c for c in root.iter("testcase")}
    assert cases["completeness[generic]"].find("failure") is not None
    assert cases["equivalence[generic]"].find("failure") is None
    assert root.find("testsuite").get("failures") == "1"
    ungated = junit.junit_document(scores, {}).getroot()
    assert ungated.find("testsuite").get("failures") == "0"
    props = {p.get("name"): p.get("value")
             for p in cases["completeness[generic]"].iter("property")}
    assert props["score"] == "0.5" and "1 short of 10" in props["counterexample"]


def test_strict_json_writes_unbounded_values_as_text():
    text = report.strict_dumps({"value": float("inf"), "xs": [1.0, float("nan")],
                                "n": float("-inf")})
    assert text == ('{"value": null, "value_text": "inf", "xs": [1.0, "nan"], "n": null, '
                    '"n_text": "-inf"}')


def test_the_loaded_plugins_sources_count_as_inputs(registry):
    import kinmodels.plugins.poe as poe
    from kinmodels.conformance.conform import plugin_files

    assert poe.__file__ in plugin_files(registry)
