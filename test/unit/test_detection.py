"""Fruit detection core: the paper's CIELab blob pipeline, its fast path, the blob stage and HSI/HSV."""
import colorsys

import cv2
import numpy as np
import pytest
from scipy import ndimage

from eyeinhand.detection import BlobFeatures, colour, create, detect
from eyeinhand.detection.blob import blob_features, blob_features_reference, check_rgb, components, disc
from eyeinhand.detection.overlay import draw_overlay
from eyeinhand.errors import InputError

LEAF = (40, 120, 30)      # green leaf, a ~ -45
PEPPER = (180, 20, 20)    # red sweet-pepper, a ~ 49
SHADOW_PEPPER = (70, 8, 8)
YELLOW = (230, 200, 30)   # yellow sweet-pepper: a ~ -18, not found by the paper's detector


def scene(height=480, width=640, background=LEAF):
    image = np.zeros((height, width, 3), np.uint8)
    image[:] = background
    return image


def disc_mask(shape, cx, cy, radius):
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]]
    return (cols - cx) ** 2 + (rows - cy) ** 2 <= radius ** 2


# the paper's pipeline as printed: no smoothing, colour constancy or shape priors (the defaults add them)
PAPER_ONLY = {"smoothing_px": 1, "colour_constancy": "none", "max_elongation": 0.0, "min_width_px": 0.0,
              "min_region_px": 1}


@pytest.fixture(scope="module")
def paper():
    detector = create("cielab_blob", PAPER_ONLY)
    detector.prepare()
    return detector


# --- eq. (2)-(6) -----------------------------------------------------------------------------------
def test_reference_is_the_printed_equations():
    # pure red: X = 0.412453, Y = 0.212671 (first column of eq. 2), both above (6/29)^3 -> cube roots
    expected = 500 * (0.412453 ** (1 / 3) - 0.212671 ** (1 / 3))
    assert colour.lab_a_reference(np.array([255, 0, 0], np.uint8)) == pytest.approx(expected, abs=1e-9)
    # a dark red: X = 0.412453 * 5/255 < (6/29)^3 -> the linear branch of eq. (6) for X and Y
    x, y = 0.412453 * 5 / 255, 0.212671 * 5 / 255
    linear = 500 * ((29 / 6) ** 2 / 3 * x - (29 / 6) ** 2 / 3 * y)
    assert colour.lab_a_reference(np.array([5, 0, 0], np.uint8)) == pytest.approx(linear, abs=1e-9)
    # white: no white-point normalisation in the paper, so l = 100 but a = 500 (0.950465^(1/3) - 1) < 0
    lab = colour.rgb_to_lab_reference(np.array([255, 255, 255], np.uint8))
    assert lab[0] == pytest.approx(116 * 1.0 ** (1 / 3) - 16, abs=1e-9)
    assert lab[1] == pytest.approx(500 * (0.950465 ** (1 / 3) - 1.0), abs=1e-9)


def test_f_is_continuous_at_the_branch_point():
    t0 = (6 / 29) ** 3
    assert colour.lab_f(t0 * (1 - 1e-9)) == pytest.approx(colour.lab_f(t0 * (1 + 1e-9)), abs=1e-8)


def test_reference_matches_opencv_when_given_the_textbook_white_point():
    # Validates the implementation against an independent one: with the D65 white point and the sRGB
    # matrix, the reference must be OpenCV's L*a*b* of *linear* RGB (COLOR_LRGB2Lab, float32).
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (200, 200, 3), dtype=np.uint8)
    srgb_matrix = colour.PAPER_RGB_TO_XYZ.copy()
    srgb_matrix[0, 2] = 0.180423
    ours = colour.rgb_to_lab_reference(rgb, white_point=colour.D65_WHITE, matrix=srgb_matrix)
    opencv = cv2.cvtColor(rgb.astype(np.float32) / 255.0, cv2.COLOR_LRGB2Lab)
    assert np.abs(ours - opencv).max() < 0.05


def test_pepper_and_leaf_colours_fall_on_either_side_of_the_threshold():
    a = colour.lab_a_reference(np.array([PEPPER, SHADOW_PEPPER, (200, 40, 30), LEAF, (90, 160, 60), YELLOW],
                                        np.uint8))
    assert ((a[:3] >= 25) & (a[:3] <= 70)).all()
    assert (a[3:] < 25).all()


# --- fast path against the reference --------------------------------------------------------------------
def test_fast_a_and_mask_agree_with_the_reference_on_all_2_24_colours(paper):
    # Every colour once: a 256 x 65536 image per red level slice, so the packing of real image memory
    # (RGB -> table index) is exercised for every colour, not only the table contents.
    table = colour.ColourTable(colour.lab_a_reference, np.float32)  # fresh, not from the cache
    worst = 0.0
    for first in range(0, 256, 32):
        colours = colour.all_colours(first, 32).reshape(32 * 16, 4096, 3)
        reference = colour.lab_a_reference(colours)
        worst = max(worst, float(np.abs(table.lookup(colours) - reference).max()))
        assert np.array_equal(paper.segment(colours).astype(bool), (reference >= 25.0) & (reference <= 70.0))
    assert worst <= 0.5
    assert worst < 1e-4  # float32 storage only


def test_pack_rgb_index_order():
    rgb = np.array([[[1, 2, 3], [255, 0, 128]]], np.uint8)
    assert colour.pack_rgb(rgb).tolist() == [[(1 << 16) | (2 << 8) | 3, (255 << 16) | 128]]


def test_colour_table_cache_round_trip(tmp_path, monkeypatch):
    monkeypatch.setenv("EYEINHAND_CACHE_DIR", str(tmp_path))
    calls = []

    def red_dominant(c):
        calls.append(1)
        return c[:, 0] > c[:, 1]

    first = colour.ColourTable(red_dominant, np.uint8, cache_key="test red>green")
    built = len(calls)
    second = colour.ColourTable(red_dominant, np.uint8, cache_key="test red>green")
    assert built > 0 and len(calls) == built  # second one was loaded, not rebuilt
    assert np.array_equal(first.table, second.table)
    assert len(list(tmp_path.glob("colour-table-*.npy"))) == 1


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_pipeline_equals_the_reference_pipeline(paper, seed):
    rng = np.random.default_rng(seed)
    image = scene()
    noise = rng.integers(-25, 26, image.shape)
    for _ in range(4):
        cx, cy, r = rng.integers(40, 600), rng.integers(40, 440), rng.integers(5, 70)
        image[disc_mask(image.shape, cx, cy, r)] = PEPPER
    specks = rng.integers(0, 480 * 640, 300)
    image.reshape(-1, 3)[specks] = PEPPER
    image = np.clip(image.astype(int) + noise, 0, 255).astype(np.uint8)
    fast = paper.detect(image, want_masks=True)
    reference = paper.detect_reference(image, want_masks=True)
    assert fast.found and fast == BlobFeatures(**{**reference.__dict__, "time_ms": fast.time_ms,
                                                    "mask": None, "segmentation": None})
    assert fast.cog_x == pytest.approx(reference.cog_x, abs=1e-9)
    assert np.array_equal(fast.mask, reference.mask)
    assert np.array_equal(fast.segmentation, reference.segmentation)


# --- the blob stage on synthetic images ------------------------------------------------------------------
def test_centre_of_gravity_within_half_a_pixel(paper):
    image = scene()
    cx, cy = 311.3, 187.7
    image[disc_mask(image.shape, cx, cy, 45.0)] = PEPPER
    features = paper.detect(image)
    assert features.found and features.num_regions == 1
    assert abs(features.cog_x - cx) < 0.5 and abs(features.cog_y - cy) < 0.5
    assert features.detector == "cielab_blob" and (features.image_width, features.image_height) == (640, 480)


def test_size_and_box_are_exact_without_noise(paper):
    # A shape that is a union of translates of the opening element is unchanged by the opening, so its
    # size and bounding box are known exactly.
    seed = np.zeros((480, 640), bool)
    seed[100:160, 200:290] = True
    seed[150:200, 250:260] = True
    fruit = ndimage.binary_dilation(seed, structure=disc(5).astype(bool))
    image = scene()
    image[fruit] = PEPPER
    features = paper.detect(image)
    rows, cols = np.nonzero(fruit)
    assert features.size_px == fruit.sum()
    assert features.bbox == (cols.min(), rows.min(), cols.max() - cols.min() + 1, rows.max() - rows.min() + 1)
    assert features.cog_x == pytest.approx(cols.mean(), abs=1e-9)
    assert features.cog_y == pytest.approx(rows.mean(), abs=1e-9)


def test_partly_occluded_fruit_gives_the_visible_part_centre(paper):
    image = scene()
    fruit = disc_mask(image.shape, 320, 240, 60)
    leaf = np.zeros_like(fruit)
    leaf[:, 330:] = True  # a leaf covers the right part of the fruit
    visible = fruit & ~leaf
    image[visible] = PEPPER
    features = paper.detect(image)
    rows, cols = np.nonzero(visible)
    assert abs(features.cog_x - cols.mean()) < 0.5 and abs(features.cog_y - rows.mean()) < 0.5
    assert features.cog_x < 300  # not the hidden full fruit's centre (320)
    assert abs(features.size_px - visible.sum()) <= 0.01 * visible.sum()


def test_specks_are_removed_by_the_opening(paper):
    rng = np.random.default_rng(7)
    image = scene()
    for _ in range(200):  # 1x1 and 2x2 specks: smaller than the 5 px element
        y, x, s = rng.integers(0, 478), rng.integers(0, 638), rng.integers(1, 3)
        image[y:y + s, x:x + s] = PEPPER
    assert not paper.detect(image).found
    unopened = blob_features(paper.segment(image), opening_diameter_px=1)
    assert unopened.found and unopened.num_regions > 100
    image[disc_mask(image.shape, 400, 300, 30)] = PEPPER
    features = paper.detect(image)
    assert features.found and features.num_regions == 1
    assert abs(features.cog_x - 400) < 0.5 and abs(features.cog_y - 300) < 0.5


def test_the_largest_of_several_regions_is_chosen(paper):
    image = scene()
    for (cx, cy, r) in [(100, 100, 30), (500, 350, 55), (300, 400, 40)]:
        image[disc_mask(image.shape, cx, cy, r)] = PEPPER
    features = paper.detect(image)
    assert features.num_regions == 3
    assert abs(features.cog_x - 500) < 0.5 and abs(features.cog_y - 350) < 0.5


def test_min_region_px_ignores_small_regions():
    image = scene()
    image[disc_mask(image.shape, 100, 100, 10)] = PEPPER
    detector = create("cielab_blob", {"min_region_px": 1000})
    assert not detector.detect(image).found
    image[disc_mask(image.shape, 400, 300, 30)] = PEPPER
    assert detector.detect(image).num_regions == 1


def test_no_fruit_means_not_found(paper):
    features = paper.detect(scene())
    assert not features.found and features.size_px == 0 and features.num_regions == 0
    assert not paper.detect(scene(background=YELLOW)).found


def test_region_at_the_image_border(paper):
    image = scene()
    image[disc_mask(image.shape, 0, 240, 50)] = PEPPER
    fast, reference = paper.detect(image), paper.detect_reference(image)
    assert fast.found and fast.bbox[0] == 0
    assert (fast.size_px, fast.bbox) == (reference.size_px, reference.bbox)


def test_blob_stage_implementations_agree_on_random_masks():
    rng = np.random.default_rng(11)
    for _ in range(5):
        mask = ndimage.binary_dilation(rng.random((120, 160)) > 0.97, iterations=rng.integers(1, 4))
        fast = blob_features(mask.astype(np.uint8), 5)
        reference = blob_features_reference(mask, 5)
        assert (fast.found, fast.size_px, fast.bbox, fast.num_regions) == (
            reference.found, reference.size_px, reference.bbox, reference.num_regions)
        if fast.found:
            assert fast.cog_x == pytest.approx(reference.cog_x) and fast.cog_y == pytest.approx(reference.cog_y)


def test_window_labelling_equals_labelling_the_whole_image():
    """components() labels only the window around the regions; labels, stats and centroids must be OpenCV's on
    the whole image, wherever the regions lie (odd and even offsets, touching the borders, none at all)."""
    rng = np.random.default_rng(5)
    for trial in range(40):
        mask = np.zeros((120, 160), np.uint8)
        for _ in range(trial % 5):
            centre = (int(rng.integers(-10, 170)), int(rng.integers(-10, 130)))
            axes = (int(rng.integers(1, 30)), int(rng.integers(1, 20)))
            cv2.ellipse(mask, centre, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
        found = components(mask, 1)
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=cv2.CV_32S)
        assert np.array_equal(found.labels, labels)
        assert np.array_equal(found.stats[1:], stats[1:]) and np.array_equal(found.centroids[1:], centroids[1:])
        for label in range(1, count):
            x, y, w, h = stats[label, :4]
            assert np.array_equal(found.pixels(label), labels[y:y + h, x:x + w] == label)


def test_disc_element():
    assert disc(5).tolist() == [[0, 1, 1, 1, 0], [1, 1, 1, 1, 1], [1, 1, 1, 1, 1], [1, 1, 1, 1, 1], [0, 1, 1, 1, 0]]
    assert disc(1).tolist() == [[1]]


def test_module_level_detect_uses_the_default_config():
    image = scene()
    image[disc_mask(image.shape, 200, 150, 40)] = PEPPER
    features = detect(image, want_masks=True)
    assert features.found and features.detector == "cielab_blob"
    assert features.mask.shape == (480, 640) and features.mask.sum() == features.size_px


# --- HSV / HSI ---------------------------------------------------------------------------------------------
def test_hsv_reference_matches_colorsys():
    rng = np.random.default_rng(5)
    colours = rng.integers(0, 256, (500, 3), dtype=np.uint8)
    ours = colour.rgb_to_hsv_reference(colours)
    for rgb, (h, s, v) in zip(colours, ours):
        eh, es, ev = colorsys.rgb_to_hsv(*(rgb / 255.0))
        assert s == pytest.approx(es, abs=1e-9) and v == pytest.approx(ev, abs=1e-9)
        if es > 0:
            assert min(abs(h - eh * 360), 360 - abs(h - eh * 360)) < 1e-6


def test_hsi_reference_known_values():
    hsi = colour.rgb_to_hsi_reference(np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0],
                                                [128, 128, 128], [0, 0, 0]], np.uint8))
    assert hsi[:4, 0] == pytest.approx([0, 120, 240, 60], abs=1e-6)
    assert hsi[:3, 1] == pytest.approx([1, 1, 1]) and hsi[:3, 2] == pytest.approx([1 / 3] * 3)
    assert hsi[4, 1] == pytest.approx(0, abs=1e-12) and hsi[5].tolist() == [0, 0, 0]


@pytest.mark.parametrize("name", ["hsi_range", "hsv_range"])
def test_hue_detector_finds_a_yellow_fruit(name):
    image = scene()
    image[disc_mask(image.shape, 450, 150, 50)] = YELLOW
    image[disc_mask(image.shape, 150, 350, 70)] = PEPPER  # larger, but red: not this detector's colour
    detector = create(name)
    features = detector.detect(image)
    assert features.found and features.num_regions == 1 and features.detector == name
    assert abs(features.cog_x - 450) < 0.5 and abs(features.cog_y - 150) < 0.5
    assert np.array_equal(detector.segment(image).astype(bool), detector.segment_reference(image))
    assert abs(create("cielab_blob").detect(image).cog_x - 150) < 0.5  # the paper's detector takes the red one


def test_hue_range_wraps_through_zero_for_red():
    image = scene()
    image[disc_mask(image.shape, 320, 240, 40)] = PEPPER
    detector = create("hsv_range", {"hue_min_deg": 340.0, "hue_max_deg": 20.0})
    features = detector.detect(image)
    assert features.found and abs(features.cog_x - 320) < 0.5


# --- input checks and the overlay -----------------------------------------------------------------------
@pytest.mark.parametrize("bad, words", [
    (np.zeros((0, 640, 3), np.uint8), "empty"),
    (np.zeros((48, 64, 4), np.uint8), "shape"),
    (np.zeros((48, 64, 3), np.uint16), "dtype"),
    (np.full((48, 64, 3), np.nan, np.float32), "NaN"),
    (np.full((48, 64, 3), 2.0, np.float32), "[0, 1]"),
    ("not an image", "numpy"),
])
def test_bad_images_raise_input_error(paper, bad, words):
    with pytest.raises(InputError, match=None) as err:
        paper.detect(bad)
    assert words in str(err.value)


def test_grey_and_float_images_are_accepted(paper):
    assert check_rgb(np.zeros((4, 5), np.uint8)).shape == (4, 5, 3)
    image = scene().astype(np.float32) / 255.0
    image[disc_mask(image.shape, 100, 100, 20)] = np.array(PEPPER) / 255.0
    assert paper.detect(image).found


def test_overlay_marks_the_region(paper):
    image = scene()
    image[disc_mask(image.shape, 320, 240, 50)] = PEPPER
    features = paper.detect(image, want_masks=True)
    out = draw_overlay(image, features)
    assert out.shape == image.shape and out.dtype == np.uint8
    assert not np.array_equal(out[240, 300], image[240, 300])  # tinted inside the region
    assert np.array_equal(out[400, 100], image[400, 100])       # untouched far away
    assert tuple(out[240, 320]) == (255, 255, 0)                 # the centre-of-gravity marker
    empty = paper.detect(scene(), want_masks=True)
    assert draw_overlay(scene(), empty).shape == image.shape
