"""``conform --markdown FILE`` rewrites only its generated section: a CRLF file stays CRLF
(it became LF), and its byte-order mark stays."""

from kinmodels.conformance.outputs import MARK_END, MARK_START, update_markdown


def test_a_crlf_file_keeps_its_line_ends_and_its_bom(tmp_path):
    path = tmp_path / "results.md"
    path.write_bytes(b"\xef\xbb\xbf# Results\r\n\r\nkept text\r\n")
    update_markdown(path, "| model | score |\n|---|---|\n| dh | 1 |\n")
    raw = path.read_bytes()
    assert raw.startswith(b"\xef\xbb\xbf# Results\r\n\r\nkept text\r\n")
    assert raw.count(b"\n") == raw.count(b"\r\n") > 4  # no bare LF anywhere
    update_markdown(path, "| model | score |\n|---|---|\n| mdh | 0.9 |\n")  # replaced in place
    text = path.read_bytes().decode("utf-8-sig")
    assert text.count(MARK_START) == 1 and text.count(MARK_END) == 1 and "| mdh |" in text
    assert "| dh |" not in text and "\r\n" in text and "\n" not in text.replace("\r\n", "")


def test_an_lf_file_stays_lf(tmp_path):
    path = tmp_path / "results.md"
    path.write_text("# Results\n")
    update_markdown(path, "| a |\n")
    assert b"\r" not in path.read_bytes()
