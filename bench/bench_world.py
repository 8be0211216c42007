#!/usr/bin/env python3
"""The world model on simulated sessions of seeded plants: map position error against ground truth.

The plants are those of config/scenes/plant/plant.yaml's generator (3-8 fruits, ripe and unripe,
clusters of touching fruits, one behind the stem): ``--seeds train`` (its seeds.train, to tune on),
``test`` (its seeds.test, the default, to report) or a range such as 1-10. For each plant:

* the scan: the hand camera sweeps MapPlant's scan (config/plant_session.yaml's scan_waypoints, or
  ``--scan``) about the scene's stem from home (the scene's robot_home), ``--frames`` rendered views per
  leg, as the arm does during MapPlant;
* the approaches (unless ``--scan-only``): for every ripe fruit the map holds after the scan, in id
  order, the camera moves straight at the true fruit from ``start_distance_m`` (config/plant_session.yaml)
  to the stand-off (application_control's nominal_fruit_radius_m + standoff_m) in ``--approach-frames``
  views, the fruit is detached (the simulator's harvest), the map fruit is set harvested, and the camera
  backs out to the start in half as many views: the close views a session adds.

Each view (with the simulator's noise) goes through the node's region detector
(eyeinhand.detection.regions, config/fruit_detection.yaml) and into eyeinhand.world.model.WorldModel
(config/world_model.yaml) with the camera's true pose, as the world model node gets it from tf. Each map
is scored with eyeinhand.world.score.score_map against the fruits on the plant: per fruit the distance
of the mapped centre from the true one, mm, and over all fruits of all seeds the median and 90th
percentile (``scan.*`` after the scan, ``session.*`` at the end, harvested fruits scored where they hung).
``false_fruits`` counts every hypothesis that is no fruit, ``confirmed_false`` those the model confirmed
(the ones a session plans with), ``ghosts`` the confirmed fruits, not harvested, within a harvested
fruit's radius of where it hung. The stem segmentation (eyeinhand.detection.stems) of the scan views is
scored per pixel against the simulator's stem labels, and the mapped stems against the true axes.

Prints one line per seed and a final JSON line. Run: scripts/eyeinhand exec python bench/bench_world.py
[--seeds test|train|1-10] [--frames 6] [--approach-frames 8] [--scan-only] [--scan WAYPOINTS] [--set KEY=VALUE]
[--json FILE]
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import yaml

from eyeinhand import config
from eyeinhand.detection import evaluate, registry
from eyeinhand.detection.regions import RegionDetector
from eyeinhand.detection.stems import StemDetector
from eyeinhand.geometry import pose_matrix
from eyeinhand.harvest.geometry import camera_looking_at
from eyeinhand.harvest.plant_session import scan_waypoint_cameras
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.experiment import tip_T_camera
from eyeinhand.sim.kinematics import Kinematics
from eyeinhand.world import model as world
from eyeinhand.world.score import scene_stems, scene_truth, score_map, score_stems

PLANT_SCENE = config.CONFIG_DIR / "scenes" / "plant" / "plant.yaml"


def seed_list(text: str, seeds: dict) -> list[int]:
    """``train``/``test`` (the scene's seed sets) or a range ``low-high`` or one seed."""
    if text in seeds:
        return list(seeds[text])
    low, _, high = text.partition("-")
    return list(range(int(low), int(high or low) + 1))


def plant_scene(seed: int) -> Scene:
    """config/scenes/plant/plant.yaml's plant of ``seed`` (visit 1)."""
    return Scene.from_dict({**config.load_yaml(PLANT_SCENE), "seed": seed}, source=f"plant_{seed}")


def look(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Camera at ``position`` facing ``target``, its x axis horizontal (as the scan waypoints are)."""
    z = target - position
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = np.stack([x, np.cross(z, x), z], axis=1), position
    return pose


def scan_views(scene: Scene, home: np.ndarray, frames_per_leg: int, waypoints) -> list[np.ndarray]:
    """Camera poses along MapPlant's scan ``waypoints`` (plant_session's scan_waypoints entries) about the stem,
    from home: ``frames_per_leg`` per leg, each facing the point of the stem between the legs' ends' points."""
    plant = np.asarray(scene.plant.position[:2], float)
    radius = float(np.linalg.norm(plant - home[:2, 3]))
    stops = [home]
    for camera in scan_waypoint_cameras(home, plant, waypoints):
        if np.linalg.norm(camera[:3, 3] - stops[-1][:3, 3]) > 1e-9:  # a waypoint where the camera is: no leg
            stops.append(camera)
    poses = []
    for a, b in zip(stops[:-1], stops[1:]):
        ta, tb = (p[:3, 3] + p[:3, 2] * radius for p in (a, b))  # the point of the stem each faces
        for t in np.linspace(0.0, 1.0, frames_per_leg, endpoint=False):
            poses.append(look((1 - t) * a[:3, 3] + t * b[:3, 3], (1 - t) * ta + t * tb))
    return poses + [stops[-1]]


def approach_line(fruit: np.ndarray, home: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(start, stand-off) camera positions of the straight-on approach to ``fruit`` from the home camera."""
    app, session = config.defaults("application_control"), config.defaults("plant_session")
    d = np.array([*(fruit[:2] - home[:2, 3]), 0.0])
    d /= np.linalg.norm(d)
    return (fruit - session["start_distance_m"] * d,
            fruit - (app["nominal_fruit_radius_m"] + app["standoff_m"]) * d)


class Mapper:
    """Renders views of one plant, detects and fuses them; keeps the stem pixel counts of the scored views."""

    def __init__(self, sim: Simulator, detector: RegionDetector, stem_detector: StemDetector, settings: dict):
        self.sim, self.detector, self.stem_detector = sim, detector, stem_detector
        self.model = world.WorldModel(settings)
        self.pixels = np.zeros(3, int)
        self.views = 0

    def view(self, pose: np.ndarray, score_stem_pixels: bool = False) -> None:
        rgb, _ = self.sim.render_from(pose, effects=True, segmentation=False)
        cache = {}
        found = self.detector.detect(rgb, cache)
        stems = self.stem_detector.detect(rgb, want_mask=score_stem_pixels, cache=cache)
        if score_stem_pixels:
            _, labels = evaluate.sim_labels(self.sim, pose)
            self.pixels += evaluate.score_stems(labels, stems.mask)
        detections = [world.Detection(r.centre_px, float(r.area_px), tuple(float(v) for v in r.bbox), r.ripeness)
                      for r in found.regions]
        segments = [world.StemDetection(g.start_px, g.end_px, g.width_px) for g in stems.segments]
        self.model.update(world.View(0.1 * self.views, pose, self.sim.camera), detections, segments)
        self.views += 1

    def harvest(self, index: int, fruit_id: int | None) -> None:
        """Detach true fruit ``index``; its map fruit (when paired) becomes harvested."""
        self.sim.world.detach_fruit(index)
        if fruit_id is not None:
            self.model.set_status(fruit_id, "harvested", stamp_s=0.1 * self.views)


def session(mapper: Mapper, scene: Scene, home: np.ndarray, approach_frames: int) -> list[int]:
    """Approach and harvest every ripe fruit the scan mapped (module docstring); the true indices harvested."""
    ripe_classes = config.defaults("plant_session")["ripe_classes"]
    scan = score_map(mapper.model.fruits(), scene_truth(scene))
    targets = sorted((f.fruit_id, f.index) for f in scan.fruits if f.fruit_id is not None and f.kind == "red"
                     and f.ripeness in ripe_classes)
    harvested = []
    for _, index in targets:
        fruit = np.asarray(scene.fruits[index].position, float)
        start, standoff = approach_line(fruit, home)
        for t in np.linspace(0.0, 1.0, approach_frames):
            mapper.view(camera_looking_at((1 - t) * start + t * standoff, fruit))
        # the map fruit the session would harvest: the one nearest the true fruit (ids may have merged)
        live = [f for f in mapper.model.fruits() if f.status != "harvested"]
        near = min(live, key=lambda f: float(np.linalg.norm(f.position - fruit)), default=None)
        paired = near.id if near is not None and np.linalg.norm(near.position - fruit) <= 0.05 else None
        mapper.harvest(index, paired)
        harvested.append(index)
        for t in np.linspace(0.0, 1.0, max(approach_frames // 2, 2))[1:]:
            mapper.view(camera_looking_at((1 - t) * standoff + t * start, fruit))
    return harvested


def ghosts(model: world.WorldModel, scene: Scene, harvested: list[int]) -> int:
    """Confirmed fruits, not harvested, within a harvested fruit's radius of where it hung."""
    spots = [(np.asarray(scene.fruits[i].position, float), 0.5 * scene.fruits[i].diameter_m) for i in harvested]
    return sum(any(np.linalg.norm(f.position - c) <= r for c, r in spots)
               for f in model.fruits() if f.status != "harvested" and f.confirmed)


def summary(errors: list[float], false: int, confirmed_false: int, missed: int) -> dict:
    return {"map_error_mm_median": round(float(np.median(errors)), 2) if errors else None,
            "map_error_mm_p90": round(float(np.percentile(errors, 90)), 2) if errors else None,
            "fruits_mapped": len(errors), "fruits_missed": missed, "false_fruits": false,
            "confirmed_false": confirmed_false}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="test", help="test, train (plant.yaml's seed sets) or a range, e.g. 1-10")
    parser.add_argument("--frames", type=int, default=6, help="rendered views per scan leg")
    parser.add_argument("--approach-frames", type=int, default=8, help="rendered views per approach")
    parser.add_argument("--scan-only", action="store_true", help="no approaches: score the scan's map only")
    parser.add_argument("--scan", metavar="WAYPOINTS", help="MapPlant's scan waypoints over config/plant_session.yaml's"
                        " (YAML, e.g. '[[0, 0], [10, 0], [0, -0.1]]'), to tune on train seeds")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        help="a fusion setting over config/world_model.yaml's (YAML value), to tune on train seeds")
    parser.add_argument("--json", metavar="FILE", help="also write the per-seed results here")
    args = parser.parse_args(argv)
    seeds = seed_list(args.seeds, Scene.load(PLANT_SCENE).seeds)
    settings = {key: yaml.safe_load(value) for key, _, value in (item.partition("=") for item in args.set)}
    world.load_settings(settings)  # a bad key or value: one line before anything is rendered
    waypoints = yaml.safe_load(args.scan) if args.scan else config.defaults("plant_session")["scan_waypoints"]
    scan_waypoint_cameras(np.eye(4), [1.0, 0.0], waypoints)  # a bad waypoint: one line, as well
    detection_config = registry.load_config()
    detector, stem_detector = RegionDetector.from_config(detection_config), StemDetector.from_config(detection_config)
    detector.prepare()
    stem_detector.prepare()
    camera_in_tip = tip_T_camera(Kinematics.from_urdf())
    totals = {stage: {"errors": [], "false": 0, "confirmed_false": 0, "missed": 0} for stage in ("scan", "session")}
    stem_pixels, stem_totals = np.zeros(3, int), np.zeros(5, int)   # mapped, true, false, axes found, axes
    ghost_count, results, views = 0, [], 0
    for seed in seeds:
        scene = plant_scene(seed)
        home = pose_matrix(scene.robot_home[:3], scene.robot_home[3:]) @ camera_in_tip
        sim = Simulator(scene, {"real_time_factor": 0.0})
        try:
            mapper = Mapper(sim, detector, stem_detector, settings)
            for pose in scan_views(scene, home, args.frames, waypoints):
                mapper.view(pose, score_stem_pixels=True)
            scores = {"scan": (score_map(mapper.model.fruits(), scene_truth(scene)), mapper.model.fruits())}
            stems = score_stems(mapper.model.stems(), scene_stems(scene))
            harvested = [] if args.scan_only else session(mapper, scene, home, args.approach_frames)
            if not args.scan_only:
                scores["session"] = (score_map(mapper.model.fruits(), scene_truth(scene)), mapper.model.fruits())
            plant_ghosts = ghosts(mapper.model, scene, harvested)
            views += mapper.views
        finally:
            sim.close()
        stem_pixels += mapper.pixels
        stem_totals += (len(stems.errors_mm), stems.true_stems, stems.false_stems, stems.axes_found, stems.axes)
        ghost_count += plant_ghosts
        result = {"seed": seed, "harvested": harvested, "ghosts": plant_ghosts, **stems.as_dict(),
                  "stem_pixels_tp_fp_fn": mapper.pixels.tolist()}
        line = [f"seed {seed}: {len(scene.fruits)} fruits"]
        for stage, (score, fruits) in scores.items():
            false_confirmed = sum(f.confirmed for f in fruits if f.id in score.false_ids)
            total = totals[stage]
            total["errors"] += score.errors_mm
            total["false"] += len(score.false_ids)
            total["confirmed_false"] += false_confirmed
            total["missed"] += len(score.missed)
            result[stage] = {**score.as_dict(), "confirmed_false": false_confirmed}
            per = ", ".join(f"{f.kind[0]}{f.index}:{'-' if f.error_mm is None else f'{f.error_mm:.1f}'}"
                            for f in score.fruits)
            line.append(f"{stage} mm {per}; false {len(score.false_ids)} ({false_confirmed} confirmed)")
        results.append(result)
        print("; ".join(line) + f"; ghosts {plant_ghosts}; stems {stems.as_dict()}", flush=True)
    out = {stage: summary(t["errors"], t["false"], t["confirmed_false"], t["missed"])
           for stage, t in totals.items() if t["errors"] or stage == "scan"}
    out.update(ghosts=ghost_count,
               stem_pixel_precision=round(float(stem_pixels[0] / max(stem_pixels[0] + stem_pixels[1], 1)), 3),
               stem_pixel_recall=round(float(stem_pixels[0] / max(stem_pixels[0] + stem_pixels[2], 1)), 3),
               stems_mapped=int(stem_totals[0]), stems_true=int(stem_totals[1]), stems_false=int(stem_totals[2]),
               stem_axes_found=int(stem_totals[3]), stem_axes=int(stem_totals[4]), seeds=seeds, views=views)
    if args.json:
        with open(args.json, "w") as out_file:
            json.dump({"summary": out, "plants": results}, out_file, indent=1)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
