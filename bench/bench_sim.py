#!/usr/bin/env python3
"""Benchmark of the simulator: real-time factor with the hand camera at 20 Hz (640x480), render time.

Runs the ROS-free core exactly as the baxter_sim node's loop does (step every ``step_s``, joint
commands streamed at 20 Hz, a camera frame with noise every 1/20 s of sim time, and by default the
rgb8 Image message the node would publish), as fast as possible (real_time_factor 0), on the default
scene with the arm sweeping. Prints, for the renderer the config picks (EGL if it loads) and, as the
baseline in the same run, for ER_TINY_RENDERER:
  sim_rtf     sim seconds per wall second (>= 1.0 means the node can run in real time)
  render_ms   median wall time of one 640x480 RGB + depth + segmentation render
and a final JSON line with sim_rtf, render_ms (configured renderer), renderer, cpu_s_per_sim_s (CPU
time of all the process's threads per sim second: what the sim needs whatever else runs),
load_average, tiny_sim_rtf, tiny_render_ms, egl_speedup_vs_tiny.

Run: scripts/eyeinhand exec python bench/bench_sim.py [--seconds S] [--scene FILE] [--no-tiny] [--no-message]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from eyeinhand.sim import Scene, Simulator


def run(renderer: str, seconds: float, scene_path, with_message: bool) -> dict:
    sim = Simulator(Scene.load(scene_path), {"renderer": renderer, "real_time_factor": 0.0})
    try:
        p = sim.params
        dt, frame = p["step_s"], 1.0 / p["camera_rate_hz"]
        to_message = None
        if with_message:
            try:
                from eyeinhand.ros.conversions import array_to_image

                to_message = array_to_image
            except ImportError:  # outside the ROS environment: time the core only
                to_message = None
        start_q = sim.joint_positions()
        sim.render()  # warm-up (first EGL frame builds the GL objects)
        next_frame = next_cmd = 0.0
        render_ms, frames = [], 0
        wall0, cpu0 = time.perf_counter(), time.process_time()
        while sim.time_s < seconds:
            t = sim.time_s
            if t >= next_cmd:
                q = start_q + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.8]) * np.sin(0.5 * t)
                sim.set_joint_targets(q)
                next_cmd += 0.05
            sim.step(dt)
            if sim.time_s >= next_frame:
                next_frame += frame
                r0 = time.perf_counter()
                rgb, _ = sim.render(segmentation=False)
                render_ms.append((time.perf_counter() - r0) * 1000.0)
                if to_message is not None:
                    to_message(rgb, "rgb8")
                frames += 1
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        return {"renderer": sim.renderer_name, "sim_rtf": sim.time_s / wall, "render_ms": statistics.median(render_ms),
                "frames": frames, "sim_s": sim.time_s, "wall_s": wall, "cpu_per_sim_s": cpu / sim.time_s}
    finally:
        sim.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="sim seconds per renderer (default 10)")
    parser.add_argument("--scene", default=None, help="scene YAML (default config/scenes/default.yaml)")
    parser.add_argument("--no-tiny", action="store_true", help="skip the ER_TINY_RENDERER baseline")
    parser.add_argument("--no-message", action="store_true", help="do not build the rgb8 Image message per frame")
    args = parser.parse_args()
    main_run = run("auto", args.seconds, args.scene, not args.no_message)
    print(f"{main_run['renderer']}: sim_rtf {main_run['sim_rtf']:.2f} ({main_run['frames']} frames, "
          f"{main_run['sim_s']:.1f} s sim in {main_run['wall_s']:.1f} s wall), "
          f"render {main_run['render_ms']:.1f} ms/frame")
    print(f"{main_run['renderer']}: {main_run['cpu_per_sim_s']:.2f} CPU s (all threads) per sim s; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (other processes slow the wall-clock figures)")
    result = {"sim_rtf": round(main_run["sim_rtf"], 3), "render_ms": round(main_run["render_ms"], 2),
              "renderer": main_run["renderer"], "cpu_s_per_sim_s": round(main_run["cpu_per_sim_s"], 3),
              "load_average": round(os.getloadavg()[0], 2)}
    if not args.no_tiny and main_run["renderer"] != "tiny":
        tiny = run("tiny", min(args.seconds, 5.0), args.scene, not args.no_message)
        print(f"tiny: sim_rtf {tiny['sim_rtf']:.2f} ({tiny['frames']} frames), render {tiny['render_ms']:.1f} ms/frame")
        print(f"EGL vs tiny: render {tiny['render_ms'] / main_run['render_ms']:.1f}x faster")
        result.update(tiny_sim_rtf=round(tiny["sim_rtf"], 3), tiny_render_ms=round(tiny["render_ms"], 2),
                      egl_speedup_vs_tiny=round(tiny["render_ms"] / main_run["render_ms"], 2))
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
