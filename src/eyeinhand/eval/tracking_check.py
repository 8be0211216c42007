"""Target tracking on rendered approaches: does VisualServo's gate (harvest/tracking.py) refuse exactly the jumps?

For each scene, the hand camera is rendered (with the scene's exposure, colour gains and noise) at
``frames`` poses on the straight line from 0.45 m to 0.11 m before the target fruit (the servo's
approach; 60 frames are ~5.8 mm apart, about 4x the travel between two frames at the paper's
0.03 m/s and 20 Hz, so the gate sees larger changes than in a harvest). The detector of
config/fruit_detection.yaml gives the largest region, the simulator's segmentation buffer says what
it is (the label most of its pixels carry), and the gate of config/application_control.yaml compares
each frame with the last one it accepted, as VisualServo does. A frame without the fruit (a leaf in
front of the camera) ends the track: the servo would hold there, while the line here goes on, so the
next frame with the fruit starts a new one.

Counted per scene: frames whose largest region is not the target fruit (``wrong``), of these the ones
the gate refused (``wrong_refused``), and frames the gate refused while the region was the target
(``false_refusals``). :func:`provoked` turns a scene into the issue's case: dim light, a short
exposure, more noise, a darker red fruit and a reddish stem.

:func:`check` scores one scene; bench/check_tracking.py is its command line.
"""
from __future__ import annotations

import contextlib
import io

import numpy as np

from eyeinhand.detection import evaluate
from eyeinhand.harvest import tracking
from eyeinhand.harvest.ports import Features
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.experiment import look_at

PROVOKE = {"camera": {"exposure_ms": 20.0, "noise_std": 0.03, "colour_gains": [0.6, 0.55, 0.5]},
           "fruit_colour": [0.42, 0.05, 0.04], "stem_colour": [0.55, 0.30, 0.22], "stem_radius_m": 0.012}


def provoked(data: dict) -> dict:
    """The scene data as the issue's case: dim light, short exposure, more noise, darker fruit, reddish stem."""
    data = dict(data, name=f"{data.get('name', 'scene')}_provoked", camera=PROVOKE["camera"])
    data["plant"] = dict(data["plant"], stem_colour=PROVOKE["stem_colour"], stem_radius_m=PROVOKE["stem_radius_m"])
    target = next((k for k, f in enumerate(data["fruits"]) if f.get("target")), 0)
    data["fruits"] = [dict(f, colour=PROVOKE["fruit_colour"]) if k == target else f
                      for k, f in enumerate(data["fruits"])]
    return data


def check(scene: Scene, frames: int, detector, cfg: dict) -> dict:
    """The counts of one scene's approach (see the module docstring); ``cfg``: the application's settings."""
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
