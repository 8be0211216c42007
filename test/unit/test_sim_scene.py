"""Scene files: every shipped scene loads; every bad field is named in the error."""
import copy

import pytest

from eyeinhand.config import CONFIG_DIR, load_yaml
from eyeinhand.errors import ConfigError
from eyeinhand.sim.scene import DEFAULT_SCENE, Scene

GOOD = {
    "name": "t",
    "seed": 3,
    "plant": {"position": [1.1, -0.5, -0.92]},
    "fruits": [{"position": [1.05, -0.5, 0.2], "target": True}],
    "leaves": {"count": 4, "overrides": [{"index": 1, "azimuth_deg": 180.0}], "extra": [{"height_m": 1.0}],
               "occluders": [{"fruit": 0, "bearing_deg": 180}]},
    "events": [{"type": "push_fruit", "offset_m": [0, 0.05, 0], "after_state": "VisualServo", "delay_s": 2}],
}


def test_shipped_scenes_load():
    # not scenes: sets/ (scene_sets) and a generated set's seeds and check results (occlusion/{seeds,index}.yaml)
    paths = sorted(p for p in (CONFIG_DIR / "scenes").rglob("*.yaml")
                   if "sets" not in p.parts and p.name not in ("seeds.yaml", "index.yaml"))
    assert DEFAULT_SCENE in paths
    for path in paths:
        scene = Scene.load(path)
        assert scene.fruits and scene.fruits[scene.target_index].kind == "red", path


def test_good_scene_and_generator_are_seeded():
    a, b = Scene.from_dict(GOOD), Scene.from_dict(GOOD)
    assert a.leaves == b.leaves and len(a.leaves) == 5 and len(a.occluders) == 1
    assert a.leaves[1].azimuth_deg == 180.0
    other = Scene.from_dict({**GOOD, "seed": 4})
    assert other.leaves[0] != a.leaves[0]
    assert a.events[0].offset_m == (0.0, 0.05, 0.0) and a.events[0].after_state == "VisualServo"


def _set(data, path, value):
    d = data
    for key in path[:-1]:
        d = d[key]
    if value is KeyError:
        del d[path[-1]]
    else:
        d[path[-1]] = value


@pytest.mark.parametrize("path, value, words", [
    (("plant", "position"), [1, 2], ["plant.position", "3 finite numbers"]),
    (("plant",), KeyError, ["plant.position is required"]),
    (("plant", "stem_height_m"), -1, ["plant.stem_height_m", "outside"]),
    (("fruits", 0, "diameter_m"), 0.3, ["fruits[0].diameter_m", "outside"]),
    (("fruits", 0, "colour"), [1, 0, "red"], ["fruits[0].colour"]),
    (("fruits", 0, "kind"), "blue", ["fruits[0].kind", "red, green"]),
    (("fruits", 0, "positon"), [1, 2, 3], ["fruits[0]", "unknown field", "positon"]),
    (("fruits",), [], ["at least one fruit"]),
    (("leaves", "count"), "many", ["leaves.count", "integer"]),
    (("leaves", "overrides", 0, "index"), 9, ["leaves.overrides[0].index", "[0, 3]"]),
    (("leaves", "overrides", 0, "pitch_deg"), 120, ["leaves.overrides[0].pitch_deg", "outside"]),
    (("leaves", "occluders", 0, "fruit"), 2, ["leaves.occluders[0].fruit", "[0, 0]"]),
    (("events", 0, "offset_m"), [0, float("nan"), 0], ["events[0].offset_m", "finite"]),
    (("events", 0, "type"), "explode", ["events[0].type", "push_fruit"]),
    (("lighting",), {"direction": [0, 0, 0]}, ["lighting.direction", "zero"]),
    (("camera",), {"noise_std": 2}, ["camera.noise_std", "outside"]),
    (("robot_home",), [0.7, -0.5, 0.2, 0, 0, 0, 0.5], ["robot_home", "normalised"]),
    (("colour",), 1, ["unknown field", "colour"]),
])
def test_bad_fields_are_named(path, value, words):
    data = copy.deepcopy(GOOD)
    _set(data, path, value)
    with pytest.raises(ConfigError) as info:
        Scene.from_dict(data, source="bad.yaml")
    text = str(info.value)
    assert text.startswith("bad.yaml")
    for word in words:
        assert word in text, text


def test_load_reports_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        Scene.load(tmp_path / "nope.yaml")


def test_default_scene_matches_its_yaml():
    assert Scene.load().plant.position == tuple(load_yaml(DEFAULT_SCENE)["plant"]["position"])
