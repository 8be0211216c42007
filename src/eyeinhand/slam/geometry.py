"""Rigid and similarity transforms for SLAM: SE(3) exp/log, quaternions, Sim(3), Umeyama alignment.

Poses are 4x4 homogeneous matrices. ``T_ab`` maps points from frame b to frame a (``x_a = T_ab x_b``),
so a camera-to-world pose is ``T_wc``. Twists are ordered (v_x, v_y, v_z, w_x, w_y, w_z) and
updates are left-multiplied: ``T <- exp(delta) T``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def hat(w: np.ndarray) -> np.ndarray:
    """3-vector -> skew-symmetric matrix with hat(w) @ x == cross(w, x)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def so3_exp(w: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) -> rotation matrix (Rodrigues)."""
    w = np.asarray(w, float)
    theta = float(np.linalg.norm(w))
    k = hat(w)
    if theta < 1e-10:
        return np.eye(3) + k
    return np.eye(3) + np.sin(theta) / theta * k + (1.0 - np.cos(theta)) / theta**2 * (k @ k)


def so3_log(r: np.ndarray) -> np.ndarray:
    """Rotation matrix -> rotation vector (rad)."""
    cos = np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)
    theta = float(np.arccos(cos))
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if theta < 1e-8:
        return 0.5 * v
    if np.pi - theta < 1e-5:  # near pi: take the axis from the symmetric part
        axis = np.sqrt(np.clip((np.diag(r) + 1.0) / 2.0, 0.0, None))
        i = int(np.argmax(axis))
        axis = (r[:, i] + np.eye(3)[i]) / np.sqrt(2.0 * (1.0 + r[i, i]))
        return theta * axis / np.linalg.norm(axis)
    return theta / (2.0 * np.sin(theta)) * v


def se3_exp(xi: np.ndarray) -> np.ndarray:
    """Twist (v, w) -> 4x4 transform."""
    xi = np.asarray(xi, float)
    v, w = xi[:3], xi[3:]
    theta = float(np.linalg.norm(w))
    k = hat(w)
    r = so3_exp(w)
    if theta < 1e-10:
        jac = np.eye(3) + 0.5 * k
    else:
        jac = (np.eye(3) + (1.0 - np.cos(theta)) / theta**2 * k
               + (theta - np.sin(theta)) / theta**3 * (k @ k))
    out = np.eye(4)
    out[:3, :3] = r
    out[:3, 3] = jac @ v
    return out


def se3_log(t: np.ndarray) -> np.ndarray:
    """4x4 transform -> twist (v, w)."""
    w = so3_log(t[:3, :3])
    theta = float(np.linalg.norm(w))
    k = hat(w)
    if theta < 1e-10:
        jac_inv = np.eye(3) - 0.5 * k
    else:
        jac_inv = (np.eye(3) - 0.5 * k
                   + (1.0 / theta**2 - (1.0 + np.cos(theta)) / (2.0 * theta * np.sin(theta))) * (k @ k))
    return np.concatenate([jac_inv @ t[:3, 3], w])


def inv(t: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    out = np.eye(4)
    r = t[:3, :3]
    out[:3, :3] = r.T
    out[:3, 3] = -r.T @ t[:3, 3]
    return out


def nearest_rotation(m: np.ndarray) -> np.ndarray:
    """The rotation matrix nearest to ``m`` in the Frobenius norm (SVD projection onto SO(3))."""
    u, _, vt = np.linalg.svd(np.asarray(m, float))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    return u @ d @ vt


def quat_to_rot(q) -> np.ndarray:
    """Quaternion (x, y, z, w), any norm -> rotation matrix."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rot_to_quat(r: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (x, y, z, w) with w >= 0."""
    tr = np.trace(r)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 1e-12))
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
        q[3] = (r[k, j] - r[j, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def pose_matrix(position, quaternion) -> np.ndarray:
    """(t (3,), q xyzw (4,)) -> 4x4."""
    out = np.eye(4)
    out[:3, :3] = quat_to_rot(quaternion)
    out[:3, 3] = np.asarray(position, float)
    return out


@dataclass
class Sim3:
    """Similarity transform x' = s R x + t (a keyframe's camera-to-world in monocular SLAM)."""

    rotation: np.ndarray
    translation: np.ndarray
    scale: float = 1.0

    @classmethod
    def from_se3(cls, t: np.ndarray, scale: float = 1.0) -> Sim3:
        return cls(np.array(t[:3, :3], float), np.array(t[:3, 3], float), float(scale))

    def matrix(self) -> np.ndarray:
        out = np.eye(4)
        out[:3, :3] = self.scale * self.rotation
        out[:3, 3] = self.translation
        return out

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) -> (N, 3)."""
        return self.scale * points @ self.rotation.T + self.translation

    def __matmul__(self, other: Sim3) -> Sim3:
        return Sim3(self.rotation @ other.rotation,
                    self.scale * self.rotation @ other.translation + self.translation, self.scale * other.scale)

    def inverse(self) -> Sim3:
        r_inv = self.rotation.T
        return Sim3(r_inv, -(r_inv @ self.translation) / self.scale, 1.0 / self.scale)

    def se3(self) -> np.ndarray:
        """The rigid part: rotation and translation, scale dropped (a camera pose in world units)."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.translation
        return out

    # LSD-SLAM's camToWorld layout: qx qy qz qw tx ty tz, quaternion norm = scale (LSD's own Sophus).
    def to_lsd(self) -> np.ndarray:
        q = rot_to_quat(self.rotation) * self.scale
        return np.concatenate([q, self.translation]).astype(np.float32)

    @classmethod
    def from_lsd(cls, values) -> Sim3:
        values = np.asarray(values, float)
        q = values[:4]
        scale = float(np.linalg.norm(q))
        if not np.isfinite(values).all() or scale <= 0.0:
            raise ValueError("camToWorld must be finite with a non-zero quaternion")
        return cls(quat_to_rot(q), values[4:7].copy(), scale)


def umeyama(source: np.ndarray, target: np.ndarray, with_scale: bool = True) -> Sim3:
    """Least-squares Sim(3) (or SE(3)) with target ~= s R source + t (Umeyama 1991).

    ``source``, ``target``: (N, 3) corresponding points, N >= 3 not collinear.
    """
    x = np.asarray(source, float)
    y = np.asarray(target, float)
    if x.shape != y.shape or x.ndim != 2 or x.shape[1] != 3 or len(x) < 3:
        raise ValueError("umeyama needs two (N, 3) arrays of the same shape with N >= 3")
    mu_x, mu_y = x.mean(0), y.mean(0)
    xc, yc = x - mu_x, y - mu_y
    var_x = float((xc**2).sum() / len(x))
    cov = yc.T @ xc / len(x)
    u, d, vt = np.linalg.svd(cov)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1.0
    r = u @ s @ vt
    c = float(np.trace(np.diag(d) @ s) / var_x) if with_scale and var_x > 0 else 1.0
    return Sim3(r, mu_y - c * r @ mu_x, c)
