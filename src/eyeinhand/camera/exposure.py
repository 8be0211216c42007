"""Exposure control: keep the image's median brightness in a band by changing the camera's exposure.

The paper fixes the exposure at 50 ms. Under a dimmer light (evening, a cloud, a shaded row) the image
darkens in proportion, the fruit's colour sinks into the sensor noise and the detector loses it.
:class:`ExposureControl` is a simple loop: after each new frame, when the median grey level (of a
subsampled image) lies outside ``target +- band``, the exposure is scaled by ``(target / median) **
damping`` (a camera is linear in its exposure, so damping 1 would put the median on target in one
step; saturated or black frames are only scaled by the limit factor), within ``[min_ms, max_ms]``,
and no more than ``max_step`` either way. After a change it waits ``settle_frames`` frames before the
next, as the new exposure reaches the images a few frames later.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eyeinhand.errors import ConfigError


def median_grey(rgb: np.ndarray, step: int = 4) -> float:
    """Median grey level (mean of the channels, 0-255) of every ``step``-th pixel in both directions."""
    sample = rgb[::step, ::step]
    grey = sample.mean(axis=2) if sample.ndim == 3 else sample
    return float(np.median(grey))


@dataclass
class ExposureControl:
    target: float  # median grey level aimed at, 0-255
    band: float  # no change while the median is within target +- band, grey levels
    min_ms: float
    max_ms: float
    damping: float = 0.7  # exponent of the correction, (0, 1]
    max_step: float = 2.0  # largest change factor per step
    settle_frames: int = 3  # frames to wait after a change

    def __post_init__(self):
        if not (0.0 < self.target < 255.0 and 0.0 <= self.band < min(self.target, 255.0 - self.target)):
            raise ConfigError(f"exposure control: target {self.target} +- band {self.band} must lie within (0, 255)")
        if not 0.0 < self.min_ms <= self.max_ms:
            raise ConfigError(f"exposure control: need 0 < min_ms ({self.min_ms}) <= max_ms ({self.max_ms})")
        if not (0.0 < self.damping <= 1.0 and self.max_step > 1.0 and self.settle_frames >= 0):
            raise ConfigError("exposure control: damping in (0, 1], max_step > 1 and settle_frames >= 0")
        self._wait = 0

    def update(self, rgb: np.ndarray, exposure_ms: float) -> float | None:
        """The new exposure for the frame ``rgb`` taken at ``exposure_ms``, or None to keep it."""
        if self._wait > 0:
            self._wait -= 1
            return None
        median = median_grey(rgb)
        if abs(median - self.target) <= self.band:
            return None
        factor = (self.target / max(median, 1.0)) ** self.damping
        factor = min(max(factor, 1.0 / self.max_step), self.max_step)
        new = min(max(exposure_ms * factor, self.min_ms), self.max_ms)
        if math.isclose(new, exposure_ms, rel_tol=1e-3):
            return None  # at a limit
        self._wait = self.settle_frames
        return new
