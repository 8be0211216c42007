"""The feature depth estimate: Z0, travel along the optical axis, measurements, clamping."""
import math

import numpy as np
import pytest

from eyeinhand.errors import ConfigError
from eyeinhand.servo.depth import DepthEstimator, optical_axis

FORWARD = (-0.5, 0.5, -0.5, 0.5)  # optical z along base +x (REP 103 camera looking forward)


def test_optical_axis_of_quaternions():
    np.testing.assert_allclose(optical_axis((0, 0, 0, 1)), [0, 0, 1])
    np.testing.assert_allclose(optical_axis(FORWARD), [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(optical_axis((0, 0, 0, 2)), [0, 0, 1])  # normalised
    with pytest.raises(ValueError):
        optical_axis((0, 0, 0, 0))


def test_starts_at_z0_and_follows_travel_along_the_optical_axis_only():
    est = DepthEstimator(0.40, 0.05, 2.0)
    est.reset(((0.7, -0.9, 0.45), FORWARD))
    assert (est.estimate.depth_m, est.estimate.source) == (0.40, "initial")
    out = est.update(camera_pose=((0.8, -0.9, 0.45), FORWARD))
    assert out.source == "odometry"
    assert out.depth_m == pytest.approx(0.30)
    out = est.update(camera_pose=((0.8, -0.7, 0.30), FORWARD))  # sideways and down: no change
    assert out.depth_m == pytest.approx(0.30)
    assert est.update().depth_m == pytest.approx(0.30)  # no source this cycle: keep the last
    assert est.update().source == "last"


def test_a_measurement_wins_and_reanchors_the_odometry():
    est = DepthEstimator(0.40, 0.05, 2.0)
    est.reset(((0.0, 0.0, 0.0), FORWARD))
    out = est.update(measured_depth_m=0.62, camera_pose=((0.1, 0.0, 0.0), FORWARD))
    assert (out.depth_m, out.source) == (0.62, "measured")
    out = est.update(camera_pose=((0.15, 0.0, 0.0), FORWARD))
    assert out.depth_m == pytest.approx(0.57)


@pytest.mark.parametrize("bad", [math.nan, math.inf, 0.0, -0.2])
def test_invalid_measurements_are_ignored(bad):
    est = DepthEstimator(0.40, 0.05, 2.0)
    est.reset(((0.0, 0.0, 0.0), FORWARD))
    out = est.update(measured_depth_m=bad, camera_pose=((0.05, 0.0, 0.0), FORWARD))
    assert out.source == "odometry" and out.depth_m == pytest.approx(0.35)


def test_clamped_and_first_pose_becomes_the_reference():
    est = DepthEstimator(0.40, 0.05, 2.0)
    est.reset(None)  # tf was not available at initialisation
    assert est.update(camera_pose=((1.0, 0.0, 0.0), FORWARD)).depth_m == pytest.approx(0.40)
    assert est.update(camera_pose=((2.0, 0.0, 0.0), FORWARD)).depth_m == 0.05
    assert est.update(camera_pose=((-5.0, 0.0, 0.0), FORWARD)).depth_m == 2.0
    assert est.update(camera_pose=((math.nan, 0.0, 0.0), FORWARD)).source == "last"


def test_bad_limits_are_a_config_error():
    with pytest.raises(ConfigError):
        DepthEstimator(0.40, 0.5, 2.0)
    with pytest.raises(ConfigError):
        DepthEstimator(0.40, 0.0, 2.0)
