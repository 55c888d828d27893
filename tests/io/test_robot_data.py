"""kinmodels/io/robot_data.py: example-robot-data's robot descriptions found from the
distribution's file list, or along sys.path, or a clear error."""

from __future__ import annotations

import pytest

from kinmodels.errors import RobotDataError
from kinmodels.io import robot_data
from kinmodels.io.robot_data import robots_directory


def test_missing_robot_data_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(robot_data, "_robots_dir_from_metadata", lambda: None)
    monkeypatch.setattr(robot_data, "_robots_dir_from_sys_path", lambda: None)
    robots_directory.cache_clear()
    try:
        with pytest.raises(RobotDataError, match="example-robot-data"):
            robots_directory()
    finally:
        robots_directory.cache_clear()


def test_robots_directory_found_along_sys_path():
    """The fallback search alone finds the same folder as the metadata search."""
    assert robot_data._robots_dir_from_sys_path() == robot_data._robots_dir_from_metadata()
