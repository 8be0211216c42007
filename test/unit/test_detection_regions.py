"""Every fruit region with its ripeness class (eyeinhand.detection.regions), against drawn images."""
import cv2
import numpy as np
import pytest

from eyeinhand.detection import registry
from eyeinhand.detection.regions import RegionDetector, read_classes, solidity
from eyeinhand.errors import ConfigError, InputError

BACKGROUND = (200, 200, 205)  # a light wall: white patch leaves the fruit colours about as drawn
RED = (150, 12, 9)            # the simulator's ripe pepper as rendered
GREEN = (40, 110, 20)         # an unripe one
GREEN_RIM = (24, 66, 12)      # its shaded rim
YELLOW = (220, 180, 20)


@pytest.fixture(scope="module")
def config():
    return registry.load_config()


@pytest.fixture(scope="module")
def detector(config):
    found = RegionDetector.from_config(config)
    found.prepare()
    return found


def image(*shapes):
    """A 640x480 image of BACKGROUND with filled discs (colour, (cx, cy), radius) drawn in order; a GREEN disc
    is a curved fruit, shaded towards its rim (the unripe class refuses flat regions: leaf blades)."""
    out = np.full((480, 640, 3), BACKGROUND, np.uint8)
    for colour, centre, radius in shapes:
        if colour == GREEN:
            cv2.circle(out, centre, radius, GREEN_RIM, -1)
            radius = int(0.7 * radius)
        cv2.circle(out, centre, radius, colour, -1)
    return out


def test_every_region_with_its_class_centre_area_box_and_colour(detector):
    rgb = image((RED, (120, 120), 40), (RED, (480, 140), 25), (GREEN, (300, 330), 35), (YELLOW, (520, 360), 30))
    found = detector.detect(rgb)
    assert sorted(r.ripeness for r in found.regions) == ["ripe", "ripe", "unripe", "yellow"]
    ripe = found.of_class("ripe")
    assert [round(r.centre_px[0]) for r in ripe] == [120, 480]   # largest first
    big = ripe[0]
    assert big.centre_px == pytest.approx((120, 120), abs=0.5)
    assert big.area_px == pytest.approx(np.pi * 40 ** 2, rel=0.05)
    assert big.bbox[0] == pytest.approx(80, abs=2) and big.bbox[2] == pytest.approx(81, abs=3)
    assert big.mean_rgb == pytest.approx(tuple(v / 255 for v in RED), abs=0.02)
    (green,) = found.of_class("unripe")
    assert green.centre_px == pytest.approx((300, 330), abs=0.5)
    (yellow,) = found.of_class("yellow")
    assert yellow.centre_px == pytest.approx((520, 360), abs=0.5)
    assert (found.image_width, found.image_height) == (640, 480)


def test_the_largest_ripe_region_is_the_servo_features(config, detector):
    rgb = image((RED, (200, 200), 45), (RED, (450, 300), 30), (GREEN, (100, 400), 30))
    servo = registry.from_config(config)
    features = servo.detect(rgb)
    largest = detector.detect(rgb).of_class("ripe")[0]
    assert features.found
    assert largest.centre_px == pytest.approx((features.cog_x, features.cog_y), abs=1e-9)
    assert largest.area_px == features.size_px and largest.bbox == features.bbox


def test_green_leaf_shapes_are_not_unripe_fruit(detector):
    rgb = image((GREEN, (320, 240), 35))
    cv2.ellipse(rgb, (150, 120), (110, 25), 20, 0, 360, GREEN, -1)        # a blade seen at an angle: elongated
    crescent = np.zeros((480, 640), np.uint8)
    cv2.circle(crescent, (500, 330), 70, 1, -1)
    cv2.circle(crescent, (540, 330), 60, 0, -1)                           # a curled blade: not convex
    rgb[crescent > 0] = GREEN
    cv2.circle(rgb, (320, 420), 40, GREEN, -1)                            # a blade seen face-on: round but flat
    found = detector.detect(rgb)
    (green,) = found.of_class("unripe")
    assert green.centre_px == pytest.approx((320, 240), abs=0.5)
    assert any("elongated" in r for r in found.rejected)
    assert any(r.startswith("unripe: flat (shading") and "at (320, 420)" in r for r in found.rejected)


def test_no_pixel_belongs_to_two_classes():
    plain = PLAIN
    classes = [{"name": "ripe", "detector": "cielab_blob", **plain},
               {"name": "everything", "detector": "hsv_range", **plain,
                "params": {"hue_min_deg": 0.0, "hue_max_deg": 360.0, "saturation_min": 0.3, "value_min": 0.1,
                           "max_elongation": 0.0, "min_width_px": 0.0}}]
    both = RegionDetector(classes)
    found = both.detect(image((RED, (200, 200), 40), (GREEN, (450, 300), 40)))
    assert [r.ripeness for r in found.regions] == ["ripe", "everything"]
    assert found.regions[1].centre_px == pytest.approx((450, 300), abs=0.5)   # the red disc went to ripe


def test_nothing_on_a_blank_image(detector):
    found = detector.detect(image())
    assert found.regions == ()


def test_bad_images_are_refused_with_the_reason(detector):
    nan = np.full((480, 640, 3), np.nan)
    with pytest.raises(InputError, match="NaN"):
        detector.detect(nan)
    with pytest.raises(InputError, match="empty image"):
        detector.detect(np.zeros((0, 640, 3), np.uint8))
    with pytest.raises(InputError, match="shape"):
        detector.detect(np.zeros((480, 640, 4), np.uint8))


def test_touching_fruits_are_split_into_one_region_each(detector):
    rgb = image((RED, (200, 200), 50), (RED, (290, 210), 40), (RED, (350, 150), 30), (GREEN, (480, 330), 40),
                (GREEN, (548, 330), 28))
    found = detector.detect(rgb)
    ripe = found.of_class("ripe")
    assert len(ripe) == 3
    for region, (cx, cy) in zip(ripe, [(200, 200), (290, 210), (350, 150)]):
        assert region.centre_px == pytest.approx((cx, cy), abs=6.0)   # the shared boundary shifts them a little
    assert sorted(r.centre_px[0] for r in found.of_class("unripe")) == pytest.approx([480, 548], abs=6.0)


def test_solidity():
    square = np.zeros((50, 50), bool)
    square[10:40, 10:40] = True
    assert solidity(square) == pytest.approx(1.0, abs=0.01)
    ell = square.copy()
    ell[10:30, 25:40] = False
    assert solidity(ell) == pytest.approx(600 / 750, abs=0.02)   # the hull cuts the corner off (150 px)


PLAIN = {"min_solidity": 0.0, "split_touching": False, "split_min_radius_fraction": 0.35}


@pytest.mark.parametrize("classes, message", [
    ([], "non-empty list"),
    ([{"name": "ripe", "detector": "cielab_blob", **PLAIN}, {"name": "ripe", "detector": "hsv_range", **PLAIN}],
     "new, non-empty"),
    ([{"name": "ripe", "detector": "no_such", **PLAIN}], "is not one of"),
    ([{"name": "ripe", "detector": "cielab_blob", "colour": "red", **PLAIN}], "colour"),
    ([{"name": "ripe", "detector": "cielab_blob", **PLAIN, "min_solidity": 2.0}], "min_solidity"),
    ([{"name": "ripe", "detector": "cielab_blob"}], "is missing"),
    (["ripe"], "must be a mapping"),
])
def test_bad_classes_are_config_errors(classes, message):
    with pytest.raises(ConfigError, match=message):
        read_classes(classes)


def test_the_configured_classes(config):
    assert [c["name"] for c in read_classes(config["ripeness_classes"])] == ["ripe", "yellow", "unripe"]
