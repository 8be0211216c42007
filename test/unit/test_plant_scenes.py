"""Whole plants from a seed (the scenes' ``generate`` section, visits) and the simulator's harvest action."""
import itertools

import numpy as np
import pytest

from eyeinhand import config
from eyeinhand.errors import ConfigError
from eyeinhand.geometry import invert
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.experiment import look_at

PLANT = config.CONFIG_DIR / "scenes" / "plant" / "plant.yaml"
SEEDS = Scene.load(PLANT).seeds


def plant(seed, **extra):
    data = config.load_yaml(PLANT)
    data.update(seed=seed, **extra)
    return Scene.from_dict(data)


def test_training_and_test_seeds_are_apart():
    assert SEEDS["train"] and SEEDS["test"] and not set(SEEDS["train"]) & set(SEEDS["test"])


@pytest.mark.parametrize("seed", [*SEEDS["train"], *SEEDS["test"]])
def test_every_seeded_plant_is_valid(seed):
    scene = plant(seed)
    fruits = scene.fruits
    assert 3 <= len(fruits) <= 8
    assert any(f.kind == "red" for f in fruits)
    stem = np.asarray(scene.plant.position[:2])
    for a, b in itertools.combinations(fruits, 2):  # apart or touching, never inside each other
        gap = np.linalg.norm(np.subtract(a.position, b.position)) - 0.5 * (a.diameter_m + b.diameter_m)
        assert gap > -0.003
    for f in fruits:
        assert np.linalg.norm(np.asarray(f.position[:2]) - stem) > 0.5 * f.diameter_m + scene.plant.stem_radius_m


def test_the_seed_set_has_clusters_a_fruit_behind_the_stem_and_fruit_that_ripens():
    scenes = [plant(seed) for seed in SEEDS["train"] + SEEDS["test"]]
    touching = behind = ripens = 0
    for scene in scenes:
        stem = np.asarray(scene.plant.position)
        for a, b in itertools.combinations(scene.fruits, 2):
            gap = np.linalg.norm(np.subtract(a.position, b.position)) - 0.5 * (a.diameter_m + b.diameter_m)
            touching += abs(gap) < 0.003
        behind += any(f.position[0] > stem[0] for f in scene.fruits)  # the stem between the robot and it
        ripens += any(f.ripens_at_visit == 2 for f in scene.fruits)
    assert touching >= 3 and behind >= 2 and ripens >= 3


def test_same_seed_same_plant_other_seed_other_plant():
    assert plant(3).fruits == plant(3).fruits
    assert plant(3).fruits != plant(4).fruits


def test_a_fruit_ripens_at_its_visit():
    seed = next(s for s in SEEDS["train"] if any(f.ripens_at_visit for f in plant(s).fruits))
    first, second = plant(seed), plant(seed, visit=2)
    index = next(i for i, f in enumerate(first.fruits) if f.ripens_at_visit)
    assert first.fruits[index].kind == "green" and second.fruits[index].kind == "red"
    assert second.fruits[index].colour != first.fruits[index].colour
    assert [f.position for f in first.fruits] == [f.position for f in second.fruits]


@pytest.mark.parametrize("change,message", [
    ({"harvested": [99]}, "harvested must list fruit indices"),
    ({"visit": 0}, "visit = 0 is outside"),
    ({"generate": {"count": [5, 3]}}, "generate.count: the first value must not exceed the second"),
    ({"generate": {"clusters": 1}}, "unknown field(s) clusters"),
])
def test_bad_plant_fields_are_named(change, message):
    data = {**config.load_yaml(PLANT), **change}
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        Scene.from_dict(data, source="plant.yaml")


FRUITS = [[1.0, -0.5, 0.2], [1.0, -0.36, 0.2]]
SCENE = {"name": "two", "seed": 2, "plant": {"position": [1.12, -0.43, -0.92]}, "leaves": {"count": 0},
         "backdrop": False, "camera": {"noise_std": 0.0},
         "fruits": [{"position": FRUITS[0], "diameter_m": 0.09}, {"position": FRUITS[1], "diameter_m": 0.08,
                                                                 "kind": "green"}]}


def put_camera(sim, camera_pose):
    """Move the arm (at rest) so that the hand camera is at ``camera_pose``."""
    tip_T_cam = invert(sim.link_pose("right_gripper")) @ sim.camera_pose()
    result = sim.ik(camera_pose @ invert(tip_T_cam))
    assert result.valid
    sim.reset_joints(result.q)


def test_harvest_detaches_the_fruit_centred_at_the_standoff_only():
    sim = Simulator(Scene.from_dict(SCENE))
    try:
        fruit = np.array(FRUITS[0])
        put_camera(sim, look_at(fruit + [-0.20, 0.0, 0.0], fruit))  # centred but 155 mm from the surface
        far = sim.harvest()
        assert far.fruit == 0 and not far.detached and "not harvested" in far.message
        put_camera(sim, look_at(fruit + [-0.085, 0.0, 0.0], fruit))  # centred at the stand-off
        before, _ = sim.visible_fraction(index=0)
        done = sim.harvest()
        assert done.detached and done.fruit == 0 and done.kind == "red" and done.lateral_m < 0.002
        sim.step(0.01)
        after, _ = sim.visible_fraction(index=0)
        assert before > 0.9 and after == 0.0
        again = sim.harvest()  # the neighbour is now the nearest, far off the axis
        assert again.fruit == 1 and not again.detached
    finally:
        sim.close()


def test_fruit_harvested_on_an_earlier_visit_is_not_on_the_plant():
    sim = Simulator(Scene.from_dict({**SCENE, "harvested": [0]}))
    try:
        fruit = np.array(FRUITS[0])
        put_camera(sim, look_at(fruit + [-0.3, 0.0, 0.0], fruit))
        assert sim.visible_fraction(index=0)[0] == 0.0 and sim.visible_fraction(index=1)[0] > 0.5
        assert sim.harvest().fruit == 1
    finally:
        sim.close()
