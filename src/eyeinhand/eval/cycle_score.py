"""Score one harvest cycle from the state trace and the simulator's ground truth: the records
(:class:`StateEvent`, :class:`TruthSample`, :class:`FeatureSample`) and :func:`score_cycle`.

The same function scores a live run (``eyeinhand harvest``) and a recorded rosbag
(:func:`eyeinhand.eval.bag_rescore.score_bag`), so both give identical numbers for the same messages.
The cycle is the one started by the request at ``requested_s`` when that is given (the live run,
:mod:`eyeinhand.eval.cycle_watch`), else the first in the trace (a bag).

Definitions (camera = the eye-in-hand optical frame, fruit = the target fruit as a sphere):

* ``lateral_error_mm``: distance from the fruit centre to the camera's optical axis at the end;
* ``stop_distance_mm``: camera origin to the fruit surface (centre distance minus radius);
* ``pixel_error_px``: the fruit centre's projection to the principal point, px;
* ``cycle_time_s``: sim time from leaving Ready (start) to returning to Ready;
* ``fruit_displacement_mm``: how far the fruit centre moved (a scene push) between the first ground
  truth of the cycle and the end of the cycle (largest distance), mm;
* ``detected_scan``: the fruit detector found the fruit (``found`` and ``size_px >=
  min_fruit_area_px`` of config/application_control.yaml, ScanPlant's own criterion) in at least one
  frame stamped while the cycle's first ScanPlant was active (entry to exit);
* ``detected_home``: the same, restricted to the frames taken at the home pose before the scan moved:
  stamped from ``HOME_LEAD_S`` before that ScanPlant entry to its exit, with the ground-truth camera
  (the sample nearest the frame's stamp, at most ``TRUTH_GAP_S`` away) within ``HOME_TOLERANCE_M``
  and ``HOME_TOLERANCE_DEG`` of its pose at the ScanPlant entry (the arm has reached home by then;
  the first scan waypoint is the home view itself). Both are None when no frames were recorded or
  the cycle never reached ScanPlant;
* success: the cycle reached the fruit (its approach state, VisualServo or LookAndMove, ended in
  "goal reached"), lateral error
  <= 10 mm, stop distance in [0, 60] mm, and no contact with the stem during the cycle.
"""
from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

MAX_LATERAL_MM = 10.0
STOP_RANGE_MM = (0.0, 60.0)
APPROACH_STATES = ("VisualServo", "LookAndMove")  # servo or look-and-move: scored alike
HOME_LEAD_S = 0.5
HOME_TOLERANCE_M = 0.005
HOME_TOLERANCE_DEG = 1.0
TRUTH_GAP_S = 0.1


@dataclass(frozen=True)
class StateEvent:
    time_s: float
    name: str
    description: str = ""


@dataclass(frozen=True)
class TruthSample:
    time_s: float
    fruit_centre: np.ndarray       # base, m
    fruit_radius_m: float
    camera_pose: np.ndarray        # 4x4 base_T_camera_optical
    stem_contact: bool
    visible_fraction: float = float("nan")


@dataclass(frozen=True)
class FeatureSample:
    time_s: float                  # stamp of the image the features were computed on
    found: bool
    size_px: int


def _nearest(truth: Sequence[TruthSample], times: list[float], t: float) -> TruthSample | None:
    k = bisect.bisect_left(times, t)
    best = min((j for j in (k - 1, k) if 0 <= j < len(truth)), key=lambda j: abs(times[j] - t), default=None)
    return truth[best] if best is not None and abs(times[best] - t) <= TRUTH_GAP_S else None


def viewpoint_detections(states: Sequence[StateEvent], truth: Sequence[TruthSample],
                         features: Sequence[FeatureSample] | None, min_area_px: int,
                         start: int = 0) -> tuple[bool | None, bool | None]:
    """(detected_home, detected_scan) of the first ScanPlant at or after ``states[start]`` (see the module doc)."""
    if not features:
        return None, None
    scan = next((i for i in range(start, len(states)) if states[i].name == "ScanPlant"), None)
    if scan is None:
        return None, None
    t_in = states[scan].time_s
    t_out = states[scan + 1].time_s if scan + 1 < len(states) else math.inf
    seen = [f for f in features if f.found and f.size_px >= min_area_px]
    detected_scan = any(t_in <= f.time_s < t_out for f in seen)
    times = [s.time_s for s in truth]
    home = _nearest(truth, times, t_in)
    detected_home = False
    if home is not None:
        cos_tol = math.cos(math.radians(HOME_TOLERANCE_DEG))
        for f in seen:
            if not t_in - HOME_LEAD_S <= f.time_s < t_out:
                continue
            at = _nearest(truth, times, f.time_s)
            if at is None:
                continue
            shift = float(np.linalg.norm(at.camera_pose[:3, 3] - home.camera_pose[:3, 3]))
            cos_turn = (float(np.trace(home.camera_pose[:3, :3].T @ at.camera_pose[:3, :3])) - 1.0) / 2.0
            if shift <= HOME_TOLERANCE_M and cos_turn >= cos_tol:
                detected_home = True
                break
    return detected_home, detected_scan


def default_min_area_px() -> int:
    """ScanPlant's criterion for a fruit view: min_fruit_area_px of config/application_control.yaml."""
    from eyeinhand import config

    return int(config.defaults("application_control")["min_fruit_area_px"])


def final_errors(camera_pose: np.ndarray, fruit_centre, fruit_radius_m: float, fx: float, fy: float) -> dict:
    """Lateral error (m), stop distance (m), pixel error (px) of the camera relative to the fruit."""
    rot, origin = camera_pose[:3, :3], camera_pose[:3, 3]
    p = rot.T @ (np.asarray(fruit_centre, float) - origin)
    lateral = float(math.hypot(p[0], p[1]))
    stop = float(np.linalg.norm(p)) - fruit_radius_m
    pixel = float(math.hypot(fx * p[0] / p[2], fy * p[1] / p[2])) if p[2] > 1e-6 else float("inf")
    return {"lateral_error_m": lateral, "stop_distance_m": stop, "pixel_error_px": pixel, "depth_m": float(p[2])}


def cycle_start(states: Sequence[StateEvent], requested_s: float | None = None) -> int | None:
    """Index of a cycle's start event, or None: the first state other than Ready stamped at or after
    ``requested_s`` (the cycle started by that request), without it the first event leaving Ready."""
    if requested_s is None:
        return next((i for i in range(1, len(states))
                     if states[i - 1].name == "Ready" and states[i].name != "Ready"), None)
    return next((i for i, s in enumerate(states) if s.name != "Ready" and s.time_s >= requested_s), None)


def cycle_end(states: Sequence[StateEvent], start: int) -> int | None:
    """Index of the Ready that ends the cycle beginning at ``states[start]``, or None (still running)."""
    return next((i for i in range(start + 1, len(states)) if states[i].name == "Ready"), None)


def _round(value, digits):
    return None if value is None or not math.isfinite(value) else round(float(value), digits)


def score_cycle(states: Sequence[StateEvent], truth: Sequence[TruthSample], fx: float, fy: float,
                wall_time_s: float | None = None, features: Sequence[FeatureSample] | None = None,
                min_area_px: int | None = None, requested_s: float | None = None) -> dict:
    """The result of one cycle in ``states`` (JSON-ready dict, keys as documented by the CLI): the cycle
    whose start event is the first state other than Ready stamped at or after ``requested_s``, or without
    it the first cycle (the first event leaving Ready)."""
    states = sorted(states, key=lambda s: s.time_s)
    truth = sorted(truth, key=lambda s: s.time_s)
    features = sorted(features or [], key=lambda f: f.time_s)
    out = {"success": False, "reached": False, "lateral_error_mm": None, "stop_distance_mm": None,
           "pixel_error_px": None, "cycle_time_s": None, "wall_time_s": _round(wall_time_s, 2), "states": [],
           "failure": None, "stem_contact": None, "fruit_displacement_mm": None,
           "detected_home": None, "detected_scan": None}
    start = cycle_start(states, requested_s)
    if start is None:
        last = states[-1].name if states else "none"
        out["failure"] = f"no cycle started (last state {last})"
        return out
    end = cycle_end(states, start)
    out["detected_home"], out["detected_scan"] = viewpoint_detections(
        states[:end + 1] if end is not None else states, truth, features,
        default_min_area_px() if min_area_px is None else min_area_px, start)
    cycle = states[start:end + 1] if end is not None else states[start:]
    out["states"] = [[a.name, round(b.time_s - a.time_s, 3)] for a, b in zip(cycle, cycle[1:])]
    if end is None:
        out["failure"] = f"cycle did not return to Ready (last state {cycle[-1].name})"
        return out
    t0, t1 = states[start].time_s, states[end].time_s
    out["cycle_time_s"] = round(t1 - t0, 3)
    errors = [s for s in cycle if s.name == "Error"]
    out["reached"] = states[end - 1].name in APPROACH_STATES
    window = [s for s in truth if t0 <= s.time_s <= t1 + 1e-9]
    contact = any(s.stem_contact for s in window)
    out["stem_contact"] = contact
    if window:
        moved = max(float(np.linalg.norm(s.fruit_centre - window[0].fruit_centre)) for s in window)
        out["fruit_displacement_mm"] = _round(moved * 1000.0, 2)
    before = [s for s in truth if s.time_s <= t1 + 1e-9]
    final = before[-1] if before else None
    if final is not None:
        e = final_errors(final.camera_pose, final.fruit_centre, final.fruit_radius_m, fx, fy)
        out["lateral_error_mm"] = _round(e["lateral_error_m"] * 1000.0, 2)
        out["stop_distance_mm"] = _round(e["stop_distance_m"] * 1000.0, 2)
        out["pixel_error_px"] = _round(e["pixel_error_px"], 2)
    problems = []
    if errors:
        problems.append("Error: " + (errors[-1].description or "unknown cause"))
    if not out["reached"]:
        problems.append(f"the fruit was not reached (cycle ended from {states[end - 1].name})")
    if final is None:
        problems.append("no ground truth received")
    else:
        if out["lateral_error_mm"] is None or out["lateral_error_mm"] > MAX_LATERAL_MM:
            problems.append(f"lateral error {out['lateral_error_mm']} mm > {MAX_LATERAL_MM:.0f} mm")
        stop = out["stop_distance_mm"]
        if stop is None or not (STOP_RANGE_MM[0] <= stop <= STOP_RANGE_MM[1]):
            problems.append(f"stop distance {stop} mm outside [{STOP_RANGE_MM[0]:.0f}, {STOP_RANGE_MM[1]:.0f}] mm")
    if contact:
        problems.append("contact with the stem")
    out["success"] = not problems
    out["failure"] = "; ".join(problems) if problems else None
    return out
