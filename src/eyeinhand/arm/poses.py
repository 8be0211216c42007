"""What the arm needs beyond :mod:`eyeinhand.geometry`: distances between poses, a look-at rotation."""
from __future__ import annotations

import numpy as np

from eyeinhand.geometry import so3_log


def position_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance between the translations of two transforms (or two positions), m."""
    pa = a[:3, 3] if np.ndim(a) == 2 else np.asarray(a, float)
    pb = b[:3, 3] if np.ndim(b) == 2 else np.asarray(b, float)
    return float(np.linalg.norm(pa - pb))


def angle_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle between the orientations of two transforms, rad."""
    return float(np.linalg.norm(so3_log(a[:3, :3].T @ b[:3, :3])))


def look_rotation(forward, up_hint=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Rotation (3x3) of a gripper/camera frame whose +z points along ``forward``.

    For the gripper and the optical frame alike z is the approach/viewing axis; x is chosen
    horizontal-ish so that the image y axis points down (REP 103 optical frame: y down).
    """
    z = np.asarray(forward, float)
    z = z / np.linalg.norm(z)
    up = np.asarray(up_hint, float)
    x = np.cross(-up, z)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross([0.0, 1.0, 0.0], z)
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)
