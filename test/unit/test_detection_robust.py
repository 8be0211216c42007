"""Colour constancy before segmentation and the shape priors of the blob stage."""
import cv2
import numpy as np
import pytest

from eyeinhand.detection import constancy, create
from eyeinhand.detection.blob import ShapePriors, blob_features, blob_features_reference
from eyeinhand.errors import InputError

PRIORS = ShapePriors(max_elongation=3.0, min_width_px=12.0)


def disc(shape, cx, cy, r):
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]]
    return (cols - cx) ** 2 + (rows - cy) ** 2 <= r ** 2


def test_grey_world_removes_a_cast():
    rng = np.random.default_rng(0)
    scene = rng.uniform(40, 200, (120, 160, 3))
    scene[..., :] = scene.mean(axis=2, keepdims=True)  # a grey world
    cast = np.clip(scene * [1.3, 1.0, 0.7], 0, 255).astype(np.uint8)
    gains = constancy.estimate_gains(cast, "grey_world")
    assert gains == pytest.approx([1 / 1.3, 1.0, 1 / 0.7], rel=0.03)
    fixed = constancy.correct(cast, "grey_world").astype(float)
    assert np.abs(fixed[..., 0] - fixed[..., 2]).mean() < 3.0


def test_white_patch_stretches_a_dim_image_to_white():
    image = np.full((100, 100, 3), 20, np.uint8)
    image[:10, :10] = (120, 100, 80)       # the white patch under a dim warm light
    gains = constancy.estimate_gains(image, "white_patch", percentile=99.0)
    assert gains == pytest.approx([255 / 120, 255 / 100, 255 / 80], rel=0.02)
    assert constancy.correct(image, "white_patch")[0, 0].tolist() == [255, 255, 255]


def test_gains_are_clamped_and_none_is_identity():
    black = np.zeros((50, 50, 3), np.uint8)
    black[0, 0] = 1
    assert constancy.estimate_gains(black, "white_patch").tolist() == [1.0, 1.0, 1.0]  # nothing usable
    dark = np.full((50, 50, 3), 10, np.uint8)
    assert constancy.estimate_gains(dark, "white_patch", max_gain=4.0).tolist() == [4.0, 4.0, 4.0]
    image = np.full((8, 8, 3), 77, np.uint8)
    assert constancy.correct(image, "none") is image
    with pytest.raises(InputError, match="unknown colour constancy"):
        constancy.estimate_gains(image, "retinex")


def test_saturated_pixels_do_not_vote():
    image = np.full((100, 100, 3), 100, np.uint8)
    image[:50] = (255, 255, 120)  # blown-out highlights of unknown colour
    assert constancy.estimate_gains(image, "grey_world") == pytest.approx([1, 1, 1])


def test_gains_from_histograms_match_the_percentile_and_mean_of_the_usable_pixels():
    rng = np.random.default_rng(5)
    image = rng.integers(0, 256, (97, 131, 3), dtype=np.uint8)  # odd size: the subsampling is not a plain stride
    image[:20] = 255                                             # saturated rows do not vote
    sub = cv2.resize(image, (131 // constancy.STRIDE, 97 // constancy.STRIDE),
                     interpolation=cv2.INTER_NEAREST).reshape(-1, 3)
    brightest = sub.max(axis=1)
    usable = sub[(brightest < constancy.SATURATED_LEVEL) & (brightest >= constancy.DARK_LEVEL)].astype(float)
    means = usable.mean(axis=0)
    assert constancy.estimate_gains(image, "grey_world").tolist() == (means.mean() / means).tolist()
    # white patch: the smallest level whose cumulative count reaches the percentile's rank
    levels = [np.searchsorted(np.cumsum(np.bincount(usable[:, c].astype(int), minlength=256)), 0.9 * len(usable))
              for c in range(3)]
    assert constancy.estimate_gains(image, "white_patch", 90.0).tolist() == (255.0 / np.array(levels, float)).tolist()


def shaded_disc(image, cx, cy, r, rgb, shading):
    """A disc lit from the top left: brightness falls by ``shading`` from its lit side to the far side."""
    rows, cols = np.mgrid[0:image.shape[0], 0:image.shape[1]]
    inside = (cols - cx) ** 2 + (rows - cy) ** 2 <= r ** 2
    light = 1.0 - shading * ((cols - cx + rows - cy) / (2 * r) + 0.5)
    image[inside] = np.clip(np.asarray(rgb)[None] * light[inside][:, None], 0, 255).astype(np.uint8)


def test_shading_prior_refuses_a_flat_blade_and_keeps_a_shaded_fruit():
    image = np.zeros((240, 320, 3), np.uint8)
    image[:] = (90, 90, 110)
    image[40:200, 180:300] = (50, 150, 10)                 # a flat, evenly lit green blade, larger than the fruit
    shaded_disc(image, 90, 120, 45, (60, 180, 12), 0.6)    # the green fruit, shaded over its curved surface
    params = {"hue_min_deg": 75.0, "hue_max_deg": 150.0, "saturation_min": 0.5, "colour_constancy": "none"}
    plain = create("hsv_range", params).detect(image)
    assert plain.cog_x == pytest.approx(240, abs=1)         # without the prior the blade wins
    detector = create("hsv_range", {**params, "min_shading": 0.1})
    features = detector.detect(image)
    assert features.cog_x == pytest.approx(90, abs=2) and features.rejected[0].startswith("flat (shading 0.0")
    assert detector.detect_reference(image) == features
    with pytest.raises(InputError, match="needs the image"):
        blob_features(np.ones((10, 10), np.uint8), 1, priors=ShapePriors(min_shading=0.1))


def test_priors_refuse_a_stem_and_keep_the_smaller_fruit():
    mask = np.zeros((480, 640), np.uint8)
    mask[:, 300:330] = 1                       # a pole: 30 x 480 px, larger than the fruit
    mask[disc(mask.shape, 150, 240, 50)] = 1   # the fruit: about 7850 px
    plain = blob_features(mask, 5)
    assert plain.cog_x == pytest.approx(314.5, abs=0.5)  # without priors the pole wins
    features = blob_features(mask, 5, priors=PRIORS)
    assert features.found and features.cog_x == pytest.approx(150, abs=0.5)
    assert features.num_regions == 1 and len(features.rejected) == 1
    assert features.rejected[0].startswith("elongated (aspect 16.")
    assert "14400 px at (314, 240)" in features.rejected[0] or "px at (314" in features.rejected[0]


def test_priors_refuse_thin_regions_and_report_when_nothing_is_left():
    mask = np.zeros((200, 200), np.uint8)
    mask[disc(mask.shape, 100, 100, 5)] = 1    # round but only about 10 px across
    features = blob_features(mask, 1, priors=PRIORS, want_masks=True)
    assert not features.found and features.num_regions == 0
    assert features.rejected[0].startswith("thin (width 10.")
    assert not features.segmentation.any()


def test_priors_fast_and_reference_agree():
    rng = np.random.default_rng(3)
    mask = np.zeros((240, 320), np.uint8)
    for _ in range(12):
        x, y = rng.integers(20, 300), rng.integers(20, 220)
        if rng.uniform() < 0.5:
            mask[disc(mask.shape, x, y, rng.integers(4, 30))] = 1
        else:
            mask[y:y + rng.integers(5, 15), x:x + rng.integers(30, 120)] = 1
    fast = blob_features(mask, 3, 20, want_masks=True, priors=PRIORS)
    ref = blob_features_reference(mask, 3, 20, want_masks=True, priors=PRIORS)
    assert fast == ref and fast.rejected
    assert np.array_equal(fast.segmentation, ref.segmentation) and np.array_equal(fast.mask, ref.mask)


def test_detector_corrects_a_warm_cast_before_the_window():
    # a brown pole under a strongly red light reaches the paper's a window; white-patch constancy removes the cast
    image = np.zeros((240, 320, 3), np.uint8)
    image[:] = (60, 110, 40)                               # leaves
    image[:40, :] = (140, 140, 140)                        # a grey wall at the top
    image[:, 200:230] = (140, 102, 66)                     # the wooden pole
    image[disc(image.shape[:2], 90, 150, 40)] = (160, 13, 10)
    warm = np.clip(image * np.array([1.7, 0.75, 0.6]), 0, 255).astype(np.uint8)
    params = {"max_elongation": 0.0, "min_width_px": 0.0}
    plain = create("cielab_blob", {**params, "colour_constancy": "none"}).detect(warm, want_masks=True)
    assert plain.segmentation[:, 205:225].mean() > 0.9     # the cast pole is fruit-coloured
    fixed = create("cielab_blob", {**params, "colour_constancy": "white_patch"}).detect(warm, want_masks=True)
    assert fixed.segmentation[:, 205:225].mean() < 0.05
    assert fixed.cog_x == pytest.approx(90, abs=1) and fixed.size_px > 4500


def test_detector_priors_from_params():
    image = np.zeros((240, 320, 3), np.uint8)
    image[:] = (60, 110, 40)
    image[:, 200:230] = (170, 15, 12)                      # a red-lit pole, larger than the fruit
    image[disc(image.shape[:2], 90, 150, 30)] = (170, 15, 12)
    found = create("cielab_blob", {"colour_constancy": "none", "max_elongation": 3.0, "min_width_px": 10.0})
    features = found.detect(image)
    assert features.cog_x == pytest.approx(90, abs=1) and "elongated" in features.rejected[0]
    assert found.detect_reference(image) == features
