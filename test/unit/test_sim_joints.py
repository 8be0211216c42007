"""Joint dynamics: velocity limits, and the series-elastic overshoot of fast (not slow) moves."""
import math

import numpy as np

from eyeinhand import config
from eyeinhand.sim.joints import JointDynamics

TOLERANCE = 0.008726646  # Baxter's JOINT_ANGLE_TOLERANCE (0.5 deg)


def _move(speed_ratio, series_elastic=True, target=0.5, seconds=6.0, dt=0.005):
    cfg = config.defaults("baxter_sim")
    j = JointDynamics([0.0], [-3.0], [3.0], [1.5], cfg["position_gain"], series_elastic,
                      cfg["sea_stiffness"][:1], cfg["sea_damping"][:1])
    j.set_position_target([target], speed_ratio)
    trace = []
    for _ in range(int(seconds / dt)):
        j.step(dt)
        trace.append((j.q[0], j.q_dot[0]))
    return np.array(trace)


def _oscillations(q, target):
    """Number of times the link crosses from beyond +tolerance to beyond -tolerance or back."""
    side = 0
    count = 0
    for err in q - target:
        s = 1 if err > TOLERANCE else -1 if err < -TOLERANCE else 0
        if s and side and s != side:
            count += 1
        if s:
            side = s
    return count


def test_velocity_limit_times_speed_ratio():
    trace = _move(0.3, series_elastic=False)
    assert np.max(np.abs(trace[:, 1])) <= 1.5 * 0.3 + 1e-9
    assert abs(trace[-1, 0] - 0.5) < 1e-6


def test_fast_moves_overshoot_and_oscillate_slow_moves_do_not():
    fast = _move(1.0)
    slow = _move(0.1)
    fast_overshoot = fast[:, 0].max() - 0.5
    slow_overshoot = slow[:, 0].max() - 0.5
    assert fast_overshoot > 4 * TOLERANCE, math.degrees(fast_overshoot)
    assert _oscillations(fast[:, 0], 0.5) >= 2
    assert slow_overshoot < TOLERANCE, math.degrees(slow_overshoot)
    assert _oscillations(slow[:, 0], 0.5) == 0
    for trace in (fast, slow):  # both settle on the target
        assert abs(trace[-1, 0] - 0.5) < 1e-3


def test_rigid_model_never_overshoots():
    trace = _move(1.0, series_elastic=False)
    assert trace[:, 0].max() <= 0.5 + 1e-9


def test_targets_are_clamped_to_the_limits():
    j = JointDynamics([0.0], [-1.0], [1.0], [1.5])
    j.set_position_target([5.0], 1.0)
    for _ in range(400):
        j.step(0.01)
    assert j.q[0] <= 1.0 + 1e-9 and abs(j.q[0] - 1.0) < 1e-6


def test_hold_stops_where_the_motor_is():
    j = JointDynamics([0.0], [-3.0], [3.0], [1.5])
    j.set_velocity([1.0])
    j.step(0.2)
    j.hold()
    here = j.q[0]
    j.step(1.0)
    assert abs(j.q[0] - here) < 1e-9 and 0.15 < here < 0.25


def _hold_after_motion(hold_damping_s):
    """A series-elastic joint turning at 0.3 rad/s, then held: (link angle at the hold, link angles and speeds of
    the 2 s after it, 5 ms apart)."""
    cfg = config.defaults("baxter_sim")
    j = JointDynamics([0.0], [-3.0], [3.0], [1.5], cfg["position_gain"], True, cfg["sea_stiffness"][:1],
                      cfg["sea_damping"][:1], hold_gain=cfg["hold_gain"], hold_damping_s=hold_damping_s)
    j.set_velocity([0.3])
    j.step(1.0)
    held = j.q[0]
    j.hold()
    trace = []
    for _ in range(400):
        j.step(0.005)
        trace.append((j.q[0], j.q_dot[0]))
    return held, np.array(trace)


def test_a_hold_keeps_the_link_angle_and_damps_the_links_ringing():
    held, damped = _hold_after_motion(config.defaults("baxter_sim")["hold_damping_s"])
    held_plain, plain = _hold_after_motion(0.0)
    late = slice(100, None)  # from 0.5 s after the hold
    assert np.max(np.abs(damped[late, 1])) < 1e-3          # at rest (rad/s)
    assert np.max(np.abs(plain[late, 1])) > 5e-3           # without the damping the link still rings
    swing, plain_swing = np.max(np.abs(damped[:, 0] - held)), np.max(np.abs(plain[:, 0] - held_plain))
    assert swing < 0.75 * plain_swing, (swing, plain_swing)  # it swings less past the angle it had (0.0096 / 0.0166)
    assert abs(damped[-1, 0] - held) < 1e-3
