"""``eyeinhand calibrate-detector IMAGE... --mask MASK.png [--detector NAME] --out PARAMS.yaml``.

Fits a detector's colour ranges to labelled pixels and writes a ``--params`` YAML for ``eyeinhand
detect`` and fruit_detection_node. Labels: a mask per image (``--mask`` once for all images or once
per image; white = fruit, black = not fruit, other grey levels unlabelled) or rectangles
(``--roi x,y,w,h`` on fruit, ``--background-roi x,y,w,h`` on no fruit, the same for every image).

The images go through the detector's colour constancy first (what the detector will see). The fit
searches the range bounds among quantiles of the fruit pixels (CIELab a for cielab_blob; hue about
the fruit's mean hue, saturation and value or intensity for hsv_range / hsi_range) and keeps the
bounds with the best F1 score on the labelled pixels. It prints the precision and recall of the
per-pixel rule and of the whole pipeline (opening, shape priors) on the labelled pixels, and for
``--check IMAGE --check-mask MASK`` (held back from the fit) the same figures on that image.

Bad input (missing or unreadable files, 16-bit, black, saturated, single-colour or grey images,
masks of another size or without fruit or background pixels) is one line on stderr, exit status 1.
"""
from __future__ import annotations

import argparse
import itertools
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from eyeinhand.camera.sources import BadFrame, read_image_file
from eyeinhand.detection import registry
from eyeinhand.errors import EyeInHandError, InputError

MAX_SAMPLES = 40000          # labelled pixels per class used by the search
LOWER_Q = (0.0, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1)   # candidate quantiles of the fruit pixels for lower bounds
BLACK_LEVEL = 10             # an image whose brightest value is below this is black
SATURATED_SHARE = 0.5        # more than this share of pixels at 255 in a channel: saturated


@dataclass
class Labelled:
    name: str
    raw: np.ndarray          # as read
    rgb: np.ndarray          # as the detector's colour rule sees it (after colour constancy)
    fruit: np.ndarray        # (H, W) bool
    background: np.ndarray   # (H, W) bool


def check_colour_image(rgb: np.ndarray, name: str) -> None:
    """InputError naming why ``rgb`` cannot calibrate colour ranges."""
    if int(rgb.max()) < BLACK_LEVEL:
        raise InputError(f"{name}: image is black (brightest value {int(rgb.max())})")
    if (rgb == 255).mean(axis=(0, 1)).max() > SATURATED_SHARE:
        raise InputError(f"{name}: image is saturated (over {SATURATED_SHARE:.0%} of the pixels at 255)")
    flat = rgb.reshape(-1, 3)
    if (flat == flat[0]).all():
        raise InputError(f"{name}: image is a single colour {tuple(int(v) for v in flat[0])}")
    if (flat[:, 0] == flat[:, 1]).all() and (flat[:, 1] == flat[:, 2]).all():
        raise InputError(f"{name}: image is grey (monochrome); colour ranges need a colour image")


def read_mask(path: str, shape: tuple[int, int], image_name: str) -> tuple[np.ndarray, np.ndarray]:
    """(fruit, background) bool masks from a mask file: white (> 200) fruit, black (< 55) background."""
    data = Path(path).read_bytes() if Path(path).is_file() else b""
    mask = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
    if mask is None:
        raise InputError(f"{path}: mask is missing or not a readable image")
    if mask.dtype != np.uint8:
        raise InputError(f"{path}: {mask.dtype} masks are not supported (need 8-bit)")
    if mask.ndim == 3:
        mask = mask[..., :3].max(axis=2)
    if mask.shape != shape:
        raise InputError(f"{path}: mask is {mask.shape[1]}x{mask.shape[0]} but {image_name} is {shape[1]}x{shape[0]}")
    fruit, background = mask > 200, mask < 55
    if not fruit.any():
        raise InputError(f"{path}: mask has no fruit (white) pixels")
    if not background.any():
        raise InputError(f"{path}: mask has no background (black) pixels")
    return fruit, background


def parse_roi(text: str, option: str) -> tuple[int, int, int, int]:
    try:
        x, y, w, h = (int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{option} {text!r}: expected x,y,w,h in px") from None
    if x < 0 or y < 0 or w <= 0 or h <= 0:
        raise InputError(f"{option} {text!r}: x and y must be >= 0, w and h > 0")
    return x, y, w, h


def roi_mask(roi: tuple[int, int, int, int], shape: tuple[int, int], option: str, image_name: str) -> np.ndarray:
    x, y, w, h = roi
    if x + w > shape[1] or y + h > shape[0]:
        raise InputError(f"{option} {x},{y},{w},{h} reaches outside {image_name} ({shape[1]}x{shape[0]})")
    mask = np.zeros(shape, bool)
    mask[y:y + h, x:x + w] = True
    return mask


def load(image: str, detector, mask: str | None = None, roi=None, background_roi=None) -> Labelled:
    """One labelled image, checked, colour-corrected as ``detector`` would."""
    try:
        rgb = read_image_file(image)
    except BadFrame as err:
        raise InputError(str(err)) from None
    check_colour_image(rgb, image)
    shape = rgb.shape[:2]
    if mask is not None:
        fruit, background = read_mask(mask, shape, image)
    else:
        fruit = roi_mask(roi, shape, "--roi", image)
        background = roi_mask(background_roi, shape, "--background-roi", image) & ~fruit
        if not background.any():
            raise InputError("--background-roi lies entirely inside --roi: no background pixels")
    normalise = getattr(detector, "normalise", None)
    return Labelled(image, rgb, normalise(rgb) if callable(normalise) else rgb, fruit, background)


def _sample(pixels: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return pixels if len(pixels) <= MAX_SAMPLES else pixels[rng.choice(len(pixels), MAX_SAMPLES, replace=False)]


def candidates(name: str, channels: np.ndarray):
    """Candidate colour-range parameters of detector ``name`` from its :meth:`channels` of the fruit pixels."""
    if name == "cielab_blob":
        for low, high in itertools.product(LOWER_Q, LOWER_Q):
            yield {"a_min": float(np.quantile(channels, low)), "a_max": float(np.quantile(channels, 1.0 - high))}
        return
    third = "value" if name == "hsv_range" else "intensity"
    hue, sat, bright = channels[:, 0], channels[:, 1], channels[:, 2]
    angle = np.deg2rad(hue)
    centre = np.rad2deg(np.arctan2((sat * np.sin(angle)).sum(), (sat * np.cos(angle)).sum()))
    offset = (hue - centre + 180.0) % 360.0 - 180.0
    for hue_q, sat_q, bright_q in itertools.product(LOWER_Q, LOWER_Q, LOWER_Q):
        low, high = np.quantile(offset, hue_q), np.quantile(offset, 1.0 - hue_q)
        yield {"hue_min_deg": float((centre + low) % 360.0), "hue_max_deg": float((centre + high) % 360.0),
               "saturation_min": float(np.quantile(sat, sat_q)), "saturation_max": 1.0,
               f"{third}_min": float(np.quantile(bright, bright_q)), f"{third}_max": 1.0}


def precision_recall(predicted_fruit: np.ndarray, predicted_background: np.ndarray) -> tuple[float, float]:
    """From the predictions on fruit pixels and on background pixels."""
    tp, fn = int(np.count_nonzero(predicted_fruit)), int(np.count_nonzero(~predicted_fruit))
    fp = int(np.count_nonzero(predicted_background))
    return (tp / (tp + fp) if tp + fp else 0.0), (tp / (tp + fn) if tp + fn else 0.0)


def _f1(precision: float, recall: float) -> float:
    return 2 * precision * recall / (precision + recall) if precision + recall else 0.0


def fit(name: str, base: dict, images: list[Labelled], seed: int = 0) -> tuple[dict, tuple[float, float]]:
    """(fitted colour parameters rounded to 3 decimals, per-pixel (precision, recall) on the labelled pixels)."""
    rng = np.random.default_rng(seed)
    fruit = _sample(np.concatenate([im.rgb[im.fruit] for im in images]), rng)
    background = _sample(np.concatenate([im.rgb[im.background] for im in images]), rng)
    start = registry.create(name, base)
    fruit, background = start.channels(fruit), start.channels(background)
    best, best_score = None, (-1.0, 0.0, 0.0)
    for candidate in candidates(name, fruit):
        candidate = {k: round(v, 3) for k, v in candidate.items()}
        try:
            detector = registry.create(name, {**base, **candidate})
        except EyeInHandError:
            continue  # e.g. a collapsed range
        pr = precision_recall(detector.in_range(fruit), detector.in_range(background))
        score = (_f1(*pr), *pr)
        if score > best_score:
            best, best_score = candidate, score
    if best is None:
        raise InputError(f"no usable {name} colour range fits the labelled fruit pixels")
    return best, best_score[1:]


def scores(detector, images: list[Labelled]) -> tuple[tuple[float, float], tuple[float, float]]:
    """((precision, recall) of the colour rule, the same of the whole pipeline) on the labelled pixels.

    The pipeline is the reference one (numpy, scipy), bit-identical to the fast path without building
    its colour table."""
    rule = [detector.classify(im.rgb) for im in images]
    pipeline = [detector.detect_reference(im.raw, want_masks=True).segmentation for im in images]
    return tuple(precision_recall(np.concatenate([m[im.fruit] for m, im in zip(masks, images)]),
                                  np.concatenate([m[im.background] for m, im in zip(masks, images)]))
                 for masks in (rule, pipeline))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("images", nargs="+", metavar="IMAGE", help="colour images showing the fruit")
    parser.add_argument("--mask", action="append", metavar="MASK.png",
                        help="white on fruit, black elsewhere; once for all images or once per image")
    parser.add_argument("--roi", metavar="x,y,w,h", help="a rectangle on fruit (instead of --mask)")
    parser.add_argument("--background-roi", metavar="x,y,w,h", help="a rectangle without fruit (with --roi)")
    parser.add_argument("--detector", default=None, help="detector to fit (cielab_blob, hsv_range, hsi_range; "
                        "default: the one of --params or config/fruit_detection.yaml)")
    parser.add_argument("--params", metavar="FILE.yaml", help="start from these detection parameters "
                        "(colour constancy, opening, priors)")
    parser.add_argument("--out", required=True, metavar="PARAMS.yaml", help="where to write the fitted parameters")
    parser.add_argument("--check", metavar="IMAGE", help="a held-back image to report the fitted figures on")
    parser.add_argument("--check-mask", metavar="MASK.png", help="its mask")


def _labels(args) -> list[tuple]:
    """(image, mask, roi, background roi) per image from the options."""
    if args.mask:
        if args.roi or args.background_roi:
            raise InputError("give either --mask or --roi with --background-roi, not both")
        if len(args.mask) not in (1, len(args.images)):
            raise InputError(f"{len(args.mask)} masks for {len(args.images)} images: give one, or one per image")
        masks = args.mask * len(args.images) if len(args.mask) == 1 else args.mask
        return [(image, mask, None, None) for image, mask in zip(args.images, masks)]
    if not (args.roi and args.background_roi):
        raise InputError("label the fruit: --mask MASK.png, or --roi x,y,w,h with --background-roi x,y,w,h")
    roi, background = parse_roi(args.roi, "--roi"), parse_roi(args.background_roi, "--background-roi")
    return [(image, None, roi, background) for image in args.images]


def run(args: argparse.Namespace) -> int:
    if bool(args.check) != bool(args.check_mask):
        raise InputError("--check IMAGE needs --check-mask MASK.png (and the other way round)")
    config = registry.load_config(args.params)
    name = args.detector or config["detector"]
    if name not in ("cielab_blob", "hsv_range", "hsi_range"):
        raise InputError(f"calibrate-detector fits cielab_blob, hsv_range or hsi_range, not {name!r}")
    base = registry.merge_params(config, {"detector": name})["detectors"].get(name) or {}
    start = registry.create(name, base)
    images = [load(image, start, mask, roi, bg) for image, mask, roi, bg in _labels(args)]
    fitted, _ = fit(name, base, images)
    detector = registry.create(name, {**base, **fitted})
    (rule_p, rule_r), (pipe_p, pipe_r) = scores(detector, images)
    print(f"{name} fitted on {len(images)} image(s): " + ", ".join(f"{k} {v:g}" for k, v in fitted.items()))
    print(f"labelled pixels: colour rule precision {rule_p:.3f} recall {rule_r:.3f}; "
          f"pipeline (opening, priors) precision {pipe_p:.3f} recall {pipe_r:.3f}")
    if args.check:
        (rule_p, rule_r), (pipe_p, pipe_r) = scores(detector, [load(args.check, start, args.check_mask)])
        print(f"held-back {args.check}: colour rule precision {rule_p:.3f} recall {rule_r:.3f}; "
              f"pipeline precision {pipe_p:.3f} recall {pipe_r:.3f}")
    out = Path(args.out)
    text = (f"# Written by `eyeinhand calibrate-detector` from {', '.join(args.images)}; a --params file for\n"
            f"# `eyeinhand detect` and fruit_detection_node (shape of config/fruit_detection.yaml).\n"
            + yaml.safe_dump({"detector": name, "detectors": {name: {**base, **fitted}}}, sort_keys=False))
    try:
        out.write_text(text)
    except OSError as err:
        raise InputError(f"cannot write {out}: {err.strerror or err}") from None
    print(f"wrote {out}")
    return 0
