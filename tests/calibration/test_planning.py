"""Planning: the exchange improves on the greedy start where it must, the index reported is the
index of the configurations returned, and ``kinmodels plan`` writes them."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration.identification import identification_jacobian
from kinmodels.calibration.observability import observability_indices
from kinmodels.calibration.planning import (
    candidate_configurations,
    choose_configurations,
    plan_configurations,
)
from kinmodels.errors import ParameterError, ShapeError
from kinmodels.kinematics.screw import trans_x, trans_y

#: The index of a set recomputed from scratch (a new Jacobian, an SVD instead of eigenvalues
#: of the information matrix) agrees to round-off of eigenvalues of a ~30x30 information
#: matrix, ~1e-14 relative; 1e-9 leaves margin.
RECOMPUTE_RTOL = 1e-9


def outer_blocks(vectors):
    v = np.asarray(vectors, dtype=float)[:, None, :]
    return np.swapaxes(v, 1, 2) @ v


def test_exchange_escapes_the_greedy_trap():
    # greedy takes the longest vector first and then cannot do better than det 0.72;
    # the best pair is the two unit axes (det 1), reachable by one exchange
    blocks = outer_blocks([1.2 * np.array([1, 1]) / np.sqrt(2), [1, 0], [0, 1]])
    greedy, chosen, swaps = choose_configurations(blocks, 2, "D")
    assert 0 in greedy
    assert sorted(chosen.tolist()) == [1, 2] and swaps >= 1
    det = lambda rows: np.linalg.det(blocks[rows].sum(axis=0))  # noqa: E731
    assert det(greedy) == pytest.approx(0.72) and det(chosen) == pytest.approx(1.0)


def test_choosing_every_candidate_needs_no_exchange():
    blocks = outer_blocks(np.random.default_rng(0).normal(size=(5, 3)))
    greedy, chosen, swaps = choose_configurations(blocks, 5, "O1")
    assert sorted(chosen.tolist()) == list(range(5)) and swaps == 0


@pytest.fixture(scope="module")
def puma_job(registry):
    reg = registry
    model = reg.model("dh")
    chain = reg.robot("puma560").chain()
    chain = chain.with_tool(chain.tool @ trans_x(0.05) @ trans_y(0.03))  # a point off the flange
    rng = np.random.default_rng(7)
    cand = candidate_configurations([[-np.pi, np.pi]] * chain.n, 120, rng)
    return model, model.from_screw(chain), model.structure_for(chain), cand, chain


@pytest.mark.parametrize("index", ["O1", "O2", "O3", "O4", "O5"])
def test_the_plan_beats_random_and_greedy_and_reports_its_own_index(puma_job, index):
    model, params, structure, cand, chain = puma_job
    plan = plan_configurations(model, params, structure, cand, 12, index=index,
                               measurement="position", seed=3)
    assert plan.after[index] >= plan.greedy[index]
    assert plan.after[index] > 1.05 * plan.before[index]  # random 12 are clearly worse
    assert plan.configurations.shape == (12, 6) and len(set(plan.chosen.tolist())) == 12
    np.testing.assert_array_equal(plan.configurations, cand[plan.chosen])

    # recompute the index of the chosen and of the random set from scratch, scaling columns
    # by their RMS over the candidates as the planner does
    length = chain.characteristic_length()
    names = model.parameter_names(structure)
    cols = [names.index(p) for p in plan.parameters]
    full = identification_jacobian(model, params, cand, structure, length=length,
                                   measurement="position")[:, cols]
    scales = np.linalg.norm(full, axis=0) / np.sqrt(len(cand))
    for rows, reported in ((plan.chosen, plan.after), (plan.random_chosen, plan.before)):
        jac = identification_jacobian(model, params, cand[rows], structure, length=length,
                                      measurement="position")[:, cols]
        again = observability_indices(jac, scales=scales, rows_per_configuration=3)
        assert again[index] == pytest.approx(reported[index], rel=RECOMPUTE_RTOL)
    assert plan.std_after.shape == (len(plan.parameters),)
    assert np.all(np.isfinite(plan.std_after)) and np.all(plan.std_after > 0)
    # the held parameters are exactly the ones not scored, none twice
    assert sorted(plan.held + plan.parameters) == sorted(names)


def test_a_d_optimal_plan_shrinks_the_predicted_uncertainty(puma_job):
    model, params, structure, cand, _ = puma_job
    plan = plan_configurations(model, params, structure, cand, 12, index="O1",
                               measurement="position", seed=3)
    # D-optimality (O1) maximises det(J^T J), so the geometric mean of the variances falls
    assert np.mean(np.log(plan.std_after)) < np.mean(np.log(plan.std_before))


def test_bad_requests_are_typed_errors(puma_job):
    model, params, structure, cand, _ = puma_job
    with pytest.raises(ParameterError, match="unknown observability index 'O9'"):
        plan_configurations(model, params, structure, cand, 12, index="O9")
    with pytest.raises(ShapeError, match="choose k >="):
        plan_configurations(model, params, structure, cand, 2)
    with pytest.raises(ShapeError, match=r"shape \(N, 6\)"):
        plan_configurations(model, params, structure, cand[:, :5], 12)
    with pytest.raises(ShapeError, match="between 1 and the 120"):
        plan_configurations(model, params, structure, cand, 500)
    with pytest.raises(ShapeError, match="lower <= upper"):
        candidate_configurations([[1.0, -1.0]], 5, np.random.default_rng(0))


def test_candidates_lie_within_the_limits():
    limits = np.array([[-1.0, 0.5], [0.2, 0.3], [-3.0, 3.0]])
    q = candidate_configurations(limits, 500, np.random.default_rng(1))
    assert np.all(q >= limits[:, 0]) and np.all(q <= limits[:, 1])


def test_plan_command_rejects_too_few_configurations_and_writes_nothing(tmp_path):
    from click.testing import CliRunner

    from kinmodels.cli.main import main

    bad = tmp_path / "none.csv"
    res = CliRunner().invoke(main, ["plan", "mdh", "--robot", "panda", "-k", "2", "-o",
                                    str(bad)])
    assert res.exit_code == 2 and "choose k >=" in res.output and not bad.exists()


def test_plan_command_takes_a_urdf_and_its_limits(tmp_path):
    from click.testing import CliRunner

    from kinmodels.cli.main import main
    from kinmodels.io.robot_data import robots_directory

    urdf = robots_directory() / "z1_description/urdf/z1.urdf"
    out = tmp_path / "z1.csv"
    res = CliRunner().invoke(main, ["plan", "poe", "--urdf", str(urdf), "--tip", "link06",
                                    "-k", "12", "--candidates", "60", "-o", str(out)])
    assert res.exit_code == 0, res.output
    q = np.loadtxt(out, delimiter=",", skiprows=1)
    assert q.shape == (12, 6)
    assert q[:, 1].min() >= 0.0 and q[:, 1].max() <= 2.967  # joint2's URDF limits
    res = CliRunner().invoke(main, ["plan", "poe", "--urdf", str(urdf), "-k", "12", "-o",
                                    str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and "needs --tip" in res.output


def test_plan_noise_takes_units_like_calibrate(tmp_path):
    from click.testing import CliRunner

    from kinmodels.cli.main import main

    out = tmp_path / "poses.csv"
    args = ["plan", "mdh", "--robot", "puma560", "-k", "8", "--candidates", "40", "-o", str(out)]
    with_units = CliRunner().invoke(main, args + ["--position-noise", "0.05mm",
                                                  "--rotation-noise", "0.01deg"])
    bare = CliRunner().invoke(main, args + ["--position-noise", "5e-5",
                                            "--rotation-noise", str(np.deg2rad(0.01))])
    assert with_units.exit_code == 0 and bare.exit_code == 0, with_units.output
    assert with_units.output == bare.output  # the same noise, so the same predictions
    zero = CliRunner().invoke(main, args + ["--position-noise", "0mm"])
    assert zero.exit_code == 2 and "--position-noise: must be positive" in zero.output
