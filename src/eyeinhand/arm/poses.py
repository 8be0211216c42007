"""Rigid transforms as 4x4 matrices, poses as (position (3,), quaternion xyzw (4,)), REP 103 units."""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from eyeinhand.errors import InputError


def check_quaternion(quaternion, what: str = "quaternion") -> np.ndarray:
    """Return ``quaternion`` (x, y, z, w) normalised; InputError if not finite, zero or far from unit."""
    q = np.asarray(quaternion, dtype=float).reshape(-1)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise InputError(f"{what} must be 4 finite numbers (x, y, z, w), got {list(q)}")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-3:
        raise InputError(f"{what} is not normalised (|q| = {norm:.4f})")
    return q / norm


def check_position(position, what: str = "position") -> np.ndarray:
    p = np.asarray(position, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise InputError(f"{what} must be 3 finite numbers, got {list(p)}")
    return p


def check_rigid(transform, what: str = "transform", tolerance: float = 1e-6) -> np.ndarray:
    """Return ``transform`` as a 4x4 float array; InputError unless it is a finite rigid transform.

    Rigid: bottom row (0, 0, 0, 1), a rotation block with R^T R = I and det R = +1 within ``tolerance``.
    """
    t = np.asarray(transform, dtype=float)
    if t.shape != (4, 4) or not np.isfinite(t).all():
        raise InputError(f"{what} must be a finite 4x4 matrix, got shape {t.shape}")
    rot = t[:3, :3]
    error = float(np.max(np.abs(rot.T @ rot - np.eye(3))))
    if not np.allclose(t[3], [0.0, 0.0, 0.0, 1.0], atol=tolerance) or error > tolerance or np.linalg.det(rot) < 0:
        raise InputError(f"{what} is not a rigid transform (|R^T R - I| = {error:.2g}, det R = "
                         f"{np.linalg.det(rot):.3f}, bottom row {list(t[3])})")
    return t


def matrix(position, quaternion) -> np.ndarray:
    """(position, quaternion xyzw) -> 4x4 homogeneous transform."""
    out = np.eye(4)
    out[:3, :3] = Rotation.from_quat(np.asarray(quaternion, float)).as_matrix()
    out[:3, 3] = np.asarray(position, float)
    return out


def from_matrix(transform: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """4x4 homogeneous transform -> (position, quaternion xyzw with w >= 0)."""
    q = Rotation.from_matrix(np.asarray(transform)[:3, :3]).as_quat()
    if q[3] < 0:
        q = -q
    return np.array(transform[:3, 3], dtype=float), q


def invert(transform: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    rot = transform[:3, :3]
    out[:3, :3] = rot.T
    out[:3, 3] = -rot.T @ transform[:3, 3]
    return out


def position_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance between the translations of two transforms (or two positions), m."""
    pa = a[:3, 3] if np.ndim(a) == 2 else np.asarray(a, float)
    pb = b[:3, 3] if np.ndim(b) == 2 else np.asarray(b, float)
    return float(np.linalg.norm(pa - pb))


def angle_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle between the orientations of two transforms, rad."""
    rel = a[:3, :3].T @ b[:3, :3]
    return float(math.acos(max(-1.0, min(1.0, (np.trace(rel) - 1.0) / 2.0))))


def twist_exp(twist, dt_s: float) -> np.ndarray:
    """Transform of a constant body twist (vx, vy, vz, wx, wy, wz) applied for ``dt_s`` seconds.

    Exact SE(3) exponential, so a pure rotation about the camera axis does not translate the camera.
    """
    xi = np.asarray(twist, dtype=float).reshape(6) * dt_s
    v, w = xi[:3], xi[3:]
    theta = float(np.linalg.norm(w))
    out = np.eye(4)
    if theta < 1e-9:
        out[:3, 3] = v
        return out
    k = w / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rot = np.eye(3) + math.sin(theta) * kx + (1 - math.cos(theta)) * kx @ kx
    left_jacobian = (np.eye(3) + (1 - math.cos(theta)) / theta * kx + (theta - math.sin(theta)) / theta * kx @ kx)
    out[:3, :3] = rot
    out[:3, 3] = left_jacobian @ v
    return out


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
