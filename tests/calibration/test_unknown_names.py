"""Unknowns of a marker or plane are named with a separator between the group and its id:
a marker ``t`` has ``marker_t_x``, not ``markert_x``; the former spellings still name them."""

import pytest

from kinmodels.calibration.layout import resolved_unknowns
from kinmodels.errors import CalibrationError

NAMES = ["d1", "frame_x", "marker_t_x", "marker_t_y", "marker_1_x", "marker_10_x",
         "plane_2_a"]


def test_a_group_and_its_former_spelling_name_the_same_unknowns():
    assert resolved_unknowns(NAMES, ["marker_t"], "fix") == [2, 3]
    assert resolved_unknowns(NAMES, ["markert"], "fix") == [2, 3]
    assert resolved_unknowns(NAMES, ["marker1_x"], "fix") == [4]
    assert resolved_unknowns(NAMES, ["marker_1"], "fix") == [4]  # not marker_10's
    assert resolved_unknowns(NAMES, ["plane2"], "fix") == [6]
    assert resolved_unknowns(NAMES, ["markers"], "fix") == [2, 3, 4, 5]


def test_an_unknown_name_lists_the_groups_with_their_separator():
    with pytest.raises(CalibrationError, match=r"marker_\{id\}, plane_\{id\}"):
        resolved_unknowns(NAMES, ["marker_q"], "fix")


def test_a_calibration_names_a_markers_unknowns_with_the_separator(cli, tmp_path):
    import json

    job = tmp_path / "job.csv"
    assert cli("simulate", "--robot", "puma560", "--count", "30", "--kind", "point",
               "--marker", "t=0,0,100mm", "-o", job).exit_code == 0
    res = cli("calibrate", "mdh", "--robot", "puma560", "--measurements", job,
              "--marker", "t=0,0,100mm", "--json", tmp_path / "r.json")
    assert res.exit_code == 0, res.output
    names = {e["name"] for e in json.loads((tmp_path / "r.json").read_text())["estimates"]}
    assert {"marker_t_x", "marker_t_y", "marker_t_z"} <= names
    assert not any(n.startswith("markert") for n in names)


def test_an_unknown_both_fixed_and_freed_is_refused(cli, tmp_path):
    """`--fix d2 --free d2` ran, one of the two dropped without a word."""
    job = tmp_path / "job.csv"
    assert cli("simulate", "--robot", "puma560", "--count", "30", "-o", job).exit_code == 0
    res = cli("calibrate", "dh", "--robot", "puma560", "--measurements", job,
              "--fix", "d2", "--free", "d2")
    assert res.exit_code == 2, res.output
    assert "d2: both held (fix) and chosen first (free)" in res.output
