"""Scoring of one harvest cycle from the state trace and ground truth."""
from __future__ import annotations

import numpy as np

from eyeinhand.eval.cycle_score import StateEvent, TruthSample, final_errors, score_cycle
from eyeinhand.geometry import pose_matrix

# camera looking along base +x (optical z = base x, x = -y, y = -z)
CAM_ROT = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def camera_at(x, y, z):
    pose = np.eye(4)
    pose[:3, :3] = CAM_ROT
    pose[:3, 3] = [x, y, z]
    return pose


def trace(*names_times):
    return [StateEvent(t, n, d) for n, t, d in names_times]


def truth(t, cam, fruit=(1.10, -0.50, 0.20), contact=False):
    return TruthSample(t, np.array(fruit), 0.045, cam, contact)


CYCLE = trace(("ColdBoot", 0.0, ""), ("Ready", 1.0, ""), ("MoveToHome", 2.0, ""), ("ScanPlant", 5.0, ""),
              ("VisualServo", 12.0, ""), ("Ready", 25.5, ""))


def test_final_errors_geometry():
    cam = camera_at(1.02, -0.497, 0.196)
    e = final_errors(cam, [1.10, -0.50, 0.20], 0.045, 517.0, 517.0)
    assert np.isclose(e["lateral_error_m"], 0.005)
    assert np.isclose(e["stop_distance_m"], np.hypot(0.08, 0.005) - 0.045)
    assert np.isclose(e["pixel_error_px"], 517.0 * 0.005 / 0.08)
    assert np.isclose(e["depth_m"], 0.08)


def test_successful_cycle():
    samples = [truth(10.0, camera_at(0.7, -0.5, 0.2)), truth(25.4, camera_at(1.02, -0.497, 0.196)),
               truth(40.0, camera_at(0.5, -0.5, 0.2))]
    out = score_cycle(CYCLE, samples, 517.0, 517.0, wall_time_s=30.0)
    assert out["success"] and out["reached"] and out["failure"] is None
    assert out["cycle_time_s"] == 23.5
    assert out["lateral_error_mm"] == 5.0 and out["stop_distance_mm"] == 35.16
    assert out["states"] == [["MoveToHome", 3.0], ["ScanPlant", 7.0], ["VisualServo", 13.5]]


def test_lateral_error_stop_distance_and_contact_fail():
    far = [truth(25.4, camera_at(0.9, -0.48, 0.2))]
    out = score_cycle(CYCLE, far, 517.0, 517.0)
    assert not out["success"] and "lateral error 20.0 mm" in out["failure"] and "stop distance" in out["failure"]
    touching = [truth(20.0, camera_at(1.0, -0.5, 0.2), contact=True), truth(25.4, camera_at(1.02, -0.5, 0.2))]
    out = score_cycle(CYCLE, touching, 517.0, 517.0)
    assert not out["success"] and out["failure"] == "contact with the stem"


def test_error_path_and_unfinished_cycles():
    errored = trace(("Ready", 1.0, ""), ("MoveToHome", 2.0, ""), ("ScanPlant", 5.0, ""), ("VisualServo", 9.0, ""),
                    ("Error", 12.0, "VisualServo: no fruit features for 0.6 s"), ("Ready", 12.1, ""))
    out = score_cycle(errored, [truth(12.0, camera_at(0.8, -0.5, 0.2))], 517.0, 517.0)
    assert not out["success"] and not out["reached"]
    assert out["failure"].startswith("Error: VisualServo: no fruit features")
    out = score_cycle(errored[:4], [], 517.0, 517.0)
    assert out["failure"] == "cycle did not return to Ready (last state VisualServo)"
    assert score_cycle(trace(("ColdBoot", 0.0, "")), [], 517.0, 517.0)["failure"].startswith("no cycle started")


def test_pose_helpers_used_by_scoring_agree():
    cam = pose_matrix([1, 2, 3], [0, 0, 0, 1])
    assert np.isclose(final_errors(cam, [1, 2, 3.5], 0.045, 500, 500)["stop_distance_m"], 0.455)
