"""LSD-SLAM's keyframe and graph message layouts, packed and decoded without ROS, and the viewer filter.

``pointcloud`` of a keyframe message is width x height little-endian records of 12 bytes (float32
idepth, float32 idepth_var, uint8 colour[4]), row-major, invalid idepth = -1. colour[3] is 255 (LSD-SLAM),
or PREFILTERED_ALPHA for a pixel the SLAM node already kept by its own publish filter (the node left out
its unconfirmed neighbours, so the viewer's near-support test does not apply to it). ``camToWorld`` is
(qx, qy, qz, qw, tx, ty, tz) with the quaternion's norm equal to the Sim(3) scale. The graph's
frameData holds (int32 id, float32[7] camToWorld) records, constraintsData (int32 from, int32 to,
float32 err) records. The same dataclasses fill eyeinhand/Keyframe and eyeinhand/KeyframeGraph.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eyeinhand.errors import InputError
from eyeinhand.slam.geometry import Sim3

POINT_DTYPE = np.dtype([("idepth", "<f4"), ("idepth_var", "<f4"), ("color", "u1", (4,))])
FRAME_DTYPE = np.dtype([("id", "<i4"), ("camToWorld", "<f4", (7,))])
CONSTRAINT_DTYPE = np.dtype([("from", "<i4"), ("to", "<i4"), ("err", "<f4")])
PREFILTERED_ALPHA = 254  # colour[3] of a pixel the node's publishFilter kept (see keyframe_mask)
assert POINT_DTYPE.itemsize == 12 and FRAME_DTYPE.itemsize == 32 and CONSTRAINT_DTYPE.itemsize == 12


@dataclass
class KeyframeData:
    """The fields of a keyframe message (LSD-SLAM keyframeMsg)."""

    id: int
    time: float
    is_keyframe: bool
    cam_to_world: np.ndarray  # (7,) float32
    fx: float
    fy: float
    cx: float
    cy: float
    height: int
    width: int
    pointcloud: bytes


def pack_points(idepth: np.ndarray, var: np.ndarray, grey: np.ndarray, prefiltered: bool = False) -> bytes:
    """(H, W) inverse depth (invalid < 0 or non-finite), variance and grey -> LSD point records.

    ``prefiltered``: the map was already thinned by the node's publish filter; its pixels get colour[3] =
    PREFILTERED_ALPHA (else 255, as LSD-SLAM).
    """
    h, w = idepth.shape
    rec = np.zeros(h * w, POINT_DTYPE)
    d = np.asarray(idepth, np.float32).ravel()
    v = np.asarray(var, np.float32).ravel()
    bad = ~np.isfinite(d) | ~np.isfinite(v) | (d <= 0) | (v <= 0)
    rec["idepth"] = np.where(bad, -1.0, d)
    rec["idepth_var"] = np.where(bad, -1.0, v)
    g = np.asarray(grey, np.uint8).ravel()
    rec["color"][:, 0] = g
    rec["color"][:, 1] = g
    rec["color"][:, 2] = g
    rec["color"][:, 3] = PREFILTERED_ALPHA if prefiltered else 255
    return rec.tobytes()


def make_keyframe(kf_id: int, stamp: float, cam_to_world: Sim3, intrinsics, idepth, var, grey,
                  is_keyframe: bool = True, prefiltered: bool = False) -> KeyframeData:
    """Build the message fields from a depth map; ``intrinsics`` = (fx, fy, cx, cy) of its resolution.

    ``prefiltered``: the depth map holds only the pixels the node's publish filter kept (pack_points).
    """
    h, w = idepth.shape
    fx, fy, cx, cy = (float(v) for v in intrinsics)
    return KeyframeData(int(kf_id), float(stamp), bool(is_keyframe), cam_to_world.to_lsd(), fx, fy, cx, cy,
                        int(h), int(w), pack_points(idepth, var, grey, prefiltered))


def decode_points(data: KeyframeData) -> np.ndarray:
    """Point records (H*W,) of a keyframe message; InputError if the byte count does not fit."""
    n = int(data.width) * int(data.height)
    raw = bytes(data.pointcloud)
    if n == 0 or len(raw) != n * POINT_DTYPE.itemsize:
        raise InputError(f"keyframe {data.id}: pointcloud has {len(raw)} bytes, expected "
                         f"{n * POINT_DTYPE.itemsize} for {data.width}x{data.height}")
    return np.frombuffer(raw, POINT_DTYPE)


@dataclass
class ViewerFilter:
    """LSD-SLAM viewer's point filter (KeyFrameDisplay::refreshPC); values from config/slam_bridge.yaml."""

    scaled_depth_var_th: float
    abs_depth_var_th: float
    min_near_support: int
    sparsify_factor: int

    @classmethod
    def from_config(cls, values: dict) -> ViewerFilter:
        return cls(float(values["scaledDepthVarTH"]), float(values["absDepthVarTH"]), int(values["minNearSupport"]),
                   int(values["sparsifyFactor"]))


def keyframe_mask(idepth: np.ndarray, var: np.ndarray, scale: float, flt: ViewerFilter,
                  prefiltered=False) -> np.ndarray:
    """(H, W) bool: the pixels LSD-SLAM's viewer would draw (see :func:`keyframe_points`).

    ``prefiltered`` ((H, W) bool, or a bool for all pixels): pixels the node's publish filter already kept.
    The near-support test is not applied to them: it counts the message's consistent neighbours, and the
    node left out the unconfirmed ones, so a kept pixel would lose support for neighbours the map has
    (offline replay of a live kinematic harvest cycle, 513 frames: of 40,644 published pixels 5,260 pass the
    variance tests and 112 also the near-support test on the thinned message).
    The variance tests apply as in LSD-SLAM.
    """
    d = np.asarray(idepth, np.float64)
    v = np.asarray(var, np.float64)
    h, w = d.shape
    finite = np.isfinite(d) & np.isfinite(v)
    d = np.where(finite, d, -1.0)
    v = np.where(finite, v, -1.0)
    ok = (d > 0) & (v > 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        depth4 = np.where(ok, (1.0 / np.where(ok, d, 1.0)) ** 4, np.inf)
        ok &= v * depth4 <= flt.scaled_depth_var_th
        ok &= v * depth4 * scale * scale <= flt.abs_depth_var_th
    if flt.min_near_support > 0:
        pad_d = np.pad(d, 1, constant_values=-1.0)
        support = np.zeros((h, w), np.int32)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == 0 and dx == 0:
                    continue
                nd = pad_d[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
                support += ((nd > 0) & ((nd - d) ** 2 < 2.0 * v)).astype(np.int32)
        exempt = np.broadcast_to(np.asarray(prefiltered, bool), (h, w))
        ok &= (support >= flt.min_near_support) | exempt
    if flt.sparsify_factor > 1:
        keep = np.zeros(h * w, bool)
        keep[::flt.sparsify_factor] = True
        ok &= keep.reshape(h, w)
    return ok


def keyframe_points(data: KeyframeData, flt: ViewerFilter) -> tuple[np.ndarray, np.ndarray]:
    """Filtered points of a keyframe in its camera frame (N, 3) (keyframe units) and grey (N,) uint8.

    Applies idepth > 0, the relative and absolute variance thresholds, the 3x3 near-support test (not to
    pixels marked PREFILTERED_ALPHA, see :func:`keyframe_mask`) and the sparsify factor. Multiply by the
    Sim(3) of ``cam_to_world`` to get world coordinates.
    """
    if data.fx <= 0 or data.fy <= 0 or not np.isfinite([data.fx, data.fy, data.cx, data.cy]).all():
        raise InputError(f"keyframe {data.id}: invalid intrinsics")
    rec = decode_points(data)
    h, w = int(data.height), int(data.width)
    d = rec["idepth"].reshape(h, w).astype(np.float64)
    v = rec["idepth_var"].reshape(h, w).astype(np.float64)
    grey = rec["color"][:, 0].reshape(h, w)
    scale = float(np.linalg.norm(np.asarray(data.cam_to_world, float)[:4]))
    ok = keyframe_mask(d, v, scale, flt, prefiltered=rec["color"][:, 3].reshape(h, w) == PREFILTERED_ALPHA)
    d = np.where(ok, d, 1.0)
    ys, xs = np.nonzero(ok)
    z = 1.0 / d[ys, xs]
    pts = np.stack([(xs - data.cx) / data.fx * z, (ys - data.cy) / data.fy * z, z], axis=1)
    return pts, grey[ys, xs]


# --- graph ---------------------------------------------------------------------------------------------
@dataclass
class GraphData:
    """The fields of a keyframe graph message (LSD-SLAM keyframeGraphMsg)."""

    num_frames: int
    frame_data: bytes
    num_constraints: int
    constraints_data: bytes


def make_graph(frames: list[tuple[int, Sim3]], constraints: list[tuple[int, int, float]]) -> GraphData:
    f = np.zeros(len(frames), FRAME_DTYPE)
    for i, (kf_id, sim) in enumerate(frames):
        f[i]["id"] = kf_id
        f[i]["camToWorld"] = sim.to_lsd()
    c = np.zeros(len(constraints), CONSTRAINT_DTYPE)
    for i, (a, b, err) in enumerate(constraints):
        c[i] = (a, b, err)
    return GraphData(len(frames), f.tobytes(), len(constraints), c.tobytes())


def decode_graph(data: GraphData) -> tuple[dict[int, np.ndarray], np.ndarray]:
    """{keyframe id: camToWorld (7,)} and the constraint records; InputError on inconsistent sizes."""
    fraw, craw = bytes(data.frame_data), bytes(data.constraints_data)
    if len(fraw) != int(data.num_frames) * FRAME_DTYPE.itemsize:
        raise InputError(f"graph: frameData has {len(fraw)} bytes for {data.num_frames} frames")
    if len(craw) != int(data.num_constraints) * CONSTRAINT_DTYPE.itemsize:
        raise InputError(f"graph: constraintsData has {len(craw)} bytes for {data.num_constraints} constraints")
    frames = np.frombuffer(fraw, FRAME_DTYPE)
    poses = {int(r["id"]): np.array(r["camToWorld"], np.float64) for r in frames}
    return poses, np.frombuffer(craw, CONSTRAINT_DTYPE)
