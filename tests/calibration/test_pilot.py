"""kinmodels/calibration/pilot.py and the restart it gives calibrate: a fit from the
nominal that stalls (DH and MDH across nearly parallel axes) restarts from the proportional
pilot's robot, also where the user holds an unknown (it stays held); a pilot no better than the
first fit changes nothing."""

from __future__ import annotations

import numpy as np

from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
from kinmodels.calibration.simulate import simulate

#: The jobs' noise: 0.05 mm per coordinate and 5e-5 rad per rotation component, as in
#: tests/calibration/test_calibrate.py.
SIGMA_P = 5e-5


def _calibrated(model, chain, meas, **options):
    """``model`` calibrated from the nominal ``chain`` with these FitOptions."""
    return calibrate(CalibrationProblem.from_measurements(model, chain, meas,
                                                          FitOptions(**options)))


#: A fit that stops early leaves residuals several times the noise: the 20-reading PUMA job
#: below, cut at 100 evaluations, stops near 3x; converged it is within the diagnosis' 1.5.
CONVERGED_SCALE = 1.5


def test_default_evaluation_limit_converges_a_20_reading_puma_job(registry):
    puma = registry.robot("puma560").chain()
    # ill-conditioned (DH across the parallel shoulder axes) and few readings: the fit from
    # the nominal creeps along DH's valley; cut short, the pilot's start finishes it
    limits = registry.robot("puma560").joint_limits()
    meas = simulate(puma, count=20, kind="point", seed=0, limits=limits,
                    position_noise=SIGMA_P).measurements
    model = registry.model("dh")
    cut = _calibrated(model, puma, meas, sigma_position=SIGMA_P, max_nfev=2)
    assert not cut.converged and cut.nfev == 2
    assert any("stopped after 2 evaluations" in d for d in cut.diagnoses)
    for limit in (100, None):
        result = _calibrated(model, puma, meas, sigma_position=SIGMA_P, max_nfev=limit)
        assert result.converged, result.message
        assert result.residual_scale < CONVERGED_SCALE
        assert not any("stopped after" in d for d in result.diagnoses)


#: An evaluation limit that cuts the fit from the nominal short on the UR10 job below (MDH
#: walks ~100 evaluations along its valley there) but leaves a fit from the pilot's robot
#: (a few evaluations) room to finish.
SHORT_LIMIT = 6


def test_a_stalled_dh_family_fit_restarts_from_the_pilot(registry):
    # UR10, full pose, seed 4: the true shoulder axes are 0.1 deg from parallel and MDH's d's
    # go hundreds of metres from nominal; cut short on the way, the fit stalls at tens of
    # times the noise, and the proportional pilot's robot, converted by from_screw, starts it
    # next to the solution that CPC reaches
    robot = registry.robot("ur10")
    chain, limits = robot.chain(), robot.joint_limits()
    sim = simulate(chain, count=100, test_count=100, position_noise=SIGMA_P,
                   orientation_noise=SIGMA_P, kind="pose", seed=4, limits=limits)
    fits = {}
    for name, limit in (("mdh", SHORT_LIMIT), ("cpc", None), ("mdh-free", None)):
        fits[name] = _calibrated(registry.model(name.split("-")[0]), chain, sim.measurements,
                                 sigma_position=SIGMA_P, sigma_orientation=SIGMA_P,
                                 max_nfev=limit)
    assert fits["mdh"].residual_scale < 1.2
    assert any("restarted from a proportional pilot" in d for d in fits["mdh"].diagnoses)
    # the same robot fitted: equal held-out errors to 1e-3 of the noise; also without a limit,
    # where the fit walks all the way from the nominal
    for name in ("mdh", "mdh-free"):
        assert abs(fits[name].validation_after.position_rms
                   - fits["cpc"].validation_after.position_rms) < 1e-3 * SIGMA_P
    held = [e for e in fits["mdh"].estimates if e.status == "held" and e.kind == "model"]
    assert held and all("held at the value of the pilot fit" in e.note for e in held)
    # a parameter the user holds stays at its value, and the restart still runs: the pilot's
    # robot converted by from_screw, the held parameter put back (DH's theta1 only adds to
    # the base's turn: holding it costs nothing)
    fixed = _calibrated(registry.model("dh"), chain, sim.measurements, sigma_position=SIGMA_P,
                        sigma_orientation=SIGMA_P, fix=["theta1"], max_nfev=SHORT_LIMIT)
    est = {e.name: e for e in fixed.estimates}
    assert est["theta1"].status == "fixed" and est["theta1"].value == est["theta1"].nominal
    assert fixed.residual_scale < 1.2
    assert any("restarted from a proportional pilot" in d for d in fixed.diagnoses)
    assert abs(fixed.validation_after.position_rms
               - fits["cpc"].validation_after.position_rms) < 1e-3 * SIGMA_P


def test_pilot_model_is_the_nominal_at_zero_and_its_chain_is_its_forward(registry, reference):
    from kinmodels.calibration.pilot import LinkDisplacements
    from kinmodels.kinematics.chain import forward_kinematics

    chain = registry.robot("ur10").chain()  # horizontal axes: some joints move about -z
    pilot = LinkDisplacements(chain)
    s = chain.structure
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (20, 6))
    zero = np.zeros(pilot.parameter_count(s))
    assert np.max(np.abs(pilot.forward(zero, q, s) - forward_kinematics(chain, q))) < 1e-12
    delta = rng.normal(0, 1e-2, zero.size)
    moved = pilot.to_screw(delta, s)
    assert np.max(np.abs(pilot.forward(delta, q, s) - forward_kinematics(moved, q))) < 1e-12
    # redundant (a frame's turn about and slide along its axis are free): the same robot
    back = pilot.from_screw(moved)
    assert np.max(np.abs(pilot.forward(back, q, s) - pilot.forward(delta, q, s))) < 1e-12
    exact = pilot.pose_jacobian(delta, q, s)
    assert np.max(np.abs(exact - reference.complex_step_pose_jacobian(pilot, delta, q, s))) \
        < 1e-12


def test_a_pilot_fit_no_better_than_the_first_is_not_kept(registry):
    puma = registry.robot("puma560").chain()
    # the default orientation noise (sigma_position / L) understates the drawn 5e-5 rad, so
    # the chi-square passes its quantile: held theta1 (not certifiable: the stall test
    # decides) the pilot runs; its fit equals the first to round-off, on other branches of
    # DH's angles: the first (near the nominal) stays. Without a held parameter the pilot's
    # stationarity test finds DH's fit at its minimum, and no pilot runs at all.
    import kinmodels.calibration.restart as restart_module

    sim = simulate(puma, count=100, test_count=50, position_noise=SIGMA_P,
                   orientation_noise=SIGMA_P, kind="pose", seed=1)
    model = registry.model("dh")
    real = restart_module.pilot_start
    for fix, runs in ((["theta1"], True), ([], False)):
        calls = []

        def counting(*a, **k):
            calls.append(1)
            return real(*a, **k)

        restart_module.pilot_start = counting
        try:
            result = _calibrated(model, puma, sim.measurements, sigma_position=SIGMA_P,
                                 fix=fix)
        finally:
            restart_module.pilot_start = real
        assert bool(calls) == runs
        assert not any("pilot" in e.note for e in result.estimates)
        near = {e.name: e for e in result.estimates}
        assert abs(near["alpha1"].value - near["alpha1"].nominal) < 0.01  # not -pi/2 for +pi/2


def test_a_marker_the_user_fixes_stays_where_stated(registry):
    robot = registry.robot("ur10")
    chain = robot.chain()
    markers = {"1": [0.05, 0.0, 0.1], "2": [0.03, -0.069, 0.12]}
    sim = simulate(chain, count=60, position_noise=SIGMA_P, kind="point", seed=4,
                   limits=robot.joint_limits(), markers=markers)
    stated = {"1": markers["1"], "2": [0.03, -0.068, 0.12]}  # 1 mm off, held by the user
    result = _calibrated(registry.model("mdh"), chain, sim.measurements,
                         sigma_position=SIGMA_P, markers=stated,
                         fix=["marker2_x", "marker2_y", "marker2_z"])
    np.testing.assert_array_equal(result.markers["2"], stated["2"])


def test_a_model_whose_extraction_fails_on_the_pilot_s_robot_keeps_its_own_fit(registry):
    # the stalled UR10 job above, with an MDH whose from_screw raises a plain ValueError once
    # the problem is set up: its plugin boundary makes it a ModelContractError, the pilot's
    # start (and the generic point of the choice of unknowns) is then optional, and the fit
    # from the nominal is the result, stalled as it is, with no restart claimed
    from kinmodels.plugins.mdh import MDH

    class FailsLater(MDH):
        name = "mdh_fails_later"
        failing = False

        def _from_screw(self, chain, structure):
            if self.failing:
                raise ValueError("this model's extraction fails here")
            return super()._from_screw(chain, structure)

    robot = registry.robot("ur10")
    chain = robot.chain()
    sim = simulate(chain, count=100, test_count=100, position_noise=SIGMA_P,
                   orientation_noise=SIGMA_P, kind="pose", seed=4, limits=robot.joint_limits())
    model = FailsLater()
    problem = CalibrationProblem.from_measurements(
        model, chain, sim.measurements,
        FitOptions(sigma_position=SIGMA_P, sigma_orientation=SIGMA_P, max_nfev=SHORT_LIMIT))
    model.failing = True
    result = calibrate(problem)
    assert not any("pilot" in d for d in result.diagnoses)
    assert result.residual_scale > 1.2  # stalled: the restart the test above needs is not run
