"""Simulated calibration data: the true robot, its errors, the readings and their noise."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration.simulate import chain_with_offsets, perturbed_chain, simulate
from kinmodels.errors import ParameterError
from kinmodels.kinematics.chain import forward_kinematics
from kinmodels.robots import BY_NAME

#: FK identities below are exact to round-off on a ~1 m arm.
FK_TOL = 1e-12


@pytest.fixture(scope="module")
def puma():
    return BY_NAME["puma560"].chain()


def test_chain_with_offsets_moves_the_zero(puma):
    rng = np.random.default_rng(0)
    offsets = rng.uniform(-1, 1, 6)
    q = rng.uniform(-np.pi, np.pi, (20, 6))
    np.testing.assert_allclose(forward_kinematics(chain_with_offsets(puma, offsets), q),
                               forward_kinematics(puma, q + offsets), atol=FK_TOL)


def test_errors_have_their_stated_size(puma):
    true, offsets = perturbed_chain(puma, np.random.default_rng(1), length_error=1e-3,
                                    angle_error=2e-3)
    np.testing.assert_allclose(np.abs(offsets), 2e-3)
    # undo the offsets: what remains is the displacement of the axes and the tool
    undone = chain_with_offsets(true, -offsets)
    tilt = np.arccos(np.clip(np.sum(undone.axes * puma.axes, axis=1), -1, 1))
    np.testing.assert_allclose(tilt, 2e-3, rtol=1e-6)
    tool_shift = np.linalg.norm(undone.tool[:3, 3] - puma.tool[:3, 3])
    assert tool_shift == pytest.approx(1e-3, rel=1e-6)


def test_noise_free_readings_are_the_true_robot(puma):
    markers = {"a": [0.1, 0, 0], "b": [0, 0.1, 0.02]}
    sim = simulate(puma, count=7, test_count=3, position_noise=0.0, kind="pose",
                   markers=markers, seed=4)
    meas = sim.measurements
    assert meas.count == 20 and meas.marker_ids == ("a", "b")
    assert meas.markers[:4].tolist() == ["a", "b", "a", "b"]  # one configuration's rows adjacent
    assert meas.sets.tolist().count("test") == 6
    poses = forward_kinematics(sim.true_chain, meas.q)
    offsets = np.array([markers[m] for m in meas.markers.tolist()])
    expected = poses[:, :3, 3] + np.einsum("nij,nj->ni", poses[:, :3, :3], offsets)
    np.testing.assert_allclose(meas.positions, expected, atol=FK_TOL)
    np.testing.assert_allclose(meas.rotations(), poses[:, :3, :3], atol=FK_TOL)


def test_noise_has_its_stated_size_and_configurations_respect_limits(puma):
    limits = np.tile([-0.5, 1.0], (6, 1))
    sim = simulate(puma, count=4000, position_noise=1e-4, orientation_noise=0.0, kind="point",
                   limits=limits, seed=2)
    clean = simulate(puma, count=4000, position_noise=0.0, kind="point", limits=limits, seed=2)
    noise = sim.measurements.positions - clean.measurements.positions
    # 12000 samples: the sample standard deviation is within 3% of the truth (about 5 sigma)
    assert np.std(noise) == pytest.approx(1e-4, rel=0.03)
    q = sim.measurements.q
    assert np.all(q >= -0.5) and np.all(q <= 1.0)


def test_seeded_and_validated(puma):
    a = simulate(puma, count=5, seed=9).measurements
    b = simulate(puma, count=5, seed=9).measurements
    np.testing.assert_array_equal(a.positions, b.positions)
    with pytest.raises(ParameterError, match="position_noise"):
        simulate(puma, position_noise=-1.0)
    with pytest.raises(ParameterError, match="limits"):
        simulate(puma, limits=np.zeros((5, 2)))


def test_non_geometric_truth_is_the_documented_formula(puma):
    """Noise-free readings of a robot with compliance, backlash and thermal growth are the
    true chain at q - c tau - (b/2) d, positions grown by 1 + alpha (T - 20); the inputs
    (payload per set, directions, temperature) are recorded with the readings."""
    def torques(q, mass, com):  # any function of the readings and payload will do here
        return np.cos(q) * 50.0 + mass[:, None] * (1.0 + com[:, :1])

    c = np.full(6, 2e-6)
    b = np.full(6, 1e-4)
    sim = simulate(puma, count=5, test_count=4, position_noise=0.0, kind="pose", seed=3,
                   compliance=c, backlash=b, torques=torques, payload=(5.0, np.zeros(3)),
                   test_payload=(1.0, np.array([0.1, 0, 0])), temperature=(10.0, 30.0),
                   expansion=1.2e-5)
    meas = sim.measurements
    inp = meas.inputs
    assert inp["payload_mass"].tolist() == [5.0] * 5 + [1.0] * 4
    assert set(np.unique(inp["direction"])) == {-1.0, 1.0}
    q_true = meas.q - c * torques(meas.q, inp["payload_mass"], inp["payload_com"]) \
        - 0.5 * b * inp["direction"]
    poses = forward_kinematics(sim.true_chain, q_true)
    grow = 1 + 1.2e-5 * (inp["temperature"] - 20.0)
    np.testing.assert_allclose(meas.positions, poses[:, :3, 3] * grow[:, None], atol=FK_TOL)
    np.testing.assert_allclose(meas.rotations(), poses[:, :3, :3], atol=FK_TOL)
    assert sim.nongeometric["expansion"] == 1.2e-5


def test_non_geometric_options_are_validated(puma):
    with pytest.raises(ParameterError, match="torques"):
        simulate(puma, count=3, compliance=np.full(6, 1e-6))
    with pytest.raises(ParameterError, match="backlash"):
        simulate(puma, count=3, backlash=np.full(5, 1e-4))
    with pytest.raises(ParameterError, match="payload"):
        simulate(puma, count=3, payload=(-1.0, np.zeros(3)))


def test_options_that_cannot_apply_are_refused_not_dropped(registry, tmp_path):
    from click.testing import CliRunner

    from kinmodels.cli.main import main
    from kinmodels.errors import ParameterError

    chain = registry.robot("ur10").chain()
    with pytest.raises(ParameterError, match="plane contacts .*: compliance, torques cannot"):
        simulate(chain, kind="plane", compliance=np.full(6, 1e-6), torques=lambda q: q)
    with pytest.raises(ParameterError, match=r"position_noise 2 exceeds 1.22 m, the robot's "
                                             r"size: a unit mistake"):
        simulate(chain, position_noise=2.0)
    runner = CliRunner()
    base = ["simulate", "--robot", "ur10", "--count", "5"]
    for extra, words in ((["-o", str(tmp_path / "a.txt")], "must end in .csv or .json"),
                         (["-o", str(tmp_path / "a.csv"), "--planes", "4"],
                          "--planes: the planes of --kind plane"),
                         (["-o", str(tmp_path / "a.csv"), "--kind", "point", "--marker",
                           "m=0,0,0.1,0,0,1"], "measured by pose readings only")):
        res = runner.invoke(main, base + extra)
        assert res.exit_code == 2 and words in res.output, (extra, res.output)
    assert not list(tmp_path.iterdir())


def test_a_simulation_larger_than_the_machine_is_refused_before_drawing(registry):
    """Called from Python (the command line checks the same before it calls), a billion
    readings were a 2.7 TiB allocation and a MemoryError."""
    from kinmodels.calibration.simulate import simulate
    from kinmodels.errors import ParameterError

    with pytest.raises(ParameterError, match="readings would need about .* of memory"):
        simulate(registry.robot("puma560").chain(), count=10**9)
