"""Depth frames for the occupancy grid from kinematic SLAM keyframes (metric, in ``base``) and the detector's
fruit region."""
from __future__ import annotations

import numpy as np

from eyeinhand.slam.geometry import Sim3
from eyeinhand.slam.messages import KeyframeData, decode_points
from eyeinhand.viewplan.grid import DepthFrame


def keyframe_depth_frame(data: KeyframeData, fruit_bbox=None, image_size=(640, 480),
                         fruit_band_m: float = 0.06) -> DepthFrame:
    """The keyframe's semi-dense depth as a :class:`DepthFrame` (pixels without depth: nan).

    ``fruit_bbox`` (x, y, w, h in the detector's image of ``image_size`` px) marks the fruit: the pixels
    inside it, scaled to the keyframe's resolution, whose depth lies within ``fruit_band_m`` of the median
    depth inside it (the leaf edges a partly hidden fruit's box takes in stay obstacles). InputError when
    the message's byte count does not fit its size.
    """
    rec = decode_points(data)
    h, w = int(data.height), int(data.width)
    idepth = rec["idepth"].reshape(h, w).astype(np.float64)
    sim3 = Sim3.from_lsd(data.cam_to_world)
    with np.errstate(divide="ignore"):
        depth = np.where(idepth > 0, sim3.scale / np.where(idepth > 0, idepth, 1.0), np.nan)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = sim3.rotation, sim3.translation
    fruit = None
    if fruit_bbox is not None and fruit_bbox[2] > 0 and fruit_bbox[3] > 0:
        sx, sy = w / float(image_size[0]), h / float(image_size[1])
        x0, y0 = int(np.floor(fruit_bbox[0] * sx)), int(np.floor(fruit_bbox[1] * sy))
        x1, y1 = int(np.ceil((fruit_bbox[0] + fruit_bbox[2]) * sx)), int(np.ceil((fruit_bbox[1] + fruit_bbox[3]) * sy))
        fruit = np.zeros((h, w), bool)
        box = depth[max(y0, 0):min(y1, h), max(x0, 0):min(x1, w)]
        if np.isfinite(box).any():
            median = float(np.nanmedian(box))
            fruit[max(y0, 0):min(y1, h), max(x0, 0):min(x1, w)] = np.abs(box - median) <= fruit_band_m
    return DepthFrame(float(data.time), depth, pose, float(data.fx), float(data.fy), float(data.cx), float(data.cy),
                      fruit)


def fruit_depth_m(frame: DepthFrame) -> float | None:
    """Median depth of the frame's fruit pixels (m, along the optical axis), or None without any."""
    if frame.fruit is None or not frame.fruit.any():
        return None
    values = frame.depth_m[frame.fruit]
    values = values[np.isfinite(values)]
    return float(np.median(values)) if len(values) else None
