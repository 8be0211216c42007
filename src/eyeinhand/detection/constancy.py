"""Colour constancy before segmentation: per-channel gains that undo a colour cast and the exposure.

Two classic estimates of the illuminant, each giving gains g_c for the R, G and B channels that are
applied as one 8-bit look-up (out = min(255, round(g_c * in))):

``grey_world``
    The scene averages to grey: g_c = mean(channel means) / mean_c. Keeps the mean brightness.
``white_patch``
    The brightest surfaces are white: g_c = 255 / p_c, p_c the ``percentile`` of channel c. Also
    normalises brightness, so a dim light or a short exposure is stretched back to full scale.

Gains are clamped to [1 / max_gain, max_gain]. Statistics are taken on the image shrunk by
``STRIDE`` in each direction (nearest pixel; the estimate does not need every pixel), skipping
pixels saturated in any channel (their true colour is unknown) and near-black ones (noise).
``none`` leaves the image untouched.
"""
from __future__ import annotations

import cv2
import numpy as np

from eyeinhand.detection.blob import brightest_channel
from eyeinhand.errors import InputError

METHODS = ("none", "grey_world", "white_patch")
STRIDE = 4           # statistics on every 4th row and column
DARK_LEVEL = 8       # pixels whose channels are all below this grey level carry no colour
SATURATED_LEVEL = 254


def _histograms(rgb: np.ndarray) -> np.ndarray:
    """(3, 256) int64 histograms of R, G, B over the subsampled pixels that are neither saturated nor near black."""
    height, width = rgb.shape[:2]
    size = (max(1, width // STRIDE), max(1, height // STRIDE))
    sub = cv2.resize(rgb, size, interpolation=cv2.INTER_NEAREST)
    usable = cv2.inRange(brightest_channel(sub), DARK_LEVEL, SATURATED_LEVEL - 1)
    return np.stack([cv2.calcHist([sub], [c], usable, [256], [0, 256])[:, 0] for c in range(3)]).astype(np.int64)


def estimate_gains(rgb: np.ndarray, method: str, percentile: float = 99.0, max_gain: float = 4.0) -> np.ndarray:
    """(3,) float gains for an (H, W, 3) uint8 RGB image; ones for ``none`` or when nothing is usable."""
    if method not in METHODS:
        raise InputError(f"unknown colour constancy {method!r}; choose from {', '.join(METHODS)}")
    ones = np.ones(3)
    if method == "none":
        return ones
    counts = _histograms(rgb)
    usable = int(counts[0].sum())
    if usable < 16:
        return ones
    if method == "grey_world":
        means = (counts @ np.arange(256, dtype=np.float64)) / usable
        gains = means.mean() / np.maximum(means, 1.0)
    else:
        cumulative = np.cumsum(counts, axis=1)
        rank = percentile / 100.0 * usable
        levels = np.array([np.searchsorted(cumulative[c], rank) for c in range(3)], float)
        gains = 255.0 / np.maximum(levels, 1.0)
    return np.clip(gains, 1.0 / max_gain, max_gain)


def gain_table(gains) -> np.ndarray:
    """(256, 3) uint8: each channel's level times its gain, rounded and saturated at 255."""
    levels = np.arange(256, dtype=np.float64)[:, None] * np.asarray(gains, float)[None, :]
    return np.clip(np.rint(levels), 0, 255).astype(np.uint8)


def apply_gains(rgb: np.ndarray, gains) -> np.ndarray:
    """``rgb`` with each channel multiplied by its gain, rounded and saturated at 255 (one look-up)."""
    gains = np.asarray(gains, float)
    if np.all(gains == 1.0):
        return rgb
    return cv2.LUT(rgb, gain_table(gains).reshape(256, 1, 3))


def correct(rgb: np.ndarray, method: str, percentile: float = 99.0, max_gain: float = 4.0) -> np.ndarray:
    """The colour-constant image: gains of ``method`` estimated on ``rgb`` and applied to it."""
    return apply_gains(rgb, estimate_gains(rgb, method, percentile, max_gain))
