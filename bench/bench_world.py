#!/usr/bin/env python3
"""The world model on simulated scans of multi-fruit plants: map position error against ground truth.

For every seed, a plant of 3-6 fruits (ripe and unripe, some touching) is built from the default
scene (its stem, leaves and light); the hand camera sweeps the scan of config/application_control.yaml
(home, then the scan angles, at ``--heights``) with ``--frames`` rendered views per leg, as the arm
does during ScanPlant. Each view (with the simulator's noise) goes through the node's region detector
(eyeinhand.detection.regions, config/fruit_detection.yaml) and into eyeinhand.world.model.WorldModel
(config/world_model.yaml) with the camera's true pose, as the world model node gets it from tf. The
map is scored with eyeinhand.world.score.score_map: per fruit the distance of the mapped centre from
the true one, mm, and over all fruits of all seeds the median and 90th percentile.

Prints one line per seed and a final JSON line (map_error_mm_median, map_error_mm_p90,
fruits_mapped, fruits_missed, false_fruits, seeds). Tune on --seeds 1-10, report on --seeds 101-110.

Run: scripts/eyeinhand exec python bench/bench_world.py [--seeds 101-110] [--frames 6] [--json FILE]
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import sys

import numpy as np

from eyeinhand import config
from eyeinhand.detection import registry
from eyeinhand.detection.regions import RegionDetector
from eyeinhand.harvest.geometry import scan_camera_poses
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.scene import DEFAULT_SCENE
from eyeinhand.world import model as world
from eyeinhand.world.score import scene_truth, score_map


def seed_range(text: str) -> list[int]:
    low, _, high = text.partition("-")
    return list(range(int(low), int(high or low) + 1))


def plant_scene(seed: int) -> Scene:
    """The default plant with 3-6 fruits from ``seed``: around the stem's robot side, some in touching pairs."""
    data = copy.deepcopy(config.load_yaml(DEFAULT_SCENE))
    rng = np.random.default_rng([seed, 1402])
    stem = np.asarray(data["plant"]["position"][:2], float)
    fruits: list[dict] = []
    count = int(rng.integers(3, 7))
    while len(fruits) < count:
        diameter = float(rng.uniform(0.075, 0.095))
        if fruits and rng.uniform() < 0.3:   # touching the previous one
            prev = fruits[-1]
            a = rng.uniform(0, 2 * math.pi)
            gap = 0.5 * (diameter + prev["diameter_m"]) * 0.99
            centre = np.asarray(prev["position"]) + gap * np.array([math.cos(a) * 0.4, math.sin(a), math.cos(a) * 0.9])
        else:
            a = math.radians(rng.uniform(140.0, 220.0))
            r = rng.uniform(0.07, 0.11)
            centre = np.array([stem[0] + r * math.cos(a), stem[1] + r * math.sin(a), rng.uniform(0.13, 0.36)])
        clear_stem = np.linalg.norm(centre[:2] - stem) >= 0.5 * diameter + 0.02
        clear = all(np.linalg.norm(centre - np.asarray(f["position"])) >= 0.5 * (diameter + f["diameter_m"]) * 0.98
                    for f in fruits)
        if clear_stem and clear:
            fruits.append({"position": [round(float(v), 4) for v in centre], "diameter_m": round(diameter, 4),
                           "height_m": round(diameter * 1.05, 4), "kind": "red" if rng.uniform() < 0.6 else "green"})
    data.update(name=f"plant_{seed}", seed=seed, fruits=fruits)
    data["leaves"] = {"count": 14, "height_range_m": [0.75, 1.65]}
    return Scene.from_dict(data, source=f"plant_{seed}")


def scan_views(frames_per_leg: int, heights: list[float]) -> list[np.ndarray]:
    """Camera poses along the scan: home and the scan angles of config/application_control.yaml, per height."""
    app = config.defaults("application_control")
    poses = []
    for height in heights:
        waypoints = scan_camera_poses(app["plant_position_m"][:2], height, app["approach_origin_m"][:2],
                                      app["home_distance_m"], app["scan_angles_deg"])
        for a, b in zip(waypoints[:-1], waypoints[1:]):
            for t in np.linspace(0.0, 1.0, frames_per_leg, endpoint=False):
                pose = a.copy()
                pose[:3, 3] = (1 - t) * a[:3, 3] + t * b[:3, 3]
                # look at the same point of the stem as the waypoints do
                target = a[:3, 3] + a[:3, 2] * app["home_distance_m"]
                z = target - pose[:3, 3]
                z /= np.linalg.norm(z)
                x = np.cross(z, [0.0, 0.0, 1.0])
                x /= np.linalg.norm(x)
                pose[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
                poses.append(pose)
        poses.append(waypoints[-1])
    return poses


def to_detections(found) -> list[world.Detection]:
    return [world.Detection(r.centre_px, float(r.area_px), tuple(float(v) for v in r.bbox), r.ripeness)
            for r in found.regions]


def map_plant(sim: Simulator, detector: RegionDetector, poses: list[np.ndarray]) -> world.WorldModel:
    model = world.WorldModel()
    for k, pose in enumerate(poses):
        rgb, _ = sim.render_from(pose, effects=True, segmentation=False)
        model.update(world.View(0.1 * k, pose, sim.camera), to_detections(detector.detect(rgb)))
    return model


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="101-110", help="plant seeds, e.g. 1-10 (tuning) or 101-110 (report)")
    parser.add_argument("--frames", type=int, default=6, help="rendered views per scan leg")
    parser.add_argument("--heights", type=float, nargs="+", default=[0.25], help="scan heights, m (base z)")
    parser.add_argument("--json", metavar="FILE", help="also write the per-seed results here")
    args = parser.parse_args(argv)
    detector = RegionDetector.from_config(registry.load_config())
    detector.prepare()
    poses = scan_views(args.frames, args.heights)
    errors, results = [], []
    missed = false = 0
    for seed in seed_range(args.seeds):
        scene = plant_scene(seed)
        sim = Simulator(scene, {"real_time_factor": 0.0})
        try:
            model = map_plant(sim, detector, poses)
        finally:
            sim.close()
        score = score_map(model.fruits(), scene_truth(scene))
        errors += score.errors_mm
        missed += len(score.missed)
        false += len(score.false_ids)
        results.append({"seed": seed, **score.as_dict()})
        per = ", ".join(f"{f.kind[0]}{f.index}:{'-' if f.error_mm is None else f'{f.error_mm:.1f}'}"
                        for f in score.fruits)
        print(f"seed {seed}: {len(scene.fruits)} fruits, errors mm {per}; false {len(score.false_ids)}", flush=True)
    summary = {"map_error_mm_median": round(float(np.median(errors)), 2) if errors else None,
               "map_error_mm_p90": round(float(np.percentile(errors, 90)), 2) if errors else None,
               "fruits_mapped": len(errors), "fruits_missed": missed, "false_fruits": false,
               "seeds": args.seeds, "views": len(poses)}
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"summary": summary, "plants": results}, out, indent=1)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
