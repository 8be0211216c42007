#!/usr/bin/env python3
"""Benchmark of the fruit detection pipeline per 640x480 frame (paper 3.3.3; target: median <= 3 ms).

Times, in one run on the same frames:
  detection  the default pipeline of config/fruit_detection.yaml (colour table, OpenCV opening,
             connectedComponentsWithStats, features) -- what fruit_detection_node runs;
  reference  the literal pipeline: numpy eq. (2)-(6), threshold, scipy.ndimage opening and labelling;
  skimage    the straightforward scikit-image pipeline: rgb2lab + binary_opening + label + regionprops
             (textbook L*a*b* with sRGB gamma, so its mask differs; it is timed as the usual baseline).
and prints the medians, the ratios, and a final JSON line with detection_ms, reference_ms, skimage_ms,
detection_speedup_vs_reference, detection_speedup_vs_skimage (wall-clock medians) and detection_cpu_ms
(the median CPU time of the same calls, every thread: on a loaded machine the wall clock counts the
time other processes hold the cores).

Run: scripts/eyeinhand exec python bench/bench_detection.py [--frames N] [--repeats N] [--images FILE...]
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np

from eyeinhand.camera.sources import read_image_file
from eyeinhand.detection import default_detector
from eyeinhand.detection.blob import disc


def synthetic_frames(count: int, seed: int = 0) -> list[np.ndarray]:
    """Leafy green frames with sensor noise, a partly occluded red pepper and red specks, 640x480 RGB."""
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:480, 0:640]
    frames = []
    for _ in range(count):
        image = np.empty((480, 640, 3), np.float32)
        shade = 0.6 + 0.4 * np.sin(cols / rng.uniform(20, 60) + rng.uniform(0, 6)) * np.cos(rows / rng.uniform(20, 60))
        image[:] = np.array([40, 120, 30], np.float32)
        image *= shade[..., None]
        cx, cy, r = rng.uniform(100, 540), rng.uniform(100, 380), rng.uniform(30, 90)
        fruit = (cols - cx) ** 2 + ((rows - cy) / 1.3) ** 2 <= r ** 2
        image[fruit] = np.array([180, 20, 20], np.float32) * (0.7 + 0.3 * shade[fruit, None])
        leaf = np.abs((cols - cx) * 0.6 + (rows - cy) - rng.uniform(-40, 40)) < rng.uniform(5, 25)
        image[leaf] = (50, 140, 35)
        specks = rng.integers(0, 480 * 640, 400)
        image.reshape(-1, 3)[specks] = (170, 25, 20)
        image += rng.normal(0, 6, image.shape).astype(np.float32)
        frames.append(np.clip(image, 0, 255).astype(np.uint8))
    return frames


def skimage_pipeline(rgb: np.ndarray, a_min: float = 25.0, a_max: float = 70.0, diameter_px: int = 5):
    from skimage import color, measure, morphology

    a = color.rgb2lab(rgb)[..., 1]
    mask = morphology.binary_opening((a >= a_min) & (a <= a_max), disc(diameter_px).astype(bool))
    regions = measure.regionprops(measure.label(mask, connectivity=2))
    if not regions:
        return None
    largest = max(regions, key=lambda region: region.area)
    return largest.centroid, largest.area, largest.bbox


def median_ms(function, frames, repeats: int) -> tuple[float, float]:
    """(median wall-clock ms, median CPU ms) per call."""
    wall, cpu = [], []
    for _ in range(repeats):
        for frame in frames:
            start, start_cpu = time.perf_counter(), time.process_time()
            function(frame)
            wall.append((time.perf_counter() - start) * 1e3)
            cpu.append((time.process_time() - start_cpu) * 1e3)
    return statistics.median(wall), statistics.median(cpu)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10, help="distinct synthetic frames (default 10)")
    parser.add_argument("--repeats", type=int, default=30, help="passes over the frames for the fast pipeline")
    parser.add_argument("--slow-repeats", type=int, default=2, help="passes for the reference and skimage")
    parser.add_argument("--images", nargs="*", help="640x480 image files to use instead of synthetic frames")
    args = parser.parse_args(argv)
    frames = [read_image_file(path) for path in args.images] if args.images else synthetic_frames(args.frames)
    bad = [f.shape for f in frames if f.shape != (480, 640, 3)]
    if bad:
        print(f"bench_detection: frames must be 640x480 RGB, got {bad[0]}", file=sys.stderr)
        return 1
    detector = default_detector()  # builds or loads the colour table; not part of the per-frame time
    for frame in frames[:3]:
        detector.detect(frame)  # warm-up
    detection, detection_cpu = median_ms(detector.detect, frames, args.repeats)
    reference = median_ms(detector.detect_reference, frames, args.slow_repeats)[0]
    skimage = median_ms(skimage_pipeline, frames, args.slow_repeats)[0]
    agree = sum(detector.detect(f) == detector.detect_reference(f) for f in frames)
    print(f"frames: {len(frames)} x 640x480, detector {detector.name}; fast and reference features equal on "
          f"{agree}/{len(frames)} frames")
    print(f"detection (default pipeline): median {detection:.3f} ms/frame ({detection_cpu:.3f} CPU-ms) over "
          f"{args.repeats * len(frames)} runs")
    print(f"reference (literal numpy eq. 2-6 + scipy.ndimage): median {reference:.3f} ms/frame "
          f"-> detection is {reference / detection:.1f}x faster")
    print(f"skimage (rgb2lab + binary_opening + label + regionprops): median {skimage:.3f} ms/frame "
          f"-> detection is {skimage / detection:.1f}x faster")
    print(json.dumps({"detection_ms": round(detection, 4), "detection_cpu_ms": round(detection_cpu, 4),
                      "reference_ms": round(reference, 4), "skimage_ms": round(skimage, 4),
                      "detection_speedup_vs_reference": round(reference / detection, 2),
                      "detection_speedup_vs_skimage": round(skimage / detection, 2)}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
