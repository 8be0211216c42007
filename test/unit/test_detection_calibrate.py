"""eyeinhand calibrate-detector: fitting colour ranges to labelled pixels, and its bad input."""
import cv2
import numpy as np
import pytest
import yaml

from eyeinhand.cli import main
from eyeinhand.detection import registry

LEAF, POLE, WALL = (50, 120, 35), (140, 102, 66), (180, 185, 190)


def make_image(seed, fruit_rgb=(150, 18, 14), cx=300, cy=240, r=70):
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:480, 0:640]
    image = np.empty((480, 640, 3), np.float32)
    image[:] = LEAF
    image[:80] = WALL
    image[:, 480:500] = POLE
    shade = 0.75 + 0.25 * np.cos((cols - cx) / r) * np.cos((rows - cy) / r)
    fruit = (cols - cx) ** 2 + (rows - cy) ** 2 <= r ** 2
    image[fruit] = np.asarray(fruit_rgb, np.float32) * shade[fruit, None]
    image += rng.normal(0, 5, image.shape).astype(np.float32)
    return np.clip(image, 0, 255).astype(np.uint8), fruit


def write(tmp_path, name, rgb, fruit):
    image, mask = tmp_path / f"{name}.png", tmp_path / f"{name}_mask.png"
    cv2.imwrite(str(image), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(mask), fruit.astype(np.uint8) * 255)
    return str(image), str(mask)


def figures(line):
    words = line.replace(";", "").split()
    return {f"{words[i - 1]}_{words[i]}": float(words[i + 1]) for i, w in enumerate(words)
            if w in ("precision", "recall") and i + 1 < len(words)}


def test_fit_writes_params_that_detect_the_fruit_and_hold_on_a_held_back_image(tmp_path, capsys):
    image, mask = write(tmp_path, "a", *make_image(1))
    held, held_mask = write(tmp_path, "b", *make_image(2, cx=250, cy=260, r=60))
    out = tmp_path / "params.yaml"
    assert main(["calibrate-detector", image, "--mask", mask, "--out", str(out),
                 "--check", held, "--check-mask", held_mask]) == 0
    lines = capsys.readouterr().out.splitlines()
    fitted = [ln for ln in lines if ln.startswith("labelled pixels")][0]
    check = [ln for ln in lines if ln.startswith("held-back")][0]
    fit_numbers = [float(w) for w in fitted.replace(";", "").split() if w[0].isdigit()]
    held_numbers = [float(w) for w in check.replace(";", "").split() if w[0].isdigit()]
    assert min(fit_numbers) > 0.95
    assert max(abs(a - b) for a, b in zip(fit_numbers, held_numbers)) < 0.03
    params = yaml.safe_load(out.read_text())
    assert params["detector"] == "cielab_blob"
    fitted_range = params["detectors"]["cielab_blob"]
    assert 5 < fitted_range["a_min"] < fitted_range["a_max"]
    detector = registry.from_config(registry.load_config(out))
    features = detector.detect(make_image(3, cx=200)[0])
    assert features.found and features.cog_x == pytest.approx(200, abs=3)


def test_fit_hsv_to_a_yellow_fruit_with_rectangles(tmp_path, capsys):
    rgb, _ = make_image(4, fruit_rgb=(230, 200, 30))
    image, _ = write(tmp_path, "y", rgb, np.zeros((480, 640), bool))
    out = tmp_path / "yellow.yaml"
    assert main(["calibrate-detector", image, "--detector", "hsv_range", "--roi", "270,210,60,60",
                 "--background-roi", "0,0,640,480", "--out", str(out)]) == 0
    assert "hsv_range fitted" in capsys.readouterr().out
    params = yaml.safe_load(out.read_text())["detectors"]["hsv_range"]
    assert 35 < params["hue_min_deg"] < params["hue_max_deg"] < 70
    features = registry.from_config(registry.load_config(out)).detect(make_image(5, fruit_rgb=(230, 200, 30))[0])
    assert features.found and features.cog_x == pytest.approx(300, abs=3)


def test_fit_red_hue_range_wraps_through_zero(tmp_path, capsys):
    rgb, fruit = make_image(6, fruit_rgb=(170, 12, 30))  # hue just below 360
    image, mask = write(tmp_path, "r", rgb, fruit)
    out = tmp_path / "red.yaml"
    assert main(["calibrate-detector", image, "--mask", mask, "--detector", "hsi_range", "--out", str(out)]) == 0
    params = yaml.safe_load(out.read_text())["detectors"]["hsi_range"]
    assert params["hue_min_deg"] > 300
    assert min(figures([ln for ln in capsys.readouterr().out.splitlines() if "labelled" in ln][0]).values()) > 0.9


def bad_inputs(tmp_path):
    rgb, fruit = make_image(7)
    good, mask = write(tmp_path, "good", rgb, fruit)
    cases = {}

    def image_case(name, array, expected):
        path = tmp_path / f"{name}.png"
        cv2.imwrite(str(path), array)
        cases[name] = ([str(path), "--mask", mask], expected)

    image_case("black", np.zeros((480, 640, 3), np.uint8), "image is black")
    image_case("saturated", np.full((480, 640, 3), 255, np.uint8), "saturated")
    image_case("single", np.full((480, 640, 3), (20, 90, 200), np.uint8), "single colour")
    image_case("mono", cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), "grey (monochrome)")
    image_case("deep", (rgb.astype(np.uint16) * 256), "uint16")
    image_case("small", cv2.resize(rgb, (320, 240)), "mask is 640x480 but")
    empty = tmp_path / "empty_mask.png"
    cv2.imwrite(str(empty), np.zeros((480, 640), np.uint8))
    cases["no_fruit"] = ([good, "--mask", str(empty)], "no fruit (white) pixels")
    full = tmp_path / "full_mask.png"
    cv2.imwrite(str(full), np.full((480, 640), 255, np.uint8))
    cases["no_background"] = ([good, "--mask", str(full)], "no background (black) pixels")
    cases["missing_mask"] = ([good, "--mask", str(tmp_path / "nope.png")], "mask is missing")
    cases["missing_image"] = ([str(tmp_path / "nope.png"), "--mask", mask], "cannot read")
    cases["roi_outside"] = ([good, "--roi", "600,400,100,100", "--background-roi", "0,0,10,10"], "reaches outside")
    cases["roi_garbled"] = ([good, "--roi", "1,2,3", "--background-roi", "0,0,10,10"], "expected x,y,w,h")
    cases["no_labels"] = ([good], "label the fruit")
    cases["two_masks_three_images"] = ([good, good, good, "--mask", mask, "--mask", mask], "2 masks for 3 images")
    cases["check_without_mask"] = ([good, "--mask", mask, "--check", good], "--check IMAGE needs --check-mask")
    cases["unfittable_detector"] = ([good, "--mask", mask, "--detector", "pkg.mod:factory"], "fits cielab_blob")
    return cases


@pytest.mark.parametrize("case", ["black", "saturated", "single", "mono", "deep", "small", "no_fruit",
                                  "no_background", "missing_mask", "missing_image", "roi_outside", "roi_garbled",
                                  "no_labels", "two_masks_three_images", "check_without_mask",
                                  "unfittable_detector"])
def test_bad_input_is_one_line(tmp_path, capsys, case):
    args, expected = bad_inputs(tmp_path)[case]
    out = tmp_path / "out.yaml"
    assert main(["calibrate-detector", *args, "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err, err
    assert "internal error" not in err and "Traceback" not in err
    assert not out.exists()
