"""The blob stage shared by every detector: opening, labelling, largest region -> features (paper 3.3.3).

A binary segmentation is cleaned by an opening (erosion then dilation) with a round element, the
connected regions (8-neighbourhood) are labelled, and the largest one gives the features: centre of
gravity (mean column and row of its pixels), size (pixel count) and bounding box. Pixels outside
the image count as background for the opening, so a region touching the border is eroded there too
(Halcon's region semantics). Two implementations: :func:`blob_features` (OpenCV, the fast path)
and :func:`blob_features_reference` (scipy.ndimage, straightforward); they give identical results.
"""
from __future__ import annotations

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
    (H, W) bool arrays when the caller asked for them, else None.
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

    def as_dict(self) -> dict:
        """JSON-ready dict of the scalar features (no masks)."""
        return {"found": self.found, "cog_x": self.cog_x, "cog_y": self.cog_y, "size_px": self.size_px,
                "bbox": list(self.bbox), "num_regions": self.num_regions, "image_width": self.image_width,
                "image_height": self.image_height, "time_ms": self.time_ms, "detector": self.detector}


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


def blob_features(segmented: np.ndarray, opening_diameter_px: int, min_region_px: int = 1,
                  want_masks: bool = False) -> BlobFeatures:
    """Fast path: (H, W) uint8/bool segmentation -> features of the largest region after the opening.

    Regions smaller than ``min_region_px`` after the opening are ignored (1 keeps all).
    """
    start = time.perf_counter()
    mask = segmented.view(np.uint8) if segmented.dtype == np.bool_ else segmented
    height, width = mask.shape
    if opening_diameter_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, disc(opening_diameter_px),
                                borderType=cv2.BORDER_CONSTANT, borderValue=0)
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=cv2.CV_32S)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = areas >= min_region_px
    num_regions = int(np.count_nonzero(keep))
    masks = {}
    if num_regions == 0:
        if want_masks:
            masks = {"mask": np.zeros((height, width), bool), "segmentation": np.zeros((height, width), bool)}
        return BlobFeatures(False, image_width=width, image_height=height, num_regions=0,
                            time_ms=(time.perf_counter() - start) * 1e3, **masks)
    label = 1 + int(np.argmax(np.where(keep, areas, -1)))  # first of equal areas = first in raster order
    x, y, w, h, area = (int(v) for v in stats[label])
    if want_masks:
        masks = {"mask": labels == label, "segmentation": np.isin(labels, 1 + np.flatnonzero(keep))}
    return BlobFeatures(True, float(centroids[label, 0]), float(centroids[label, 1]), area, (x, y, w, h),
                        num_regions, width, height, (time.perf_counter() - start) * 1e3, **masks)


def blob_features_reference(segmented: np.ndarray, opening_diameter_px: int, min_region_px: int = 1,
                            want_masks: bool = False) -> BlobFeatures:
    """Reference: the same blob stage with scipy.ndimage (binary_opening, label, bincount)."""
    start = time.perf_counter()
    mask = np.asarray(segmented, dtype=bool)
    height, width = mask.shape
    if opening_diameter_px > 1:
        mask = ndimage.binary_opening(mask, structure=disc(opening_diameter_px).astype(bool), border_value=0)
    labels, count = ndimage.label(mask, structure=np.ones((3, 3), bool))
    areas = np.bincount(labels.ravel(), minlength=count + 1)[1:]
    keep = areas >= min_region_px
    num_regions = int(np.count_nonzero(keep))
    masks = {}
    if num_regions == 0:
        if want_masks:
            masks = {"mask": np.zeros((height, width), bool), "segmentation": np.zeros((height, width), bool)}
        return BlobFeatures(False, image_width=width, image_height=height,
                            time_ms=(time.perf_counter() - start) * 1e3, **masks)
    label = 1 + int(np.argmax(np.where(keep, areas, -1)))
    rows, cols = np.nonzero(labels == label)
    bbox = (int(cols.min()), int(rows.min()), int(cols.max() - cols.min() + 1), int(rows.max() - rows.min() + 1))
    if want_masks:
        masks = {"mask": labels == label, "segmentation": np.isin(labels, 1 + np.flatnonzero(keep))}
    return BlobFeatures(True, float(cols.mean()), float(rows.mean()), int(rows.size), bbox, num_regions,
                        width, height, (time.perf_counter() - start) * 1e3, **masks)
