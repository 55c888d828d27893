"""Jobs shaped like a lab's recordings, shared by the calibration tests: a camera on a UR10's
wrist seen from an instrument frame far from the base, a few dozen readings at millimetre
noise (the issue's recordings).

Tests run with ``--import-mode=importlib``, so they cannot import a sibling module: what they
share reaches them as fixtures.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kinmodels.calibration import CalibrationProblem, FitOptions, calibrate
from kinmodels.calibration.simulate import simulate
from kinmodels.kinematics.screw import pose_from_vector
from kinmodels.robots import resolve_nominal

#: The camera recordings' noise: 2 mm per coordinate and 2 mrad per rotation component.
CAMERA_SIGMA = 2e-3
#: The instrument's pose of the robot's base: 1.8 m away, turned by 2.2 rad (a tracker on
#: a tripod beside the robot).
CAMERA_FRAME = pose_from_vector([1.5, -0.8, 0.4, 0.3, -0.2, 2.1])
#: The camera's optical frame on the flange: 60 mm and 50 mm off, turned 90 deg about z.
CAMERA_MARKER = {"cam": [0.0, 0.06, 0.05, 0.0, 0.0, np.pi / 2]}



@pytest.fixture(scope="package")
def camera_job(registry):
    """``job(count, test_count, seed, **simulate options) -> (robot, Simulation)`` on the UR10
    (within its joint limits)."""
    robot = registry.robot("ur10")

    def job(count=25, test_count=25, seed=3, **kw):
        args = dict(count=count, test_count=test_count, position_noise=CAMERA_SIGMA,
                    orientation_noise=CAMERA_SIGMA, kind="pose", markers=CAMERA_MARKER,
                    seed=seed, limits=robot.joint_limits(), frame=CAMERA_FRAME)
        return robot, simulate(robot.chain(), **(args | kw))

    return job


@pytest.fixture(scope="package")
def fit(registry):
    """``fit(name, robot, measurements, **options)`` from the robot's nominal
    (:func:`~kinmodels.robots.resolve_nominal`: its joint limits and torques), with the
    camera's noise unless told otherwise: ``joint_limits`` replaces the robot's,
    ``validation`` holds readings out, the other keywords are
    :class:`~kinmodels.calibration.FitOptions` fields."""

    def run(name, robot, meas, *, joint_limits=None, validation=None, **kw):
        nominal = resolve_nominal(robot)
        if joint_limits is not None:
            nominal = dataclasses.replace(nominal, joint_limits=np.asarray(joint_limits))
        options = FitOptions(**(dict(sigma_position=CAMERA_SIGMA,
                                     sigma_orientation=CAMERA_SIGMA) | kw))
        return calibrate(CalibrationProblem.from_measurements(
            registry.model(name), nominal, meas, options, validation=validation))

    return run
