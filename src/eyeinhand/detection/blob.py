"""The blob stage shared by every detector: opening, labelling, largest region -> features (paper 3.3.3).

A binary segmentation is cleaned by an opening (erosion then dilation) with a round element, the
connected regions (8-neighbourhood) are labelled, regions refused by the shape priors
(:class:`ShapePriors`: elongated like a stem or peduncle, or thinner than a fruit) are set aside with
their reason, and the largest remaining one gives the features: centre of gravity (mean column and
row of its pixels), size (pixel count) and bounding box. Pixels outside
the image count as background for the opening, so a region touching the border is eroded there too
(Halcon's region semantics). Two implementations: :func:`blob_features` (OpenCV, the fast path)
and :func:`blob_features_reference` (scipy.ndimage, straightforward); they give identical results.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy import ndimage

from eyeinhand.errors import InputError


@dataclass(frozen=True)
class BlobFeatures:
    """Features of the largest fruit region in one image; pixel coordinates, (0, 0) = top-left pixel centre.

    ``found`` is False when no region survived; the numbers are then 0. ``bbox`` is (x, y, w, h) in
    px. ``mask`` (the chosen region) and ``segmentation`` (all regions after the opening) are
    (H, W) bool arrays when the caller asked for them, else None; ``segmentation`` holds the regions
    the shape priors accepted. ``rejected`` gives one reason per refused region, largest first.
    """

    found: bool
    cog_x: float = 0.0
    cog_y: float = 0.0
    size_px: int = 0
    bbox: tuple[int, int, int, int] = (0, 0, 0, 0)
    num_regions: int = 0
    image_width: int = 0
    image_height: int = 0
    time_ms: float = field(default=0.0, compare=False)
    detector: str = ""
    mask: np.ndarray | None = field(default=None, repr=False, compare=False)
    segmentation: np.ndarray | None = field(default=None, repr=False, compare=False)
    rejected: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        """JSON-ready dict of the scalar features (no masks)."""
        return {"found": self.found, "cog_x": self.cog_x, "cog_y": self.cog_y, "size_px": self.size_px,
                "bbox": list(self.bbox), "num_regions": self.num_regions, "image_width": self.image_width,
                "image_height": self.image_height, "time_ms": self.time_ms, "detector": self.detector,
                "rejected": list(self.rejected)}


@dataclass(frozen=True)
class ShapePriors:
    """What a fruit region looks like, from the second moments of its pixels (equivalent ellipse).

    ``max_elongation``: largest ratio of the ellipse's major to minor axis (a round fruit is about 1,
    a stem seen along its length many times that); 0 = no limit. ``min_width_px``: smallest minor
    axis, px (4 sqrt of the smaller moment eigenvalue; a W px wide bar gives 1.15 W); 0 = no limit.
    ``min_shading``: smallest spread of the region's brightness (:func:`shading`): a fruit is a curved,
    glossy body, shaded from its lit side to its edges and with a highlight, a leaf blade is flat and
    evenly lit; 0 = no limit (it needs the image, see :func:`components`).
    """

    max_elongation: float = 0.0
    min_width_px: float = 0.0
    min_shading: float = 0.0

    @property
    def active(self) -> bool:
        return self.max_elongation > 0 or self.min_width_px > 0 or self.min_shading > 0

    def shading_reason(self, brightness: np.ndarray, area: int, cog_x: float, cog_y: float) -> str:
        """Why a region whose pixels have these brightness values is not a fruit; "" when it may be one."""
        if self.min_shading > 0:
            value = shading(brightness)
            if value < self.min_shading:
                return (f"flat (shading {value:.3f} < {self.min_shading:g}), "
                        f"{area} px at ({cog_x:.0f}, {cog_y:.0f})")
        return ""

    def reason(self, area: int, mu20: float, mu02: float, mu11: float, cog_x: float, cog_y: float) -> str:
        """Why a region with these central moments is not a fruit; "" when it may be one."""
        cxx, cyy, cxy = mu20 / area, mu02 / area, mu11 / area
        half_sum, root = 0.5 * (cxx + cyy), float(np.hypot(0.5 * (cxx - cyy), cxy))
        major, minor = half_sum + root, max(half_sum - root, 0.0)
        width = 4.0 * np.sqrt(minor)
        where = f"{area} px at ({cog_x:.0f}, {cog_y:.0f})"
        if self.max_elongation > 0:
            elongation = np.sqrt(major / minor) if minor > 0 else np.inf
            if elongation > self.max_elongation:
                return f"elongated (aspect {elongation:.1f} > {self.max_elongation:g}), {where}"
        if self.min_width_px > 0 and width < self.min_width_px:
            return f"thin (width {width:.1f} px < {self.min_width_px:g} px), {where}"
        return ""


def shading(brightness: np.ndarray) -> float:
    """Spread of a region's brightness: standard deviation over mean of its pixels' brightest channel values."""
    values = np.asarray(brightness, np.float64)
    mean = float(values.mean()) if values.size else 0.0
    return float(values.std()) / mean if mean > 0 else 0.0


def brightest_channel(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) RGB -> (...) the largest of the three channels (HSV's value)."""
    return np.maximum(np.maximum(rgb[..., 0], rgb[..., 1]), rgb[..., 2])


def disc(diameter_px: int) -> np.ndarray:
    """Round structuring element of the given diameter: pixels whose centre is within diameter/2 of the middle."""
    if diameter_px < 1:
        raise InputError(f"structuring element diameter must be >= 1 px, got {diameter_px}")
    radius = diameter_px / 2.0
    offsets = np.arange(diameter_px) - (diameter_px - 1) / 2.0
    return (offsets[:, None] ** 2 + offsets[None, :] ** 2 <= radius ** 2).astype(np.uint8)


def check_rgb(rgb) -> np.ndarray:
    """Validate an image for the detectors; returns a C-contiguous (H, W, 3) uint8 RGB array.

    Accepts uint8 RGB, uint8 grey (H, W) (replicated to 3 channels) and float images in [0, 1].
    Raises InputError naming the problem otherwise.
    """
    if not isinstance(rgb, np.ndarray):
        raise InputError(f"expected a numpy image, got {type(rgb).__name__}")
    if rgb.ndim == 2:
        rgb = rgb[:, :, None].repeat(3, axis=2)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InputError(f"expected an RGB image of shape (H, W, 3), got shape {rgb.shape}")
    if rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise InputError(f"empty image ({rgb.shape[1]}x{rgb.shape[0]})")
    if np.issubdtype(rgb.dtype, np.floating):
        if not np.isfinite(rgb).all():
            raise InputError("image contains NaN or inf values")
        if rgb.min() < 0.0 or rgb.max() > 1.0:
            raise InputError(f"float image values must be in [0, 1], got [{rgb.min():g}, {rgb.max():g}]")
        rgb = np.rint(rgb * 255.0).astype(np.uint8)
    elif rgb.dtype != np.uint8:
        raise InputError(f"unsupported image dtype {rgb.dtype}; expected uint8 RGB or float in [0, 1]")
    return np.ascontiguousarray(rgb)


def _result(found_label: int, rejected: list[str], num_regions: int, width: int, height: int, start: float,
            labels_fn, accepted_labels, features_fn) -> BlobFeatures:
    """Assemble BlobFeatures; ``features_fn()`` -> (cog_x, cog_y, area, bbox) of ``found_label``."""
    masks = {}
    if found_label == 0:
        if labels_fn is not None:
            masks = {"mask": np.zeros((height, width), bool), "segmentation": np.zeros((height, width), bool)}
        return BlobFeatures(False, image_width=width, image_height=height, num_regions=0,
                            time_ms=(time.perf_counter() - start) * 1e3, rejected=tuple(rejected), **masks)
    cog_x, cog_y, area, bbox = features_fn()
    if labels_fn is not None:
        labels = labels_fn()
        masks = {"mask": labels == found_label, "segmentation": np.isin(labels, accepted_labels)}
    return BlobFeatures(True, cog_x, cog_y, area, bbox, num_regions, width, height,
                        (time.perf_counter() - start) * 1e3, rejected=tuple(rejected), **masks)


def _choose(areas: np.ndarray, min_region_px: int, priors: ShapePriors | None,
            reason_of) -> tuple[int, np.ndarray, list]:
    """(chosen label or 0, accepted labels, reasons of refused regions largest first).

    ``reason_of(index)`` -> the priors' verdict on region ``index + 1``; called only for regions of at
    least ``min_region_px``."""
    keep = areas >= min_region_px
    rejected = []
    if priors is not None and priors.active:
        for index in np.flatnonzero(keep)[np.argsort(-areas[keep], kind="stable")]:
            reason = reason_of(int(index))
            if reason:
                keep[index] = False
                rejected.append(reason)
    if not keep.any():
        return 0, np.zeros(0, int), rejected
    label = 1 + int(np.argmax(np.where(keep, areas, -1)))  # first of equal areas = first in raster order
    return label, 1 + np.flatnonzero(keep), rejected


def _need_image(priors: ShapePriors | None, image: np.ndarray | None) -> None:
    if priors is not None and priors.min_shading > 0 and image is None:
        raise InputError("the shading prior (min_shading > 0) needs the image the segmentation came from")


@dataclass(frozen=True)
class Components:
    """The labelled regions of one segmentation after the opening (OpenCV's connected components).

    ``stats`` (N + 1, 5) x, y, w, h, area per label and ``centroids`` (N + 1, 2) column, row, in image
    coordinates (row 0, the background, is not filled in); ``chosen`` the largest accepted label (0 =
    none), ``accepted`` the labels the size limit and the shape priors kept, ``rejected`` the priors'
    reasons. The labels are kept for the window that holds every region (``window_labels`` at
    ``origin``); :attr:`labels` gives them over the whole image.
    """

    window_labels: np.ndarray
    origin: tuple[int, int]
    shape: tuple[int, int]
    stats: np.ndarray
    centroids: np.ndarray
    chosen: int
    accepted: np.ndarray
    rejected: list

    @property
    def labels(self) -> np.ndarray:
        """(H, W) int32 labels, 0 = background."""
        labels = np.zeros(self.shape, np.int32)
        x0, y0 = self.origin
        h, w = self.window_labels.shape
        labels[y0:y0 + h, x0:x0 + w] = self.window_labels
        return labels

    def pixels(self, label: int) -> np.ndarray:
        """(h, w) bool: which pixels of region ``label``'s bounding box (``stats[label]``) belong to it."""
        x, y, w, h = (int(v) for v in self.stats[label, :4])
        x, y = x - self.origin[0], y - self.origin[1]
        return self.window_labels[y:y + h, x:x + w] == label


def _label(mask: np.ndarray):
    """OpenCV's labelling (8-neighbourhood) of the smallest window with every foreground pixel: (window labels,
    origin, stats and centroids in image coordinates). The window starts at an even row and column, so
    Grana's 2x2 blocks fall as on the whole image and the labels are numbered the same; the background
    pixels around it cost no labelling time."""
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0:  # no foreground
        return np.zeros((0, 0), np.int32), (0, 0), np.zeros((1, 5), np.int32), np.zeros((1, 2))
    x0, y0 = x - x % 2, y - y % 2
    window = mask[y0:y + h, x0:x + w]
    # Grana's block-based labelling: the same labels and stats as OpenCV's default (Spaghetti), in less time here
    _, labels, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(window, 8, cv2.CV_32S, cv2.CCL_GRANA)
    if x0 or y0:
        area = stats[1:, cv2.CC_STAT_AREA].astype(np.float64)[:, None]
        # the centroid as OpenCV computes it on the whole image: the sum of the pixels' coordinates over the area
        centroids[1:] = (np.rint(centroids[1:] * area) + area * np.array([x0, y0], np.float64)) / area
        stats[1:, cv2.CC_STAT_LEFT] += x0
        stats[1:, cv2.CC_STAT_TOP] += y0
    stats[0], centroids[0] = 0, 0.0
    return labels, (x0, y0), stats, centroids


def components(segmented: np.ndarray, opening_diameter_px: int, min_region_px: int = 1,
               priors: ShapePriors | None = None, image: np.ndarray | None = None) -> Components:
    """Open, label (8-neighbourhood) and judge the regions of an (H, W) uint8/bool segmentation.

    ``image``: the (H, W, 3) RGB image the segmentation came from; needed when the priors judge shading."""
    _need_image(priors, image)
    mask = segmented.view(np.uint8) if segmented.dtype == np.bool_ else segmented
    if opening_diameter_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, disc(opening_diameter_px),
                                borderType=cv2.BORDER_CONSTANT, borderValue=0)
    labels, origin, stats, centroids = _label(mask)
    found = Components(labels, origin, mask.shape, stats, centroids, 0, np.zeros(0, int), [])
    areas = stats[1:, cv2.CC_STAT_AREA]

    def reason_of(index: int) -> str:
        x, y, w, h, area = (int(v) for v in stats[index + 1])
        inside = found.pixels(index + 1)
        m = cv2.moments(inside.view(np.uint8), binaryImage=True)
        reason = priors.reason(area, m["mu20"], m["mu02"], m["mu11"], *centroids[index + 1])
        if not reason and priors.min_shading > 0:
            brightness = brightest_channel(image[y:y + h, x:x + w][inside])
            reason = priors.shading_reason(brightness, area, *centroids[index + 1])
        return reason

    label, accepted, rejected = _choose(areas, min_region_px, priors, reason_of)
    return dataclasses.replace(found, chosen=label, accepted=accepted, rejected=rejected)


def blob_features(segmented: np.ndarray, opening_diameter_px: int, min_region_px: int = 1,
                  want_masks: bool = False, priors: ShapePriors | None = None,
                  image: np.ndarray | None = None) -> BlobFeatures:
    """Fast path: (H, W) uint8/bool segmentation -> features of the largest region after the opening.

    Regions smaller than ``min_region_px`` after the opening are ignored (1 keeps all); regions the
    ``priors`` refuse are listed in ``rejected`` and not chosen (``image``: see :func:`components`).
    """
    start = time.perf_counter()
    height, width = segmented.shape
    found = components(segmented, opening_diameter_px, min_region_px, priors, image)
    stats, centroids = found.stats, found.centroids
    label, accepted, rejected = found.chosen, found.accepted, found.rejected

    def features():
        x, y, w, h, area = (int(v) for v in stats[label])
        return float(centroids[label, 0]), float(centroids[label, 1]), area, (x, y, w, h)

    return _result(label, rejected, len(accepted), width, height, start,
                   (lambda: found.labels) if want_masks else None, accepted, features)


def blob_features_reference(segmented: np.ndarray, opening_diameter_px: int, min_region_px: int = 1,
                            want_masks: bool = False, priors: ShapePriors | None = None,
                            image: np.ndarray | None = None) -> BlobFeatures:
    """Reference: the same blob stage with scipy.ndimage (binary_opening, label, bincount)."""
    start = time.perf_counter()
    _need_image(priors, image)
    mask = np.asarray(segmented, dtype=bool)
    height, width = mask.shape
    if opening_diameter_px > 1:
        mask = ndimage.binary_opening(mask, structure=disc(opening_diameter_px).astype(bool), border_value=0)
    labels, count = ndimage.label(mask, structure=np.ones((3, 3), bool))
    areas = np.bincount(labels.ravel(), minlength=count + 1)[1:]

    def pixels(label: int):
        rows, cols = np.nonzero(labels == label)
        return rows.astype(np.float64), cols.astype(np.float64)

    def reason_of(index: int) -> str:
        rows, cols = pixels(index + 1)
        dx, dy = cols - cols.mean(), rows - rows.mean()
        reason = priors.reason(rows.size, float(dx @ dx), float(dy @ dy), float(dx @ dy), cols.mean(), rows.mean())
        if not reason and priors.min_shading > 0:
            brightness = image[rows.astype(int), cols.astype(int)].max(axis=1)
            reason = priors.shading_reason(brightness, rows.size, cols.mean(), rows.mean())
        return reason

    label, accepted, rejected = _choose(areas, min_region_px, priors, reason_of)

    def features():
        rows, cols = pixels(label)
        bbox = (int(cols.min()), int(rows.min()), int(cols.max() - cols.min() + 1), int(rows.max() - rows.min() + 1))
        return float(cols.mean()), float(rows.mean()), int(rows.size), bbox

    return _result(label, rejected, len(accepted), width, height, start, (lambda: labels) if want_masks else None,
                   accepted, features)
