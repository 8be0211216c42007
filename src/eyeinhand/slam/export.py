"""``eyeinhand export-sequence``: render a simulated scan of the plant into a TUM-style folder.

The hand camera starts at the arm's home pose (the scene's ``robot_home`` through IK, else the initial
joint angles) and sweeps a smooth figure
(a horizontal sine sweep with a slower vertical drift and a small yaw), as when the arm scans the
plant before servoing; ``back_m`` moves the whole scan back along the camera's optical axis (negative:
nearer the plant). Each frame is rendered by the simulator from its pose (``render_from``,
with the live camera's exposure and noise). Written: rgb/*.png, depth/*.png (16-bit mm), rgb.txt,
depth.txt, groundtruth.txt (base -> eih_camera_optical, TUM order) and camera.yaml.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from eyeinhand.errors import InputError
from eyeinhand.geometry import so3_exp
from eyeinhand.slam.sequence import SequenceWriter


def scan_poses(start_wc: np.ndarray, frames: int, sweep_m: float, rise_m: float, yaw_rad: float) -> list[np.ndarray]:
    """Camera-to-base poses of the scan, in the camera's own axes (x right, y down, z forward)."""
    poses = []
    for i in range(frames):
        s = i / max(frames - 1, 1)
        offset = np.array([0.5 * sweep_m * math.sin(2 * math.pi * s), -rise_m * s, 0.01 * math.sin(math.pi * s)])
        rot = so3_exp(np.array([0.0, yaw_rad * math.sin(2 * math.pi * s), 0.0]))
        pose = start_wc.copy()
        pose[:3, :3] = start_wc[:3, :3] @ rot
        pose[:3, 3] = start_wc[:3, 3] + start_wc[:3, :3] @ offset
        poses.append(pose)
    return poses


def export(scene_path: str, out_dir: str, frames: int, rate_hz: float, sweep_m: float, rise_m: float,
           yaw_rad: float, noise: bool = True, back_m: float = 0.0) -> dict:
    from eyeinhand.sim import Scene, Simulator  # pybullet is imported only for this job

    scene = Scene.load(scene_path)
    sim = Simulator(scene)
    try:
        start = sim.camera_pose()
        if scene.robot_home is not None:  # the scan starts where the harvest cycle starts
            home = np.asarray(scene.robot_home, float)
            ik = sim.ik(home[:3], home[3:])
            if ik.valid:
                start = sim.camera_pose(ik.q)
        start[:3, 3] -= back_m * start[:3, 2]
        writer = SequenceWriter(out_dir, sim.camera)
        for i, pose in enumerate(scan_poses(start, frames, sweep_m, rise_m, yaw_rad)):
            rgb, depth = sim.render_from(pose, effects=noise)
            writer.add(i / rate_hz, rgb, pose, np.where(np.isfinite(depth), depth, 0.0))
        writer.close()
        finite = np.isfinite(depth)
        return {"frames": frames, "median_depth_m": float(np.median(depth[finite])) if finite.any() else 0.0}
    finally:
        sim.close()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", required=True, metavar="FILE", help="scene YAML (e.g. config/scenes/default.yaml)")
    parser.add_argument("dir", metavar="DIR", help="output folder (created)")
    parser.add_argument("--frames", type=int, default=120, help="number of frames (default 120)")
    parser.add_argument("--rate-hz", type=float, default=20.0, help="frame rate, Hz (default 20, the camera's)")
    parser.add_argument("--sweep-m", type=float, default=0.12, help="horizontal sweep, m peak to peak (default 0.12)")
    parser.add_argument("--rise-m", type=float, default=0.03, help="vertical drift over the scan, m (default 0.03)")
    parser.add_argument("--yaw-deg", type=float, default=3.0, help="yaw amplitude, degrees (default 3)")
    parser.add_argument("--back-m", type=float, default=0.0,
                        help="move the scan back along the optical axis, m (negative: nearer; default 0)")
    parser.add_argument("--no-noise", action="store_true", help="render without sensor noise and exposure")


def run(args: argparse.Namespace) -> int:
    if args.frames < 2 or args.rate_hz <= 0:
        raise InputError("--frames must be >= 2 and --rate-hz > 0")
    if not Path(args.scene).is_file():
        raise InputError(f"scene file {args.scene} does not exist")
    info = export(args.scene, args.dir, args.frames, args.rate_hz, args.sweep_m, args.rise_m,
                  math.radians(args.yaw_deg), noise=not args.no_noise, back_m=args.back_m)
    print(f"wrote {info['frames']} frames to {args.dir} (median depth {info['median_depth_m']:.3f} m)")
    return 0
