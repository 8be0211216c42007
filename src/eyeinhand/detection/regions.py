"""Every fruit region of an image with its ripeness class, for the world model (issue 14).

The servo's detector reports the largest ripe region only (:mod:`eyeinhand.detection.detectors`).
:class:`RegionDetector` reports all of them, each with a ripeness class from configurable colour
classes (``ripeness_classes`` in config/fruit_detection.yaml: ripe red, unripe green, yellow). A
class is a registered detector (its colour rule, smoothing, colour constancy, opening, size limit
and shape priors) with parameters of its own, plus an optional ``min_solidity`` (area over convex
hull area; a round fruit is close to 1, a leaf blade folded or merged with its neighbours is not).
A pixel belongs to the first class in the configured order whose colour rule it meets, so two
classes never share a pixel. Each region gives its centre of gravity, area, bounding box and mean
colour (of the image as received, [0, 1]). ROS-free.
"""
from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from eyeinhand import config
from eyeinhand.config import Param
from eyeinhand.detection import registry
from eyeinhand.detection.blob import brightest_channel, check_rgb, components
from eyeinhand.errors import ConfigError

CLASS_SPEC = (
    Param("name", str, "ripeness class name, e.g. ripe"),
    Param("detector", str, "registered detector whose pipeline finds this class's regions"),
    Param("params", dict, "parameters of that detector for this class, over detectors.<detector>"),
    Param("min_solidity", float, "regions with a smaller area / convex hull area are refused; 0 = off", 0.0, 1.0),
    Param("split_touching", bool, "split regions of touching fruits, then judge each part's shape"),
    Param("split_min_radius_fraction", float, "a part's inscribed radius is at least this fraction of the largest",
          0.05, 1.0),
)


@dataclass(frozen=True)
class Region:
    """One fruit region: centre (column, row) px, area px, box (x, y, w, h) px, ripeness class, mean RGB [0, 1]."""

    ripeness: str
    centre_px: tuple[float, float]
    area_px: int
    bbox: tuple[int, int, int, int]
    mean_rgb: tuple[float, float, float]

    def as_dict(self) -> dict:
        return {"ripeness": self.ripeness, "centre_px": [round(v, 3) for v in self.centre_px],
                "area_px": self.area_px, "bbox": list(self.bbox), "mean_rgb": [round(v, 4) for v in self.mean_rgb]}


@dataclass(frozen=True)
class Detections:
    """Every region of one image (largest first within each class, classes in the configured order)."""

    regions: tuple[Region, ...]
    image_width: int
    image_height: int
    time_ms: float
    rejected: tuple[str, ...] = ()   # "class: reason" of every region a class refused

    def of_class(self, name: str) -> list[Region]:
        return [r for r in self.regions if r.ripeness == name]


@dataclass(frozen=True)
class _Class:
    name: str
    detector: object
    min_solidity: float
    split: bool
    split_min_radius_fraction: float


def solidity(mask: np.ndarray) -> float:
    """Area over the area of the convex hull of one region's (H, W) bool/uint8 mask (1 for a convex shape)."""
    mask = np.ascontiguousarray(mask, dtype=np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return 0.0
    hull = cv2.convexHull(np.vstack(contours))
    # the hull of pixel centres misses half a pixel all round: compare with the region's pixels inside it
    hull_mask = np.zeros_like(mask)
    cv2.fillConvexPoly(hull_mask, hull, 1)
    return float(np.count_nonzero(mask)) / max(float(np.count_nonzero(hull_mask)), 1.0)


def prepared(detector, rgb: np.ndarray, cache: dict) -> tuple[np.ndarray, np.ndarray]:
    """A colour detector's ``prepared(rgb)`` (smoothed image, colour-table index of the colour-corrected one);
    ``cache`` keeps it per (smoothing, constancy) setting so that detectors with the same setting compute it
    once per image."""
    key = (detector.smoothing_px, detector.constancy, detector.percentile, detector.max_gain)
    if key not in cache:
        cache[key] = detector.prepared(rgb)
    return cache[key]


def segment(detector, rgb: np.ndarray, cache: dict) -> np.ndarray:
    """A colour detector's (H, W) uint8 mask of ``rgb`` (``cache``: see :func:`prepared`)."""
    return detector.segment_index(prepared(detector, rgb, cache)[1])


def read_classes(data: Sequence) -> list[dict]:
    """The checked ``ripeness_classes`` list of a detection config (ConfigError naming the entry)."""
    if not isinstance(data, (list, tuple)) or not data:
        raise ConfigError("ripeness_classes must be a non-empty list of {name, detector, params, min_solidity}")
    out, names = [], set()
    for index, entry in enumerate(data):
        where = f"ripeness_classes[{index}]"
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{where} must be a mapping, got {entry!r}")
        checked = config.check(CLASS_SPEC, {"params": {}, **entry}, where=where)
        if not checked["name"] or checked["name"] in names:
            raise ConfigError(f"{where}.name must be a new, non-empty class name, got {checked['name']!r}")
        if checked["detector"] not in registry.available():
            raise ConfigError(f"{where}.detector {checked['detector']!r} is not one of "
                              f"{', '.join(registry.available())}")
        names.add(checked["name"])
        out.append(checked)
    return out


class RegionDetector:
    """Every fruit region of an image, classified by ripeness (see the module docstring)."""

    def __init__(self, classes: Sequence[Mapping]):
        self.classes = [_Class(c["name"], registry.create(c["detector"], c["params"]), c["min_solidity"],
                               c["split_touching"], c["split_min_radius_fraction"]) for c in read_classes(classes)]

    @classmethod
    def from_config(cls, data: Mapping) -> RegionDetector:
        """From a detection config (config/fruit_detection.yaml's shape)."""
        return cls(data.get("ripeness_classes"))

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.classes]

    @property
    def description(self) -> str:
        """The classes and their detectors, e.g. "ripe:cielab_blob unripe:hsv_range"."""
        return " ".join(f"{c.name}:{c.detector.name}" for c in self.classes)

    def prepare(self) -> None:
        """Build (or load) every class's colour table now rather than on the first image."""
        for c in self.classes:
            c.detector.prepare()

    def detect(self, rgb: np.ndarray, cache: dict | None = None) -> Detections:
        """All regions of an (H, W, 3) RGB image (InputError if the image is unusable).

        ``cache``: the image's normalised versions (see :func:`segment`), shared with other detectors of it."""
        start = time.perf_counter()
        rgb = check_rgb(rgb)
        height, width = rgb.shape[:2]
        cache = {} if cache is None else cache
        claimed = np.zeros((height, width), bool)
        regions, rejected = [], []
        for c in self.classes:
            d = c.detector
            smoothed, index = prepared(d, rgb, cache)
            mask = d.segment_index(index).astype(bool)
            mask &= ~claimed
            claimed |= mask
            # split classes judge the shape of each part, not of the touching group
            found = components(mask, d.opening_diameter_px, d.min_region_px, None if c.split else d.priors,
                               smoothed)
            rejected += [f"{c.name}: {reason}" for reason in found.rejected]
            mine = []
            for label in found.accepted:
                x, y = (int(v) for v in found.stats[label, :2])
                pixels = found.pixels(label)
                parts = split_touching(pixels, c.split_min_radius_fraction) if c.split else [pixels]
                for part in parts:
                    region, reason = self._region(c, part, (x, y), rgb, smoothed, judge_shape=c.split)
                    if region is not None:
                        mine.append(region)
                    elif reason:
                        rejected.append(f"{c.name}: {reason}")
            regions += sorted(mine, key=lambda r: -r.area_px)
        return Detections(tuple(regions), width, height, (time.perf_counter() - start) * 1e3, tuple(rejected))

    @staticmethod
    def _region(c: _Class, pixels: np.ndarray, offset: tuple[int, int], rgb: np.ndarray, smoothed: np.ndarray,
                judge_shape: bool) -> tuple[Region | None, str]:
        """The region of one mask (crop at ``offset``) or (None, why not); the priors only when ``judge_shape``
        (the shading prior on ``smoothed``, the image the detector smoothed)."""
        d = c.detector
        m = cv2.moments(pixels.view(np.uint8), binaryImage=True)
        area = int(round(m["m00"]))
        if area < d.min_region_px:
            return None, ""
        cx, cy = m["m10"] / m["m00"] + offset[0], m["m01"] / m["m00"] + offset[1]
        if judge_shape and d.priors.active:
            reason = d.priors.reason(area, m["mu20"], m["mu02"], m["mu11"], cx, cy)
            if not reason and d.priors.min_shading > 0:
                h, w = pixels.shape
                values = brightest_channel(smoothed[offset[1]:offset[1] + h, offset[0]:offset[0] + w][pixels])
                reason = d.priors.shading_reason(values, area, cx, cy)
            if reason:
                return None, reason
        if c.min_solidity > 0:
            value = solidity(pixels)
            if value < c.min_solidity:
                return None, (f"not convex (solidity {value:.2f} < {c.min_solidity:g}), {area} px "
                              f"at ({cx:.0f}, {cy:.0f})")
        bx, by, bw, bh = cv2.boundingRect(pixels.view(np.uint8))
        x, y = offset[0] + bx, offset[1] + by
        inside = pixels[by:by + bh, bx:bx + bw]
        mean = tuple(float(v) / 255.0 for v in rgb[y:y + bh, x:x + bw][inside].mean(axis=0))
        return Region(c.name, (float(cx), float(cy)), area, (x, y, bw, bh), mean), ""


NECK = 0.75  # two touching round fruits narrow to well under this fraction of the smaller radius


def split_touching(mask: np.ndarray, min_radius_fraction: float) -> list[np.ndarray]:
    """Split one region of touching round fruits into one mask per fruit (a single fruit stays whole).

    The centres are the peaks of the distance transform (inscribed circles) that have at least
    ``min_radius_fraction`` of the largest radius and lie outside the inscribed circle of every larger
    peak, with the region narrowing between the two (a neck under NECK of the smaller radius: an
    elongated leaf keeps its width and stays whole); every pixel goes to the circle it lies deepest in
    (its radius minus the distance to its centre).
    """
    padded = np.pad(mask.view(np.uint8), 1)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 5)[1:-1, 1:-1]
    top = float(dist.max())
    peaks = (dist >= cv2.dilate(dist, np.ones((3, 3), np.uint8))) & (dist >= max(min_radius_fraction * top, 1.0))
    rows, cols = np.nonzero(peaks)
    order = np.argsort(-dist[rows, cols], kind="stable")
    centres: list[tuple[float, float, float]] = []   # (column, row, radius)
    steps = np.linspace(0.0, 1.0, 24)

    def pinched(a: float, b: float, col: float, row: float, radius: float) -> bool:
        """The region narrows between the two centres to under NECK of the smaller radius."""
        path = dist[np.rint(b + steps * (row - b)).astype(int), np.rint(a + steps * (col - a)).astype(int)]
        return float(path.min()) < NECK * radius

    for k in order:
        col, row, radius = float(cols[k]), float(rows[k]), float(dist[rows[k], cols[k]])
        if all(np.hypot(col - a, row - b) > r and pinched(a, b, col, row, radius) for a, b, r in centres):
            centres.append((col, row, radius))
    if len(centres) <= 1:
        return [mask]
    grid_rows, grid_cols = np.mgrid[0:mask.shape[0], 0:mask.shape[1]]
    depth = np.stack([r - np.hypot(grid_cols - a, grid_rows - b) for a, b, r in centres])
    owner = np.argmax(depth, axis=0)
    return [mask & (owner == i) for i in range(len(centres))]
