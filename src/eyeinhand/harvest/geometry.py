"""Where the camera goes: the home pose in front of the plant and the scan waypoints (paper 3.3.5).

All poses are in the robot's ``base`` frame. The approach direction is horizontal, from
``approach_origin`` (the right shoulder, seen from above) to the plant's stem; the home camera pose
is ``distance`` before the stem, looking at it; scan waypoints lie on the horizontal circle of the
same radius around the stem at the given angles, each looking at the stem (the approach angle
stays within +-90 degrees of the frontal one).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from eyeinhand.arm import poses
from eyeinhand.errors import ConfigError
from eyeinhand.geometry import invert, rigid


def camera_looking_at(camera_position, target) -> np.ndarray:
    """base_T_camera (REP 103 optical: z forward, y down) at ``camera_position`` looking at ``target``."""
    position = np.asarray(camera_position, float)
    forward = np.asarray(target, float) - position
    if np.linalg.norm(forward) < 1e-6:
        raise ConfigError("camera position and target coincide")
    return rigid(poses.look_rotation(forward), position)


def tip_for_camera(base_T_cam: np.ndarray, tip_T_cam: np.ndarray) -> np.ndarray:
    """The end-effector pose that puts the camera at ``base_T_cam``."""
    return base_T_cam @ invert(tip_T_cam)


def scan_camera_poses(plant_xy: Sequence[float], height_m: float, approach_origin_xy: Sequence[float],
                      radius_m: float, angles_deg: Sequence[float]) -> list[np.ndarray]:
    """Camera poses on a circle (sphere) around the stem, facing it; angle 0 is the home pose.

    Each entry of ``angles_deg`` is an azimuth around the stem from the frontal view (in the
    horizontal plane, the paper's scan), or a pair [azimuth, elevation]: elevation > 0 puts the
    camera above the scan plane, looking down at the same point of the stem.
    """
    plant = np.array([plant_xy[0], plant_xy[1], height_m], dtype=float)
    direction = plant[:2] - np.asarray(approach_origin_xy, float)
    if np.linalg.norm(direction) < 1e-6:
        raise ConfigError("plant_position_m coincides with approach_origin_m")
    base_angle = math.atan2(direction[1], direction[0])
    out = []
    for entry in angles_deg:
        angle, elevation = scan_angle_pair(entry)
        a = base_angle + math.radians(angle)
        e = math.radians(elevation)
        camera = plant - radius_m * np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), -math.sin(e)])
        out.append(camera_looking_at(camera, plant))
    return out


def scan_angle_pair(entry) -> tuple[float, float]:
    """(azimuth, elevation) in deg of one scan_angles_deg entry: a number (elevation 0) or [azimuth, elevation]."""
    if isinstance(entry, (list, tuple)):
        if len(entry) != 2:
            raise ConfigError(f"scan angle {list(entry)} must be an azimuth or [azimuth, elevation] in deg")
        angle, elevation = float(entry[0]), float(entry[1])
    else:
        angle, elevation = float(entry), 0.0
    if abs(angle) >= 90.0:
        raise ConfigError(f"scan angle {angle} deg is not within (-90, 90) of the frontal approach")
    if abs(elevation) >= 60.0:
        raise ConfigError(f"scan elevation {elevation} deg is not within (-60, 60) of the scan plane")
    return angle, elevation


def triangulate(origins, directions, weights, min_spread_deg: float) -> np.ndarray | None:
    """The point nearest (weighted least squares, ``weights`` None: equal) to the rays ``origins[i] + t directions[i]``.

    None when the rays are too close to parallel for a stable answer (every ray within ``min_spread_deg``
    of their mean direction) or when the point lies behind the rays' origins.
    """
    origins = np.asarray(origins, float).reshape(-1, 3)
    directions = np.asarray(directions, float).reshape(-1, 3)
    directions = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    weights = np.ones(len(origins)) if weights is None else np.asarray(weights, float)
    mean = weights @ directions
    mean /= np.linalg.norm(mean)
    if len(origins) < 2 or np.max(np.arccos(np.clip(directions @ mean, -1.0, 1.0))) < math.radians(min_spread_deg):
        return None
    a, b = ray_normal_equations(origins, directions, weights)
    point = np.linalg.solve(a, b)
    if np.any(np.einsum("ij,ij->i", point - origins, directions) <= 0.0):
        return None
    return point


def ray_normal_equations(origins, directions, weights) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) of the weighted least-squares point of rays: A p = b, A = sum_i w_i P_i, b = sum_i w_i P_i o_i.

    P_i = I - d_i d_i^T projects onto the plane perpendicular to ray i.

    ``directions`` are unit vectors. A is the information matrix of the point when w_i is the inverse
    variance of the point's distance from ray i (its inverse is the point's covariance, singular for
    one ray or parallel rays).
    """
    origins = np.asarray(origins, float).reshape(-1, 3)
    directions = np.asarray(directions, float).reshape(-1, 3)
    projectors = np.eye(3)[None] - directions[:, :, None] * directions[:, None, :]
    a = np.einsum("i,ijk->jk", weights, projectors)
    b = np.einsum("i,ijk,ik->j", weights, projectors, origins)
    return a, b
