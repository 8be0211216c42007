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

IDENTITY_R = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class PinholeCamera:
    """One camera at one resolution, as a ROS camera_info describes it.

    K (fx, fy, cx, cy) and the distortion D (OpenCV's plumb_bob, k1 k2 p1 p2 k3) are the raw image's;
    ``rectification`` is R (3x3, row-major) and ``projection`` P (3x4, row-major), the rectified
    image's projection. Left empty, R is the identity and P = [K | 0], as for a single camera calibrated
    without a new camera matrix; a camera_calibration YAML gives both, and they are kept as given.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))
    name: str = "camera"
    rectification: tuple[float, ...] = ()
    projection: tuple[float, ...] = ()

    def __post_init__(self):
        values = (self.fx, self.fy, self.cx, self.cy, *self.distortion, *self.rectification, *self.projection)
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"camera {self.name!r}: intrinsics must be finite, got {values}")
        if self.width <= 0 or self.height <= 0:
            raise ConfigError(f"camera {self.name!r}: image size must be positive, got {self.width}x{self.height}")
        if self.fx <= 0 or self.fy <= 0:
            raise ConfigError(f"camera {self.name!r}: focal lengths must be > 0 px (uncalibrated?), "
                              f"got fx={self.fx}, fy={self.fy}")
        if len(self.rectification) not in (0, 9) or len(self.projection) not in (0, 12):
            raise ConfigError(f"camera {self.name!r}: R needs 9 numbers and P 12, got {len(self.rectification)} "
                              f"and {len(self.projection)}")
        if self.projection and (self.projection[0] <= 0 or self.projection[5] <= 0):
            raise ConfigError(f"camera {self.name!r}: the projection's focal lengths must be > 0 px, got "
                              f"P[0]={self.projection[0]}, P[5]={self.projection[5]}")
        # one form for "not given": R = I and P = [K | 0] are stored as empty, so equal cameras compare equal
        if self.rectification and tuple(map(float, self.rectification)) == IDENTITY_R:
            object.__setattr__(self, "rectification", ())
        if self.projection and tuple(map(float, self.projection)) == tuple(np.hstack(
                [self.K, np.zeros((3, 1))]).ravel()):
            object.__setattr__(self, "projection", ())

    @property
    def K(self) -> np.ndarray:  # noqa: N802  (the usual name of the camera matrix)
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def D(self) -> np.ndarray:  # noqa: N802
        return np.asarray(self.distortion, dtype=float)

    @property
    def distortion_model(self) -> str:
        """camera_info's name of D's model: OpenCV's 5 (plumb_bob) or 8 (rational_polynomial) coefficients."""
        return "rational_polynomial" if len(self.distortion) == 8 else "plumb_bob"

    @property
    def R(self) -> np.ndarray:  # noqa: N802
        return np.asarray(self.rectification or IDENTITY_R, dtype=float).reshape(3, 3)

    @property
    def P(self) -> np.ndarray:  # noqa: N802
        if self.projection:
            return np.asarray(self.projection, dtype=float).reshape(3, 4)
        return np.hstack([self.K, np.zeros((3, 1))])

    def rectified(self) -> PinholeCamera:
        """The ideal pinhole camera of the rectified image: K = P's left 3x3, no distortion, R = I.

        Nodes that work on ``image_rect_color`` take their intrinsics from this, as ROS consumers of a
        rectified image take theirs from P."""
        p = self.P
        return PinholeCamera(self.width, self.height, float(p[0, 0]), float(p[1, 1]), float(p[0, 2]), float(p[1, 2]),
                             (0.0,) * 5, self.name)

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
        projection = ()
        if self.projection:  # P's pixel rows map like K's: u' = sx (u + 0.5) - 0.5
            p = self.P.copy()
            p[0] = sx * p[0] + (0.5 * sx - 0.5) * p[2]
            p[1] = sy * p[1] + (0.5 * sy - 0.5) * p[2]
            projection = tuple(float(v) for v in p.ravel())
        return PinholeCamera(width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
                             (self.cy + 0.5) * sy - 0.5, self.distortion, self.name, self.rectification, projection)

    # --- the ROS camera_calibration / camera_info_manager YAML format ----------------------------
    def to_yaml_dict(self) -> dict:
        k, p = self.K, self.P
        return {
            "image_width": self.width,
            "image_height": self.height,
            "camera_name": self.name,
            "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in k.ravel()]},
            "distortion_model": self.distortion_model,
            "distortion_coefficients": {"rows": 1, "cols": len(self.distortion),
                                        "data": [float(v) for v in self.distortion]},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in self.R.ravel()]},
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
        r = _matrix_field(data, "rectification_matrix", 9, source)
        p = _matrix_field(data, "projection_matrix", 12, source)
        return cls(width, height, k[0], k[4], k[2], k[5], d, str(data.get("camera_name", "camera")), r, p)


def _matrix_field(data: dict, key: str, size: int, source: str) -> tuple[float, ...]:
    """The ``data`` list of an optional matrix field of a camera_info YAML (empty when absent)."""
    entry = data.get(key)
    if entry is None:
        return ()
    try:
        values = tuple(float(v) for v in entry["data"])
    except (KeyError, TypeError, ValueError):
        raise ConfigError(f"{source}: {key}.data must be a list of numbers") from None
    if len(values) != size:
        raise ConfigError(f"{source}: {key}.data must have {size} numbers, got {len(values)}")
    return values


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
