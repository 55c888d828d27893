"""The report files of a run, checked before it starts: a long run never ends in a traceback
about a folder that does not exist, nor overwrites a file it was asked to read or another report
of the same run."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from kinmodels.errors import OutputPathError
from kinmodels.io.chain_io import unwritable_reason, write_atomic

#: The generated section of a Markdown file that ``conform --markdown`` replaces.
MARK_START = "<!-- kinmodels conform --all --markdown: start (generated, do not edit) -->"
MARK_END = "<!-- kinmodels conform --all --markdown: end -->"



MARKDOWN_SUFFIXES = (".md", ".markdown")


@dataclass(frozen=True)
class Output:
    option: str  # the command-line option, for messages
    path: str
    is_dir: bool = False


def _resolved(path) -> Path:
    return Path(os.path.realpath(path))


def plot_formats() -> set[str]:
    """File extensions matplotlib writes (without the dot)."""
    from matplotlib.figure import Figure

    return set(Figure().canvas.get_supported_filetypes())


def _check_writable_file(out: Output) -> None:
    reason = unwritable_reason(out.path)
    if reason:
        raise OutputPathError(f"{out.option} {out.path}: {reason}")


def _check_dir(out: Output) -> None:
    target = _resolved(out.path)
    if target.exists():
        if not target.is_dir():
            raise OutputPathError(f"{out.option} {out.path}: exists and is not a folder")
        if not os.access(target, os.W_OK | os.X_OK):
            raise OutputPathError(f"{out.option} {out.path}: the folder is not writable")
        return
    if not target.parent.is_dir() or not os.access(target.parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{out.option} {out.path}: cannot create it in {target.parent}")


def check_markdown_target(path) -> None:
    """A Markdown file whose generated section can be replaced without touching the rest."""
    if Path(path).suffix.lower() not in MARKDOWN_SUFFIXES:
        raise OutputPathError(f"--markdown {path}: not a Markdown file (expected a name ending "
                              f"in {' or '.join(MARKDOWN_SUFFIXES)})")
    target = _resolved(path)
    if not target.is_file():
        return
    try:
        text = target.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise OutputPathError(f"--markdown {path}: cannot read it as UTF-8 text ({exc})") from None
    starts, ends = text.count(MARK_START), text.count(MARK_END)
    if starts != ends or starts > 1 or (starts and text.index(MARK_START) > text.index(MARK_END)):
        raise OutputPathError(
            f"--markdown {path}: its generated-section markers do not pair up ({starts} start, "
            f"{ends} end; expected one of each, start first, or none): fix the file by hand, "
            f"nothing between them would be kept")


def check_outputs(outputs: list[Output], inputs: list[str] = ()) -> None:
    """Refuse, before the run, outputs that cannot be written, that name the same file twice,
    or that would overwrite an input of the run (a plugin file, a chain file)."""
    seen: dict[Path, str] = {}
    read = {_resolved(p): p for p in inputs}
    for out in outputs:
        target = _resolved(out.path)
        if target in seen:
            raise OutputPathError(f"{out.option} {out.path} and {seen[target]} name the same "
                                  f"file: give each report its own")
        seen[target] = f"{out.option} {out.path}"
        if target in read:
            raise OutputPathError(f"{out.option} {out.path}: is an input of this run "
                                  f"({read[target]}); it would be overwritten")
        if out.is_dir:
            _check_dir(out)
            continue
        _check_writable_file(out)
        if out.option == "--markdown":
            check_markdown_target(out.path)
        if out.option == "--plot":
            suffix = Path(out.path).suffix.lower().lstrip(".")
            formats = plot_formats()
            if suffix not in formats:
                raise OutputPathError(
                    f"--plot {out.path}: unsupported picture format {suffix or '(none)'!r}; "
                    f"one of {', '.join(sorted(formats))}")


def update_markdown(path, table_md: str) -> None:
    """Put ``table_md`` between the generated-section markers of ``path`` (appending the
    section if the file has none), keeping everything else of the file as it is."""
    check_markdown_target(path)  # markers that do not pair up: refused, nothing lost
    path = Path(path)
    raw = path.read_bytes().decode("utf-8") if path.exists() else ""
    # the file's own line ends (a CRLF file stays CRLF), and its byte-order mark
    crlf, bom = "\r\n" in raw, raw.startswith("\ufeff")
    text = raw.removeprefix("\ufeff").replace("\r\n", "\n")
    block = f"{MARK_START}\n{table_md}{MARK_END}"
    pattern = re.compile(re.escape(MARK_START) + r".*?" + re.escape(MARK_END), re.S)
    if pattern.search(text):
        text = pattern.sub(lambda _: block, text)
    else:
        text = (text.rstrip() + "\n\n" if text else "") + block + "\n"
    write_atomic(path, ("\ufeff" if bom else "") + (text.replace("\n", "\r\n") if crlf
                                                     else text))
