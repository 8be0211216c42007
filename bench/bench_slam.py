#!/usr/bin/env python3
"""Benchmark of the semi-dense SLAM on a simulated plant scan: rates, ATE and depth errors, both modes.

In one run, on the same frames (a scan exported from the simulator unless --sequence is given):
  monocular  LSD-SLAM mode at the configured working resolution (config/lsd_slam.yaml, 160x120), with
             the configured start (monocularInit, two_view by default);
  random     the same with LSD-SLAM's own start from random inverse depth, the monocular baseline;
  kinematic  poses from the ground truth ("the arm's kinematics"), metric depth, same resolution;
  baseline   kinematic mode at 320x240 (LSD-SLAM tracks its 640x480 input down to 320x240), to show
             what the reduced resolution costs and buys.
Rates are single-process capacities: pose_hz = processed frames per second of SLAM compute (the node
publishes one pose per processed frame, at most the camera's 20 Hz); keyframe_hz = keyframe messages
per second the node would publish (one per processed frame, capped by keyframe_rate_hz);
new_keyframe_hz = keyframes created per second of scan time.

The last line is one JSON object with flat keys: slam_pose_hz, slam_keyframe_hz, slam_ate_pct_path,
slam_ate_rmse_m, slam_depth_abs_rel_mono, slam_depth_abs_rel_kinematic (every valid pixel), the
*_off_edges and *_viewer variants (see eyeinhand.slam.evaluate), densities, the random start's ATE and
depth (slam_*_random), and the 320x240 baseline's numbers with the ratio slam_speedup_vs_320x240.

Run: scripts/eyeinhand exec python bench/bench_slam.py [--sequence DIR] [--frames N]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import cv2  # noqa: E402

from eyeinhand import config  # noqa: E402
from eyeinhand.slam.evaluate import run_sequence, slam_defaults  # noqa: E402
from eyeinhand.slam.sequence import Sequence  # noqa: E402

cv2.setNumThreads(1)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequence", help="TUM-style folder (default: export a scan of config/scenes/default.yaml)")
    parser.add_argument("--frames", type=int, default=120, help="frames of the exported scan (default 120)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.sequence
        if root is None:
            from eyeinhand.slam.export import export
            root = os.path.join(tmp, "scan")
            export(str(config.CONFIG_DIR / "scenes" / "default.yaml"), root, args.frames, 20.0, 0.12, 0.03,
                   0.0524, noise=True)
        seq = Sequence.load(root)
        duration_s = float(seq.stamps[-1] - seq.stamps[0]) or 1.0
        kf_cap = float(config.defaults("lsd_slam")["keyframe_rate_hz"])
        runs = {
            "mono": slam_defaults("monocular"),
            "random": slam_defaults("monocular", {"monocularInit": "random"}),
            "kinematic": slam_defaults("kinematic"),
            "baseline": slam_defaults("kinematic", {"width": 320, "height": 240, "trackingMinLevel": 1}),
        }
        results = {}
        for name, params in runs.items():
            m = run_sequence(seq, params)
            results[name] = m
            print(f"{name:10s} {m['working_resolution']:>8s}  fps {m['fps']:6.1f}  keyframes {m['keyframes']:3d}  "
                  f"ATE {m['ate_rmse_m'] * 1000:7.2f} mm ({m['ate_pct_path']:.2f} % of {m['path_length_m']:.3f} m)  "
                  f"depth abs-rel {m['depth_abs_rel']:.3f} (off edges {m['depth_abs_rel_off_edges']:.3f}, "
                  f"viewer-filtered {m['depth_abs_rel_viewer']:.3f} at {100 * m['density_viewer']:.1f} %)  "
                  f"delta<1.25 {m['depth_delta_1_25']:.3f}  density {100 * m['density']:.1f} %  "
                  f"lost {m['lost_frames']}  initialising {m['init_frames']}")
    mono, rand, kin, base = results["mono"], results["random"], results["kinematic"], results["baseline"]
    pose_hz = min(mono["fps"], kin["fps"])
    out = {
        "slam_working_resolution": mono["working_resolution"],
        "slam_frames": mono["frames"],
        "slam_pose_hz": pose_hz,
        "slam_pose_hz_mono": mono["fps"],
        "slam_pose_hz_kinematic": kin["fps"],
        "slam_keyframe_hz": min(pose_hz, kf_cap),
        "slam_new_keyframe_hz_mono": mono["keyframes"] / duration_s,
        "slam_ate_rmse_m": mono["ate_rmse_m"],
        "slam_ate_pct_path": mono["ate_pct_path"],
        "slam_depth_abs_rel_mono": mono["depth_abs_rel"],
        "slam_depth_abs_rel_mono_off_edges": mono["depth_abs_rel_off_edges"],
        "slam_depth_abs_rel_mono_viewer": mono["depth_abs_rel_viewer"],
        "slam_density_mono_viewer": mono["density_viewer"],
        "slam_density_mono": mono["density"],
        "slam_init_frames_mono": mono["init_frames"],
        "slam_ate_pct_path_random": rand["ate_pct_path"],
        "slam_depth_abs_rel_mono_random": rand["depth_abs_rel"],
        "slam_depth_abs_rel_kinematic": kin["depth_abs_rel"],
        "slam_depth_abs_rel_kinematic_off_edges": kin["depth_abs_rel_off_edges"],
        "slam_depth_abs_rel_kinematic_viewer": kin["depth_abs_rel_viewer"],
        "slam_density_kinematic_viewer": kin["density_viewer"],
        "slam_density_kinematic": kin["density"],
        "slam_baseline_resolution": base["working_resolution"],
        "slam_baseline_pose_hz": base["fps"],
        "slam_baseline_depth_abs_rel_kinematic": base["depth_abs_rel"],
        "slam_speedup_vs_320x240": kin["fps"] / base["fps"] if base["fps"] else float("nan"),
    }
    print(f"kinematic {kin['working_resolution']} runs {out['slam_speedup_vs_320x240']:.1f}x faster than "
          f"{base['working_resolution']}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
