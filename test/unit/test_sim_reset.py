"""Simulator.reset_scene: the next trial's scene in the same simulator looks, moves and is scored as in a new one."""
import numpy as np
import pytest

from eyeinhand.config import CONFIG_DIR
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.experiment import look_at

FIRST = CONFIG_DIR / "scenes" / "paper" / "loc01_low.yaml"
SECOND = CONFIG_DIR / "scenes" / "paper" / "loc06_high.yaml"
PUSHED = {"name": "pushed", "seed": 3, "plant": {"position": [1.07, -0.5, -0.92]},
          "fruits": [{"position": [1.0, -0.5, 0.2], "diameter_m": 0.09, "target": True}],
          "leaves": {"count": 2}, "backdrop": False,
          "events": [{"type": "push_fruit", "offset_m": [0.0, 0.05, 0.0], "after_state": "", "delay_s": 0.2,
                      "duration_s": 0.0}]}


@pytest.fixture(scope="module")
def reused():
    """A simulator that ran a while on FIRST (arm moving, fruit pushed, exposure changed), then reset to SECOND."""
    sim = Simulator(Scene.load(FIRST))
    sim.set_joint_targets([0.4, -0.6, 0.3, 1.2, -0.2, 0.8, 0.1])
    sim.step(0.5)
    sim.push_fruit(0, [0.0, 0.03, 0.0])
    sim.exposure_ms = 80.0
    sim.render()
    assert np.abs(sim.joint_velocities()).max() > 0.01  # it was moving when reset
    sim.reset_scene(Scene.load(SECOND))
    yield sim
    sim.close()


@pytest.fixture(scope="module")
def fresh():
    sim = Simulator(Scene.load(SECOND))
    yield sim
    sim.close()


def test_the_arm_is_back_at_its_start_posture_at_rest(reused, fresh):
    np.testing.assert_array_equal(reused.joint_positions(), fresh.joint_positions())
    np.testing.assert_array_equal(reused.joint_velocities(), np.zeros(7))
    np.testing.assert_allclose(reused.camera_pose(), fresh.camera_pose(), atol=1e-12)
    reused.step(0.2)  # no command: it stays there
    np.testing.assert_allclose(reused.joint_positions(), fresh.joint_positions(), atol=1e-9)


def test_the_new_scene_is_in_the_world_and_the_old_one_is_gone(reused, fresh):
    assert reused.scene.name == fresh.scene.name
    np.testing.assert_allclose(reused.fruit_position(), fresh.fruit_position())
    target = fresh.fruit_position()
    pose = look_at(target + [-0.35, 0.05, 0.02], target)
    rgb_reused, depth_reused = reused.render_from(pose)
    rgb_fresh, depth_fresh = fresh.render_from(pose)
    # the same bodies, lighting, exposure and noise sequence: the same image
    np.testing.assert_array_equal(depth_reused, depth_fresh)
    np.testing.assert_array_equal(rgb_reused, rgb_fresh)
    assert reused.visible_fraction(pose) == pytest.approx(fresh.visible_fraction(pose), abs=1e-9)
    assert reused.exposure_ms == fresh.exposure_ms
    assert reused.world._p.getNumBodies() == fresh.world._p.getNumBodies()


def test_events_count_from_the_reset():
    sim = Simulator(Scene.load(FIRST), {"renderer": "tiny"})
    try:
        sim.step(1.0)
        sim.reset_scene(Scene.from_dict(PUSHED))
        start = sim.fruit_position().copy()
        sim.step(0.1)  # 1.1 s of sim time, but only 0.1 s of the scene: the push (delay 0.2 s) has not fired
        np.testing.assert_array_equal(sim.fruit_position(), start)
        sim.step(0.15)
        np.testing.assert_allclose(sim.fruit_position() - start, [0.0, 0.05, 0.0], atol=1e-12)
    finally:
        sim.close()


def test_a_disabled_arm_stays_disabled_and_harvested_fruit_come_back():
    sim = Simulator(Scene.load(FIRST), {"renderer": "tiny"})
    try:
        sim.world.detach_fruit(0)
        sim.set_enabled(False)
        sim.reset_scene(Scene.load(FIRST))
        assert not sim.enabled
        assert sim.world.detached == set()
        np.testing.assert_allclose(sim.fruit_position(), Scene.load(FIRST).fruits[0].position)
    finally:
        sim.close()
