"""A small exact renderer of textured planes for testing SLAM without the simulator.

Each pixel's ray is intersected with every plane; the nearest hit gives the depth and a bilinear
lookup of a smooth random texture gives the grey value. Depth is exact, so tests can compare
estimated depth with ground truth.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.slam.frame import interpolate


def make_texture(size_px: int = 512, blur_px: float = 2.0, seed: int = 0) -> np.ndarray:
    """Blurred uniform noise stretched to 0..255 (float32), a texture with gradients at every scale."""
    rng = np.random.default_rng(seed)
    tex = np.zeros((size_px, size_px), np.float32)
    for cell, weight in ((1, 0.35), (4, 0.35), (16, 0.3)):
        n = size_px // cell
        layer = rng.random((n, n)).astype(np.float32)
        layer = cv2.resize(layer, (size_px, size_px), interpolation=cv2.INTER_CUBIC)
        tex += weight * layer
    tex = cv2.GaussianBlur(tex, (0, 0), blur_px)
    tex -= tex.min()
    return (tex * (235.0 / max(float(tex.max()), 1e-6)) + 10.0).astype(np.float32)


@dataclass
class Plane:
    """The plane n . X = offset (world frame, m); texture coordinates along axes ``ax``, ``ay``."""

    normal: np.ndarray
    offset_m: float
    ax: np.ndarray
    ay: np.ndarray
    texture: np.ndarray
    texel_m: float = 0.001


class PlaneScene:
    """A set of textured planes rendered by exact ray casting."""

    def __init__(self, planes: list[Plane]):
        self.planes = planes

    @classmethod
    def fronto_parallel(cls, depth_m: float = 0.4, seed: int = 0, texel_m: float = 0.0008) -> PlaneScene:
        """One plane z = depth_m (world = first camera frame) with a random texture."""
        return cls([Plane(np.array([0.0, 0.0, 1.0]), depth_m, np.array([1.0, 0.0, 0.0]),
                          np.array([0.0, 1.0, 0.0]), make_texture(seed=seed), texel_m)])

    @classmethod
    def two_planes(cls, seed: int = 0, texel_scale: float = 1.0) -> PlaneScene:
        """A back plane at 0.5 m and a tilted plane in front of its left half (depth 0.3..0.45 m).

        ``texel_scale`` > 1 coarsens the texture (less aliasing at low working resolutions).
        """
        n2 = np.array([0.5, 0.0, 1.0]) / np.linalg.norm([0.5, 0.0, 1.0])
        ax2 = np.array([1.0, 0.0, -0.5]) / np.linalg.norm([1.0, 0.0, -0.5])
        return cls([
            Plane(np.array([0.0, 0.0, 1.0]), 0.5, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]),
                  make_texture(seed=seed), 0.0008 * texel_scale),
            Plane(n2, float(n2 @ np.array([-0.05, 0.0, 0.36])), ax2, np.array([0.0, 1.0, 0.0]),
                  make_texture(seed=seed + 1), 0.0006 * texel_scale),
        ])

    def render(self, camera: PinholeCamera, pose_wc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grey image (H, W) float32 0..255 and depth (H, W) in m (z in the camera frame; 0 = no hit)."""
        u, v = np.meshgrid(np.arange(camera.width, dtype=float), np.arange(camera.height, dtype=float))
        rays_c = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], -1)
        rays_c = rays_c.reshape(-1, 3)
        r, c = pose_wc[:3, :3], pose_wc[:3, 3]
        rays_w = rays_c @ r.T
        best = np.full(len(rays_c), np.inf)
        grey = np.zeros(len(rays_c), np.float32)
        for plane in self.planes:
            denom = rays_w @ plane.normal
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = (plane.offset_m - plane.normal @ c) / denom
            hit = np.isfinite(lam) & (lam > 1e-6) & (lam < best)
            if not hit.any():
                continue
            pts = c + lam[hit, None] * rays_w[hit]
            size = plane.texture.shape[0]
            tu = np.mod(pts @ plane.ax / plane.texel_m + size / 2, size - 1)
            tv = np.mod(pts @ plane.ay / plane.texel_m + size / 2, size - 1)
            grey[hit] = interpolate(plane.texture, tu, tv)
            best[hit] = lam[hit]
        depth = np.where(np.isfinite(best), best, 0.0)  # ray z component is 1 -> lambda is the z depth
        return grey.reshape(camera.height, camera.width), depth.reshape(camera.height, camera.width).astype(np.float32)
