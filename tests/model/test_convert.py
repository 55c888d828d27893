"""Tests of kinmodels/model/convert.py: the same robot in another convention, a chain or a URDF."""

import itertools

import numpy as np
import pytest

from kinmodels.errors import ExtractionError, StructureError
from kinmodels.kinematics.chain import Chain, Joint, forward_kinematics
from kinmodels.kinematics.screw import rot_x, rot_z
from kinmodels.model.convert import (
    CONVERT_TOLERANCE,
    Table,
    check_readings,
    convert,
    parse_structure,
    structure_text,
)

#: Round trips are exact up to round-off: every pair of lower-pair conventions on the catalogue
#: robots agrees to ~5e-15 L (measured); the requirement is the tool's own tolerance, 1e-9 L.
ROUND_TRIP_TOL = CONVERT_TOLERANCE
#: Fewer readings than the CLI's 64 keep 7 robots x 55 round trips fast; a wrong parameter shows at
#: almost every reading.
PAIR_SAMPLES = 8
CATALOGUE = ("kinova", "panda", "puma560", "so100", "ur10", "ur5", "z1")


def lower_pair_models(registry):
    return [registry.model(n) for n in sorted(registry.models)
            if registry.model(n).inapplicable_properties() == {}]


def test_the_lower_pair_conventions_include_whitney(registry):
    names = {m.name for m in lower_pair_models(registry)}
    assert {"dh", "mdh", "hayati", "cpc", "poe", "whitney"} <= names


@pytest.mark.parametrize("robot", CATALOGUE)
def test_round_trips_between_every_pair_of_conventions(registry, robot):
    chain = registry.robot(robot).chain()
    models = lower_pair_models(registry)
    tables = {m.name: Table(m, m.from_screw(chain), m.structure_for(chain)) for m in models}
    q = check_readings(chain, 4)
    expected = forward_kinematics(chain, q)
    # a -> b -> a for each unordered pair converts in both directions (b's table of the same
    # robot is a's round trip's middle leg)
    for a, b in itertools.combinations(models, 2):
        there = convert(tables[a.name], b, samples=PAIR_SAMPLES)
        back = convert(Table(b, there.params, there.structure), a, samples=PAIR_SAMPLES)
        for c in (there, back):
            assert c.position_deviation <= ROUND_TRIP_TOL, (robot, a.name, b.name)
            assert c.rotation_deviation <= ROUND_TRIP_TOL, (robot, a.name, b.name)
        # the round trip returns the source's own extraction of the same robot
        assert np.allclose(a.forward(back.params, q, back.structure), expected,
                           atol=ROUND_TRIP_TOL * chain.characteristic_length())


def _tilted(chain: Chain, tilts: dict) -> Chain:
    joints = list(chain.joints)
    for i, rot in tilts.items():
        j = joints[i]
        joints[i] = Joint(j.kind, rot[:3, :3] @ j.axis, j.point, j.name)
    return Chain(tuple(joints), chain.tool)


#: A factory calibration of a UR10: joints 2 and 3 tilted by 1e-4..1e-3 rad, mostly in the
#: plane of the parallel axes 2, 3, 4 (where DH's common normals run off).
FACTORY_TILTS = {1: rot_z(2e-4) @ rot_x(1e-4), 2: rot_z(-1e-3) @ rot_x(-5e-5)}
#: The CPC parameters of the calibrated arm differ from the nominal ones by the calibration
#: itself: line shifts of ~L x tilt = 0.6 mm and direction components of ~1e-3. 2 mm and 2e-3
#: bound that with margin; DH's d values change by hundreds of metres instead.
CPC_LENGTH_CHANGE = 2e-3
CPC_DIRECTION_CHANGE = 2e-3


def factory_calibrated_ur10_dh(registry):
    """``(nominal chain, calibrated chain, DH parameters of the calibrated arm)``."""
    nominal = registry.robot("ur10").chain()
    calibrated = _tilted(nominal, FACTORY_TILTS)
    return nominal, calibrated, registry.model("dh").from_screw(calibrated)


def test_factory_dh_table_with_huge_offsets_converts_to_millimetre_cpc(registry):
    dh, cpc = registry.model("dh"), registry.model("cpc")
    nominal, calibrated, p_dh = factory_calibrated_ur10_dh(registry)
    names = dh.parameter_names("RRRRRR")
    d = np.array([p_dh[names.index(f"d{i}")] for i in range(1, 7)])
    assert np.max(np.abs(d)) > 100.0  # the DH table of the calibrated arm: hundreds of metres
    result = convert(Table(dh, p_dh, "RRRRRR"), cpc)
    assert result.within_tolerance
    assert result.position_deviation <= CONVERT_TOLERANCE
    structure = cpc.structure_for(nominal)
    assert result.structure == structure
    change = result.params - cpc.from_screw(nominal)
    units = np.array(cpc.parameter_units(structure))
    rad = units == "rad"  # angles compare modulo a full turn
    change[rad] = np.angle(np.exp(1j * change[rad]))
    assert np.max(np.abs(change[units == "m"])) <= CPC_LENGTH_CHANGE
    assert 1e-5 < np.max(np.abs(change[units == "m"]))  # the calibration shows, in mm
    assert np.max(np.abs(change[units != "m"])) <= CPC_DIRECTION_CHANGE


def test_a_convention_that_cannot_express_the_robot_refuses(registry):
    # axes 2 and 3 of a UR10 tilted by 1e-10 rad in their plane: DH's common normal is
    # ~6e9 m away and its parameters cannot reproduce the arm to 1e-9 L in doubles
    nominal = registry.robot("ur10").chain()
    chain = _tilted(nominal, {2: rot_z(1e-10)})
    with pytest.raises(ExtractionError, match="cannot convert to 'dh'.*exactly"):
        convert(chain, registry.model("dh"))
    assert convert(chain, registry.model("cpc")).within_tolerance  # CPC is proportional


@pytest.mark.parametrize("target", ["chain", "urdf"])
def test_chain_and_urdf_outputs_are_checked_as_written(registry, target):
    chain = registry.robot("puma560").chain()
    result = convert(chain, target, urdf_name="puma")
    assert result.within_tolerance and result.params is None
    assert ("<robot" in result.text) == (target == "urdf")


def test_bad_target_and_source():
    with pytest.raises(ValueError, match="expected a Model or one of"):
        convert(Chain.from_arrays("R", [[0, 0, 1]]), "table")
    with pytest.raises(TypeError, match="Table or a Chain"):
        convert({"theta1": 0.0}, "chain")


def test_structure_text_round_trips(registry):
    hayati, cpc, dh = registry.model("hayati"), registry.model("cpc"), registry.model("dh")
    s = parse_structure(hayati, "RRR:1=beta")
    assert s == hayati.make_structure("RRR", {1: "beta"})
    assert structure_text(s) == "RRR:1=beta"
    assert parse_structure(hayati, str(s)) == s  # the printed form "RRR (link 1: beta)"
    assert parse_structure(dh, "RPR") == "RPR" and structure_text("RPR") == "RPR"
    assert parse_structure(cpc, "RR") == cpc.make_structure("RR")
    for bad, match in (("RRR:1beta", "JOINT=OPTION"), ("RRR:x=beta", "JOINT=OPTION"),
                       ("RRR:1=nope", "not one of"), ("RXR", "'X'")):
        with pytest.raises(StructureError, match=match):
            parse_structure(hayati, bad)
    with pytest.raises(StructureError, match="no per-joint choice"):
        parse_structure(dh, "RR:1=beta")
