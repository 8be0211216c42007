"""The crop profiles under config/crops/: each loads as a --params file and finds its own fruit colour."""
import numpy as np
import pytest

from eyeinhand.config import CONFIG_DIR
from eyeinhand.detection import registry

# a fruit of the crop's colour on leaves (8-bit, roughly how the simulator renders it at the default light)
FRUIT_RGB = {"red_pepper": (150, 12, 10), "yellow_pepper": (205, 150, 10), "green_pepper": (55, 110, 8),
             "tomato": (170, 25, 12)}
LEAF, POLE, WALL = (32, 84, 20), (140, 102, 66), (180, 185, 190)


def test_every_profile_is_listed():
    assert sorted(p.stem for p in (CONFIG_DIR / "crops").glob("*.yaml")) == sorted(FRUIT_RGB)


def test_red_pepper_is_the_default_pipeline():
    profile = registry.load_config(CONFIG_DIR / "crops" / "red_pepper.yaml")
    assert profile == registry.load_config()


@pytest.mark.parametrize("crop", sorted(FRUIT_RGB))
def test_profile_finds_its_fruit_and_refuses_the_pole(crop):
    detector = registry.from_config(registry.load_config(CONFIG_DIR / "crops" / f"{crop}.yaml"))
    rows, cols = np.mgrid[0:480, 0:640]
    image = np.empty((480, 640, 3), np.uint8)
    image[:] = LEAF
    image[:60] = WALL
    image[:, 450:475] = POLE
    fruit = (cols - 250) ** 2 + (rows - 260) ** 2 <= 60 ** 2
    lit = (cols - 240) ** 2 + (rows - 250) ** 2 <= 42 ** 2     # a curved fruit: lit on one side, shaded towards its rim

    def draw(rgb):
        image[fruit] = np.asarray(rgb) * 0.6
        image[fruit & lit] = rgb

    draw(FRUIT_RGB[crop])
    features = detector.detect_reference(image)
    assert features.found and abs(features.cog_x - 250) < 2 and abs(features.cog_y - 260) < 2
    # a fruit of another crop's colour is not this crop's; red pepper and tomato share their colour, and the
    # green pepper's hue range (fitted on green fruit among leaves) reaches into yellow
    shared = ({"red_pepper", "tomato"}, {"green_pepper", "yellow_pepper"})
    others = [c for c in FRUIT_RGB if c != crop and not any({c, crop} <= pair for pair in shared)]
    for other in others:
        draw(FRUIT_RGB[other])
        assert not detector.detect_reference(image).found, other
