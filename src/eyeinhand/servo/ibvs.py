"""The IBVS law for point features: interaction matrix, gains, input validation and saturation.

Conventions (ViSP's, REP 103 optical frame): a point feature is s = (x, y), normalised image
coordinates from pixels by the paper's eq. (8)-(9), x = (u - u0) / px, y = (v - v0) / py, with the
intrinsics taken from a :class:`~eyeinhand.camera.model.PinholeCamera` (never from constants here).
The error of N points is e = s - s* = (x1 - x1*, y1 - y1*, ..., yN - yN*), the camera velocity
v = (vx, vy, vz [m/s], wx, wy, wz [rad/s]) in the camera optical frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import ConfigError, InputError


class InteractionType(str, Enum):
    """Which interaction matrix the law inverts (ViSP's vpServo::vpServoIteractionMatrixType)."""

    CURRENT = "current"  # L(s, Z): the estimate at the current features and depths
    DESIRED = "desired"  # L(s*, Z*): constant, computed at the desired features
    MEAN = "mean"  # (L(s, Z) + L(s*, Z*)) / 2

    @classmethod
    def parse(cls, name: str) -> InteractionType:
        try:
            return cls(name)
        except ValueError:
            raise ConfigError(f"interaction type {name!r} is not one of "
                              f"{', '.join(t.value for t in cls)}") from None


def interaction_matrix(x, y, depth_m) -> np.ndarray:
    """Stacked interaction matrices (2N, 6) of N point features, paper eq. (7) completed with wz.

    Lx = [-1/Z, 0, x/Z, xy, -(1 + x^2), y],  Ly = [0, -1/Z, y/Z, 1 + y^2, -xy, -x].
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    inv_z = 1.0 / np.atleast_1d(np.asarray(depth_m, dtype=float))
    n = x.shape[0]
    L = np.empty((2 * n, 6))  # noqa: N806  (the usual name)
    L[0::2] = np.stack([-inv_z, np.zeros(n), x * inv_z, x * y, -(1.0 + x * x), y], axis=1)
    L[1::2] = np.stack([np.zeros(n), -inv_z, y * inv_z, 1.0 + y * y, -x * y, -x], axis=1)
    return L


@dataclass(frozen=True)
class Gain:
    """Constant gain lambda, or ViSP's adaptive gain (vpAdaptiveGain).

    Adaptive: lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf with l0 = ``lambda_zero``,
    linf = ``lambda_infinity``, l0' = ``slope_zero``. As in vpServo::computeControlLaw, x is the infinity
    norm of L^+ (s - s*), the velocity before scaling (ViSP evaluates the gain on that vector, not on e).
    Every gain is in 1/s and must lie in (0, 1] (the paper's range for the convergence coefficient).
    """

    kind: str = "constant"
    lambda_: float = 0.3
    lambda_zero: float = 0.0
    lambda_infinity: float = 0.0
    slope_zero: float = 0.0

    def __post_init__(self):
        def in_unit(name, value):
            if not (math.isfinite(value) and 0.0 < value <= 1.0):
                raise ConfigError(f"gain: {name} = {value!r} is outside (0, 1] (1/s)")

        if self.kind == "constant":
            in_unit("lambda", self.lambda_)
        elif self.kind == "adaptive":
            in_unit("lambda_zero", self.lambda_zero)
            in_unit("lambda_infinity", self.lambda_infinity)
            if not self.lambda_zero > self.lambda_infinity:
                raise ConfigError(f"gain: adaptive needs lambda_zero > lambda_infinity, got {self.lambda_zero} "
                                  f"and {self.lambda_infinity}")
            if not (math.isfinite(self.slope_zero) and self.slope_zero > 0.0):
                raise ConfigError(f"gain: slope_zero = {self.slope_zero!r} must be finite and > 0")
        else:
            raise ConfigError(f"gain: kind {self.kind!r} is not one of constant, adaptive")

    @classmethod
    def constant(cls, lam: float) -> Gain:
        return cls("constant", float(lam))

    @classmethod
    def adaptive(cls, lambda_zero: float, lambda_infinity: float, slope_zero: float) -> Gain:
        return cls("adaptive", 0.0, float(lambda_zero), float(lambda_infinity), float(slope_zero))

    def value(self, norm: float) -> float:
        """lambda at ``norm`` (= |L^+ e|_inf); the constant gain ignores it."""
        if self.kind == "constant":
            return self.lambda_
        span = self.lambda_zero - self.lambda_infinity
        return span * math.exp(-self.slope_zero * norm / span) + self.lambda_infinity


@dataclass(frozen=True)
class LawSettings:
    """Everything a backend needs besides the features: camera, gain, matrix type, pinv threshold."""

    camera: PinholeCamera
    gain: Gain
    interaction: InteractionType = InteractionType.CURRENT
    pinv_threshold: float = 1e-6  # singular values below threshold * largest are treated as zero

    def __post_init__(self):
        if not (math.isfinite(self.pinv_threshold) and 0.0 <= self.pinv_threshold < 1.0):
            raise ConfigError(f"pinv_threshold = {self.pinv_threshold!r} is outside [0, 1)")


@dataclass(frozen=True)
class ControlResult:
    """One control-law evaluation."""

    velocity: np.ndarray  # (6,) vx vy vz [m/s] wx wy wz [rad/s], camera optical frame
    error: np.ndarray  # (2N,) s - s*, normalised image coordinates
    interaction: np.ndarray  # (2N, 6) the matrix that was inverted
    lambda_: float  # gain used, 1/s


def check_points(uv_px, depth_m, camera: PinholeCamera | None = None, what: str = "feature"):
    """Validate N pixels (N, 2) and depths (N,); returns float arrays. Raises InputError naming the problem.

    With ``camera``, pixels must lie inside its image ([-0.5, size - 0.5] in each axis, pixel centres at
    integers).
    """
    try:
        uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
        depth = np.asarray(depth_m, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what}: pixels must be numbers of shape (N, 2), depths (N,)") from None
    if uv.shape[0] == 0:
        raise InputError(f"{what}: no points")
    if depth.shape[0] != uv.shape[0]:
        raise InputError(f"{what}: {uv.shape[0]} point(s) but {depth.shape[0]} depth(s)")
    if not np.isfinite(uv).all():
        raise InputError(f"{what}: pixel coordinates must be finite, got {uv.tolist()}")
    if not (np.isfinite(depth).all() and (depth > 0.0).all()):
        raise InputError(f"{what}: depth Z must be finite and > 0 m, got {depth.tolist()}")
    if camera is not None:
        inside = ((uv[:, 0] >= -0.5) & (uv[:, 0] <= camera.width - 0.5)
                  & (uv[:, 1] >= -0.5) & (uv[:, 1] <= camera.height - 0.5))
        if not inside.all():
            bad = uv[~inside][0]
            raise InputError(f"{what}: pixel ({bad[0]:.1f}, {bad[1]:.1f}) is outside the "
                             f"{camera.width}x{camera.height} image")
    return uv, depth


def saturate(velocity, max_linear_mps: float, max_angular_rps: float) -> np.ndarray:
    """Scale the whole 6-vector down (direction kept) so |v| <= max_linear and |w| <= max_angular."""
    velocity = np.asarray(velocity, dtype=float).reshape(6)
    lin, ang = np.linalg.norm(velocity[:3]), np.linalg.norm(velocity[3:])
    scale = 1.0
    if lin > max_linear_mps:
        scale = min(scale, max_linear_mps / lin)
    if ang > max_angular_rps:
        scale = min(scale, max_angular_rps / ang)
    return velocity * scale
