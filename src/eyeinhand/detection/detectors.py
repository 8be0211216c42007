"""The detectors: the paper's CIELab blob (default) and HSV / HSI colour ranges (paper 3.3.3).

Every detector is an optional box smoothing against sensor noise (``smoothing_px``), colour
constancy (:mod:`eyeinhand.detection.constancy`, ``colour_constancy``), a per-pixel colour
classifier and the shared blob stage with its shape priors (:mod:`eyeinhand.detection.blob`).
The classifier has a literal numpy reference
(:mod:`eyeinhand.detection.colour`) and a fast path: the same reference tabulated over all 2^24
colours (:class:`~eyeinhand.detection.colour.ColourTable`), so fast and reference segmentations are
bit-identical. ``detect()`` is the fast pipeline, ``detect_reference()`` the straightforward one.
"""
from __future__ import annotations

import dataclasses
import time

import cv2
import numpy as np

from eyeinhand.config import Param
from eyeinhand.detection import colour, constancy
from eyeinhand.detection.blob import BlobFeatures, ShapePriors, blob_features, blob_features_reference, check_rgb
from eyeinhand.errors import ConfigError

_TABLES: dict[str, colour.ColourTable] = {}

BLOB_PARAMS = (
    Param("opening_diameter_px", int, "diameter of the round element of the opening, px (paper: 5)", 1, 51),
    Param("min_region_px", int, "regions smaller than this after the opening are ignored, px", 1, None),
    Param("smoothing_px", int, "box filter over the image before the colour rule, px, odd; 1 = off", 1, 15),
    Param("colour_constancy", str, "per-channel gains before segmentation", choices=constancy.METHODS),
    Param("white_patch_percentile", float, "white_patch: channel percentile taken as white, %", 50, 100),
    Param("max_gain", float, "colour constancy gains are clamped to [1/max_gain, max_gain]", 1, 16),
    Param("max_elongation", float, "regions with a longer major/minor axis ratio are refused; 0 = off", 0, None),
    Param("min_width_px", float, "regions with a narrower equivalent-ellipse minor axis are refused, px; 0 = off",
          0, None),
    Param("min_shading", float, "regions whose brightness spread (std / mean) is smaller are refused; 0 = off",
          0, None),
)


def _table(key: str, function) -> colour.ColourTable:
    if key not in _TABLES:
        _TABLES[key] = colour.ColourTable(function, np.uint8, cache_key=key)
    return _TABLES[key]


class ColourBlobDetector:
    """Base: subclasses define ``name``, ``channels``, ``in_range`` and ``table_key``."""

    name = "colour_blob"

    def __init__(self, params: dict):
        self.params = dict(params)
        self.opening_diameter_px = int(params["opening_diameter_px"])
        self.min_region_px = int(params["min_region_px"])
        self.smoothing_px = int(params["smoothing_px"])
        if self.smoothing_px % 2 == 0:
            raise ConfigError(f"{self.name}: smoothing_px must be odd, got {self.smoothing_px}")
        self.constancy = str(params["colour_constancy"])
        self.percentile, self.max_gain = float(params["white_patch_percentile"]), float(params["max_gain"])
        self.priors = ShapePriors(float(params["max_elongation"]), float(params["min_width_px"]),
                                  float(params["min_shading"]))
        self._lut: colour.ColourTable | None = None

    # --- to be provided by subclasses -------------------------------------------------------------
    def channels(self, colours: np.ndarray) -> np.ndarray:
        """The colour space the ranges are in: (..., 3) uint8 RGB -> (..., k) float."""
        raise NotImplementedError

    def in_range(self, channels: np.ndarray) -> np.ndarray:
        """bool (...,): which of the :meth:`channels` values lie in the detector's ranges."""
        raise NotImplementedError

    def classify(self, colours: np.ndarray) -> np.ndarray:
        """bool (...,): which (..., 3) uint8 RGB colours are fruit colours."""
        return self.in_range(self.channels(colours))

    @property
    def table_key(self) -> str:
        raise NotImplementedError

    # --- the pipeline -------------------------------------------------------------------------------
    def prepare(self) -> None:
        """Build (or load) the colour table now rather than on the first image."""
        if self._lut is None:
            self._lut = _table(self.table_key, self.classify)
            # warm-up: the first gather and OpenCV's first morphology call cost several ms
            blob_features(self._lut.lookup(np.zeros((480, 640, 3), np.uint8)), self.opening_diameter_px)

    def segment(self, rgb: np.ndarray) -> np.ndarray:
        """Fast per-pixel segmentation: (H, W) uint8, 1 = fruit colour."""
        return self.segment_index(colour.pack_rgb(check_rgb(rgb)))

    def segment_index(self, index: np.ndarray) -> np.ndarray:
        """The segmentation of colours given as (H, W) colour-table indices (:func:`colour.pack_rgb`)."""
        self.prepare()
        return self._lut.table.take(index)

    def segment_reference(self, rgb: np.ndarray) -> np.ndarray:
        """Reference per-pixel segmentation computed directly with numpy: (H, W) bool."""
        return np.asarray(self.classify(check_rgb(rgb)), dtype=bool)

    def _normalised(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the checked image smoothed against sensor noise, that image colour-corrected)."""
        rgb = check_rgb(rgb)
        if self.smoothing_px > 1:
            rgb = cv2.blur(rgb, (self.smoothing_px, self.smoothing_px), borderType=cv2.BORDER_REFLECT)
        gains = constancy.estimate_gains(rgb, self.constancy, self.percentile, self.max_gain)
        return rgb, constancy.apply_gains(rgb, gains)

    def normalise(self, rgb: np.ndarray) -> np.ndarray:
        """The image the classifier sees: checked, smoothed (sensor noise) and colour-corrected."""
        return self._normalised(rgb)[1]

    def prepared(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the smoothed image, the colour-table index ``pack_rgb(normalise(rgb))``). The shading prior judges the
        smoothed image: a spread over the mean does not change with the gains."""
        smoothed, normalised = self._normalised(rgb)
        return smoothed, colour.pack_rgb(normalised)

    def detect(self, rgb: np.ndarray, want_masks: bool = False) -> BlobFeatures:
        """Features of the largest fruit region of an (H, W, 3) RGB image; time_ms covers the whole pipeline."""
        start = time.perf_counter()
        smoothed, index = self.prepared(rgb)
        features = blob_features(self.segment_index(index), self.opening_diameter_px, self.min_region_px,
                                 want_masks, self.priors, smoothed)
        return _stamp(features, self.name, start)

    def detect_reference(self, rgb: np.ndarray, want_masks: bool = False) -> BlobFeatures:
        """The same features through the literal numpy conversion and scipy.ndimage."""
        start = time.perf_counter()
        smoothed, normalised = self._normalised(rgb)
        features = blob_features_reference(self.segment_reference(normalised), self.opening_diameter_px,
                                           self.min_region_px, want_masks, self.priors, smoothed)
        return _stamp(features, self.name, start)


def _stamp(features: BlobFeatures, name: str, start: float) -> BlobFeatures:
    return dataclasses.replace(features, detector=name, time_ms=(time.perf_counter() - start) * 1e3)


class CielabBlobDetector(ColourBlobDetector):
    """The paper's sweet-pepper detector: eq. (2)-(6) CIELab, a in [a_min, a_max], opening, largest region."""

    name = "cielab_blob"
    SPEC = (
        Param("a_min", float, "lower bound of the CIELab a channel of eq. (4), inclusive (paper: 25)", -200, 200),
        Param("a_max", float, "upper bound of the a channel, inclusive (paper: 70)", -200, 200),
        *BLOB_PARAMS,
    )

    def __init__(self, params: dict):
        super().__init__(params)
        self.a_min, self.a_max = float(params["a_min"]), float(params["a_max"])
        if self.a_min > self.a_max:
            raise ConfigError(f"cielab_blob: a_min ({self.a_min}) must not exceed a_max ({self.a_max})")

    def channels(self, colours: np.ndarray) -> np.ndarray:
        return colour.lab_a_reference(colours)

    def in_range(self, a: np.ndarray) -> np.ndarray:
        return (a >= self.a_min) & (a <= self.a_max)

    @property
    def table_key(self) -> str:
        return f"cielab_blob a in [{self.a_min!r}, {self.a_max!r}]"


class _HueRangeDetector(ColourBlobDetector):
    """Hue (deg, wrapping when hue_min_deg > hue_max_deg), saturation and a brightness channel in ranges."""

    third = "value"
    convert = staticmethod(colour.rgb_to_hsv_reference)

    @classmethod
    def spec(cls) -> tuple[Param, ...]:
        third = cls.third
        return (
            Param("hue_min_deg", float, "lower hue bound, deg; a range with min > max wraps through 0", 0, 360),
            Param("hue_max_deg", float, "upper hue bound, deg, inclusive", 0, 360),
            Param("saturation_min", float, "lower saturation bound, [0, 1]", 0, 1),
            Param("saturation_max", float, "upper saturation bound, [0, 1]", 0, 1),
            Param(f"{third}_min", float, f"lower {third} bound, [0, 1]", 0, 1),
            Param(f"{third}_max", float, f"upper {third} bound, [0, 1]", 0, 1),
            *BLOB_PARAMS,
        )

    def __init__(self, params: dict):
        super().__init__(params)
        third = self.third
        self.hue = (float(params["hue_min_deg"]), float(params["hue_max_deg"]))
        self.saturation = (float(params["saturation_min"]), float(params["saturation_max"]))
        self.brightness = (float(params[f"{third}_min"]), float(params[f"{third}_max"]))
        for label, (low, high) in (("saturation", self.saturation), (third, self.brightness)):
            if low > high:
                raise ConfigError(f"{self.name}: {label}_min ({low}) must not exceed {label}_max ({high})")

    def channels(self, colours: np.ndarray) -> np.ndarray:
        return self.convert(colours)

    def in_range(self, channels: np.ndarray) -> np.ndarray:
        hue, sat, third = channels[..., 0], channels[..., 1], channels[..., 2]
        low, high = self.hue
        in_hue = (hue >= low) & (hue <= high) if low <= high else (hue >= low) | (hue <= high)
        return (in_hue & (sat >= self.saturation[0]) & (sat <= self.saturation[1])
                & (third >= self.brightness[0]) & (third <= self.brightness[1]))

    @property
    def table_key(self) -> str:
        return f"{self.name} h {self.hue!r} s {self.saturation!r} {self.third} {self.brightness!r}"


class HsvRangeDetector(_HueRangeDetector):
    """Colour ranges in hexcone HSV (the 2015 code's choice), then the blob stage."""

    name = "hsv_range"
    third = "value"
    convert = staticmethod(colour.rgb_to_hsv_reference)


class HsiRangeDetector(_HueRangeDetector):
    """Colour ranges in HSI (the paper's suggestion for other colours), then the blob stage."""

    name = "hsi_range"
    third = "intensity"
    convert = staticmethod(colour.rgb_to_hsi_reference)


HsvRangeDetector.SPEC = HsvRangeDetector.spec()
HsiRangeDetector.SPEC = HsiRangeDetector.spec()
