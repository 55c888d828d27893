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


def test_markdown_report_has_the_tables_and_figures_beside_it(job, tmp_path):
    model, meas, result = job
    path = tmp_path / "puma.md"
    written = write_report(result, path, model=model, measurements=meas)
    text = path.read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert sorted(links) == sorted(f"puma_files/{p.name}" for p in written[1:])
    assert len(links) == 4  # histograms, by reading, by joint, correlation
    for rel in links:
        assert (tmp_path / rel).read_bytes().startswith(PNG_SIGNATURE)
    # every unknown has its row, with its status; held ones with what is identified instead
    for e in result.estimates:
        assert re.search(rf"^\| {re.escape(e.name)} \|.*\| {e.status} \|", text, re.M), e.name
    for note in result.held.values():
        assert note.replace("|", "\\|") in text
    rms_after = f"{result.validation_after.position_rms * 1e3:.4g}"
    assert re.search(rf"^\| held out \(set column\) \| 30 \|.*\| {re.escape(rms_after)} \|",
                     text, re.M)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["puma.md", "puma_files"]


def test_html_report_stands_alone(job, tmp_path):
    model, meas, result = job
    path = tmp_path / "puma.html"
    assert write_report(result, path, model=model, measurements=meas) == [path]
    text = path.read_text()
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', text)
    assert len(images) == 4
    assert all(base64.b64decode(img).startswith(PNG_SIGNATURE) for img in images)
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    # levels, errors, parameters: a header row and a row each
    assert text.count("<tr>") == (1 + len(result.levels)) + (1 + 2) + (1 + len(result.estimates))
    assert [p.name for p in tmp_path.iterdir()] == ["puma.html"]


def test_a_report_without_the_readings_says_what_it_lacks(job, tmp_path):
    _, _, result = job
    path = tmp_path / "summary.md"
    write_report(result, path)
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
