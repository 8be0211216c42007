"""Motion maths of the robot control node: trajectories within limits, twist -> pose steps, step limits."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eyeinhand.arm import poses, servo, trajectory
from eyeinhand.errors import InputError
from eyeinhand.geometry import pose_matrix

LIMITS = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])


@pytest.mark.parametrize("ratio", [0.1, 0.3, 1.0])
def test_trajectory_respects_velocity_limits_and_ends_at_goal(ratio):
    rng = np.random.default_rng(1)
    for _ in range(20):
        q0 = rng.uniform(-1.5, 1.5, 7)
        q1 = rng.uniform(-1.5, 1.5, 7)
        traj = trajectory.plan(q0, q1, LIMITS, ratio)
        times = np.linspace(0.0, traj.duration_s, 2001)
        samples = np.array([traj.sample(t) for t in times])
        numeric = np.abs(np.diff(samples, axis=0)) / np.diff(times)[:, None]
        assert (numeric.max(axis=0) <= LIMITS * ratio * 1.001).all()
        # the slowest joint is at its limit: the move is not needlessly slow
        assert np.isclose((traj.peak_velocity() / (LIMITS * ratio)).max(), 1.0)
        np.testing.assert_allclose(traj.sample(0.0), q0)
        np.testing.assert_allclose(traj.sample(traj.duration_s + 1.0), q1)
        np.testing.assert_allclose(traj.velocity(0.0), 0.0, atol=1e-12)
        np.testing.assert_allclose(traj.velocity(traj.duration_s), 0.0, atol=1e-12)


def test_trajectory_bad_input():
    with pytest.raises(InputError, match="speed ratio"):
        trajectory.plan(np.zeros(7), np.ones(7), LIMITS, 0.0)
    with pytest.raises(InputError, match="same length"):
        trajectory.plan(np.zeros(6), np.ones(7), LIMITS, 0.5)
    with pytest.raises(InputError, match="finite"):
        trajectory.plan(np.full(7, np.nan), np.ones(7), LIMITS, 0.5)


def test_limit_step_keeps_direction_and_bound():
    q = np.zeros(7)
    target = np.array([1.0, -0.5, 0, 0, 2.0, 0, 0])
    step = trajectory.limit_step(q, target, LIMITS * 0.2, 0.05)
    assert (np.abs(step - q) <= LIMITS * 0.2 * 0.05 + 1e-12).all()
    direction = (step - q) / np.linalg.norm(step - q)
    np.testing.assert_allclose(direction, target / np.linalg.norm(target))
    small = q + 1e-4
    np.testing.assert_allclose(trajectory.limit_step(q, small, LIMITS, 0.05), small)


def test_camera_forward_twist_moves_the_gripper_along_the_optical_axis():
    # gripper facing +x in base (tool z along base x), camera 5 cm above with a -90 deg yaw (2015 code)
    base_T_ee = pose_matrix([0.7, -0.9, 0.45], [0.0, 0.7071068, 0.0, 0.7071068])
    ee_T_cam = pose_matrix([0.0, 0.05, 0.0], Rotation.from_euler("z", -np.pi / 2).as_quat())
    new = servo.camera_twist_to_ee_pose(base_T_ee, ee_T_cam, [0, 0, 0.03, 0, 0, 0], 1.0)
    np.testing.assert_allclose(new[:3, 3] - base_T_ee[:3, 3], [0.03, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(new[:3, :3], base_T_ee[:3, :3], atol=1e-12)
    # a rotation about the optical axis keeps the camera centre in place
    spun = servo.camera_twist_to_ee_pose(base_T_ee, ee_T_cam, [0, 0, 0, 0, 0, 0.3], 1.0)
    np.testing.assert_allclose((spun @ ee_T_cam)[:3, 3], (base_T_ee @ ee_T_cam)[:3, 3], atol=1e-12)
    # camera x (image right) is base -y... whatever the mounting, the step is that axis in base
    side = servo.camera_twist_to_ee_pose(base_T_ee, ee_T_cam, [0.01, 0, 0, 0, 0, 0], 1.0)
    cam_x_in_base = (base_T_ee @ ee_T_cam)[:3, 0]
    np.testing.assert_allclose(side[:3, 3] - base_T_ee[:3, 3], 0.01 * cam_x_in_base, atol=1e-12)


def test_saturate_twist():
    out = servo.saturate_twist([0.3, 0.4, 0.0, 0.0, 0.0, 2.0], 0.1, 0.5)
    assert np.isclose(np.linalg.norm(out[:3]), 0.1) and np.isclose(np.linalg.norm(out[3:]), 0.5)
    np.testing.assert_allclose(out[:3] / 0.1, [0.6, 0.8, 0.0])
    small = [0.01, 0, 0, 0, 0.01, 0]
    np.testing.assert_allclose(servo.saturate_twist(small, 0.1, 0.5), small)
    with pytest.raises(InputError):
        servo.saturate_twist([np.nan] * 6, 0.1, 0.5)


def test_clamp_lead():
    measured = pose_matrix([0, 0, 0], [0, 0, 0, 1])
    goal = pose_matrix([0.2, 0, 0], [0, 0, 0, 1])
    np.testing.assert_allclose(servo.clamp_lead(goal, measured, 0.05)[:3, 3], [0.05, 0, 0])


def test_pose_distances():
    a = pose_matrix([0, 0, 0], [0, 0, 0, 1])
    b = pose_matrix([0.3, 0.4, 0], [0, 0, np.sin(0.2), np.cos(0.2)])
    assert np.isclose(poses.position_distance(a, b), 0.5)
    assert np.isclose(poses.position_distance([0, 0, 0], [0, 0, 2]), 2.0)
    assert np.isclose(poses.angle_distance(a, b), 0.4) and np.isclose(poses.angle_distance(b, a), 0.4)


def test_look_rotation_is_a_rotation_with_z_forward_and_y_down():
    rot = poses.look_rotation([1.0, 0.2, 0.0])
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(rot), 1.0)
    np.testing.assert_allclose(rot[:, 2], np.array([1.0, 0.2, 0.0]) / np.hypot(1.0, 0.2))
    assert rot[2, 1] < 0  # image y points down


def test_stopping_travel_decelerates_linearly_to_rest():
    """From the speed to rest over the period: half of it at the end, a continuous speed, nothing when instant."""
    speed, period = np.array([0.2, -0.1]), 0.2
    assert np.allclose(trajectory.stopping_travel(speed, 0.0, period), 0.0)
    assert np.allclose(trajectory.stopping_travel(speed, period, period), speed * period / 2)
    assert np.allclose(trajectory.stopping_travel(speed, 5.0, period), speed * period / 2)  # at rest after it
    h = 1e-4
    start_speed = (trajectory.stopping_travel(speed, h, period) - 0.0) / h
    end_speed = (trajectory.stopping_travel(speed, period, period) - trajectory.stopping_travel(speed, period - h,
                                                                                                  period)) / h
    assert np.allclose(start_speed, speed, rtol=1e-3) and np.allclose(end_speed, 0.0, atol=1e-4)
    assert trajectory.stopping_travel(0.03, 0.1, 0.0) == 0.0


def _stop_a_ringing_link(gain_s: float) -> np.ndarray:
    """One series-elastic joint (the simulator's right-arm model) servoed at 25 mrad/s with a ripple at the link's
    own frequency, then stopped with :func:`trajectory.damped_stop` commands at 50 Hz for 1 s; its link speeds."""
    from eyeinhand.sim.joints import JointDynamics
    k, d, dt = 150.0, 5.0, 0.02
    omega = math.sqrt(k - (d / 2) ** 2)
    joint = JointDynamics([0.0], [-3.0], [3.0], [1.5], position_gain=10.0, series_elastic=True, stiffness=[k],
                          damping=[d])
    for i in range(150):
        joint.set_position_target([0.025 * dt * (i + 1) + 0.002 * math.sin(omega * i * dt)], 1.0)
        joint.step(dt)
    q0, dq0, speeds = joint.q.copy(), joint.q_dot.copy(), []
    for i in range(100):
        joint.set_position_target(trajectory.damped_stop(q0, dq0, i * dt, 0.2, joint.q_dot, gain_s), 1.0)
        joint.step(dt)
        speeds.append(abs(joint.q_dot[0]))
    return np.array(speeds)


def test_a_damped_stop_takes_the_ringing_out_of_a_series_elastic_link():
    plain, damped = _stop_a_ringing_link(0.0), _stop_a_ringing_link(0.1)
    after = int(0.5 / 0.02)
    # 1 mm/s at the gripper is about 1.25 mrad/s on a shoulder joint 0.8 m away
    assert plain[after:].max() > 3e-3          # the spring's own damping: still ringing at 0.5 s
    assert damped[after:].max() < 0.6e-3       # damped: at rest within 0.5 s
    assert np.allclose(trajectory.damped_stop([1.0], [0.5], 0.3, 0.2, [0.0], 0.0),
                       [1.0] + trajectory.stopping_travel(np.array([0.5]), 0.3, 0.2))  # gain 0: the plain stop


def _fast_move_ringing(gain_s: float) -> float:
    """One series-elastic shoulder joint moved 0.4 rad at speed ratio 0.8 with :func:`trajectory.damped` commands at
    50 Hz (the measured link velocity against the trajectory's), then held there 1 s; its largest error from 0.5 s
    after the trajectory's end, rad."""
    from eyeinhand.sim.joints import JointDynamics
    dt = 0.02
    joint = JointDynamics([0.0], [-3.0], [3.0], [1.5], position_gain=10.0, series_elastic=True, stiffness=[150.0],
                          damping=[5.0])
    joint.speed_ratio = 1.0
    traj = trajectory.plan([0.0], [0.4], [1.5], 0.8)
    errors = []
    for i in range(int((traj.duration_s + 1.0) / dt)):
        t = i * dt
        joint.set_position_target(trajectory.damped(traj.sample(t), traj.velocity(t), joint.q_dot, gain_s))
        joint.step(dt)
        if t > traj.duration_s + 0.5:
            errors.append(abs(joint.q[0] - 0.4))
    return max(errors)


def test_a_damped_move_settles_sooner_than_the_plain_trajectory():
    plain, damped = _fast_move_ringing(0.0), _fast_move_ringing(0.1)
    # 5 mm at the gripper is about 6 mrad on a shoulder joint 0.8 m away
    assert plain > 6e-3
    assert damped < 0.3 * plain and damped < 3e-3
    assert np.allclose(trajectory.damped([1.0], [0.2], [0.2], 0.5), [1.0])  # no excess: the command as planned
