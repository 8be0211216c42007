"""Similarity transforms for monocular SLAM: Sim(3) and the Umeyama alignment.

Rotations, rigid poses and SE(3) exp/log are in :mod:`eyeinhand.geometry`; the conventions are its own
(``T_ab`` maps points from frame b to frame a, so a camera-to-world pose is ``T_wc``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eyeinhand.geometry import matrix_to_quat, quat_to_matrix, rigid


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
        return rigid(self.scale * self.rotation, self.translation)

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
        return rigid(self.rotation, self.translation)

    # LSD-SLAM's camToWorld layout: qx qy qz qw tx ty tz, quaternion norm = scale (LSD's own Sophus).
    def to_lsd(self) -> np.ndarray:
        q = matrix_to_quat(self.rotation) * self.scale
        return np.concatenate([q, self.translation]).astype(np.float32)

    @classmethod
    def from_lsd(cls, values) -> Sim3:
        values = np.asarray(values, float)
        q = values[:4]
        scale = float(np.linalg.norm(q))
        if not np.isfinite(values).all() or scale <= 0.0:
            raise ValueError("camToWorld must be finite with a non-zero quaternion")
        return cls(quat_to_matrix(q), values[4:7].copy(), scale)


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
