"""The pinhole camera model shared by every node, and its ROS camera_info YAML form.

Intrinsics always come from calibration (a camera_info YAML or a CameraInfo message), never from
constants in code. Pixel -> normalised image coordinates follows the paper's eq. (8)-(9):
x = (u - u0) / px, y = (v - v0) / py, with (u0, v0) = (cx, cy) and (px, py) = (fx, fy) in pixels.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from eyeinhand.config import load_yaml
from eyeinhand.errors import ConfigError, InputError


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics of one camera at one resolution. Distortion D is OpenCV's plumb_bob (k1 k2 p1 p2 k3)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))
    name: str = "camera"

    def __post_init__(self):
        values = (self.fx, self.fy, self.cx, self.cy, *self.distortion)
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"camera {self.name!r}: intrinsics must be finite, got {values}")
        if self.width <= 0 or self.height <= 0:
            raise ConfigError(f"camera {self.name!r}: image size must be positive, got {self.width}x{self.height}")
        if self.fx <= 0 or self.fy <= 0:
            raise ConfigError(f"camera {self.name!r}: focal lengths must be > 0 px (uncalibrated?), "
                              f"got fx={self.fx}, fy={self.fy}")

    @property
    def K(self) -> np.ndarray:  # noqa: N802  (the usual name of the camera matrix)
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def D(self) -> np.ndarray:  # noqa: N802
        return np.asarray(self.distortion, dtype=float)

    def to_normalized(self, u, v):
        """Pixel (u, v) -> normalised image coordinates (x, y), paper eq. (8)-(9)."""
        return (np.asarray(u, float) - self.cx) / self.fx, (np.asarray(v, float) - self.cy) / self.fy

    def to_pixel(self, x, y):
        """Normalised image coordinates (x, y) -> pixel (u, v); the inverse of :meth:`to_normalized`."""
        return np.asarray(x, float) * self.fx + self.cx, np.asarray(y, float) * self.fy + self.cy

    def project(self, points: np.ndarray) -> np.ndarray:
        """Points (N, 3) in the optical frame (z forward, x right, y down) -> pixels (N, 2), no distortion."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        z = points[:, 2]
        return np.stack([self.fx * points[:, 0] / z + self.cx, self.fy * points[:, 1] / z + self.cy], axis=1)

    def scaled(self, width: int, height: int) -> PinholeCamera:
        """The same lens at another resolution (pixel centres kept consistent)."""
        sx, sy = width / self.width, height / self.height
        return PinholeCamera(width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
                             (self.cy + 0.5) * sy - 0.5, self.distortion, self.name)

    # --- the ROS camera_calibration / camera_info_manager YAML format ----------------------------
    def to_yaml_dict(self) -> dict:
        k = self.K
        p = np.hstack([k, np.zeros((3, 1))])
        return {
            "image_width": self.width,
            "image_height": self.height,
            "camera_name": self.name,
            "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in k.ravel()]},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": len(self.distortion),
                                        "data": [float(v) for v in self.distortion]},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in np.eye(3).ravel()]},
            "projection_matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in p.ravel()]},
        }

    @classmethod
    def from_yaml_dict(cls, data: dict, source: str = "camera_info") -> PinholeCamera:
        """Parse a camera_info YAML mapping; every problem is a ConfigError naming the field."""
        try:
            k = [float(v) for v in data["camera_matrix"]["data"]]
            width, height = int(data["image_width"]), int(data["image_height"])
        except (KeyError, TypeError, ValueError) as err:
            raise ConfigError(f"{source}: missing or malformed field {err} (need image_width, image_height, "
                              "camera_matrix.data)") from None
        if len(k) != 9:
            raise ConfigError(f"{source}: camera_matrix.data must have 9 numbers, got {len(k)}")
        dist = data.get("distortion_coefficients", {}) or {}
        model = data.get("distortion_model", "plumb_bob")
        if model not in ("plumb_bob", "rational_polynomial"):
            raise ConfigError(f"{source}: distortion_model {model!r} is not supported (plumb_bob, rational_polynomial)")
        try:
            d = tuple(float(v) for v in dist.get("data", []) or [0.0] * 5)
        except (TypeError, ValueError):
            raise ConfigError(f"{source}: distortion_coefficients.data must be numbers") from None
        return cls(width, height, k[0], k[4], k[2], k[5], d, str(data.get("camera_name", "camera")))


def check_image_size(camera: PinholeCamera, width: int, height: int) -> None:
    """Raise InputError when an image does not have the calibrated size."""
    if (width, height) != (camera.width, camera.height):
        raise InputError(f"image is {width}x{height} but camera {camera.name!r} is calibrated for "
                         f"{camera.width}x{camera.height}")


def load_camera_info(path) -> PinholeCamera:
    """Read a camera_info YAML file (ROS camera_calibration / camera_info_manager format)."""
    return PinholeCamera.from_yaml_dict(load_yaml(path), source=str(path))


def save_camera_info(camera: PinholeCamera, path) -> None:
    """Write ``camera`` as a camera_info YAML file that :func:`load_camera_info` and camera_info_manager read."""
    text = yaml.safe_dump(camera.to_yaml_dict(), sort_keys=False, default_flow_style=None)
    try:
        Path(path).write_text(text)
    except OSError as err:
        raise ConfigError(f"cannot write {path}: {err.strerror or err}") from None
