#!/usr/bin/env python3
"""Fruit detection under a lighting sweep, scored against the simulator's ground-truth masks (issue 16).

Frames: the hand camera rendered (exposure and noise off) from approach poses on the line from each
scene's ``robot_home`` to its target fruit (camera 0.45 m down to 0.11 m from the fruit centre, some
frames aimed a few cm beside it), with the true labels of every pixel from pybullet's segmentation
buffer (:mod:`eyeinhand.detection.evaluate`). Scene sets (config/scenes/paper/): TRAIN = locations
01-05 (the colour constancy method and the shape priors of config/fruit_detection.yaml were chosen
on these), TEST = locations 06-10 (never used for tuning); every occlusion level of each.

Sweep, applied to each rendered frame by post-processing (the scene YAML has ``lighting.ambient``,
``diffuse`` and ``colour`` and ``camera.exposure_ms`` and ``noise_std``, but each change needs a new
simulator, about 4 s, and a render, about 0.8 s, per frame; the renderer's light is linear, so a
gain is the same image): LIGHT relative light levels x EXPOSURES (gain = exposure / 50 ms, saturating
at 255) x CASTS (per-channel gains: neutral, warm, cool), plus Gaussian sensor noise of NOISE[level]
(more noise in dim light, as a camera that turns its gain up). Every sweep frame is detected by the
paper's detector (cielab_blob, a in [25, 70], opening 5, no colour constancy, no priors: the
baseline) and by the pipeline of config/fruit_detection.yaml (or ``--params``), on the same frames.

Reported (JSON line): perception.precision, perception.recall, perception.wrong_object_frames (the
new pipeline on the test set), the same for the baseline, per-set and per-cast details, and
perception.detection_ms (median per 640x480 frame, masks off) with baseline_detection_ms.

Run: scripts/eyeinhand exec python bench/bench_perception.py [--quick] [--set train|test|both]
     [--params FILE.yaml] [--cache FILE.npz]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from eyeinhand.config import PACKAGE_ROOT
from eyeinhand.detection import evaluate, registry

SETS = {"train": [f"loc{k:02d}" for k in range(1, 6)], "test": [f"loc{k:02d}" for k in range(6, 11)]}
LIGHT = (0.4, 0.6, 0.8, 1.0, 1.25)          # relative light level
NOISE = (0.03, 0.025, 0.02, 0.015, 0.01)    # sensor noise std per light level, fraction of full scale
EXPOSURES_MS = (25.0, 50.0, 100.0)          # exposure; 50 ms = as rendered
CASTS = {"neutral": (1.0, 1.0, 1.0), "warm": (1.25, 1.0, 0.7), "cool": (0.8, 1.0, 1.25)}
# crop profiles (config/crops/NAME.yaml) and the target fruit fields their scenes get; the scenes' second
# fruit is an unripe green pepper, so for green_pepper it counts as fruit too
CROPS = {"yellow_pepper": {"colour": [0.85, 0.62, 0.04]},
         "green_pepper": {"colour": [0.22, 0.45, 0.04]},
         "tomato": {"colour": [0.70, 0.10, 0.05], "lobes": 0, "diameter_m": 0.065, "height_m": 0.06}}
TIME_EVERY = 4   # time the masks-off detection on every 4th sweep frame
PAPER = {"a_min": 25.0, "a_max": 70.0, "opening_diameter_px": 5, "min_region_px": 1, "smoothing_px": 1,
         "colour_constancy": "none", "max_elongation": 0.0, "min_width_px": 0.0}


def render_set(names: list[str], levels: list[str], poses_per_scene: int, fruit: dict | None = None) -> dict:
    """{'rgb': (N, H, W, 3), 'labels': (N, H, W), 'scene': (N,)} of every scene and approach pose.

    ``fruit``: scene fields (colour, lobes, diameter_m, ...) that replace the target fruit's."""
    from eyeinhand.config import load_yaml
    from eyeinhand.sim import Scene, Simulator

    rgbs, labels, scenes = [], [], []
    for name in names:
        for level in levels:
            path = PACKAGE_ROOT / "config" / "scenes" / "paper" / f"{name}_{level}.yaml"
            data = load_yaml(path)
            target = next((k for k, f in enumerate(data["fruits"]) if f.get("target")), 0)
            data["fruits"][target].update(fruit or {})
            scene = Scene.from_dict(data, source=path.name)
            with contextlib.redirect_stdout(io.StringIO()):
                sim = Simulator(scene)
            try:
                for pose in evaluate.approach_poses(scene, poses_per_scene):
                    rgb, truth = evaluate.sim_labels(sim, pose)
                    rgbs.append(rgb)
                    labels.append(truth)
                    scenes.append(path.stem)
            finally:
                sim.close()
    return {"rgb": np.stack(rgbs), "labels": np.stack(labels), "scene": np.array(scenes)}


def conditions():
    """(name, gains (3,), noise std) of every sweep condition."""
    for light, noise in zip(LIGHT, NOISE):
        for exposure in EXPOSURES_MS:
            for cast, gains in CASTS.items():
                yield f"light{light:g}-exp{exposure:g}-{cast}", np.asarray(gains) * light * exposure / 50.0, noise


class Lighting:
    """Applies a sweep condition to a frame; the noise is a random slice of a bank of unit normals."""

    def __init__(self, shape: tuple, seed: int = 0):
        self.rng = np.random.default_rng(seed)
        self.size = int(np.prod(shape))
        self.bank = self.rng.standard_normal(4 * self.size).astype(np.float32)

    def __call__(self, rgb: np.ndarray, gains: np.ndarray, noise_std: float) -> np.ndarray:
        img = np.minimum(np.rint(rgb * gains.astype(np.float32)), 255.0)  # saturates before the noise
        start = int(self.rng.integers(0, self.bank.size - self.size))
        img += self.bank[start:start + self.size].reshape(rgb.shape) * np.float32(noise_std * 255.0)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def sweep(frames: dict, detectors: dict, seed: int = 0, other_fruit_positive: bool = False) -> dict:
    """Totals per detector (overall, per cast, per light level and per exposure) and detection times, over
    every frame x condition."""
    lighting = Lighting(frames["rgb"].shape[1:], seed)
    totals = {name: {} for name in detectors}
    times = {name: [] for name in detectors}
    worst = {name: [] for name in detectors}
    count = 0
    for condition, gains, noise in conditions():
        groups = ("all", *condition.split("-"))  # all, light level, exposure, cast
        for rgb, truth, scene in zip(frames["rgb"], frames["labels"], frames["scene"]):
            image = lighting(rgb, gains, noise)
            timed, count = count % TIME_EVERY == 0, count + 1
            for name, detector in detectors.items():
                if timed:  # what the node runs: masks off
                    start = time.perf_counter()
                    detector.detect(image)
                    times[name].append((time.perf_counter() - start) * 1e3)
                features = detector.detect(image, want_masks=True)
                score = evaluate.score_frame(truth, features.segmentation, features.mask if features.found else None,
                                             other_fruit_positive)
                for group in groups:
                    totals[name].setdefault(group, evaluate.Totals()).add(score)
                if score.wrong_object:
                    worst[name].append(f"{scene} {condition}: {evaluate.NAMES[score.chosen_label]}")
    return {name: {"totals": {k: t.as_dict() for k, t in totals[name].items()},
                   "detection_ms": statistics.median(times[name]), "wrong_object_examples": worst[name][:10]}
            for name in detectors}


def frames_of(cache: str | None, tag: str, *render_args) -> tuple[dict, float]:
    """``render_set(*render_args)`` (from ``cache``.``tag``.npz when present) and the seconds rendering took."""
    path = Path(f"{cache}.{tag}.npz") if cache else None
    started = time.monotonic()
    if path is not None and path.is_file():
        return dict(np.load(path)), 0.0
    frames = render_set(*render_args)
    if path is not None:
        np.savez_compressed(path, **frames)
    return frames, time.monotonic() - started


def crops(args, levels: list[str], poses: int) -> dict:
    """Each crop profile's pipeline over the sweep on the test scenes (medium occlusion) with its fruit colour."""
    out = {}
    for name, fruit in CROPS.items():
        detector = registry.from_config(registry.load_config(PACKAGE_ROOT / "config" / "crops" / f"{name}.yaml"))
        detector.prepare()
        names = SETS["test"][::2] if args.quick else SETS["test"]
        frames, render_s = frames_of(args.cache, f"crop_{name}.test", names, ["medium"], poses, fruit)
        scored = sweep(frames, {name: detector}, other_fruit_positive=name == "green_pepper")[name]
        t = scored["totals"]["all"]
        print(f"crop {name}: precision {t['precision']:.4f} recall {t['recall']:.4f} wrong-object frames "
              f"{t['wrong_object_frames']}/{t['frames']} missed {t['missed_frames']}", file=sys.stderr)
        out[name] = {"fruit": fruit, "frames": int(len(frames["rgb"])), "render_s": round(render_s, 1), **scored}
    return out


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="medium occlusion only, 3 poses per scene")
    parser.add_argument("--set", choices=("train", "test", "both"), default="test", help="scene set(s) to score")
    parser.add_argument("--params", metavar="FILE.yaml", help="the new pipeline's detection parameters")
    parser.add_argument("--cache", metavar="PREFIX", help="keep the rendered frames in PREFIX.SET.npz (reused)")
    parser.add_argument("--no-crops", action="store_true", help="skip the crop profiles")
    args = parser.parse_args(argv)
    levels = ["medium"] if args.quick else ["low", "medium", "high"]
    poses = 3 if args.quick else 5
    new = registry.from_config(registry.load_config(args.params))
    paper = registry.create("cielab_blob", PAPER)
    for detector in (new, paper):
        detector.prepare()
    detectors = {"baseline": paper, "pipeline": new}
    result = {"light_levels": list(LIGHT), "exposures_ms": list(EXPOSURES_MS), "casts": CASTS,
              "noise_std": list(NOISE), "sets": {}}
    for name in (["train", "test"] if args.set == "both" else [args.set]):
        frames, render_s = frames_of(args.cache, name, SETS[name], levels, poses)
        scored = sweep(frames, detectors)
        result["sets"][name] = {"scenes": sorted(set(frames["scene"].tolist())), "frames": int(len(frames["rgb"])),
                                "render_s": round(render_s, 1), **scored}
        for detector in detectors:
            t = scored[detector]["totals"]["all"]
            print(f"{name} {detector}: precision {t['precision']:.4f} recall {t['recall']:.4f} iou {t['iou']:.4f} "
                  f"wrong-object frames {t['wrong_object_frames']}/{t['frames']} missed {t['missed_frames']} "
                  f"median {scored[detector]['detection_ms']:.2f} ms", file=sys.stderr)
    if not args.no_crops:
        result["crops"] = crops(args, levels, poses)
    report = result["sets"].get("test") or result["sets"]["train"]
    ours, base = report["pipeline"], report["baseline"]
    result.update({
        "perception.precision": ours["totals"]["all"]["precision"],
        "perception.recall": ours["totals"]["all"]["recall"],
        "perception.wrong_object_frames": ours["totals"]["all"]["wrong_object_frames"],
        "perception.frames": ours["totals"]["all"]["frames"],
        "perception.baseline_precision": base["totals"]["all"]["precision"],
        "perception.baseline_recall": base["totals"]["all"]["recall"],
        "perception.baseline_wrong_object_frames": base["totals"]["all"]["wrong_object_frames"],
        "perception.detection_ms": round(ours["detection_ms"], 3),
        "perception.baseline_detection_ms": round(base["detection_ms"], 3),
    })
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
