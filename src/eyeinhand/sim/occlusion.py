"""The severe-occlusion scene set (issue 15): scenes from seeds where leaves 3-8 cm in front of the target
fruit hide it from the home view and from the scan's side views, checked for a reachable view that sees it.

Per seed (``numpy.random.default_rng(seed)``), one scene of a ``kind``:

* ``view``: the fruit ``FRUIT_RANGE_M`` from the right shoulder (s1), within the arm's comfortable reach,
  at a random azimuth and height; a broad leaf whose surface lies ``GAP_RANGE_M`` (3-8 cm) in front of the
  fruit's surface, facing the robot within a few degrees, and, for half the seeds, a second leaf as close on
  one side; the scene is kept only when the fruit is hidden (visible fraction <= ``HIDDEN_FRACTION``) from
  home and from the scan's +-10 degree waypoints, and at least one of the view planner's candidate views
  sees it (>= ``SEEN_FRACTION``) and passes the planner's reach test;
* ``none``: the fruit at the paper's reach limit (1.05 m from s1, where the arm brings the camera near only
  from within about 10 degrees of straight on) behind a broad leaf as close; kept only when the fruit stays
  hidden (<= ``HIDDEN_FRACTION``, as from the scan) from every candidate view that passes the reach test:
  the right answer is to give up and say why.

The candidate views and the reach test are the planner's own (:func:`view_planner`: PlanView's
:class:`~eyeinhand.viewplan.planner.ViewPlanner` with config/views.yaml and the approach's stand-off from
config/application_control.yaml, before any view has seen the fruit: around the region of interest, the
stem's collision filter, the IK of the view and of the stand-off at the end of the approach from it); the
IK is the robot's kinematics (:class:`~eyeinhand.sim.kinematics.Kinematics`) as the simulator's IK service
runs it, seeded at the home pose.

A sample that fails its check is redrawn from the same generator (attempts are counted), so a seed always
gives the same scene. The check renders the fruit's visible fraction (:meth:`Simulator.visible_fraction`)
from every candidate that passes the reach test.

``python -m eyeinhand.sim.occlusion`` rewrites config/scenes/occlusion/{train,test}/*.yaml for the seeds
of config/scenes/occlusion/seeds.yaml and writes config/scenes/occlusion/index.yaml: per scene its kind,
the attempts, and the best reachable view found (azimuth and elevation offsets from the straight-on
approach, distance, visible fraction) or none; each scene file's description names that view too.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from eyeinhand.config import CONFIG_DIR, defaults, load_yaml
from eyeinhand.geometry import matrix_to_quat, pose_matrix
from eyeinhand.harvest import geometry, views
from eyeinhand.sim import experiment
from eyeinhand.sim.kinematics import Kinematics
from eyeinhand.viewplan.grid import OccupancyGrid
from eyeinhand.viewplan.planner import ViewPlanner, plan_settings, search_region, stem_segments

OUT_DIR = CONFIG_DIR / "scenes" / "occlusion"
SEEDS_FILE = OUT_DIR / "seeds.yaml"
FRUIT_RADIUS_M = 0.045          # the target fruit: 9 cm diameter, as the paper's
FRUIT_RANGE_M = (0.80, 0.92)    # kind view: fruit centre distance from the shoulder (s1), m
REACH_LIMIT_M = experiment.FRUIT_RADIUS_M   # kind none: the paper's "just out of reach" distance, m
AZIMUTH_RANGE_DEG = (-40.0, -12.0)  # fruit azimuth seen from the shoulder, deg
HEIGHT_RANGE_M = (0.15, 0.32)   # fruit centre z in base, m
GAP_RANGE_M = (0.03, 0.08)      # leaf surface to fruit surface, m ("leaves 3-8 cm in front of it")
HIDDEN_FRACTION = 0.05          # at most this visible from home and the scan waypoints (and, kind none, from
                                # every reachable candidate view)
SEEN_FRACTION = 0.5             # a view "sees" the fruit with at least this visible
MAX_ATTEMPTS = 25


@dataclass(frozen=True)
class ViewCheck:
    """One candidate view of the check: offsets from the straight-on approach, deg; distance, m; visible
    fraction (nan when not reachable); whether it passed the planner's reach test."""

    azimuth_deg: float
    elevation_deg: float
    distance_m: float
    visible: float
    reachable: bool


def view_planner(kin: Kinematics, scene, tip_T_cam: np.ndarray) -> ViewPlanner:
    """PlanView's planner for ``scene`` as the search starts (no fruit seen yet), with the IK of ``kin`` seeded
    at the home pose for its reach test (the simulator's IK service: the current joints, then its fallback
    seeds)."""
    vc, harvest = views.settings(), defaults("application_control")
    home_tip = pose_matrix(scene.robot_home[:3], scene.robot_home[3:])
    fallbacks = int(defaults("baxter_sim")["ik_fallback_seeds"])
    home = kin.ik(home_tip[:3, 3], matrix_to_quat(home_tip[:3, :3]), current=np.array(experiment.UNTUCK),
                  fallback_count=fallbacks)
    q_home = home.q if home.valid else np.array(experiment.UNTUCK)

    def reachable(camera: np.ndarray) -> bool:
        tip = geometry.tip_for_camera(camera, tip_T_cam)
        return kin.ik(tip[:3, 3], matrix_to_quat(tip[:3, :3]), current=q_home, fallback_count=fallbacks).valid

    stem_xy = scene.plant.position[:2]
    centre, straight_on = search_region(stem_xy, (home_tip @ tip_T_cam)[:3, 3], vc["roi_front_m"])
    return ViewPlanner(OccupancyGrid(centre, vc["grid_size_m"], vc["grid_resolution_m"]), centre, straight_on,
                       reachable, stem_segments(stem_xy, vc["stem_radius_m"]),
                       plan_settings(vc, harvest["nominal_fruit_radius_m"] + harvest["standoff_m"]))


def draws(kin: Kinematics, seed: int, kind: str, split: str):
    """The draws of ``seed``, in order: (scene data, fruit centre, straight-on azimuth deg); ``kind`` view or none."""
    rng = np.random.default_rng(seed)
    s1 = experiment.shoulder(kin)
    for _ in range(MAX_ATTEMPTS):
        yield _draw(rng, s1, seed, kind, split)


def _draw(rng, s1, seed: int, kind: str, split: str) -> tuple[dict, np.ndarray, float]:
    az = math.radians(rng.uniform(*AZIMUTH_RANGE_DEG))
    distance = rng.uniform(*FRUIT_RANGE_M) if kind == "view" else REACH_LIMIT_M
    d = np.array([math.cos(az), math.sin(az), 0.0])
    fruit = np.array([s1[0], s1[1], rng.uniform(*HEIGHT_RANGE_M)]) + distance * d
    home = fruit - experiment.HOME_DISTANCE_M * d
    stem = fruit + 0.065 * d
    towards_robot = math.degrees(az) + 180.0
    occluders = [{"fruit": 0, "bearing_deg": round(towards_robot + rng.uniform(-6.0, 6.0), 2),
                  "elevation_deg": round(rng.uniform(-6.0, 6.0), 2),
                  "distance_m": round(FRUIT_RADIUS_M + rng.uniform(*GAP_RANGE_M), 4),
                  "length_m": round(rng.uniform(0.24, 0.30), 3), "width_m": round(rng.uniform(0.14, 0.18), 3)}]
    if kind == "view" and rng.uniform() < 0.5:   # a second leaf on one side closes that side
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        occluders.append({"fruit": 0, "bearing_deg": round(towards_robot + side * rng.uniform(45.0, 60.0), 2),
                          "distance_m": round(FRUIT_RADIUS_M + rng.uniform(*GAP_RANGE_M), 4),
                          "length_m": round(rng.uniform(0.16, 0.22), 3), "width_m": round(rng.uniform(0.10, 0.14), 3)})
    green = stem + 0.05 * (0.3 * d + np.array([-d[1], d[0], 0.0]) * (1 if seed % 2 else -1)) + np.array([0, 0, 0.22])
    data = {
        "name": f"occlusion_{split}_s{seed:03d}",
        "description": f"severe occlusion ({kind}), seed {seed}: fruit {distance:.2f} m from the right shoulder at "
                       f"azimuth {math.degrees(az):.1f} deg, {len(occluders)} leaf/leaves 3-8 cm in front",
        "seed": int(seed),
        "plant": {"position": experiment._r4([stem[0], stem[1], -0.92]), "stem_height_m": 1.75},
        "fruits": [{"position": experiment._r4(fruit), "diameter_m": 2 * FRUIT_RADIUS_M, "height_m": 0.095,
                    "target": True},
                   {"position": experiment._r4(green), "diameter_m": 0.075, "kind": "green"}],
        "leaves": {"count": 10, "height_range_m": [0.9, 1.7], "occluders": occluders},
        "lighting": {"direction": [-0.6, -0.3, 1.0], "ambient": 0.55, "diffuse": 0.55, "jitter": 0.08},
        "camera": {"noise_std": 0.01, "exposure_ms": 50.0},
        "robot_home": experiment._r4([*home, *experiment.gripper_quaternion(az)]),
    }
    return data, fruit, towards_robot


def check_views(planner: ViewPlanner, sim) -> list[ViewCheck]:
    """Every candidate view of the planner: its reach test, and the rendered fraction for those that pass it."""
    out = []
    for c in planner.candidates():
        reachable = planner.reaches(c)
        visible = sim.visible_fraction(c.camera)[0] if reachable else float("nan")
        out.append(ViewCheck(c.azimuth_deg, c.elevation_deg, c.distance_m, visible, reachable))
    return out


def generate(kin: Kinematics, seed: int, kind: str, split: str) -> tuple[dict, dict] | None:
    """(scene data, index entry) of the first draw of ``seed`` that passes its kind's check, else None; the scene's
    description names the view that sees the fruit (:func:`described`)."""
    from eyeinhand.sim.scene import Scene
    from eyeinhand.sim.simulator import Simulator

    tip_T_cam = experiment.tip_T_camera(kin)
    for attempt, (data, _, _) in enumerate(draws(kin, seed, kind, split), start=1):
        scene = Scene.from_dict(data, source=data["name"])
        sim = Simulator(scene, {"camera_noise_std": 0.0})
        try:
            scan = {name: sim.visible_fraction(pose)[0] for name, pose in experiment.scan_views(kin, scene).items()}
            if max(scan.values()) > HIDDEN_FRACTION:
                continue
            checked = check_views(view_planner(kin, scene, tip_T_cam), sim)
        finally:
            sim.close()
        reachable = [v for v in checked if v.reachable]
        seeing = sorted((v for v in reachable if v.visible >= SEEN_FRACTION), key=lambda v: -v.visible)
        most = max((v.visible for v in reachable), default=0.0)
        if (kind == "view" and not seeing) or (kind == "none" and most > HIDDEN_FRACTION):
            continue
        entry = {"kind": kind, "attempts": attempt, "scan_visible": {k: round(v, 3) for k, v in scan.items()},
                 "candidate_views": len(checked), "reachable_views": len(reachable), "seeing_views": len(seeing),
                 "most_visible_reachable": round(most, 3),
                 "best_view": None if not seeing else {
                     "azimuth_deg": seeing[0].azimuth_deg, "elevation_deg": seeing[0].elevation_deg,
                     "distance_m": seeing[0].distance_m, "visible": round(seeing[0].visible, 3)}}
        return described(data, entry), entry
    return None


def described(data: dict, entry: dict) -> dict:
    """The scene data with its check in the description: the view that sees the fruit, or that none does."""
    best = entry["best_view"]
    if best is None:
        check = (f"no view the planner can reach sees it (at most {entry['most_visible_reachable']:.2f} visible from "
                 f"its {entry['reachable_views']} reachable candidates)")
    else:
        check = (f"seen ({best['visible']:.2f} visible) from the planner's view at azimuth {best['azimuth_deg']:+.0f}, "
                 f"elevation {best['elevation_deg']:+.0f} deg off straight on, {best['distance_m']:.2f} m")
    return {**data, "description": f"{data['description']}; {check}"}


def load_seeds(path: Path = SEEDS_FILE) -> dict[str, dict[str, list[int]]]:
    """{split: {kind: [seeds]}} of the seeds file (splits train and test, kinds view and none)."""
    data = load_yaml(path)
    out = {}
    for split in ("train", "test"):
        entry = data.get(split) or {}
        out[split] = {kind: [int(s) for s in entry.get(kind, [])] for kind in ("view", "none")}
    return out


def scene_path(split: str, seed: int) -> Path:
    return OUT_DIR / split / f"s{seed:03d}.yaml"


def main(argv: list[str]) -> int:
    kin = Kinematics.from_urdf()
    seeds = load_seeds()
    only = {int(a) for a in argv}
    index_path = OUT_DIR / "index.yaml"
    index = (yaml.safe_load(index_path.read_text()) or {}) if index_path.exists() else {}
    header = ("# Generated by `python -m eyeinhand.sim.occlusion` (severe-occlusion set, config/scenes/README.md);\n"
              "# edit the generator or seeds.yaml, not this file.\n")
    failed = 0
    for split, kinds in seeds.items():
        for kind, values in kinds.items():
            for seed in values:
                if only and seed not in only:
                    continue
                made = generate(kin, seed, kind, split)
                if made is None:
                    print(f"{split} seed {seed} ({kind}): no draw passed the check in {MAX_ATTEMPTS} attempts",
                          file=sys.stderr)
                    failed += 1
                    continue
                data, entry = made
                path = scene_path(split, seed)
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110))
                index[f"{split}/{path.name}"] = entry
                best = entry["best_view"]
                print(f"{split}/{path.name}: {kind}, attempt {entry['attempts']}, scan visible "
                      f"{max(entry['scan_visible'].values()):.2f}, {entry['candidate_views']} candidates, "
                      f"{entry['reachable_views']} reachable / {entry['seeing_views']} seeing views"
                      + (f", best az {best['azimuth_deg']} el {best['elevation_deg']} visible {best['visible']}"
                         if best else f", none sees it (at most {entry['most_visible_reachable']})"), flush=True)
    index_header = ("# Generated by `python -m eyeinhand.sim.occlusion`: per scene its kind, the draws tried, the\n"
                    "# visible fraction from home and the scan waypoints, the view planner's candidate views,\n"
                    "# how many pass its reach test and how many of those see the fruit, the most any of them\n"
                    "# sees, and the best (offsets from the straight-on approach, deg; distance, m) or null.\n")
    index_path.write_text(index_header + yaml.safe_dump(dict(sorted(index.items())), sort_keys=False, width=110))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
