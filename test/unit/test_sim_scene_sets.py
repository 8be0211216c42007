"""Scene sets drawn from seeds (config/scenes/sets/, eyeinhand.sim.scene_sets) and the camera's colour gains."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from eyeinhand.errors import ConfigError
from eyeinhand.sim import Scene, scene_sets
from eyeinhand.sim.rendering import Renderer


def test_colour_gains_scale_each_channel_with_the_exposure_and_saturate():
    rgb = np.full((2, 2, 3), 100, np.uint8)
    out = Renderer.effects(SimpleNamespace(reference_exposure_ms=50.0), rgb, 25.0, 0.0, (1.0, 0.5, 6.0))
    assert out.dtype == np.uint8 and out[0, 0].tolist() == [50, 25, 255]
    same = Renderer.effects(SimpleNamespace(reference_exposure_ms=50.0), rgb, 50.0, 0.0, (1.0, 1.0, 1.0))
    assert same is rgb


def test_the_scene_field_is_checked():
    base = {"plant": {"position": [1.0, -0.5, -0.92]}, "fruits": [{"position": [0.9, -0.5, 0.2]}]}
    assert Scene.from_dict(base).camera.colour_gains == (1.0, 1.0, 1.0)
    assert Scene.from_dict({**base, "camera": {"colour_gains": [0.5, 0.6, 0.7]}}).camera.colour_gains == (0.5, 0.6, 0.7)
    with pytest.raises(ConfigError, match="camera.colour_gains"):
        Scene.from_dict({**base, "camera": {"colour_gains": [0.5, 0.6]}})


def test_the_dim_light_splits_vary_disjoint_scenes_and_are_reproducible():
    cfg = scene_sets.load_set("dim_light")
    training = scene_sets.variants("dim_light", "training")
    test = scene_sets.variants("dim_light", "test")
    assert [v[2] for v in training] == [v[2] for v in scene_sets.variants("dim_light", "training")]
    locations = {split: {label[:5] for label, _, _ in rows} for split, rows in (("training", training), ("test", test))}
    assert locations["training"] == {f"loc0{k}" for k in range(1, 6)}
    assert locations["test"] == {"loc06", "loc07", "loc08", "loc09", "loc10"}
    assert len(test) == len(cfg["test"]["seeds"]) and len({label for label, _, _ in test}) == len(test)
    for label, data, light in training + test:
        scene = Scene.from_dict(data, source=label)
        low, high = cfg["light_level"]
        assert low <= light["light_level"] <= high and light["cast"] in cfg["casts"]
        np.testing.assert_allclose(scene.camera.colour_gains,
                                   np.asarray(cfg["casts"][light["cast"]]) * light["light_level"], atol=1e-3)
        assert cfg["exposure_ms"][0] <= scene.camera.exposure_ms <= cfg["exposure_ms"][1]
        assert cfg["noise_std"][0] <= scene.camera.noise_std <= cfg["noise_std"][1]
        assert scene.robot_home is not None  # the base scene's, unchanged
    assert {light["cast"] for _, _, light in test} == set(cfg["casts"])


def test_write_gives_loadable_files_and_bad_names_are_one_line(tmp_path, capsys):
    paths = scene_sets.write("dim_light", "test", tmp_path)
    assert len(paths) == len(scene_sets.load_set("dim_light")["test"]["seeds"])
    assert Scene.load(paths[0]).name == paths[0].stem
    with pytest.raises(ConfigError, match="no scene set 'nope'.*dim_light"):
        scene_sets.load_set("nope")
    assert scene_sets.main(["dim_light", "validation", str(tmp_path)]) == 2
    assert "split must be one of training, test" in capsys.readouterr().err
