"""Stems and peduncles in drawn images (eyeinhand.detection.stems)."""
import cv2
import numpy as np
import pytest

from eyeinhand.detection import evaluate, registry
from eyeinhand.detection.stems import StemDetector
from eyeinhand.errors import ConfigError, InputError

BACKGROUND = (200, 200, 205)
BROWN = (135, 98, 64)    # the simulator's wooden stem as rendered
GREEN = (40, 80, 20)     # a peduncle
LEAF = (30, 65, 12)


@pytest.fixture(scope="module")
def detector():
    found = StemDetector.from_config(registry.load_config())
    found.prepare()
    return found


def test_a_brown_stem_and_a_green_peduncle_but_not_a_leaf_or_a_fruit(detector):
    rgb = np.full((480, 640, 3), BACKGROUND, np.uint8)
    cv2.rectangle(rgb, (310, 20), (329, 460), BROWN, -1)                   # the pole: 20 px wide
    cv2.line(rgb, (330, 200), (450, 140), GREEN, 14)                       # a peduncle from the pole
    cv2.ellipse(rgb, (150, 300), (100, 60), 10, 0, 360, LEAF, -1)          # a leaf blade: too wide
    cv2.circle(rgb, (480, 150), 45, (150, 12, 9), -1)                      # a ripe fruit: not a stem colour
    found = detector.detect(rgb, want_mask=True)
    kinds = sorted(s.kind for s in found.segments)
    assert kinds == ["brown", "green"]
    (pole,) = [s for s in found.segments if s.kind == "brown"]
    assert sorted([pole.start_px[1], pole.end_px[1]]) == pytest.approx([20, 460], abs=4)
    assert pole.start_px[0] == pytest.approx(319.5, abs=1.5) and pole.width_px == pytest.approx(20, abs=2)
    (peduncle,) = [s for s in found.segments if s.kind == "green"]
    assert peduncle.length_px == pytest.approx(np.hypot(120, 60), rel=0.15)
    assert not found.mask[300, 150] and found.mask[240, 320]


def test_stem_pixels_score_against_the_labels(detector):
    rgb = np.full((120, 160, 3), BACKGROUND, np.uint8)
    cv2.rectangle(rgb, (70, 0), (81, 119), BROWN, -1)
    labels = np.zeros((120, 160), np.uint8)
    labels[:, 70:82] = evaluate.STEM
    labels[:, 82:84] = evaluate.STEM     # two columns the detector cannot see
    tp, fp, fn = evaluate.score_stems(labels, detector.detect(rgb, want_mask=True).mask)
    assert tp > 0.9 * 120 * 12 and fp < 0.05 * tp and fn >= 2 * 120


def test_bad_input(detector):
    with pytest.raises(InputError, match="NaN"):
        detector.detect(np.full((10, 10, 3), np.nan))
    with pytest.raises(ConfigError, match="at least one"):
        StemDetector({**registry.load_config()["stems"], "classes": []})
    with pytest.raises(ConfigError, match="is not one of"):
        StemDetector({**registry.load_config()["stems"], "classes": [{"name": "x", "detector": "nope"}]})
