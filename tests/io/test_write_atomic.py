"""``kinmodels.io.chain_io.write_atomic``: the permissions ``open(path, "w")`` would give, and a
symlink written through to its target."""

import os
import stat

from kinmodels.io.chain_io import write_atomic


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_a_new_file_gets_the_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "r.json", "{}\n")
        with open(tmp_path / "plain.json", "w") as f:
            f.write("{}\n")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "r.json") == _mode(tmp_path / "plain.json") == 0o644


def test_an_existing_file_keeps_its_permissions(tmp_path):
    path = tmp_path / "r.json"
    path.write_text("old")
    path.chmod(0o640)
    write_atomic(path, "new")
    assert path.read_text() == "new" and _mode(path) == 0o640


def test_a_symlink_is_written_through_to_its_target(tmp_path):
    target = tmp_path / "real" / "report.json"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    write_atomic(link, "new")
    assert link.is_symlink() and target.read_text() == "new"
    assert sorted(os.listdir(target.parent)) == ["report.json"]  # no temporary file left


def test_bytes_are_written_as_they_are(tmp_path):
    write_atomic(tmp_path / "p.png", b"\x89PNG\r\n")
    assert (tmp_path / "p.png").read_bytes() == b"\x89PNG\r\n"


def test_a_missing_folder_is_a_typed_error_naming_it(tmp_path):
    import pytest

    from kinmodels.errors import OutputFileError

    with pytest.raises(OutputFileError, match="does not exist"):
        write_atomic(tmp_path / "no" / "r.json", "{}")
    assert not (tmp_path / "no").exists()


def test_a_failing_write_is_a_typed_error_and_the_old_file_stays(tmp_path, monkeypatch):
    """A full disk at the rename (the run as root ignores read-only bits, so the failure is
    injected): the error names the file, the old content and no temporary file remain."""
    import errno

    import pytest

    from kinmodels.errors import OutputFileError

    path = tmp_path / "r.json"
    path.write_text("old")

    def full_disk(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(OutputFileError, match="r.json.*No space left"):
        write_atomic(path, "new")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["r.json"]
