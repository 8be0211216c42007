"""Per-channel colour gains and their calibration on a grey reference (paper 2.1.2).

The paper adjusts the camera's red, green and blue gains by hand until R = G = B on a recorded
image of a grey reference object. :func:`estimate_gains` does that in one step: it measures the
channel means in a region of interest and returns gains that make them equal (to the mean of the
three, so overall brightness is kept). :meth:`ColourGains.apply` multiplies an image by the gains
through a per-channel lookup table (saturating at 255).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from eyeinhand.config import Param, check, load_yaml
from eyeinhand.errors import ConfigError, InputError

SPEC = (
    Param("gain_r", float, "multiplier of the red channel, dimensionless", 0.05, 20.0),
    Param("gain_g", float, "multiplier of the green channel, dimensionless", 0.05, 20.0),
    Param("gain_b", float, "multiplier of the blue channel, dimensionless", 0.05, 20.0),
)


@dataclass(frozen=True)
class ColourGains:
    """Gains of the R, G and B channels (1.0 = unchanged)."""

    gain_r: float = 1.0
    gain_g: float = 1.0
    gain_b: float = 1.0

    @property
    def identity(self) -> bool:
        return self.gain_r == self.gain_g == self.gain_b == 1.0

    def apply(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 RGB -> the same with each channel multiplied by its gain, rounded and saturated."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise InputError(f"colour gains need an (H, W, 3) uint8 RGB image, got {rgb.dtype} {rgb.shape}")
        if self.identity:
            return rgb
        levels = np.arange(256, dtype=np.float64)[:, None] * np.array([self.gain_r, self.gain_g, self.gain_b])
        table = np.clip(np.rint(levels), 0, 255).astype(np.uint8).reshape(256, 1, 3)
        return cv2.LUT(rgb, table)

    def to_yaml_dict(self) -> dict:
        return {"gain_r": float(self.gain_r), "gain_g": float(self.gain_g), "gain_b": float(self.gain_b)}


def load_gains(path: str | Path) -> ColourGains:
    """Read a gains YAML (keys gain_r, gain_g, gain_b)."""
    return ColourGains(**check(SPEC, load_yaml(path), where=str(path)))


def save_gains(gains: ColourGains, path: str | Path, comment: str = "") -> None:
    header = "# Colour gains (paper 2.1.2), written by `eyeinhand calibrate-gains`.\n"
    if comment:
        header += f"# {comment}\n"
    try:
        Path(path).write_text(header + yaml.safe_dump(gains.to_yaml_dict(), sort_keys=False))
    except OSError as err:
        raise ConfigError(f"cannot write {path}: {err.strerror or err}") from None


def parse_roi(text: str) -> tuple[int, int, int, int]:
    """'x,y,w,h' -> (x, y, w, h) in px; InputError on anything else."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or values[2] <= 0 or values[3] <= 0 or values[0] < 0 or values[1] < 0:
        raise InputError(f"ROI must be x,y,w,h with x, y >= 0 and w, h > 0 (pixels), got {text!r}")
    return values  # type: ignore[return-value]


def estimate_gains(rgb: np.ndarray, roi: tuple[int, int, int, int] | None = None,
                   saturated_level: int = 250) -> ColourGains:
    """Gains that make the mean R, G and B of ``roi`` (x, y, w, h; whole image if None) equal.

    Raises InputError if the ROI leaves the image, or a channel is black or saturated there (no
    trustworthy ratio can be measured then).
    """
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InputError(f"gain calibration needs an RGB image, got shape {rgb.shape}")
    height, width = rgb.shape[:2]
    x, y, w, h = roi if roi is not None else (0, 0, width, height)
    if x + w > width or y + h > height:
        raise InputError(f"ROI {x},{y},{w},{h} leaves the {width}x{height} image")
    patch = rgb[y:y + h, x:x + w].reshape(-1, 3).astype(np.float64)
    means = patch.mean(axis=0)
    if (means < 1.0).any():
        raise InputError(f"the grey reference is black in a channel (means R, G, B = {means.round(2).tolist()})")
    if (patch >= saturated_level).mean(axis=0).max() > 0.01:
        raise InputError("more than 1% of the ROI is saturated in a channel: lower the exposure and retry")
    target = means.mean()
    return ColourGains(*(float(target / m) for m in means))
