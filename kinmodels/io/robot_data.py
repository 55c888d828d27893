"""Where example-robot-data's robot descriptions are installed: it ships no Python loader, only
data files under ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from kinmodels.errors import RobotDataError

__all__ = ["ROBOT_DATA_DISTRIBUTION", "ROBOT_DATA_PARTS", "robots_directory"]

#: Distribution whose data files hold the URDFs, and their folder inside its prefix.
ROBOT_DATA_DISTRIBUTION = "example-robot-data"
ROBOT_DATA_PARTS = ("share", "example-robot-data", "robots")


def _robots_dir_from_metadata() -> Path | None:
    import importlib.metadata  # for a URDF robot's files only (the PUMA's table needs none)

    try:
        dist = importlib.metadata.distribution(ROBOT_DATA_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return None
    n = len(ROBOT_DATA_PARTS)
    for f in dist.files or ():
        parts = f.parts
        for k in range(len(parts) - n):
            if parts[k:k + n] == ROBOT_DATA_PARTS:
                candidate = Path(dist.locate_file(Path(*parts[:k + n])))
                if candidate.is_dir():
                    return candidate
                break
    return None


def _robots_dir_from_sys_path() -> Path | None:
    for entry in sys.path:
        if not entry:
            continue
        base = Path(entry)
        # site-packages/cmeel.prefix/share/...; or, from cmeel.prefix/lib/pythonX/site-packages,
        # the prefix a few levels up.
        for root in (base / "cmeel.prefix", *list(base.parents)[:4]):
            candidate = root.joinpath(*ROBOT_DATA_PARTS)
            if candidate.is_dir():
                return candidate
    return None


@functools.lru_cache(maxsize=1)
def robots_directory() -> Path:
    """The folder of example-robot-data's robot descriptions (``.../robots``).

    example-robot-data 6 ships no Python loader: its files are installed under
    ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``. The folder is found from
    the distribution's file list, else by looking along ``sys.path``. Raises
    :class:`RobotDataError` if neither finds it.
    """
    found = _robots_dir_from_metadata() or _robots_dir_from_sys_path()
    if found is None:
        raise RobotDataError(
            f"cannot find the robot descriptions of {ROBOT_DATA_DISTRIBUTION!r} (looked for "
            f"{'/'.join(ROBOT_DATA_PARTS)} in its installed files and along sys.path); "
            f"install it with `pip install {ROBOT_DATA_DISTRIBUTION}`")
    return found
