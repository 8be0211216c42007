"""The SLAM bridge's core (ROS-free): keyframes -> one merged, filtered point cloud; fruit depth from it.

Each keyframe's points are filtered once (LSD viewer filter) and stored in keyframe coordinates with
the keyframe's Sim(3); a graph update only replaces Sim(3)s, so the merged cloud follows optimised
poses without re-decoding. ``fruit_depth`` projects the newest metric keyframes into a camera image
and takes the robust near depth of the points inside the fruit's mask.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import InputError
from eyeinhand.slam.geometry import Sim3
from eyeinhand.slam.messages import GraphData, KeyframeData, ViewerFilter, decode_graph, keyframe_points


@dataclass
class StoredKeyframe:
    points: np.ndarray    # (N, 3) keyframe camera coordinates (keyframe units)
    grey: np.ndarray      # (N,) uint8
    pose: Sim3            # keyframe camera -> SLAM world
    stamp: float


@dataclass
class FruitDepth:
    """The fruit's position in the camera frame: mask centroid ray at the robust depth of its points."""

    point_cam: np.ndarray  # (3,) m, optical frame
    n_points: int
    spread_m: float        # interquartile range of the depths used, m


class CloudMap:
    """Keyframes by id, merged on demand into world points."""

    def __init__(self, flt: ViewerFilter, max_points: int):
        self.filter = flt
        self.max_points = int(max_points)
        self.keyframes: OrderedDict[int, StoredKeyframe] = OrderedDict()
        self.version = 0

    def add_keyframe(self, data: KeyframeData) -> int:
        """Store (or replace) a keyframe; returns its number of points. InputError on malformed data."""
        pose = Sim3.from_lsd(data.cam_to_world)
        pts, grey = keyframe_points(data, self.filter)
        finite = np.isfinite(pts).all(axis=1)
        self.keyframes[int(data.id)] = StoredKeyframe(pts[finite], grey[finite], pose, float(data.time))
        self.keyframes.move_to_end(int(data.id))
        self.version += 1
        return int(finite.sum())

    def update_graph(self, data: GraphData) -> int:
        """Move stored keyframes to the graph's poses; returns how many moved."""
        poses, _ = decode_graph(data)
        moved = 0
        for kf_id, values in poses.items():
            kf = self.keyframes.get(kf_id)
            if kf is None:
                continue
            try:
                new = Sim3.from_lsd(values)
            except ValueError:
                continue
            if not np.allclose(new.matrix(), kf.pose.matrix(), atol=1e-7):
                kf.pose = new
                moved += 1
        if moved:
            self.version += 1
        return moved

    def cloud(self) -> tuple[np.ndarray, np.ndarray]:
        """All stored points in SLAM world coordinates (N, 3) float32 and their grey (N,), newest kept first."""
        chunks, greys, total = [], [], 0
        for kf in reversed(self.keyframes.values()):
            if total >= self.max_points:
                break
            pts = kf.pose.apply(kf.points)
            take = min(len(pts), self.max_points - total)
            chunks.append(pts[:take])
            greys.append(kf.grey[:take])
            total += take
        if not chunks:
            return np.zeros((0, 3), np.float32), np.zeros(0, np.uint8)
        pts = np.concatenate(chunks).astype(np.float32)
        grey = np.concatenate(greys)
        ok = np.isfinite(pts).all(axis=1)
        return pts[ok], grey[ok]

    def fruit_depth(self, mask: np.ndarray, camera: PinholeCamera, pose_wc: np.ndarray, newest: int = 4,
                    min_points: int = 5) -> FruitDepth | None:
        """Depth of the fruit seen through ``mask`` (H, W bool, camera's size) from camera pose ``pose_wc``.

        Uses the ``newest`` keyframes (metric poses assumed). Points projecting inside the mask are
        sorted by depth; the front cluster (within 15 % of the 10th percentile) gives the median depth,
        so background points seen through the mask's edges do not pull it back. None if too few points.
        """
        mask = np.asarray(mask, bool)
        if mask.shape != (camera.height, camera.width):
            raise InputError(f"mask is {mask.shape[1]}x{mask.shape[0]}, camera {camera.width}x{camera.height}")
        if not mask.any():
            return None
        world_to_cam = np.linalg.inv(pose_wc)
        zs = []
        for kf in list(self.keyframes.values())[-newest:]:
            pts = kf.pose.apply(kf.points) @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
            z = pts[:, 2]
            front = z > 1e-3
            pts, z = pts[front], z[front]
            u = np.rint(camera.fx * pts[:, 0] / z + camera.cx).astype(int)
            v = np.rint(camera.fy * pts[:, 1] / z + camera.cy).astype(int)
            inside = (u >= 0) & (v >= 0) & (u < camera.width) & (v < camera.height)
            hit = np.zeros(len(z), bool)
            hit[inside] = mask[v[inside], u[inside]]
            zs.append(z[hit])
        z = np.concatenate(zs) if zs else np.zeros(0)
        z = z[np.isfinite(z)]
        if len(z) < min_points:
            return None
        z10 = np.percentile(z, 10)
        front = z[z <= 1.15 * z10]
        if len(front) < min_points:
            front = np.sort(z)[:min_points]
        depth = float(np.median(front))
        ys, xs = np.nonzero(mask)
        u_c, v_c = float(xs.mean()), float(ys.mean())
        point = np.array([(u_c - camera.cx) / camera.fx * depth, (v_c - camera.cy) / camera.fy * depth, depth])
        q75, q25 = np.percentile(front, [75, 25])
        return FruitDepth(point, int(len(front)), float(q75 - q25))
