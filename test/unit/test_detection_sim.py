"""The paper's detector on the simulator's renders: red pepper found among green leaves, green fruit not."""
import numpy as np
import pytest

from eyeinhand.detection import detect
from eyeinhand.sim.simulator import Simulator

# base -> eih_camera_optical rotation of a camera looking along +x (the robot's forward direction)
LOOK_FORWARD = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
OFFSETS_M = [(0.0, 0.0, 0.0), (0.0, 0.05, 0.03), (0.0, -0.05, 0.0), (0.0, 0.0, -0.05)]


@pytest.fixture(scope="module")
def sim():
    simulator = Simulator()
    yield simulator
    simulator.close()


def views_of(sim, index):
    """Renders of fruit ``index`` from 0.40 m in front (the paper's scan distance) and a few offsets."""
    centre = sim.fruit_position(index)
    for offset in OFFSETS_M:
        pose = np.eye(4)
        pose[:3, :3] = LOOK_FORWARD
        pose[:3, 3] = centre - np.array([0.40, 0.0, 0.0]) + np.array(offset)
        rgb, depth = sim.render_from(pose)
        yield pose, rgb, depth, (np.linalg.inv(pose) @ np.r_[centre, 1.0])[2]


def test_red_fruit_is_found_and_lies_on_the_fruit(sim):
    target = sim.scene.target_index
    fruit = sim.scene.fruits[target]
    radius = 0.5 * fruit.diameter_m
    found = 0
    for _, rgb, depth, fruit_z in views_of(sim, target):
        features = detect(rgb, want_masks=True)
        if not features.found:
            continue
        found += 1
        region_depth = depth[features.mask]
        on_fruit = np.abs(region_depth - fruit_z) <= radius + 0.02
        assert on_fruit.mean() > 0.95, "the chosen region is not the fruit (leaf or stem pixels?)"
    assert found >= len(OFFSETS_M) // 2


def test_green_fruit_is_not_taken_for_a_red_one(sim):
    green = [i for i, f in enumerate(sim.scene.fruits) if f.colour[1] > f.colour[0]]
    assert green, "the default scene is expected to hold an unripe (green) fruit"
    for _, rgb, depth, fruit_z in views_of(sim, green[0]):
        features = detect(rgb, want_masks=True)
        if features.found:  # a red fruit may be in view; it must not be at the green fruit's depth only
            assert not (np.abs(depth[features.mask] - fruit_z) < 0.01).all()
