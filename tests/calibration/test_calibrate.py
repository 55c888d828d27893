"""Calibration: the exact Jacobian, identifiability, the fit, uncertainty, validation, and the
issue's acceptance job (simulated PUMA 560, full pose, dh and mdh)."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
from kinmodels.calibration.problem import Problem
from kinmodels.calibration.simulate import simulate
from kinmodels.errors import CalibrationError, MeasurementFileError
from kinmodels.robots import resolve_nominal

#: The acceptance job's noise: 0.05 mm per coordinate, and 5e-5 rad per rotation component
#: (the same noise at the PUMA's ~1 m reach).
SIGMA_P = 5e-5
SIGMA_R = 5e-5
#: Held-out position RMS may exceed the noise floor by 5% (the issue's criterion).
FLOOR_MARGIN = 0.05
#: Recovered unknowns within this many reported standard deviations of the truth.
Z_LIMIT = 3.0
#: Central differences of the residuals (step 1e-7 in L-scaled units) agree with the exact
#: Jacobian to ~1e-6 of the largest entry: truncation ~h^2 and cancellation ~eps/h.
JACOBIAN_RTOL = 1e-5
#: One tool point off the flange and off joint 6's axis, so that points see the tool's turn.
MARKER = {"1": [0.05, 0.0, 0.1]}



@pytest.fixture(scope="module")
def puma(registry):
    return registry.robot("puma560").chain()


def _job(chain, **kw):
    args = dict(count=100, test_count=100, position_noise=SIGMA_P, orientation_noise=SIGMA_R,
                kind="pose", seed=1, markers=MARKER)
    return simulate(chain, **(args | kw))


def _calibrated(model, nominal, meas, *, start=None, **options):
    """``model`` calibrated on ``meas`` from the ``nominal`` chain (or ``start``), with these
    :class:`FitOptions`."""
    return calibrate(CalibrationProblem.from_measurements(model, nominal, meas,
                                                          FitOptions(**options), start=start))


def _fit(registry, name, chain, meas, **kw):
    return _calibrated(registry.model(name), chain, meas, sigma_position=SIGMA_P,
                       sigma_orientation=SIGMA_R, markers=MARKER, **kw)


@pytest.mark.parametrize("name", ["dh", "mdh"])
def test_acceptance_puma_full_pose(registry, puma, name):
    """Held-out position RMS within 5% of sqrt(3) sigma and of the noise actually drawn (the
    true robot's own held-out error); every identified unknown within 3 reported standard
    deviations of the truth in the same gauge (the unknowns held at nominal are held in the
    truth too: the truth is the noise-free fit of 300 exact readings of the true robot)."""
    sim = _job(puma)
    result = _fit(registry, name, puma, sim.measurements)
    assert result.converged and len(result.identified) == 30  # 4R + 2P + 6 for 6R
    test = sim.measurements.subset(sim.measurements.sets == "test")
    drawn = np.sqrt(np.mean(np.sum(
        (test.positions - _job(puma, position_noise=0.0, orientation_noise=0.0)
         .measurements.subset(sim.measurements.sets == "test").positions) ** 2, axis=1)))
    after = result.validation_after.position_rms
    assert after <= (1 + FLOOR_MARGIN) * np.sqrt(3) * SIGMA_P
    assert after <= (1 + FLOOR_MARGIN) * drawn
    assert result.validation_before.position_rms > 20 * after  # the errors were real
    # axes 2 and 3 are parallel in the nominal, not in the truth: the DH lengths run off to
    # metres, and the diagnoses say why
    assert any("singularity of its parameters" in d for d in result.diagnoses)
    exact = _job(puma, position_noise=0.0, orientation_noise=0.0, count=300, test_count=0)
    truth = _fit(registry, name, puma, exact.measurements, free=list(result.identified),
                 fix=[e.name for e in result.estimates if e.status != "identified"])
    assert truth.residual_scale < 1e-6  # the model describes the true robot exactly
    z = [(result.estimate(n).value - truth.estimate(n).value) / result.estimate(n).std
         for n in result.identified]
    assert np.max(np.abs(z)) < Z_LIMIT


def test_exact_jacobian_matches_central_differences(registry, puma):
    sim = simulate(puma, count=6, kind="pose", markers={"a": [0.1, 0, 0], "b": [0, 0.1, 0]},
                   orientation_noise=1e-3, seed=5)
    model = registry.model("mdh")
    structure = model.structure_for(puma)
    prob = Problem(model, structure, sim.measurements, ("a", "b"), 1e-4, 1e-4)
    rng = np.random.default_rng(0)
    # per marker an offset and a rotation: poses see the marker's orientation
    x = np.concatenate([model.from_screw(puma), [0.1, -0.2, 0.3, 0.2, -0.1, 0.3],
                        rng.normal(scale=0.1, size=12)])
    jac, method = prob.jacobian(x)
    h = 1e-7
    num = np.stack([(prob.residuals(x + h * e) - prob.residuals(x - h * e)) / (2 * h)
                    for e in np.eye(x.size)], axis=1)
    assert method in ("analytic", "complex-step")
    assert np.max(np.abs(jac - num)) <= JACOBIAN_RTOL * np.max(np.abs(jac))


def test_parallel_axes_report_the_sum_and_free_swaps_the_held_one(registry, puma):
    # the nominal PUMA itself (axes 2 and 3 exactly parallel): DH cannot separate d2 and d3
    sim = _job(puma, count=30, test_count=0, true_chain=puma, seed=3)
    result = _fit(registry, "dh", puma, sim.measurements)
    held = result.held
    assert "d3" in held and "d2 + d3 only as a sum" in held["d3"]
    swapped = _fit(registry, "dh", puma, sim.measurements, free=["d3"])
    assert "d2" in swapped.held and "d3" in swapped.identified
    fixed = _fit(registry, "dh", puma, sim.measurements, fix=["a2"])
    assert fixed.estimate("a2").status == "fixed"
    assert fixed.estimate("a2").value == fixed.estimate("a2").nominal
    with pytest.raises(CalibrationError, match="did you mean 'theta2'"):
        _fit(registry, "dh", puma, sim.measurements, fix=["theta_2"])


def test_too_few_readings_says_how_many_are_needed(registry, puma):
    # from points, 30 less the tool's 3 rotations: 27 identifiable for a robot near the
    # nominal (the seed's count for position readings), so 10 readings; at the nominal
    # geometry itself (axes 2 and 3 exactly parallel) d3 adds nothing, and the fit of 10
    # readings starts from 26
    sim = _job(puma, count=9, test_count=0, kind="point")
    with pytest.raises(MeasurementFileError, match=r"has 27 identifiable .* need at least 10 "
                                                   r"readings \(3 equations each"):
        _fit(registry, "dh", puma, sim.measurements)
    enough = _fit(registry, "dh", puma, _job(puma, count=10, test_count=0,
                                             kind="point").measurements)
    assert enough.converged and len(enough.identified) >= 26


def test_robust_loss_lists_the_outliers(registry, puma):
    sim = _job(puma, kind="point", test_count=0, count=120)
    meas = sim.measurements
    bad = [7, 40, 99]
    meas.positions[bad] += 5e-3  # 100 sigma
    robust = _fit(registry, "dh", puma, meas, loss="soft_l1")
    flagged = {o.index for o in robust.outliers}
    # every planted outlier is listed; a good reading may cross the 1e-3 chi-square bound too
    assert set(bad) <= flagged and len(flagged) <= len(bad) + 2
    plain = _fit(registry, "dh", puma, meas)
    assert plain.residual_scale > 3 and any("times the stated noise" in d
                                            for d in plain.diagnoses)
    assert robust.train_after.count == 120
    # the robust fit predicts the good readings at the noise, the plain one does not
    good = np.setdiff1d(np.arange(meas.count), bad)
    res_r = np.linalg.norm(_errors_at(robust, registry, puma, meas)[good], axis=1)
    res_p = np.linalg.norm(_errors_at(plain, registry, puma, meas)[good], axis=1)
    assert np.sqrt(np.mean(res_r ** 2)) < 1.2 * np.sqrt(3) * SIGMA_P < np.sqrt(np.mean(res_p ** 2))


def _errors_at(result, registry, chain, meas):
    model = registry.model(result.model_name)
    prob = Problem(model, result.structure, meas, tuple(result.markers), SIGMA_P, SIGMA_R)
    x = np.concatenate([result.params, [e.value for e in result.estimates
                                        if e.kind != "model"]])
    return prob.errors(x)[:, :3]  # the position rows


#: Cross-validated RMS of the three-marker job (45 point readings of 3 markers, 3-fold: each
#: fit on 30 readings, 270 equations for 33 unknowns) within 20% of sqrt(3) sigma: predicting
#: unseen readings adds sqrt(1 + 33/270) ~ 1.06, and 405 held-out coordinates scatter the RMS
#: by ~3.5% (measured 1.06).
KFOLD_MARGIN = 1.2


def test_three_markers_kfold_and_correlations(registry, puma):
    markers = {"a": [0.1, 0, 0.05], "b": [-0.05, 0.087, 0.05], "c": [-0.05, -0.087, 0.05]}
    sim = simulate(puma, count=45, kind="point", markers=markers, position_noise=SIGMA_P,
                   seed=6)
    result = _calibrated(registry.model("mdh"), puma, sim.measurements,
                         sigma_position=SIGMA_P, markers=markers, kfold=3)
    assert result.validation_source == "3-fold"
    assert result.validation_after.position_rms < KFOLD_MARGIN * np.sqrt(3) * SIGMA_P
    assert result.validation_before.position_rms > 10 * result.validation_after.position_rms
    assert result.correlation.shape == (len(result.identified),) * 2
    np.testing.assert_allclose(np.diag(result.correlation), 1.0)
    assert all(abs(r) > 0.95 for _, _, r in result.strong_correlations)


def test_prior_pulls_an_unknown_towards_its_mean(registry, puma):
    sim = _job(puma, kind="point", test_count=0, count=40)
    free_fit = _fit(registry, "dh", puma, sim.measurements)
    d4 = free_fit.estimate("d4")
    target = d4.value + 3 * d4.std
    pulled = _fit(registry, "dh", puma, sim.measurements,
                  priors={"d4": (target, d4.std / 100)})
    assert abs(pulled.estimate("d4").value - target) < 0.05 * d4.std
    assert pulled.estimate("d4").std < d4.std / 20


def test_poe_held_to_lower_pairs(registry, puma):
    """Unconstrained, POE's fitted twists have joint scales and pitches the robot does not
    have, so they form no lower-pair chain; held to lower pairs they do, at the noise."""
    sim = _job(puma, count=60, test_count=60)
    free = _fit(registry, "poe", puma, sim.measurements)
    held = _fit(registry, "poe", puma, sim.measurements, lower_pair=True)
    twists = held.params[6:42].reshape(6, 6)
    np.testing.assert_allclose(np.linalg.norm(twists[:, 3:], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(twists[:, 3:] * twists[:, :3], axis=1), 0.0, atol=1e-12)
    assert free.chain is None and held.chain is not None
    assert held.validation_after.position_rms < (1 + 2 * FLOOR_MARGIN) * np.sqrt(3) * SIGMA_P
    with pytest.raises(CalibrationError, match="unconstrained joint twists"):
        _fit(registry, "dh", puma, sim.measurements, lower_pair=True)
    # a start that no lower-pair chain holds (the unconstrained fit) is a start like any other
    model = registry.model("poe")
    again = _calibrated(model, None, sim.measurements,
                        start=(free.params, model.structure_for(puma)), sigma_position=SIGMA_P,
                        sigma_orientation=SIGMA_R, markers=free.markers, frame=free.frame)
    assert abs(again.validation_after.position_rms - free.validation_after.position_rms) \
        < 1e-3 * SIGMA_P


def test_bent_bar_and_eccentric_gear_need_the_higher_pair_model():
    """The arm of docs/higher-pairs.md (a bent boom and an eccentric gear, simulated exactly):
    the higher-pair model reaches the noise on held-out poses, the best lower-pair one is
    several times worse and says its residuals are not noise."""
    import importlib.util
    from pathlib import Path

    from kinmodels.plugins.mdh import MDH

    path = (Path(__file__).resolve().parents[2] / "docs" / "examples"
            / "higher_pair_identification.py")
    spec = importlib.util.spec_from_file_location("higher_pair_example", path)
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    rng = np.random.default_rng(0)
    mdh, structure, noise = MDH(), ex.STRUCTURE, (10e-6, 20e-6)
    nominal = mdh.from_screw(ex.nominal_chain())
    scale = np.array([ex.LINK_ERROR[0] if u == "m" else ex.LINK_ERROR[1]
                      for u in mdh.parameter_units(structure)])
    true_base = nominal + rng.normal(size=nominal.size) * scale
    job = dict(count=60, test_count=40, kind="pose", seed=0, limits=[(-np.pi, np.pi), ex.TRAVEL,
                                                                     (-np.pi, np.pi)],
               true_poses=lambda q: ex.true_poses(true_base, q))
    meas = simulate(ex.nominal_chain(), position_noise=noise[0], orientation_noise=noise[1],
                    **job).measurements
    test = meas.sets == "test"
    clean = simulate(ex.nominal_chain(), position_noise=0.0, **job).measurements
    drawn = np.sqrt(np.mean(np.sum((meas.positions - clean.positions)[test] ** 2, axis=1)))
    kw = dict(sigma_position=noise[0], sigma_orientation=noise[1])
    lower = _calibrated(mdh, None, meas, start=(nominal, structure), **kw)
    model = ex.higher_pair_model()
    # the higher-pair model nests the lower-pair one (its corrections at zero): it starts from
    # the best lower-pair robot, as a lab would; from the nominal the solver walks a long
    # valley (~700 evaluations, not ~60) to held-out errors within 2% of these
    p0 = np.concatenate([lower.params, np.zeros(len(model.coefficient_indices(structure)))])
    higher = _calibrated(model, None, meas, start=(p0, structure), **kw)
    # 34 unknowns from 360 equations add ~5% to the RMS; 40 held-out poses scatter it by ~6%
    assert higher.validation_after.position_rms < (1 + 2 * FLOOR_MARGIN) * drawn
    assert lower.validation_after.position_rms > 4 * higher.validation_after.position_rms
    assert any("cannot describe the robot" in d for d in lower.diagnoses)
    # a chain is the calibrated robot of the lower-pair model only: the higher-pair one's
    # corrections vary with the readings, so it has none (no chain file, no URDF)
    assert lower.chain is not None and higher.chain is None


def test_the_docs_worked_example_runs_and_shows_its_figures():
    from pathlib import Path

    page = (Path(__file__).resolve().parents[2] / "docs" / "calibration.md").read_text()
    code = page.split("```python\n", 1)[1].split("```", 1)[0]
    scope: dict = {}
    exec(compile(code, "docs/calibration.md", "exec"), scope)  # noqa: S102 - our own page
    result = scope["result"]
    # the page states 4.18 mm for frames only, 3.56 mm with joint offsets and 0.0901 mm
    # after on held-out readings, the figures its commands print
    for figure in ("4.18 mm for the nominal robot", "3.56 mm with the joint offsets",
                   "0.0901 mm after"):
        assert figure in " ".join(page.split())
    assert round(result.validation_before.position_rms * 1e3, 2) == 4.18
    assert [lv.label for lv in result.levels] == ["frames only", "joint offsets", "mdh"]
    assert round(result.levels[1].held_out.position_rms * 1e3, 2) == 3.56
    assert round(result.validation_after.position_rms * 1e3, 4) == 0.0901
    assert "base_rz + theta1 only as a sum" in result.held["theta1"]


# ------------------------------------------------------------------ non-geometric errors
#: The issue's non-geometric job: a UR10 with joint compliances of the order of 1e-6 rad/N m
#: (micro-rad per N m below), a backlash of 0.01 deg on every joint, 5 kg at 50 mm off the
#: flange axis for identification and 12 kg elsewhere for the held-out readings, 0.02 mm and
#: 2e-5 rad of noise.
UR10_COMPLIANCE = np.array([1.0, 1.0, 1.5, 2.0, 2.0, 2.0])
UR10_BACKLASH = np.deg2rad(0.01)
UR10_SIGMA = 2e-5
#: "Several times worse": the geometric model alone at least this many times the floor.
SEVERAL = 3.0


@pytest.fixture(scope="module")
def ur10_job(registry):

    robot = registry.robot("ur10")
    chain, torques = robot.chain(), resolve_nominal(robot).torques
    sim = simulate(chain, count=150, test_count=100, position_noise=UR10_SIGMA,
                   orientation_noise=UR10_SIGMA, kind="pose", markers={"t": [0, 0, 0.1]},
                   seed=1, compliance=UR10_COMPLIANCE * 1e-6, backlash=np.full(6, UR10_BACKLASH),
                   torques=torques, payload=(5.0, np.array([0.05, 0.0, 0.1])),
                   test_payload=(12.0, np.array([0.0, 0.05, 0.15])))

    def run(name):  # the nominal's torques: the robot's URDF, as the simulation's
        return _calibrated(registry.model(name), resolve_nominal(robot), sim.measurements,
                           sigma_position=UR10_SIGMA, sigma_orientation=UR10_SIGMA,
                           markers={"t": [0, 0, 0.1]})

    return run("mdh"), run("mdh+compliance+backlash")


def test_compliance_and_backlash_reach_the_noise_with_another_payload(ur10_job):
    geometric, full = ur10_job
    floor = np.sqrt(3) * UR10_SIGMA
    assert full.validation_after.position_rms <= (1 + FLOOR_MARGIN) * floor
    assert geometric.validation_after.position_rms >= SEVERAL * floor
    assert full.jacobian_method == "analytic"


def test_compliances_and_backlash_recovered_within_three_sigma(ur10_job):
    _, full = ur10_job
    est = {e.name: e for e in full.estimates}
    # joint 1 turns about the vertical: gravity and payload exert no torque about it
    assert est["compliance1"].status == "held"
    for i in range(2, 7):
        e = est[f"compliance{i}"]
        assert e.status == "identified"
        assert abs(e.value - UR10_COMPLIANCE[i - 1]) <= Z_LIMIT * e.std
    for i in range(1, 7):
        e = est[f"backlash{i}"]
        assert abs(e.value - UR10_BACKLASH) <= Z_LIMIT * e.std


def test_a_bad_evaluation_limit_is_refused(registry, puma):
    meas = _job(puma, count=10, test_count=0).measurements
    with pytest.raises(CalibrationError, match="max_nfev"):
        _fit(registry, "dh", puma, meas, max_nfev=0)


def test_a_model_of_per_joint_choices_reports_its_structure_as_text(registry, puma):
    # hayati's structure is a Structure object: the JSON report must still serialise it in
    # the form parse_structure reads back
    import json

    from kinmodels.model.convert import parse_structure

    meas = _job(puma, count=40, test_count=0).measurements
    result = _fit(registry, "hayati", puma, meas)
    data = json.loads(json.dumps(result.to_dict()))
    model = registry.model("hayati")
    assert parse_structure(model, data["structure"]) == result.structure


def test_changes_of_angles_wrap_and_an_overstated_noise_is_named(registry, puma):
    from kinmodels.calibration.diagnosis import change
    from kinmodels.calibration.result import Estimate

    turned = Estimate("theta1", "rad", "model", np.pi, -np.pi + 0.0035, 0.0, "identified")
    assert abs(change(turned) - 0.0035) < 1e-12
    assert change(Estimate("d1", "m", "model", 0.0, 2 * np.pi, 0.0, "identified")) == 2 * np.pi
    sim = _job(puma, count=40, test_count=0)
    result = _calibrated(registry.model("cpc"), puma, sim.measurements, sigma_position=0.05,
                         sigma_orientation=0.05, markers=MARKER)  # 50 mm for 0.05 mm drawn
    assert any("the stated noise is" in d and "times what the readings show" in d
               for d in result.diagnoses), result.diagnoses


def test_a_marker_the_readings_do_not_have_is_refused(registry, puma):
    sim = _job(puma, count=20, test_count=0)
    with pytest.raises(CalibrationError, match=r"markers \['x'\] given"):
        _calibrated(registry.model("cpc"), puma, sim.measurements, sigma_position=SIGMA_P,
                    markers={"x": [0, 0, 0.1]})


def test_kfold_beside_held_out_readings_says_it_was_not_run(registry, puma):
    sim = _job(puma, count=40, test_count=20)
    result = _fit(registry, "cpc", puma, sim.measurements, kfold=5)
    assert result.validation_source == "set column"
    assert any("5-fold cross-validation was not run" in d for d in result.diagnoses)
