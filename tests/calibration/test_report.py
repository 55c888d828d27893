"""The calibration report: its content agrees with the CalibrationResult it reports, its
per-reading errors reproduce the result's statistics, and its figures are real PNGs."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
from kinmodels.calibration.report import ReportError, write_report
from kinmodels.calibration.simulate import simulate

#: The report's per-reading errors and the result's statistics are the same arithmetic on the
#: same numbers in a different order: they agree to round-off (~1e-15 relative).
SAME_ARITHMETIC_RTOL = 1e-10
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MARKER = [0.05, 0.03, 0.1]


@pytest.fixture(scope="module")
def job(registry):
    reg = registry
    chain = reg.robot("puma560").chain()
    model = reg.model("dh")
    sim = simulate(chain, count=60, test_count=30, kind="pose", markers={"1": MARKER},
                   orientation_noise=1e-4, seed=5)
    options = FitOptions(sigma_position=5e-5, sigma_orientation=1e-4, markers={"1": MARKER})
    result = calibrate(CalibrationProblem.from_measurements(model, chain, sim.measurements,
                                                            options))
    return model, sim.measurements, result


def test_per_reading_errors_reproduce_the_result_statistics(job):
    _, _, result = job
    pairs = ((result.reading_errors["identification"], result.train_before, result.train_after),
             (result.reading_errors["held out"], result.validation_before,
              result.validation_after))
    for (before, after), stats_before, stats_after in pairs:
        for errors, stats in ((before, stats_before), (after, stats_after)):
            assert np.sqrt(np.mean(errors ** 2)) == pytest.approx(stats.position_rms,
                                                                  rel=SAME_ARITHMETIC_RTOL)
            assert np.max(errors) == pytest.approx(stats.position_max, rel=SAME_ARITHMETIC_RTOL)
    # "before" is the frames-only baseline, the first level
    assert result.train_before == result.levels[0].train


@pytest.fixture(scope="module")
def written(job, tmp_path_factory):
    """The job's reports as a command writes them, each in a folder of its own: Markdown and
    HTML, with the readings and a provenance record (the HTML one given it as JSON data)."""
    from kinmodels.io.provenance import provenance_record

    model, meas, result = job
    readings = tmp_path_factory.mktemp("input") / "readings.csv"
    readings.write_text("q1,q2\n0,1\n")
    argv = ["kinmodels", "calibrate", "dh", "--measurements", str(readings), "--robot",
            "puma560", "--report", "puma.md"]
    prov = provenance_record(argv, {"--measurements": readings, "--validate": None},
                             robot="puma560", model="dh", date="2026-12-21T03:30:00Z")
    md = tmp_path_factory.mktemp("md") / "puma.md"
    html_path = tmp_path_factory.mktemp("html") / "puma.html"
    return {"readings": readings, "provenance": prov,
            "md": write_report(result, md, model=model, measurements=meas, provenance=prov),
            "html": write_report(result, html_path, model=model, measurements=meas,
                                 provenance=prov.to_dict())}


def test_markdown_report_has_the_tables_and_figures_beside_it(job, written):
    _, _, result = job
    path, *figures = written["md"]
    folder = path.parent
    text = path.read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert sorted(links) == sorted(f"puma_files/{p.name}" for p in figures)
    assert len(links) == 4  # histograms, by reading, by joint, correlation
    for rel in links:
        assert (folder / rel).read_bytes().startswith(PNG_SIGNATURE)
    # every unknown has its row, with its status; held ones with what is identified instead
    for e in result.estimates:
        assert re.search(rf"^\| {re.escape(e.name)} \|.*\| {e.status} \|", text, re.M), e.name
    for note in result.held.values():
        assert note.replace("|", "\\|") in text
    rms_after = f"{result.validation_after.position_rms * 1e3:.4g}"
    assert re.search(rf"^\| held out \(set column\) \| 30 \|.*\| {re.escape(rms_after)} \|",
                     text, re.M)
    assert sorted(p.name for p in folder.iterdir()) == ["puma.md", "puma_files"]


def test_html_report_stands_alone(job, written):
    _, _, result = job
    (path,) = written["html"]
    assert path.name == "puma.html"
    text = path.read_text()
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', text)
    assert len(images) == 4
    assert all(base64.b64decode(img).startswith(PNG_SIGNATURE) for img in images)
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    # provenance, levels, errors, parameters: a header row and a row each
    assert text.count("<tr>") == (1 + len(written["provenance"].rows())) + \
        (1 + len(result.levels)) + (1 + 2) + (1 + len(result.estimates))
    assert [p.name for p in path.parent.iterdir()] == ["puma.html"]


def test_a_report_without_the_readings_says_what_it_lacks(broken_reports):
    # the result's unplottable readings are left out of its figures, not out of this note
    path, written = broken_reports[".md"]
    assert path in written
    text = path.read_text()
    assert "The errors against each joint reading need the readings" in text
    assert text.count("![") == 3  # histograms, by reading (the result's own errors), correlation


def test_bad_requests_are_typed_errors(job, tmp_path):
    model, meas, result = job
    with pytest.raises(ReportError, match="a report is .md or .html"):
        write_report(result, tmp_path / "r.pdf")
    other = meas.subset(np.arange(meas.count) % 2 == 0)  # not the readings of this result
    with pytest.raises(ReportError, match="training readings, the result has 60"):
        write_report(result, tmp_path / "r.md", model=model, measurements=other)
    assert not (tmp_path / "r.md").exists()


def _parameter_rows(text: str) -> dict[str, list[str]]:
    """The parameter table of a Markdown report, by unknown: its cells as printed."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| unknown | unit |"))
    rows = [line.strip("|").split(" | ") for line in lines[start + 2:] if line.startswith("|")
            and not line.startswith("|---")]
    table = []
    for row in rows:
        if len(row) != 8:  # the next table
            break
        table.append([cell.strip() for cell in row])
    return {row[0]: row for row in table}


def test_nominal_zeros_blurred_by_round_off_print_as_zero(job, written):
    _, _, result = job
    rows = _parameter_rows(written["md"][0].read_text())
    assert len(rows) == len(result.estimates)
    nominal = {e.name: e.nominal for e in result.estimates}
    # the DH nominal of the PUMA 560 has tool angles of -1.9e-16 rad and -0.0 rad
    assert 0 < abs(nominal["tool_rx"]) < 1e-15 and rows["tool_rx"][2] == "0"
    assert rows["tool_ry"][2] == "0"
    for name, row in rows.items():
        assert not row[2].startswith("-0"), (name, row[2])
        # a nonzero nominal prints in at most 5 digits with no exponent of round-off size
        assert not re.search(r"e-(1\d|[2-9]\d)$", row[2]), (name, row[2])
    # a real nominal value is left as it is: the PUMA's a2 is 431.8 mm
    assert rows["a2"][2] == f"{nominal['a2'] * 1e3:.5g}" and nominal["a2"] > 0.4


def test_reports_state_their_provenance(written):
    import hashlib

    prov, readings = written["provenance"], written["readings"]
    digest = hashlib.sha256(readings.read_bytes()).hexdigest()
    text = written["md"][0].read_text()
    assert "## Provenance" in text
    assert f"| command | {prov.command} |" in text
    assert f"| input --measurements | {readings} (sha256 {digest}, 10 bytes) |" in text
    for line in ("| robot | puma560 |", "| model | dh |", "| date (UTC) | 2026-12-21T03:30:00Z |",
                 f"| kinmodels | {prov.version} |"):
        assert line in text
    page = written["html"][0].read_text()  # the record was given as JSON data
    assert f"<td>input --measurements</td><td>{readings} (sha256 {digest}, 10 bytes)</td>" in page
    assert "<td>date (UTC)</td><td>2026-12-21T03:30:00Z</td>" in page


#: A position error of 1e306 m is a finite float that no figure can plot: in mm it overflows.
OVERFLOWING_ERROR = 1e306


@pytest.fixture(scope="module")
def broken_reports(job, tmp_path_factory):
    """The job's result with readings no figure can plot (infinite errors, one overflowing in
    mm), by suffix ``(path, files written)``: the HTML report written with the readings, the
    Markdown one without them (the result alone)."""
    import dataclasses

    model, measurements, result = job
    before, after = (np.array(e, float) for e in result.reading_errors["identification"])
    before[2], after[4], after[6] = np.inf, np.inf, OVERFLOWING_ERROR
    broken = dataclasses.replace(result, reading_errors={**result.reading_errors,
                                                         "identification": (before, after)})
    html_path = tmp_path_factory.mktemp("broken") / "report.html"
    md = tmp_path_factory.mktemp("broken") / "report.md"
    return {".html": (html_path, write_report(broken, html_path, model=model,
                                              measurements=measurements)),
            ".md": (md, write_report(broken, md))}


@pytest.mark.parametrize("suffix", [".html", ".md"])
def test_a_report_with_an_infinite_residual_is_written_naming_it(broken_reports, suffix):
    path, written = broken_reports[suffix]
    assert path in written
    text = path.read_text()
    assert "identification, before: 1 reading(s) with a non-finite position error " \
           "(readings 3)" in text
    assert "identification, after: 2 reading(s) with a non-finite position error " \
           "(readings 5, 7)" in text
    assert text.count("non-finite position error") == 2  # the held-out set is finite
