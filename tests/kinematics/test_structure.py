import pytest

from kinmodels.errors import StructureError
from kinmodels.kinematics.structure import (
    JointChoice,
    Structure,
    check_structure,
    complete_parameter_count,
    kinds_of,
)


def test_seed_eq8_counts():
    assert complete_parameter_count("RRRRRR") == 30  # the seed's PUMA 560 example
    assert complete_parameter_count("RRR") == 18  # the seed's three-axis example
    assert complete_parameter_count("PPP") == 12  # a prismatic axis adds 2, not -2
    assert complete_parameter_count("RRPRRR", measurement="position") == 4 * 5 + 2 + 3


@pytest.mark.parametrize("bad", ["", "RXR", "rr", 5, "R R"])
def test_bad_structures_are_named(bad):
    with pytest.raises(StructureError):
        check_structure(bad)


def test_bad_structure_message_names_position():
    with pytest.raises(StructureError, match="position 2"):
        check_structure("RXR")


@pytest.mark.parametrize("text", ["r" * 10**6, "R" * 10**6 + "x"])
def test_a_huge_bad_structure_gives_a_short_message(text):
    with pytest.raises(StructureError) as info:
        check_structure(text)
    assert len(str(info.value)) < 300 and "characters)" in str(info.value)


# ----------------------------------------------------------------------------- Structure
LINK = JointChoice("link", ("dh", "beta"), ("a DH link", "a beta link"))


def test_structure_is_a_typed_readable_value():
    s = Structure.of("RRPR", LINK, {2: "beta"})
    assert s.kinds == "RRPR" and s.choices == ("dh", "beta", "dh", "dh") and len(s) == 4
    assert str(s) == "RRPR (link 2: beta)"
    assert str(Structure.of("RR", LINK)) == "RR"  # defaults only: the plain kinds
    assert s == Structure("RRPR", ("dh", "beta", "dh", "dh"), LINK)
    assert len({s, Structure.of("RRPR", LINK, {2: "beta"})}) == 1  # hashable, by value
    assert s.joints_with("beta") == (2,) and kinds_of(s) == "RRPR" and kinds_of("RP") == "RP"
    assert complete_parameter_count(s) == complete_parameter_count("RRPR")


@pytest.mark.parametrize("kinds,choices,match", [
    ("RR", ("dh",), "2 joints but 1 link choices"),
    ("RR", ("dh", "tilted"), "joint 2 is 'tilted'"),
    ("RrR", ("dh", "dh", "dh"), "Structure, not lower-case"),
    ("", (), "at least one joint"),
])
def test_bad_structures_name_what_is_wrong(kinds, choices, match):
    with pytest.raises(StructureError, match=match):
        Structure(kinds, choices, LINK)


def test_chosen_joints_must_exist():
    with pytest.raises(StructureError, match="no joint 3"):
        Structure.of("RR", LINK, {3: "beta"})
    with pytest.raises(StructureError, match="no joint 0"):
        Structure.of("RR", LINK, {0: "beta"})


def test_a_joint_choice_needs_distinct_options():
    with pytest.raises(ValueError):
        JointChoice("link", ("dh", "dh"))
    assert LINK.default == "dh"
