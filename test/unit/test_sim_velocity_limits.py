"""The links of the simulated arm never turn faster than Baxter's joint velocity limits, measured on the
pybullet links, whatever the commands: a rogue velocity command far beyond the limits (reversed at the
series-elastic joints' natural frequency) and a full-range position step at speed ratio 1."""
import numpy as np
import pytest

from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.description import RIGHT_ARM_JOINTS

# Baxter's arm-joint velocity limits (reference KINEMATICS.md: s0 s1 e0 e1 1.5 rad/s, w0 w1 w2 4.0 rad/s)
LIMITS = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
UNTUCK = [0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.5]
SCENE = {"name": "limits", "seed": 1, "plant": {"position": [1.3, -0.5, -0.92]}, "leaves": {"count": 0},
         "fruits": [{"position": [1.2, -0.5, 0.2], "target": True}], "backdrop": False}


@pytest.fixture(scope="module")
def sim():
    s = Simulator(Scene.from_dict(SCENE), {"renderer": "tiny"})
    yield s
    s.close()


def _measured_speeds(sim, seconds, command=None):
    """Per-joint max |dq/dt| of the pybullet links over ``seconds`` (one sample per step), with
    ``command(t)`` called before every step; also the max speed pybullet holds for the links."""
    dt = sim.params["step_s"]
    q_prev, _ = sim.world.arm_state()
    measured, held = np.zeros(7), np.zeros(7)
    for _ in range(int(round(seconds / dt))):
        if command is not None:
            command(sim.time_s)
        sim.step(dt)
        q, v = sim.world.arm_state()
        measured = np.maximum(measured, np.abs(q - q_prev) / dt)
        held = np.maximum(held, np.abs(v))
        q_prev = q
    return measured, held


def test_rogue_velocity_command_stays_within_the_limits(sim):
    sim.reset_joints(UNTUCK)
    sim.set_speed_ratio(1.0)

    def rogue(t):  # 10x the limits, reversed every 0.25 s (about the springs' half period)
        sign = 1.0 if int(t / 0.25) % 2 == 0 else -1.0
        sim.command("velocity", RIGHT_ARM_JOINTS, list(sign * 10.0 * LIMITS))

    measured, held = _measured_speeds(sim, 3.0, rogue)
    assert np.all(measured <= LIMITS * (1 + 1e-9)), measured
    assert np.all(held <= LIMITS * (1 + 1e-9)), held
    assert np.all(measured > 0.9 * LIMITS), measured   # the test drove every joint to its limit


def test_position_step_at_speed_ratio_1_stays_within_the_limits(sim):
    sim.reset_joints(UNTUCK)
    sim.set_speed_ratio(1.0)
    lo, hi = sim.kin.lower, sim.kin.upper
    target = list(np.where(np.asarray(UNTUCK) - lo > hi - np.asarray(UNTUCK), lo, hi))  # the farther limit
    sim.command("position", RIGHT_ARM_JOINTS, target)
    measured, held = _measured_speeds(sim, 6.0, lambda t: sim.command("position", RIGHT_ARM_JOINTS, target))
    assert np.all(measured <= LIMITS * (1 + 1e-9)), measured
    assert np.all(held <= LIMITS * (1 + 1e-9)), held
    assert np.all(measured > 0.9 * LIMITS), measured
    np.testing.assert_allclose(sim.joint_positions(), target, atol=0.01)   # it still gets there
    sim.set_speed_ratio(sim.params["speed_ratio"])
