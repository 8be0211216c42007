"""Colour transforms of the detectors: the paper's CIELab (eq. 2-6), HSV and HSI, and their fast path.

Reference implementations
    :func:`rgb_to_lab_reference` is a literal numpy transcription of eq. (2)-(6) of Barth et al. (2016):
    R, G, B are the 8-bit values divided by 255 and enter the matrix of eq. (2) directly, and
    l = 116 f(Y) - 16, a = 500 (f(X) - f(Y)), b = 200 (f(Y) - f(Z)) with f of eq. (6). As printed,
    the paper applies *no* sRGB gamma expansion and *no* white-point normalisation (X/Xn, Z/Zn);
    the threshold a in [25, 70] was tuned on exactly this quantity (Halcon's ``trans_from_rgb``
    'cielab' with byte images), so the reference keeps it that way. A neutral grey therefore has
    a = 500 (f(0.950465 g) - f(g)) < 0 (about -8.4 for white) instead of 0; that does not matter for
    separating red fruit (a > 25) from green leaves (a < 0). The optional ``white_point`` and
    ``matrix`` arguments give textbook CIE L*a*b* (used only to validate the code against OpenCV).

Fast path
    :class:`ColourTable` tabulates any per-pixel classifier over all 2^24 RGB colours once (16 MiB,
    about a second to build) and classifies an image with one gather per pixel. Because the table is
    the reference function evaluated at every colour, the fast path does **not** deviate from the
    reference: no gamma, no white point, no quantisation; the a values it returns
    (:meth:`ColourTable.values`) are stored as float32, i.e. within 1e-5 of the float64 reference, and
    the masks are bit-identical. ``cv2.cvtColor(..., COLOR_RGB2Lab)`` was not used for the fast path
    because it applies the sRGB gamma and the D65 white point (a differs from eq. 2-6 by up to ~40).
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from eyeinhand.errors import InputError

# Eq. (2) as printed in the paper (note 0.180432; the sRGB standard has 0.180423).
PAPER_RGB_TO_XYZ = np.array([
    [0.412453, 0.357580, 0.180432],
    [0.212671, 0.715160, 0.072169],
    [0.019334, 0.119193, 0.950227],
])
#: D65 white point of CIE L*a*b*, for the textbook variant only (the paper does not normalise).
D65_WHITE = (0.950456, 1.0, 1.088754)

_T0 = (6.0 / 29.0) ** 3
_SLOPE = (29.0 / 6.0) ** 2 / 3.0
_OFFSET = 4.0 / 29.0


def lab_f(t: np.ndarray) -> np.ndarray:
    """Eq. (6): f(t) = t^(1/3) if t > (6/29)^3 else (1/3)(29/6)^2 t + 4/29."""
    t = np.asarray(t, dtype=np.float64)
    return np.where(t > _T0, np.cbrt(t), _SLOPE * t + _OFFSET)


def _as_rgb_float(rgb: np.ndarray) -> np.ndarray:
    rgb = np.asarray(rgb)
    if rgb.shape[-1:] != (3,):
        raise InputError(f"expected RGB values with a last axis of 3, got shape {rgb.shape}")
    if rgb.dtype == np.uint8:
        return rgb.astype(np.float64) / 255.0
    rgb = rgb.astype(np.float64)
    if not np.isfinite(rgb).all():
        raise InputError("RGB values contain NaN or inf")
    return rgb


def rgb_to_lab_reference(rgb: np.ndarray, white_point=None, matrix: np.ndarray = PAPER_RGB_TO_XYZ) -> np.ndarray:
    """Literal eq. (2)-(6): (..., 3) RGB (uint8, or float in [0, 1]) -> (..., 3) float64 (l, a, b).

    ``white_point=None`` is the paper (no normalisation); ``D65_WHITE`` gives textbook L*a*b* of
    linear RGB. No gamma is applied in either case.
    """
    rgb = _as_rgb_float(rgb)
    xyz = rgb @ np.asarray(matrix, dtype=np.float64).T  # eq. (2), one row per pixel
    if white_point is not None:
        xyz = xyz / np.asarray(white_point, dtype=np.float64)
    fx, fy, fz = lab_f(xyz[..., 0]), lab_f(xyz[..., 1]), lab_f(xyz[..., 2])
    return np.stack([116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)], axis=-1)  # eq. (3)-(5)


def lab_a_reference(rgb: np.ndarray) -> np.ndarray:
    """The a channel of :func:`rgb_to_lab_reference` (eq. 2, 4 and 6 only: X and Y are all it needs)."""
    xy = _as_rgb_float(rgb) @ PAPER_RGB_TO_XYZ[:2].T
    return 500.0 * (lab_f(xy[..., 0]) - lab_f(xy[..., 1]))


def rgb_to_hsv_reference(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) RGB -> (..., 3) float64 (hue deg in [0, 360), saturation [0, 1], value [0, 1]).

    Hexcone HSV: V = max, S = (max - min) / max, hue from the sextant formula; grey has hue 0.
    """
    rgb = _as_rgb_float(rgb)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    vmax, vmin = rgb.max(axis=-1), rgb.min(axis=-1)
    chroma = vmax - vmin
    safe = np.where(chroma > 0, chroma, 1.0)
    hue = np.where(vmax == r, ((g - b) / safe) % 6.0,
                   np.where(vmax == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0)) * 60.0
    hue = np.where(chroma > 0, hue, 0.0) % 360.0
    sat = np.where(vmax > 0, chroma / np.where(vmax > 0, vmax, 1.0), 0.0)
    return np.stack([hue, sat, vmax], axis=-1)


def rgb_to_hsi_reference(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) RGB -> (..., 3) float64 (hue deg in [0, 360), saturation [0, 1], intensity [0, 1]).

    Gonzalez & Woods' HSI: I = (R + G + B) / 3, S = 1 - min(R, G, B) / I,
    H = theta if B <= G else 360 - theta, theta = arccos(((R-G) + (R-B)) / (2 sqrt((R-G)^2 + (R-B)(G-B)))).
    Grey has hue 0 and saturation 0; black has saturation 0.
    """
    rgb = _as_rgb_float(rgb)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    intensity = rgb.mean(axis=-1)
    sat = np.where(intensity > 0, 1.0 - rgb.min(axis=-1) / np.where(intensity > 0, intensity, 1.0), 0.0)
    num = 0.5 * ((r - g) + (r - b))
    den = np.sqrt((r - g) ** 2 + (r - b) * (g - b))
    theta = np.degrees(np.arccos(np.clip(num / np.where(den > 0, den, 1.0), -1.0, 1.0)))
    hue = np.where(den > 0, np.where(b <= g, theta, 360.0 - theta), 0.0) % 360.0
    return np.stack([hue, np.clip(sat, 0.0, 1.0), intensity], axis=-1)


def all_colours(first_red: int = 0, count_red: int = 256) -> np.ndarray:
    """Every RGB colour with red in [first_red, first_red + count_red): (count_red * 65536, 3) uint8.

    Ordered so that row ``(r << 16) | (g << 8) | b`` (relative to ``first_red``) holds (r, g, b).
    """
    r = np.arange(first_red, first_red + count_red, dtype=np.uint32)
    gb = np.arange(65536, dtype=np.uint32)
    packed = (r[:, None] << 16 | gb[None, :]).ravel()
    return np.stack([packed >> 16, (packed >> 8) & 0xFF, packed & 0xFF], axis=-1).astype(np.uint8)


def pack_rgb(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (H, W) uint32 index (r << 16) | (g << 8) | b, without Python loops.

    cvtColor(RGB2BGRA) writes B, G, R, A bytes per pixel, which a little-endian uint32 view reads as
    A << 24 | R << 16 | G << 8 | B; the mask clears the alpha byte.
    """
    bgra = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGRA)
    packed = bgra.view("<u4")[..., 0]
    return np.bitwise_and(packed, np.uint32(0x00FFFFFF), out=packed)


def cache_dir() -> Path:
    """Where built colour tables are kept: $EYEINHAND_CACHE_DIR, else $XDG_CACHE_HOME/eyeinhand, else ~/.cache."""
    if os.environ.get("EYEINHAND_CACHE_DIR"):
        return Path(os.environ["EYEINHAND_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "eyeinhand"


def _code_fingerprint() -> str:
    # A table is only reused by the code that built it: any edit of this module invalidates the cache.
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]


class ColourTable:
    """A per-pixel function of RGB tabulated over all 2^24 colours (the fast path of every detector).

    ``function`` maps (N, 3) uint8 colours to N values; it is evaluated once, in slices of 16 red
    levels to bound memory, and stored with ``dtype`` (uint8 for masks: 16 MiB, float32: 64 MiB).
    With a ``cache_key`` (a string naming the function and all its parameters) the table is also
    saved under :func:`cache_dir` and loaded from there next time (~2-4 s to build, ~20 ms to load);
    the file name includes a fingerprint of this module's code, so edited code never reads an old table.
    """

    CHUNK_RED = 16

    def __init__(self, function: Callable[[np.ndarray], np.ndarray], dtype=np.uint8, cache_key: str | None = None):
        self.dtype = np.dtype(dtype)
        path = None
        if cache_key is not None:
            digest = hashlib.sha256(f"{cache_key}|{self.dtype.str}|{_code_fingerprint()}".encode()).hexdigest()[:24]
            path = cache_dir() / f"colour-table-{digest}.npy"
            table = self._load(path)
            if table is not None:
                self.table = table
                return
        table = np.empty(1 << 24, dtype=self.dtype)
        step = self.CHUNK_RED * 65536
        for first in range(0, 256, self.CHUNK_RED):
            colours = all_colours(first, self.CHUNK_RED)
            table[first * 65536:first * 65536 + step] = np.asarray(function(colours)).astype(self.dtype, copy=False)
        self.table = table
        if path is not None:
            self._save(path, table)

    def _load(self, path: Path) -> np.ndarray | None:
        try:
            table = np.load(path, allow_pickle=False)
        except (OSError, ValueError):
            return None
        if table.shape != (1 << 24,) or table.dtype != self.dtype:
            return None
        return table

    @staticmethod
    def _save(path: Path, table: np.ndarray) -> None:
        # Best effort: an unwritable cache only costs the build time next run.
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".tmp", delete=False) as handle:
                np.save(handle, table, allow_pickle=False)
            os.replace(handle.name, path)
        except OSError:
            pass

    def lookup(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 RGB -> (H, W) table values."""
        return self.table.take(pack_rgb(np.ascontiguousarray(rgb)))


_LAB_A_TABLE: ColourTable | None = None


def lab_a_table() -> ColourTable:
    """The process-wide float32 table of the paper's a channel (64 MiB, built on first use)."""
    global _LAB_A_TABLE
    if _LAB_A_TABLE is None:
        _LAB_A_TABLE = ColourTable(lab_a_reference, dtype=np.float32, cache_key="lab_a_reference")
    return _LAB_A_TABLE


def lab_a_fast(rgb: np.ndarray) -> np.ndarray:
    """The paper's a channel of an (H, W, 3) uint8 RGB image through the table (float32)."""
    return lab_a_table().lookup(rgb)
