"""Detector registry and configuration: by name, by plug-in path, parameters checked, YAML merged."""
import numpy as np
import pytest

from eyeinhand.detection import available, create, from_config, load_config, registry
from eyeinhand.detection.detectors import CielabBlobDetector, HsiRangeDetector
from eyeinhand.errors import ConfigError


class BrightestPixel:
    """A plug-in detector for the test: the brightest pixel of the red channel."""

    name = "brightest"

    def __init__(self, params):
        self.params = params

    def detect(self, rgb, want_masks=False):
        row, col = np.unravel_index(int(np.argmax(rgb[:, :, 0])), rgb.shape[:2])
        return {"cog": (col, row), "params": self.params}


def make_plugin(params):
    return BrightestPixel(params)


def make_useless(params):
    return object()


def test_registered_names():
    assert {"cielab_blob", "hsv_range", "hsi_range"} <= set(available())


def test_defaults_are_the_papers():
    detector = create("cielab_blob")
    assert isinstance(detector, CielabBlobDetector)
    assert (detector.a_min, detector.a_max, detector.opening_diameter_px) == (25.0, 70.0, 5)
    assert load_config()["detector"] == "cielab_blob"


def test_params_override_defaults_key_by_key():
    detector = create("cielab_blob", {"a_min": 30})
    assert (detector.a_min, detector.a_max) == (30.0, 70.0)


def test_unknown_name_lists_the_choices():
    with pytest.raises(ConfigError, match="cielab_blob"):
        create("magic")


@pytest.mark.parametrize("params, words", [
    ({"a_min": "low"}, "a_min"),
    ({"opening_diameter_px": 0}, "opening_diameter_px"),
    ({"a_min": 80.0}, "a_min"),
    ({"colour": "red"}, "unknown parameter"),
])
def test_bad_parameters_name_the_parameter(params, words):
    with pytest.raises(ConfigError, match=words):
        create("cielab_blob", params)


def test_hsi_saturation_range_checked():
    with pytest.raises(ConfigError, match="saturation"):
        create("hsi_range", {"saturation_min": 0.9, "saturation_max": 0.2})


def test_plugin_by_module_path():
    name = f"{__name__}:make_plugin"
    detector = from_config({"detector": name, "detectors": {name: {"threshold": 3}}})
    image = np.zeros((10, 12, 3), np.uint8)
    image[4, 7, 0] = 200
    assert detector.detect(image) == {"cog": (7, 4), "params": {"threshold": 3}}


@pytest.mark.parametrize("name, words", [
    ("no_such_module_xyz:factory", "cannot be loaded"),
    (f"{__name__}:missing", "cannot be loaded"),
    (f"{__name__}:make_useless", "without detect"),
])
def test_bad_plugins(name, words):
    with pytest.raises(ConfigError, match=words):
        create(name)


def test_user_yaml_merges_over_the_defaults(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("detector: hsi_range\ndetectors:\n  hsi_range:\n    hue_min_deg: 30.0\n")
    data = load_config(path)
    assert data["detectors"]["hsi_range"]["hue_max_deg"] == 75.0  # kept from the defaults
    detector = from_config(data)
    assert isinstance(detector, HsiRangeDetector) and detector.hue == (30.0, 75.0)


@pytest.mark.parametrize("text, words", [
    ("detector: 3\n", "detector"),
    ("detectors: [1, 2]\n", "detectors"),
    ("detectors:\n  cielab_blob: 5\n", "cielab_blob"),
])
def test_malformed_user_yaml(tmp_path, text, words):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=words):
        from_config(load_config(path))


def test_merge_does_not_modify_its_inputs():
    base = load_config()
    registry.merge_params(base, {"detectors": {"cielab_blob": {"a_min": 1.0}}})
    assert base["detectors"]["cielab_blob"]["a_min"] == 25.0
