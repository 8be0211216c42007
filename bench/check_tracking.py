#!/usr/bin/env python3
"""Target tracking on rendered approaches: does VisualServo's gate (harvest/tracking.py) refuse exactly the jumps?

For each scene, the hand camera is rendered (with the scene's exposure, colour gains and noise) at
``--frames`` poses on the straight line from 0.45 m to 0.11 m before the target fruit (the servo's
approach; 60 frames are ~5.8 mm apart, about 4x the travel between two frames at the paper's
0.03 m/s and 20 Hz, so the gate sees larger changes than in a harvest). The detector of
config/fruit_detection.yaml gives the largest region, the simulator's segmentation buffer says what
it is (the label most of its pixels carry), and the gate of config/application_control.yaml compares
each frame with the last one it accepted, as VisualServo does. A frame without the fruit (a leaf in
front of the camera) ends the track: the servo would hold there, while the line here goes on, so the
next frame with the fruit starts a new one.

Counted per scene: frames whose largest region is not the target fruit (``wrong``), of these the ones
the gate refused (``wrong_refused``), and frames the gate refused while the region was the target
(``false_refusals``). ``--provoke`` runs each scene also as the issue's case: dim light, a short
exposure, more noise, a darker red fruit and a reddish stem.

Run: scripts/eyeinhand exec python bench/check_tracking.py [--frames N] [--provoke] SCENE.yaml...
(a JSON line per scene, then the totals).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys

import numpy as np

from eyeinhand.config import load_yaml
from eyeinhand.detection import default_detector, evaluate
from eyeinhand.harvest import settings, tracking
from eyeinhand.harvest.ports import Features
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.experiment import look_at

PROVOKE = {"camera": {"exposure_ms": 20.0, "noise_std": 0.03, "colour_gains": [0.6, 0.55, 0.5]},
           "fruit_colour": [0.42, 0.05, 0.04], "stem_colour": [0.55, 0.30, 0.22], "stem_radius_m": 0.012}


def provoked(data: dict) -> dict:
    data = dict(data, name=f"{data.get('name', 'scene')}_provoked", camera=PROVOKE["camera"])
    data["plant"] = dict(data["plant"], stem_colour=PROVOKE["stem_colour"], stem_radius_m=PROVOKE["stem_radius_m"])
    target = next((k for k, f in enumerate(data["fruits"]) if f.get("target")), 0)
    data["fruits"] = [dict(f, colour=PROVOKE["fruit_colour"]) if k == target else f
                      for k, f in enumerate(data["fruits"])]
    return data


def check(scene: Scene, frames: int, detector, cfg: dict) -> dict:
    with contextlib.redirect_stdout(io.StringIO()):
        sim = Simulator(scene)
    fruit = np.asarray(scene.fruits[scene.target_index].position, float)
    home = np.asarray(scene.robot_home[:3], float)
    direction = (fruit - home) / np.linalg.norm(fruit - home)
    counts = {"scene": scene.name, "frames": 0, "found": 0, "wrong": 0, "wrong_refused": 0, "false_refusals": 0,
              "wrong_labels": {}}
    reference = None
    try:
        for distance in np.linspace(0.45, 0.11, frames):
            eye = fruit - distance * direction
            rgb, labels = evaluate.sim_labels(sim, look_at(eye, fruit))
            rgb = sim.renderer.effects(rgb, sim.exposure_ms, sim.noise_std, scene.camera.colour_gains)
            blob = detector.detect(rgb, want_masks=True)
            counts["frames"] += 1
            if not (blob.found and blob.size_px >= cfg["min_fruit_area_px"]):
                reference = None
                continue
            counts["found"] += 1
            label = int(np.bincount(labels[blob.mask], minlength=len(evaluate.NAMES)).argmax())
            features = Features(0.0, True, blob.cog_x, blob.cog_y, blob.size_px, tuple(blob.bbox),
                                blob.image_width, blob.image_height)
            refused = tracking.jump(reference, features, cfg) is not None
            if label != evaluate.FRUIT:
                counts["wrong"] += 1
                counts["wrong_refused"] += refused
                name = evaluate.NAMES[label]
                counts["wrong_labels"][name] = counts["wrong_labels"].get(name, 0) + 1
            elif refused:
                counts["false_refusals"] += 1
            if not refused:
                reference = features
    finally:
        sim.close()
    return counts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+", help="scene YAML files")
    parser.add_argument("--frames", type=int, default=60, help="frames per approach (default 60)")
    parser.add_argument("--provoke", action="store_true", help="also run each scene as the issue's dim-light case")
    args = parser.parse_args(argv)
    detector = default_detector()
    detector.prepare()
    cfg = settings.defaults()
    totals = {"frames": 0, "found": 0, "wrong": 0, "wrong_refused": 0, "false_refusals": 0}
    for path in args.scenes:
        data = load_yaml(path)
        for variant in ([data, provoked(data)] if args.provoke else [data]):
            counts = check(Scene.from_dict(variant, source=path), args.frames, detector, cfg)
            print(json.dumps(counts), flush=True)
            for key in totals:
                totals[key] += counts[key]
    print(json.dumps({"totals": totals}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
