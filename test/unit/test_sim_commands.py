"""Baxter's command semantics without pybullet: every value that can arrive over a topic is checked against
its spec; a bad one is rejected (naming the value and the range) and changes nothing, not even the timeout."""
import math

import numpy as np
import pytest

from eyeinhand.sim.commands import SPEC, BaxterArm, Rejected
from eyeinhand.sim.simulator import load_params

NAMES = ["right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2"]
LOWER = np.full(7, -3.0)
UPPER = np.full(7, 3.0)
LIMITS = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
TIMEOUT = next(p for p in SPEC if p.name == "command_timeout_s")


@pytest.fixture
def arm():
    return BaxterArm(NAMES, np.zeros(7), LOWER, UPPER, LIMITS, load_params())


def run(arm, seconds, t0=0.0, dt=0.005):
    t = t0
    for _ in range(int(round(seconds / dt))):
        arm.step(dt, t)
        t += dt
    return t


def test_speed_ratio_outside_0_1_is_clipped_as_on_baxter_and_non_finite_is_ignored(arm):
    assert arm.set_speed_ratio(0.7) == [] and arm.speed_ratio == 0.7
    notices = arm.set_speed_ratio(1.5)
    assert arm.speed_ratio == 1.0
    assert [n.cause for n in notices] == ["speed_ratio clipped"]
    assert "1.5" in notices[0].text and "[0.0, 1.0]" in notices[0].text
    for bad in (math.nan, math.inf, "fast", None):
        with pytest.raises(Rejected, match=r"speed ratio .* ignored.*\[0.0, 1.0\]") as err:
            arm.set_speed_ratio(bad)
        assert err.value.cause == "speed_ratio invalid" and repr(bad) in str(err.value)
    assert arm.speed_ratio == 1.0


def test_command_timeout_outside_its_spec_is_ignored(arm):
    default = arm.command_timeout_s
    for bad in (1e9, 10.5, 0.005, 0.0, -1.0, math.nan, math.inf):
        with pytest.raises(Rejected, match=r"joint_command_timeout .* ignored: must be in \[0.01, 10.0\] s") as err:
            arm.set_command_timeout(bad)
        assert err.value.cause == "joint_command_timeout invalid" and repr(bad) in str(err.value)
        assert arm.command_timeout_s == default
    arm.set_command_timeout(TIMEOUT.high)
    assert arm.command_timeout_s == TIMEOUT.high


def test_one_velocity_command_moves_for_the_timeout_only(arm):
    for timeout in (arm.command_timeout_s, 0.5):
        arm.set_command_timeout(timeout)
        start = arm.joints.q[6]
        arm.command("velocity", ["right_w2"], [1.0], 0.0)
        run(arm, 3.0)
        # ran for the timeout at 1 rad/s, then held the joint angle of that moment (the link's, within its swing)
        assert abs(arm.joints.q[6] - start - timeout) <= 0.01 and np.abs(arm.joints.q_dot).max() < 1e-3


@pytest.mark.parametrize("mode, names, values, cause, words", [
    ("torque", ["right_s0"], [0.1], "mode", "unsupported command mode 'torque'"),
    ("position", ["right_s0", "right_s1"], [0.1], "length mismatch", "2 joint names but 1"),
    ("position", [], [], "empty", "empty"),
    ("position", ["right_s0", "right_s1"], [0.1, math.nan], "non-finite", "right_s1=nan"),
    ("velocity", ["right_w0"], [-math.inf], "non-finite", "right_w0=-inf"),
    ("position", ["right_s0"], ["x"], "non-finite", "right_s0='x'"),
    ("position", ["right_s0", "right_e0", "right_s0"], [0.1, 0.2, 0.3], "duplicate joint", "more than once: right_s0"),
    ("velocity", ["right_s0", "left_s0"], [0.1, 0.2], "unknown joint", "not on this arm: 'left_s0'"),
    ("position", ["head_pan"], [0.1], "unknown joint", "not on this arm: 'head_pan'"),
])
def test_bad_joint_commands_are_rejected_whole_and_do_not_refresh_the_timeout(arm, mode, names, values, cause,
                                                                               words):
    arm.command("velocity", ["right_s0"], [0.5], 0.0)
    t = run(arm, 0.1)
    with pytest.raises(Rejected, match=words) as err:
        arm.command(mode, names, values, t)
    assert err.value.cause == cause
    assert arm.joints.mode == "velocity" and arm.last_command_time_s == 0.0
    np.testing.assert_array_equal(arm.joints.velocity_command, [0.5, 0, 0, 0, 0, 0, 0])
    run(arm, 1.0, t0=t)
    assert arm.holding and arm.joints.mode == "position"    # the timeout still ran out from the good command:
    timeout = arm.command_timeout_s                           # the arm holds the joint angles of then
    assert abs(arm.joints.q[0] - 0.5 * timeout) <= 0.02   # (the link lags the motor by up to 0.02 rad)


def test_disabled_arm_rejects_commands(arm):
    arm.set_enabled(False)
    with pytest.raises(Rejected, match="disabled") as err:
        arm.command("position", ["right_s0"], [0.1], 0.0)
    assert err.value.cause == "disabled"


def test_out_of_limit_values_are_clamped_with_a_notice(arm):
    notices = arm.command("position", ["right_s0", "right_e1", "right_w0"], [0.2, 4.0, -3.5], 0.0)
    assert [n.cause for n in notices] == ["target clamped"]
    assert "right_e1 4.0000 to [-3.0000, 3.0000], right_w0 -3.5000 to [-3.0000, 3.0000]" in notices[0].text
    assert arm.joints.target[3] == UPPER[3] and arm.joints.target[4] == LOWER[4] and arm.joints.target[0] == 0.2
    notices = arm.command("velocity", ["right_w1", "right_w2"], [-9.0, 1.0], 0.0)
    assert [n.cause for n in notices] == ["velocity clamped"] and "right_w1 -9.000 to +-4.00" in notices[0].text
    assert arm.joints.velocity_command[5] == -LIMITS[5] and arm.joints.velocity_command[6] == 1.0
    assert arm.command("velocity", ["right_w1"], [3.9], 0.0) == []
