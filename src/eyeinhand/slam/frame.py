"""One grey image prepared for direct SLAM: pyramid, gradients, maxGradient, per-level intrinsics."""
from __future__ import annotations

import cv2
import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import InputError


def level_intrinsics(fx: float, fy: float, cx: float, cy: float, level: int) -> tuple[float, float, float, float]:
    """Intrinsics of pyramid level ``level`` (2x2 box averaging): f_l = f / 2^l, c_l = (c + 0.5) / 2^l - 0.5."""
    s = 2.0**level
    return fx / s, fy / s, (cx + 0.5) / s - 0.5, (cy + 0.5) / s - 0.5


def downsample(image: np.ndarray) -> np.ndarray:
    """2x2 box average (odd trailing rows/columns dropped)."""
    h, w = image.shape[0] // 2 * 2, image.shape[1] // 2 * 2
    im = image[:h, :w]
    return 0.25 * (im[0::2, 0::2] + im[1::2, 0::2] + im[0::2, 1::2] + im[1::2, 1::2])


def gradients(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central differences g = (I(x+1) - I(x-1)) / 2; zero on the border."""
    gx = np.zeros_like(image)
    gy = np.zeros_like(image)
    gx[:, 1:-1] = 0.5 * (image[:, 2:] - image[:, :-2])
    gy[1:-1, :] = 0.5 * (image[2:, :] - image[:-2, :])
    return gx, gy


def max_gradient(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """Gradient magnitude followed by a 3x3 max filter (LSD's maxGradients)."""
    mag = np.sqrt(gx * gx + gy * gy).astype(np.float32)
    return cv2.dilate(mag, np.ones((3, 3), np.uint8))


def to_grey(image: np.ndarray) -> np.ndarray:
    """RGB uint8 (H, W, 3) or grey (H, W) -> float32 grey 0..255. Raises InputError on bad input."""
    image = np.asarray(image)
    if image.ndim == 3 and image.shape[2] in (3, 4):
        grey = cv2.cvtColor(np.ascontiguousarray(image[:, :, :3]), cv2.COLOR_RGB2GRAY)
    elif image.ndim == 2:
        grey = image
    else:
        raise InputError(f"image of shape {image.shape} is neither grey nor RGB")
    grey = grey.astype(np.float32)
    if not np.isfinite(grey).all():
        raise InputError("image contains NaN or inf")
    return grey


class Frame:
    """A tracked or keyframe image at the SLAM working resolution.

    ``pose_wc`` is the camera-to-world rigid pose once known (metric in kinematic mode, the
    SLAM's own scale in monocular mode).
    """

    def __init__(self, frame_id: int, stamp: float, grey: np.ndarray, camera: PinholeCamera, levels: int = 5):
        if grey.shape != (camera.height, camera.width):
            raise InputError(f"frame is {grey.shape[1]}x{grey.shape[0]}, camera is {camera.width}x{camera.height}")
        self.id = frame_id
        self.stamp = stamp
        self.camera = camera
        self.images = [grey.astype(np.float32)]
        for _ in range(1, levels):
            self.images.append(downsample(self.images[-1]).astype(np.float32))
        self.grads = [gradients(im) for im in self.images]
        self.max_grad = max_gradient(*self.grads[0])
        self.pose_wc: np.ndarray | None = None
        self._stacked: dict[int, np.ndarray] = {}

    def intrinsics(self, level: int) -> tuple[float, float, float, float]:
        c = self.camera
        return level_intrinsics(c.fx, c.fy, c.cx, c.cy, level)

    def stacked(self, level: int) -> np.ndarray:
        """(H, W, 3) float32 of intensity, gx, gy at ``level``, for one bilinear remap per lookup."""
        if level not in self._stacked:
            gx, gy = self.grads[level]
            self._stacked[level] = np.dstack([self.images[level], gx, gy]).astype(np.float32)
        return self._stacked[level]


def interpolate(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Exact bilinear lookup of ``image`` (H, W[, C]) at float pixels; points outside [0, W-1] x [0, H-1] -> 0."""
    h, w = image.shape[:2]
    u = np.asarray(u, np.float64).ravel()
    v = np.asarray(v, np.float64).ravel()
    inside = (u >= 0) & (v >= 0) & (u <= w - 1) & (v <= h - 1)
    uc = np.clip(u, 0, w - 1.000001)
    vc = np.clip(v, 0, h - 1.000001)
    x0 = uc.astype(np.intp)
    y0 = vc.astype(np.intp)
    ax = (uc - x0).astype(np.float32)
    ay = (vc - y0).astype(np.float32)
    flat = image.reshape(h * w, -1)
    i00 = y0 * w + x0
    if image.ndim == 3:
        ax, ay = ax[:, None], ay[:, None]
    else:
        flat = flat[:, 0]
    top = flat[i00] * (1 - ax) + flat[i00 + 1] * ax
    bottom = flat[i00 + w] * (1 - ax) + flat[i00 + w + 1] * ax
    out = top * (1 - ay) + bottom * ay
    out[~inside] = 0
    return out


def interpolate_fast(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """OpenCV bilinear lookup (1/32 px fixed-point weights) for large sample sets; outside -> 0.

    ``image`` is (H, W) or (H, W, C) float32; the result has the shape of ``u`` (plus C).
    """
    shape = np.shape(u)
    n = int(np.prod(shape))
    cols = 4096 if n > 4096 else max(n, 1)  # remap needs both map dimensions below SHRT_MAX
    rows = max(1, -(-n // cols))
    mu = np.zeros(rows * cols, np.float32)
    mv = np.zeros(rows * cols, np.float32)
    mu[:n] = np.ravel(u)
    mv[:n] = np.ravel(v)
    out = cv2.remap(image, mu.reshape(rows, cols), mv.reshape(rows, cols), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    if image.ndim == 3:
        return out.reshape(-1, image.shape[2])[:n].reshape(*shape, image.shape[2])
    return out.reshape(-1)[:n].reshape(shape)
