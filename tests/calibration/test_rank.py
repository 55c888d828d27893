"""Rank decisions of ``kinmodels/calibration/rank.py``: on matrices whose answer is known by
construction, on the Kinova's Mooring Jacobian (where unit-column scaling once turned round-off
into a 31st direction), and over every built-in model and catalogue robot, where the decision
must not move under a permutation of the columns, a rescaling of each parameter's unit, the
Jacobian's method (analytic, complex step, central differences) or a 1e-15 move of the
parameters.
The default run checks each model on two of the robots (a higher-pair model, 144 parameters,
on one); ``pytest -m slow`` checks every model on every robot.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration.identification import (
    RANK_RTOL,
    identification_jacobian,
    length_scales,
    numerical_rank,
    random_configurations,
)
from kinmodels.calibration.rank import (
    COLUMN_NOISE_RTOL,
    column_noise,
    needs_moved_jacobian,
    perturbed_parameters,
    rank_decision,
    round_off_columns,
)
from kinmodels.kinematics.structure import complete_parameter_count
from kinmodels.model.bound import bind_inputs

ROBOTS = ["puma560", "ur5", "ur10", "kinova", "z1", "panda", "so100"]
#: Unit rescalings of the invariance test: each parameter's unit multiplied by 10^u, u uniform
#: in [-3, 3] (metres to millimetres or kilometres, radians to milliradians).
UNIT_DECADES = 3.0
#: Twice as many pose rows as parameters for every lower-pair model (48 at most, as the
#: harness draws); the 144-parameter higher-pair models then have 96 rows and a rank bounded
#: by them, which still shows a column wrongly set to zero or a spurious direction.
CONFIGURATIONS = 16


def _with_singular_values(rng, m, s):
    k = len(s)
    u, _ = np.linalg.qr(rng.standard_normal((m, k)))
    v, _ = np.linalg.qr(rng.standard_normal((k, k)))
    return u @ np.diag(s) @ v.T


# ----------------------------------------------------------------------------- constructed
def test_a_clear_gap_is_decided():
    a = _with_singular_values(np.random.default_rng(0), 30, [3, 2, 1, 0.5, 1e-15, 0])
    d = rank_decision(a)
    assert (d.rank, d.low, d.high, d.ambiguous) == (4, 4, 4, False)
    assert d.near_tolerance() == []


@pytest.mark.parametrize("value", [3e-9, 3e-10])
def test_a_singular_value_near_the_tolerance_is_ambiguous(value):
    """Orthogonal unit columns, one tilted into another's direction by ``value``: its singular
    value relative to the largest is ~value/2, within RANK_MARGIN of RANK_RTOL, so low and
    high differ."""
    a = np.zeros((8, 5))
    a[:4, :4] = np.eye(4)
    a[0, 4], a[4, 4] = 1.0, value
    d = rank_decision(a)
    assert d.ambiguous and (d.low, d.high) == (4, 5)
    assert d.rank == (5 if value / 2 > RANK_RTOL else 4)
    (near,) = d.near_tolerance()
    assert near == pytest.approx(value / 2, rel=0.05)  # relative to the largest, sqrt(2)
    assert d.to_dict()["ambiguous"] is True


def test_a_noisy_column_is_weak_whatever_its_norm():
    """A column that moves by 1e-4 of itself under the perturbation is round-off, even at the
    norm of the others; a column of 1e-8 of the others' norm that does not move is genuine."""
    rng = np.random.default_rng(1)
    a = rng.standard_normal((40, 5))
    a[:, 4] = a[:, 0] + 1e-6 * rng.standard_normal(40)  # a near-copy, 1e-6 apart
    a[:, 3] *= 1e-8
    moved = a.copy()
    moved[:, 4] += 1e-4 * np.linalg.norm(a[:, 4]) * rng.standard_normal(40) / np.sqrt(40)
    noise = column_noise(a, moved)
    assert noise[4] > COLUMN_NOISE_RTOL and np.all(noise[:4] == 0)
    d = rank_decision(a, moved)
    assert d.weak == (4,) and d.rank == 4 and not d.ambiguous
    # without the moved Jacobian only the norms decide: both count
    assert rank_decision(a).rank == 5 and rank_decision(a).weak == ()
    a[:, 2] *= 1e-12  # below ZERO_COLUMN_RTOL: zero by its norm, though it does not move
    moved[:, 2] *= 1e-12
    assert column_noise(a, moved)[2] == 0
    assert 2 in rank_decision(a, moved).weak and 2 in rank_decision(a).weak


def test_a_column_near_the_noise_bound_is_named_and_makes_the_decision_ambiguous():
    """A near-copy column (a direction of its own, singular value ~1e-3) whose noise is
    2e-8, within RANK_MARGIN of COLUMN_NOISE_RTOL: kept at the bound, zero at the low count:
    ambiguous, and the column named, though no singular value is near the tolerance."""
    rng = np.random.default_rng(2)
    a = rng.standard_normal((40, 4))
    a[:, 3] = a[:, 0] + 1e-3 * rng.standard_normal(40)
    moved = a.copy()
    moved[:, 3] *= 1 + 2e-8
    d = rank_decision(a, moved)
    assert (d.rank, d.low, d.high) == (4, 3, 4) and d.ambiguous
    assert d.near_bound == (3,) and d.near_tolerance() == []


def test_only_small_columns_need_the_moved_jacobian():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((30, 4))
    a[:, 3] = 0.0  # an exact zero is zero: no round-off to show
    assert not needs_moved_jacobian(a)
    a[:, 2] *= 1e-4
    assert needs_moved_jacobian(a)


def test_a_jacobian_with_nan_has_no_rank():
    a = np.eye(3)
    bad = a.copy()
    bad[1, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        rank_decision(bad, a)


def test_a_zero_column_is_weak_and_empty_input_is_rank_zero():
    a = np.eye(4)[:, [0, 1, 2, 3, 3]]
    a[:, 4] = 0.0
    assert column_noise(a, a)[4] == np.inf
    assert rank_decision(a, a).weak == (4,)
    d = rank_decision(np.zeros((0, 3)))
    assert (d.rank, d.low, d.high, d.weak) == (0, 0, 0, (0, 1, 2))
    with pytest.raises(ValueError, match="do not compare"):
        column_noise(a, a[:, :3])


def test_perturbed_parameters_move_zeros_by_their_scale():
    p = np.array([0.0, 2.0, 0.0, -3.0])
    moved = perturbed_parameters(p, np.array([0.5, 1.0, 1.0, 1.0]), np.random.default_rng(0))
    step = np.abs(moved - p)
    assert step == pytest.approx(1e-15 * np.array([0.5, 2.0, 1.0, 3.0]), rel=0.3)  # ulps
    assert np.all(step > 0)


# ----------------------------------------------------------------------------- Kinova
def _with_inputs(model, structure, rng, count=CONFIGURATIONS):
    """``model`` with per-reading inputs of a loaded arm bound (:func:`bind_inputs`) for
    ``count`` readings: torques of tens of N m, both approach directions, 15 .. 35 degC;
    ``model`` if it needs none."""
    n = len(model.joint_kinds(structure))
    values = {"torque": rng.normal(0.0, 20.0, (count, n)),
              "direction": rng.choice([-1.0, 1.0], (count, n)),
              "temperature": rng.uniform(15.0, 35.0, count)}
    return bind_inputs(model, structure, {name: values[name]
                                          for name in model.required_inputs(structure)})


def _jacobians(model, chain, method, seed=0, params=None):
    """The identification Jacobian ``(CONFIGURATIONS * 6, k)`` at the robot's parameters (or
    ``params``) and at a few-ulp move of them, at the same random readings."""
    structure = model.structure_for(chain)
    length = chain.characteristic_length()
    p = model.from_screw(chain) if params is None else params
    rng = np.random.default_rng(seed)
    q = random_configurations(model.joint_kinds(structure), CONFIGURATIONS, length, rng)
    bound = _with_inputs(model, structure, rng)
    moved = perturbed_parameters(p, length_scales(model, structure, length), rng)
    return [identification_jacobian(bound, x, q, structure, length=length, method=method)
            for x in (p, moved)]


@pytest.fixture(scope="module")
def kinova_mooring(registry):
    """Mooring, the Kinova's chain and ``pair(method)``: :func:`_jacobians` there, computed
    once per method for the module's tests; read-only, as the tests share them."""
    model, chain = registry.model("mooring"), registry.robot("kinova").chain()
    pairs = {}

    def pair(method):
        if method not in pairs:
            pairs[method] = _jacobians(model, chain, method)
            for array in pairs[method]:
                array.setflags(write=False)
        return pairs[method]

    return model, chain, pair


@pytest.mark.parametrize("method", ["analytic", "complex-step", "central"])
def test_kinova_mooring_is_rank_30_by_every_jacobian(kinova_mooring, method):
    """Mooring on the Kinova: r6_z and u6_z are structural zeros left at ~1e-11 by the axes'
    1e-12-level components. Scaled to unit norm by the old rule (zero below 1e-11 only),
    their round-off posed as a 31st direction; as weak columns they do not."""
    model, chain, pair = kinova_mooring
    jac, moved = pair(method)
    d = rank_decision(jac, moved)
    assert (d.rank, d.ambiguous) == (30, False) == (complete_parameter_count("RRRRRR"), False)
    names = model.parameter_names(model.structure_for(chain))
    assert {"r6_z", "u6_z"} <= {names[i] for i in d.weak}
    # the gap is clear: the 30th singular value is O(0.1), the 31st round-off
    assert d.singular_values[29] > 1e-2 and d.singular_values[30] < 1e-12


def test_kinova_mooring_old_rule_was_the_amplification(kinova_mooring):
    """The mechanism, shown: with columns zeroed only below 1e-11 of the largest, one of the
    ~1.1e-11 structural zeros is scaled up and its round-off counts as a direction (rank 31
    for one Jacobian at least); with the noisy columns zeroed, no Jacobian exceeds 30."""
    old = []
    for method in ("analytic", "complex-step"):
        jac, moved = kinova_mooring[2](method)
        old.append(numerical_rank(jac)[0])  # by norms alone: ZERO_COLUMN_RTOL
        assert numerical_rank(jac, weak=round_off_columns(jac, moved))[0] == 30
    assert max(old) > 30


# ----------------------------------------------------------------------------- invariance
def _methods(model, chain):
    structure = model.structure_for(chain)
    p = model.from_screw(chain)
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (2, chain.n))
    bound = _with_inputs(model, structure, np.random.default_rng(0), count=2)
    auto = identification_jacobian(bound, p, q, structure, return_method=True)[1].method
    # complex step is a Jacobian of this model only where the harness's check admits it
    return {"analytic": ["analytic", "complex-step", "central"],
            "complex-step": ["complex-step", "central"], "central": ["central"]}[auto]


def _consistent(decisions):
    """Equal ranks; or, where they differ, one decision is ambiguous and the counts overlap."""
    ranks = {d.rank for d in decisions}
    if len(ranks) == 1:
        return True
    return (any(d.ambiguous for d in decisions)
            and max(d.low for d in decisions) <= min(d.high for d in decisions))


@pytest.mark.parametrize("slot", [0, 1])
def test_rank_is_invariant(registry, model_names, not_higher_pair_name, slot):
    """Each model on two robots, rotating through the catalogue so that every robot is
    checked by four models or more; the whole grid is test_rank_is_invariant_everywhere."""
    i = model_names["not_higher_pair_name"].index(not_higher_pair_name)
    check_invariance(registry, not_higher_pair_name, ROBOTS[(i + 3 * slot) % len(ROBOTS)])


def test_rank_is_invariant_with_higher_pairs(registry, model_names, higher_pair_name):
    """Each higher-pair model on one robot, each on another (a cell costs ~5 s)."""
    i = model_names["higher_pair_name"].index(higher_pair_name)
    check_invariance(registry, higher_pair_name, ROBOTS[(2 * i + 1) % len(ROBOTS)])


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS)
def test_rank_is_invariant_everywhere(registry, registered_name, robot):
    check_invariance(registry, registered_name, robot)


def check_invariance(registry, name, robot):
    model, chain = registry.model(name), registry.robot(robot).chain()
    structure = model.structure_for(chain)
    rng = np.random.default_rng(7)
    decisions, methods = {}, _methods(model, chain)
    for method in methods:
        pair = _jacobians(model, chain, method)
        decisions[method] = rank_decision(*pair)
        if method == methods[0]:  # the Jacobian the harness uses ("auto")
            jac, moved = pair
    base = decisions[methods[0]]
    k = jac.shape[1]
    perm = rng.permutation(k)
    decisions["permuted"] = rank_decision(jac[:, perm], moved[:, perm])
    # the same physical move in other units: every column, and its change, rescaled alike
    units = 10.0 ** rng.uniform(-UNIT_DECADES, UNIT_DECADES, k)
    decisions["units"] = rank_decision(jac * units, moved * units)
    p = model.from_screw(chain)
    nearby = perturbed_parameters(p, length_scales(model, structure,
                                                   chain.characteristic_length()), rng)
    decisions["perturbed"] = rank_decision(*_jacobians(model, chain, "auto", params=nearby))
    assert _consistent(list(decisions.values())), (
        name, robot, {m: d.to_dict() for m, d in decisions.items()})
    # measured over this catalogue: every decision of an exact Jacobian is clear and all
    # agree; central differences (round-off ~1e-13 / h) may leave the SO-100's structural
    # zeros of 5e-6 within the window, and are then reported ambiguous, never just different
    exact = {m: d for m, d in decisions.items() if m != "central" or base is d}
    assert all(not d.ambiguous and d.rank == base.rank for d in exact.values()), (
        name, robot, {m: (d.rank, d.low, d.high) for m, d in decisions.items()})
    if model.category == "lower-pair":  # never above the seed's C (POE: its measured beyond)
        kinds = model.joint_kinds(structure)
        beyond = 2 * kinds.count("R") + 4 * kinds.count("P") if name == "poe" else 0
        assert base.rank <= complete_parameter_count(kinds) + beyond
    # where no column is small, the Jacobian itself stands for the moved one (as the harness
    # and calibration do): the same decision
    if not needs_moved_jacobian(jac):
        assert rank_decision(jac, jac).rank == base.rank
    # the weak columns are the same whatever the units or the column order
    auto = rank_decision(jac, moved)
    assert decisions["units"].weak == auto.weak
    assert sorted(int(i) for i in perm[list(decisions["permuted"].weak)]) == list(auto.weak)
