#!/usr/bin/env python3
"""Benchmark of the hand camera's renderers: CPU time per 640x480 frame with the segmentation mask.

Two simulators of the default scene in one process, one rendering with pybullet's EGL plugin (the
baseline), one with ours (renderer: gl), take the same camera poses in turn: the arm at angles
swept around its start pose, two frames per pose: ``Simulator.render(effects=False)`` (what the
renderer costs: colour, depth and the segmentation mask) and ``Simulator.render()`` (the frame as the
node makes it, with the exposure and noise effects, which are the same code for both renderers).
CPU time is ``time.process_time`` over the frames (the whole process, every thread: llvmpipe
rasterises on its own threads), with one OpenBLAS thread as in the simulator node (eyeinhand.ros sets
it): OpenBLAS's idle workers busy-wait and would bill their spinning to whichever frame runs. Prints
per renderer ms/frame and a final JSON line with
render_cpu_ms_pybullet, render_cpu_ms_gl, render_speedup_vs_pybullet (CPU-time ratio of the renders),
frame_cpu_ms_pybullet, frame_cpu_ms_gl (with the effects), seg_agreement_min (smallest fraction of
pixels with the same label in both, over the frames), frames and load_average.

Run: scripts/eyeinhand exec python bench/bench_render.py [--frames N] [--scene FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from eyeinhand.sim import Scene, Simulator  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100, help="frames per renderer (default 100)")
    parser.add_argument("--scene", default=None, help="scene YAML (default config/scenes/default.yaml)")
    args = parser.parse_args()
    scene = Scene.load(args.scene)
    sims = {name: Simulator(scene, {"renderer": name, "real_time_factor": 0.0}) for name in ("egl", "gl")}
    try:
        if sims["egl"].renderer_name != "egl":
            raise SystemExit("bench_render: pybullet's EGL plugin did not load, so there is no baseline")
        start = sims["egl"].joint_positions()
        sweep = np.array([0.3, 0.15, 0.0, 0.2, 0.0, 0.3, 0.8])
        poses = [start + sweep * np.sin(2 * np.pi * k / args.frames) for k in range(args.frames)]
        cpu = {(name, effects): 0.0 for name in sims for effects in (False, True)}
        agreement = []
        for sim in sims.values():
            sim.render()  # warm-up: the first frame builds the GL objects
        for q in poses:
            masks = {}
            for name, sim in sims.items():  # alternate, so load from other processes hits both alike
                sim.reset_joints(q)
                for effects in (False, True):
                    t0 = time.process_time()
                    sim.render(effects=effects)
                    cpu[(name, effects)] += time.process_time() - t0
                masks[name] = sim._last_seg[1]
            agreement.append(float(np.mean(masks["egl"] == masks["gl"])))
    finally:
        for sim in sims.values():
            sim.close()
    ms = {key: 1000.0 * t / args.frames for key, t in cpu.items()}
    for name in sims:
        print(f"{name}: {ms[(name, False)]:.1f} CPU-ms per 640x480 render with the segmentation mask, "
              f"{ms[(name, True)]:.1f} with exposure and noise ({args.frames} frames)")
    speedup = ms[("egl", False)] / ms[("gl", False)]
    print(f"gl vs pybullet EGL: {speedup:.1f}x less CPU per render; labels agree on >= {min(agreement):.2%} "
          f"of pixels; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(json.dumps({"render_cpu_ms_pybullet": round(ms[("egl", False)], 2),
                      "render_cpu_ms_gl": round(ms[("gl", False)], 2), "render_speedup_vs_pybullet": round(speedup, 2),
                      "frame_cpu_ms_pybullet": round(ms[("egl", True)], 2),
                      "frame_cpu_ms_gl": round(ms[("gl", True)], 2),
                      "seg_agreement_min": round(min(agreement), 4), "frames": args.frames,
                      "load_average": round(os.getloadavg()[0], 2)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
