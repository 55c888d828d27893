"""kinmodels/calibration/setup.py: the unknowns a level may choose are counted against the
readings before anything is fitted (at a robot near the nominal, corrections and all), and a
level that cannot apply to the nominal is refused with the reason."""

from __future__ import annotations

import pytest

from kinmodels.calibration import CalibrationProblem, FitOptions
from kinmodels.errors import CalibrationError, MeasurementFileError


def test_the_frames_level_needs_readings_for_the_frames_only(camera_job, fit):
    robot, sim = camera_job(count=4, test_count=0)
    result = fit("cpc", robot, sim.measurements, level="frames")
    assert len(result.identified) == 12  # the instrument frame and the camera's pose
    with pytest.raises(MeasurementFileError, match=r"'cpc' with these unknowns has 30 "
                                                   r"identifiable .* at least 6 readings"):
        fit("cpc", robot, sim.measurements)
    few = camera_job(count=2, test_count=0)[1]
    with pytest.raises(MeasurementFileError, match=r"the frames only level with these "
                                                   r"unknowns has 12 identifiable"):
        fit("cpc", robot, few.measurements, level="frames")


def test_corrections_count_where_the_fit_would_reach_them(registry, camera_job, fit):
    """A higher-pair model's corrections add directions once they are not zero: the count
    is taken there, so 20 readings for mdh+poly2's 136 are refused at once, not after the
    fit reaches 120 unknowns for 120 equations."""
    robot, sim = camera_job(count=20, test_count=0)
    with pytest.raises(MeasurementFileError, match=r"'mdh\+poly2' with these unknowns has "
                                                   r"\d+ identifiable .* at least \d+ readings"):
        fit("mdh+poly2", robot, sim.measurements)


def test_joint_offsets_need_a_lower_pair_nominal(registry, camera_job):
    robot, sim = camera_job()
    model = registry.model("poe")
    params = model.from_screw(robot.chain())
    names = list(model.parameter_names(model.structure_for(robot.chain())))
    params[names.index("xi1_wx")] += 0.01  # a twist no revolute joint has
    options = FitOptions(sigma_position=2e-3, sigma_orientation=2e-3, level="offsets")
    with pytest.raises(CalibrationError, match="level 'offsets' moves the zeros of a nominal "
                                               "lower-pair chain"):
        CalibrationProblem.from_measurements(model, None, sim.measurements, options,
                                             start=(params, model.structure_for(robot.chain())))


def test_a_prior_on_a_group_is_refused_naming_its_unknowns(camera_job, fit):
    robot, sim = camera_job()
    with pytest.raises(CalibrationError, match=r"a prior is set on one unknown, not on the "
                                               r"group 'frame' \(its unknowns: frame_x"):
        fit("cpc", robot, sim.measurements, priors={"frame": (0.0, 1.0)})
    with pytest.raises(CalibrationError, match="did you mean"):
        fit("cpc", robot, sim.measurements, priors={"frame_xx": (0.0, 1.0)})


def test_a_marker_stated_far_beyond_any_tool_is_a_unit_mistake(camera_job, fit):
    robot, sim = camera_job()
    with pytest.raises(CalibrationError, match=r"marker 'cam' is stated 78.1 m from the "
                                               r"flange, .* a unit mistake\?"):
        fit("cpc", robot, sim.measurements, markers={"cam": [0, 60, 50, 0, 0, 1.57]})
