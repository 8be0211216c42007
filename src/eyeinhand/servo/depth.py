"""The depth Z of the servoed feature, updated every cycle from the best source available.

The paper starts Z at 0.40 m (the scan distance) and asks for an update each cycle (section 3.3.4).
Sources, best first:

1. a metric depth measurement of the feature (the ``fruit_depth`` topic, when fresh);
2. odometry: the camera's travel along its optical axis since the last reference, from tf:
   Z = Z_ref - (p - p_ref) . z_ref, where the reference is the pose at initialisation with
   Z_ref = Z0, re-anchored at every accepted measurement;
3. the last estimate, when neither is available this cycle.

Clamped to [min_depth_m, max_depth_m] so that the interaction matrix stays finite.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eyeinhand.errors import ConfigError
from eyeinhand.geometry import quat_to_matrix


def optical_axis(quaternion_xyzw) -> np.ndarray:
    """The z axis (third column of the rotation) of a quaternion (x, y, z, w); InputError if not finite or zero."""
    return quat_to_matrix(quaternion_xyzw)[:, 2]


@dataclass
class DepthEstimate:
    depth_m: float
    source: str  # "initial", "measured", "odometry" or "last"


class DepthEstimator:
    """Feature depth for the interaction matrix; poses are (position (3,), quaternion xyzw (4,)) of the
    camera optical frame in a fixed frame (``base``)."""

    def __init__(self, initial_depth_m: float, min_depth_m: float, max_depth_m: float):
        if not (0.0 < min_depth_m <= initial_depth_m <= max_depth_m and math.isfinite(max_depth_m)):
            raise ConfigError(f"depth: need 0 < min_depth_m ({min_depth_m}) <= initial_depth_m ({initial_depth_m}) "
                              f"<= max_depth_m ({max_depth_m})")
        self.initial_depth_m = initial_depth_m
        self.min_depth_m = min_depth_m
        self.max_depth_m = max_depth_m
        self.reset()

    def reset(self, camera_pose=None) -> None:
        """Start a new task: Z = Z0, odometry referenced to ``camera_pose`` (None: unknown yet)."""
        self.estimate = DepthEstimate(self.initial_depth_m, "initial")
        self._ref_depth_m = self.initial_depth_m
        self._ref_pose = self._pose(camera_pose) if camera_pose is not None else None

    @staticmethod
    def _pose(camera_pose):
        position, quaternion = camera_pose
        position = np.asarray(position, dtype=float).reshape(3)
        if not np.isfinite(position).all():
            raise ValueError("camera position must be finite")
        return position, optical_axis(quaternion)

    def _clamp(self, depth_m: float) -> float:
        return min(max(depth_m, self.min_depth_m), self.max_depth_m)

    def update(self, measured_depth_m: float | None = None, camera_pose=None) -> DepthEstimate:
        """One cycle: a valid ``measured_depth_m`` wins, else odometry from ``camera_pose``, else the last value.

        A measurement that is not finite and > 0 is ignored (the caller logs it); so is a bad pose.
        """
        pose = None
        if camera_pose is not None:
            try:
                pose = self._pose(camera_pose)
            except ValueError:
                pose = None
        if measured_depth_m is not None and math.isfinite(measured_depth_m) and measured_depth_m > 0.0:
            depth = self._clamp(float(measured_depth_m))
            self._ref_depth_m = depth
            if pose is not None:
                self._ref_pose = pose
            self.estimate = DepthEstimate(depth, "measured")
        elif pose is not None:
            if self._ref_pose is None:
                self._ref_pose = pose  # first pose seen: this is where the travel is counted from
            ref_position, ref_axis = self._ref_pose
            travelled_m = float(np.dot(pose[0] - ref_position, ref_axis))
            self.estimate = DepthEstimate(self._clamp(self._ref_depth_m - travelled_m), "odometry")
        else:
            self.estimate = DepthEstimate(self.estimate.depth_m, "last" if self.estimate.source != "initial"
                                          else "initial")
        return self.estimate
