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

Then kinematic mode alone on the extra scans of config/bench.yaml (slam.sequences: other plants, 2-3x the
motion between frames, other distances), each rendered by the simulator (seeded by its scene):
slam_<name>_depth_abs_rel_kinematic and slam_<name>_density_kinematic (every published pixel), the same
with _viewer (the points slam_bridge puts in the cloud), and the worst of them (slam_sequences_*).
Last, with slam.compare_rev set, the kinematic frame rate of the SLAM code at that git revision against
this code on the same frames, alternating runs in subprocesses (slam_speedup_kinematic_vs_rev, frames
per CPU-second; NaN where the revision cannot be read, e.g. outside a git checkout).

The last line is one JSON object with flat keys: slam_pose_hz, slam_keyframe_hz, slam_ate_pct_path,
slam_ate_rmse_m, slam_depth_abs_rel_mono, slam_depth_abs_rel_kinematic (every valid pixel), the
*_off_edges and *_viewer variants (see eyeinhand.slam.evaluate), densities, the random start's ATE and
depth (slam_*_random), the 320x240 baseline's numbers with the ratio slam_speedup_vs_320x240, and the
extra scans' and the revision comparison's keys above.

Run: scripts/eyeinhand exec python bench/bench_slam.py [--sequence DIR] [--frames N] [--no-sequences]
[--compare-rev REV]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import cv2  # noqa: E402

from eyeinhand import config  # noqa: E402
from eyeinhand.slam.evaluate import run_sequence, slam_defaults  # noqa: E402
from eyeinhand.slam.sequence import Sequence  # noqa: E402

cv2.setNumThreads(1)
DEFAULT_SCENE = config.CONFIG_DIR / "scenes" / "default.yaml"
SCAN_FRAMES = 120  # the default scan's frames; its path is 0.12 m of sweep, 0.03 m of rise, 3 degrees of yaw


def export_scan(root: str, scene: Path, frames: int, back_m: float = 0.0) -> None:
    """Render the default scan's path (over ``frames`` frames at 20 Hz) in ``scene`` into ``root``."""
    from eyeinhand.slam.export import export
    export(str(scene), root, frames, 20.0, 0.12, 0.03, 0.0524, noise=True, back_m=back_m)


def kinematic_fps(root: str, frames: int) -> float:
    """Kinematic frames per CPU-second of ``SlamSystem.process`` on the first ``frames`` frames of ``root``."""
    from eyeinhand.slam.system import SlamSystem
    seq = Sequence.load(root)
    n = min(frames, len(seq.stamps))
    images = [seq.rgb(i) for i in range(n)]
    slam = SlamSystem(slam_defaults("kinematic"), seq.camera)
    t0 = time.process_time()
    for i in range(n):
        slam.process(images[i], float(seq.stamps[i]), seq.poses_wc[i])
    return n / (time.process_time() - t0)


def speedup_vs_rev(root: str, frames: int, rev: str, rounds: int, tmp: str) -> tuple[float, float, float]:
    """(fps here, fps at ``rev``, ratio) of kinematic mode, medians of alternating subprocess runs.

    The revision's src/eyeinhand, config and package.xml are read with ``git archive``; NaNs if that fails.
    """
    old = Path(tmp) / "rev"
    old.mkdir()
    archive = subprocess.run(["git", "-C", str(config.PACKAGE_ROOT), "archive", rev, "src/eyeinhand", "config",
                              "package.xml"], capture_output=True)
    if archive.returncode != 0 or subprocess.run(["tar", "-x", "-C", str(old)], input=archive.stdout).returncode:
        print(f"cannot read revision {rev}: {archive.stderr.decode(errors='replace').strip()}", file=sys.stderr)
        return math.nan, math.nan, math.nan
    runs: dict[str, list[float]] = {"here": [], "rev": []}
    for _ in range(rounds):
        for name in runs:
            env = dict(os.environ)
            if name == "rev":
                env["PYTHONPATH"] = os.pathsep.join([str(old / "src"), env.get("PYTHONPATH", "")])
            out = subprocess.run([sys.executable, __file__, "--kinematic-fps", root, "--frames", str(frames)],
                                 env=env, capture_output=True, text=True, check=True)
            runs[name].append(float(out.stdout.split()[-1]))
    here, then = statistics.median(runs["here"]), statistics.median(runs["rev"])
    return here, then, here / then


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequence", help="TUM-style folder (default: export a scan of config/scenes/default.yaml)")
    parser.add_argument("--frames", type=int, default=SCAN_FRAMES,
                        help=f"frames of the exported scan (default {SCAN_FRAMES})")
    parser.add_argument("--no-sequences", action="store_true", help="leave out config/bench.yaml's extra scans")
    parser.add_argument("--compare-rev", default=None,
                        help="git revision to compare the kinematic frame rate with (default: config/bench.yaml's "
                             "slam.compare_rev; '' = none)")
    parser.add_argument("--rounds", type=int, default=3, help="alternating runs per code in that comparison")
    parser.add_argument("--kinematic-fps", metavar="DIR", help=argparse.SUPPRESS)  # one timing run, for the above
    args = parser.parse_args(argv)
    if args.kinematic_fps:
        print(kinematic_fps(args.kinematic_fps, args.frames))
        return 0
    settings = config.defaults("bench")["slam"]
    rev = settings["compare_rev"] if args.compare_rev is None else args.compare_rev
    with tempfile.TemporaryDirectory() as tmp:
        root = args.sequence
        if root is None:
            root = os.path.join(tmp, "scan")
            export_scan(root, DEFAULT_SCENE, args.frames)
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
        extra = {}
        for name, spec in ({} if args.no_sequences else settings["sequences"]).items():
            path = os.path.join(tmp, name)
            export_scan(path, config.PACKAGE_ROOT / spec["scene"], int(spec["frames"]), float(spec["back_m"]))
            m = extra[name] = run_sequence(Sequence.load(path), slam_defaults("kinematic"))
            print(f"{name:14s} {spec['frames']:3d} frames, back {spec['back_m']:+.2f} m  fps {m['fps']:6.1f}  "
                  f"depth abs-rel {m['depth_abs_rel']:.3f} at {100 * m['density']:.1f} %  viewer-filtered "
                  f"{m['depth_abs_rel_viewer']:.3f} at {100 * m['density_viewer']:.1f} %  "
                  f"(off edges {m['depth_abs_rel_off_edges']:.3f})")
        here_fps = rev_fps = ratio = math.nan
        if rev:
            here_fps, rev_fps, ratio = speedup_vs_rev(root, min(args.frames, 60), rev, args.rounds, tmp)
            print(f"kinematic: {here_fps:.1f} frames per CPU-second here, {rev_fps:.1f} at {rev} ({ratio:.2f}x)")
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
        "slam_compare_rev": rev,
        "slam_pose_hz_kinematic_here": here_fps,
        "slam_pose_hz_kinematic_rev": rev_fps,
        "slam_speedup_kinematic_vs_rev": ratio,
    }
    for name, m in extra.items():
        out.update({f"slam_{name}_depth_abs_rel_kinematic": m["depth_abs_rel"],
                    f"slam_{name}_density_kinematic": m["density"],
                    f"slam_{name}_depth_abs_rel_kinematic_viewer": m["depth_abs_rel_viewer"],
                    f"slam_{name}_density_kinematic_viewer": m["density_viewer"],
                    f"slam_{name}_pose_hz_kinematic": m["fps"]})
    if extra:
        out.update({
            "slam_sequences_depth_abs_rel_kinematic_max": max(m["depth_abs_rel"] for m in extra.values()),
            "slam_sequences_density_kinematic_min": min(m["density"] for m in extra.values()),
            "slam_sequences_depth_abs_rel_kinematic_viewer_max": max(m["depth_abs_rel_viewer"] for m in extra.values()),
            "slam_sequences_density_kinematic_viewer_min": min(m["density_viewer"] for m in extra.values()),
        })
    print(f"kinematic {kin['working_resolution']} runs {out['slam_speedup_vs_320x240']:.1f}x faster than "
          f"{base['working_resolution']}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
