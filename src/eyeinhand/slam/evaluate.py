"""``eyeinhand slam-eval``: run the SLAM on a TUM-style folder and measure trajectory and depth accuracy.

Monocular: ATE after Sim(3) alignment, keyframe depth after per-keyframe median scaling.
Kinematic: ground-truth poses are the "kinematics" fed to the SLAM; depth is compared unscaled and
the ATE is that of the (optionally refined) poses after SE(3) alignment.

Depth is compared per keyframe at the working resolution, with the ground truth sampled at the pixel
centres, on pixels valid in both. ``depth_abs_rel`` pools every such pixel; ``depth_abs_rel_off_edges``
leaves out pixels within 2 px (the descriptor half-width) of a ground-truth depth discontinuity
(5x5 depth ratio > 1.25), where a window-based
line stereo gives silhouette pixels the occluder's depth (edge fattening); ``depth_abs_rel_viewer`` keeps
only the points LSD-SLAM's viewer (and slam_bridge) shows: variance and near-support filter of
config/slam_bridge.yaml's defaults. All are printed.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

from eyeinhand import config
from eyeinhand.errors import InputError
from eyeinhand.slam.messages import ViewerFilter, keyframe_mask
from eyeinhand.slam.metrics import ate, depth_errors
from eyeinhand.slam.sequence import Sequence
from eyeinhand.slam.system import SLAM_SPEC, SlamSystem


def slam_defaults(mode: str | None = None, overrides: dict | None = None) -> dict:
    """The SLAM core's parameters from config/lsd_slam.yaml, with ``mode`` and ``overrides`` applied."""
    values = config.defaults("lsd_slam")
    params = {p.name: values.get(p.name) for p in SLAM_SPEC}
    if mode is not None:
        params["mode"] = mode
    params.update(overrides or {})
    return params


def sample_depth(depth_m: np.ndarray, width: int, height: int) -> np.ndarray:
    """Ground-truth depth at the centres of the working-resolution pixels (no averaging across edges)."""
    h, w = depth_m.shape
    xs = np.clip(np.rint((np.arange(width) + 0.5) * w / width - 0.5).astype(int), 0, w - 1)
    ys = np.clip(np.rint((np.arange(height) + 0.5) * h / height - 0.5).astype(int), 0, h - 1)
    return depth_m[np.ix_(ys, xs)]


def discontinuities(depth_m: np.ndarray, ratio: float = 1.25, radius_px: int = 2) -> np.ndarray:
    """Pixels whose (2r+1)^2 ground-truth neighbourhood spans a depth ratio above ``ratio`` (or lacks depth).

    The default radius 2 is the half-width of the 5-sample stereo descriptor: pixels whose descriptor
    straddles a depth edge.
    """
    d = np.where(depth_m > 0, depth_m, np.inf).astype(np.float32)
    k = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    lo = cv2.erode(d, k)
    hi = cv2.dilate(np.where(np.isfinite(d), d, 1e6).astype(np.float32), k)
    with np.errstate(over="ignore", invalid="ignore"):
        return ~np.isfinite(lo) | (hi > ratio * lo)


def run_sequence(seq: Sequence, params: dict, max_frames: int | None = None, on_frame=None,
                 viewer_filter: dict | None = None) -> dict:
    """Process every frame of ``seq``; returns the metrics (see the module docstring).

    ``viewer_filter``: slam_bridge-style filter parameters (default: config/slam_bridge.yaml).
    """
    slam = SlamSystem(params, seq.camera)
    kinematic = slam.kinematic
    n = len(seq.stamps) if max_frames is None else min(max_frames, len(seq.stamps))
    est, truth, lost, initialising, warnings = [], [], 0, 0, []
    busy_s = 0.0
    for i in range(n):
        gt = seq.poses_wc[i]
        if kinematic and gt is None:
            continue
        image = seq.rgb(i)
        t0 = time.process_time()
        result = slam.process(image, float(seq.stamps[i]), gt if kinematic else None)
        busy_s += time.process_time() - t0
        if on_frame is not None:
            on_frame(result)
        if result.message:
            warnings.append(result.message)
        if result.stats.get("initialising"):
            initialising += 1  # the two-view start is collecting frames: no pose yet, not a tracking loss
        elif result.pose_wc is None:
            lost += 1
        elif gt is not None:
            est.append(result.pose_wc[:3, 3])
            truth.append(gt[:3, 3])
    traj = ate(np.array(est), np.array(truth), with_scale=not kinematic)
    # keyframe depth against ground truth at the keyframe's time
    stamp_index = {round(float(s), 6): i for i, s in enumerate(seq.stamps)}
    cam = slam.camera
    # each subset of pixels gets its own per-keyframe median scale (monocular), then is pooled
    subsets = ("all", "off_edges", "viewer")
    pooled_e = {k: [] for k in subsets}
    pooled_g = {k: [] for k in subsets}
    densities, viewer_densities, evaluated = [], [], 0
    viewer = ViewerFilter.from_config(viewer_filter or config.defaults("slam_bridge"))
    for kf in slam.keyframes:
        idepth, var, _ = kf.arrays()
        densities.append(float(np.mean(idepth > 0)))
        shown = keyframe_mask(idepth, var, kf.cam_to_world.scale, viewer, prefiltered=kf.prefiltered)  # as the bridge
        viewer_densities.append(float(np.mean(shown)))
        i = stamp_index.get(round(float(kf.stamp), 6))
        gt_depth = seq.depth_m(i) if i is not None else None
        if gt_depth is None:
            continue
        gt_small = sample_depth(gt_depth, cam.width, cam.height)
        with np.errstate(divide="ignore"):
            depth = np.where(idepth > 0, kf.cam_to_world.scale / np.where(idepth > 0, idepth, 1.0), 0.0)
        ok = (depth > 0) & (gt_small > 0)
        masks = {"all": ok, "off_edges": ok & ~discontinuities(gt_small), "viewer": ok & shown}
        evaluated += int(ok.sum() >= 20)
        for key, m in masks.items():
            if m.sum() < 20:
                continue
            scale = float(np.median(gt_small[m] / depth[m])) if not kinematic else 1.0
            pooled_e[key].append(depth[m] * scale)
            pooled_g[key].append(gt_small[m])
    res = {k: depth_errors(np.concatenate(pooled_e[k]), np.concatenate(pooled_g[k]), median_scaling=False)
           if pooled_e[k] else None for k in subsets}
    pooled, smooth, view = res["all"], res["off_edges"], res["viewer"]
    edge_fraction = (1.0 - smooth["n"] / pooled["n"]) if pooled and smooth else float("nan")
    processed = n - (0 if not kinematic else sum(p is None for p in seq.poses_wc[:n]))
    out = {
        "mode": params["mode"],
        "frames": processed,
        "working_resolution": f"{cam.width}x{cam.height}",
        "ate_rmse_m": traj["ate_rmse_m"],
        "ate_pct_path": traj["ate_pct_path"],
        "path_length_m": traj.get("path_length_m", float("nan")),
        "sim3_scale": traj["alignment"].scale if traj["alignment"] is not None else float("nan"),
        "depth_abs_rel": pooled["abs_rel"] if pooled else float("nan"),
        "depth_rmse_m": pooled["rmse_m"] if pooled else float("nan"),
        "depth_delta_1_25": pooled["delta_1_25"] if pooled else float("nan"),
        "depth_abs_rel_off_edges": smooth["abs_rel"] if smooth else float("nan"),
        "depth_abs_rel_viewer": view["abs_rel"] if view else float("nan"),
        "depth_delta_1_25_viewer": view["delta_1_25"] if view else float("nan"),
        "density_viewer": float(np.mean(viewer_densities)) if viewer_densities else 0.0,
        "depth_edge_fraction": edge_fraction,
        "depth_within_10pct": pooled["within_10pct"] if pooled else float("nan"),
        "depth_keyframes_evaluated": evaluated,
        "density": float(np.mean(densities)) if densities else 0.0,
        "fps": processed / busy_s if busy_s > 0 else float("nan"),
        "keyframes": len(slam.keyframes),
        "lost_frames": lost,
        "init_frames": initialising,
        "warnings": len(warnings),
    }
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sequence", required=True, metavar="DIR",
                        help="TUM-style folder: rgb.txt, groundtruth.txt, camera.yaml, optional depth.txt")
    parser.add_argument("--mode", choices=("monocular", "kinematic"), default=None,
                        help="SLAM mode (default: config/lsd_slam.yaml)")
    parser.add_argument("--params", metavar="FILE.yaml", help="YAML overriding config/lsd_slam.yaml keys")
    parser.add_argument("--max-frames", type=int, default=None, help="process at most N frames")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    overrides = {}
    if args.params:
        overrides = {k: v for k, v in config.load_yaml(args.params).items() if k in {p.name for p in SLAM_SPEC}}
    if args.max_frames is not None and args.max_frames < 1:
        raise InputError("--max-frames must be >= 1")
    seq = Sequence.load(Path(args.sequence))
    metrics = run_sequence(seq, slam_defaults(args.mode, overrides), args.max_frames)
    if args.json:
        print(json.dumps(metrics))
    else:
        for key, value in metrics.items():
            print(f"{key:28s} {value:.4f}" if isinstance(value, float) else f"{key:28s} {value}")
    return 0
