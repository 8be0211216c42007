"""Score one whole-plant session (issue 14) from ground truth: the scene, the harvest events, the map.

The records: the state trace (:class:`~eyeinhand.eval.cycle_score.StateEvent`, the session is the
cycle from its start event to the next Ready), the simulator's harvest events (``/sim/harvest_events``:
each call of the harvest action, with the fruit nearest the optical axis and whether it came off), its
ground truth samples (stem contact) and the world model's map as the session left it (:func:`session_map`:
the last map message stamped at or before the session's end). Definitions:

* ``fruits_ripe``: red fruits on the plant at this visit (the ones picked on earlier visits are gone);
* ``reachable``: a fruit is reachable when, for some approach within +-``REACH_AZIMUTH_DEG`` of the
  straight-on one (horizontal, from the scene's home pose, else the right shoulder, to the fruit; every
  ``REACH_STEP_DEG``), the robot's IK
  reaches the camera ``REACH_STANDOFF_M`` from the fruit's surface, looking at its centre, and the
  camera's straight path from ``REACH_START_M`` to there keeps ``REACH_CLEARANCE_M`` from the pole and
  from every other fruit on the plant. This is the scorer's own, generous test, not the session's;
* ``fruits_harvested``: ripe fruits the harvest action detached in this session; ``harvest_rate``:
  those over the ripe reachable fruits (None without any);
* ``unripe_attempts``: harvest actions whose nearest fruit was green within ``ATTEMPT_LATERAL_M`` of the
  optical axis (an approach that ended at an unripe fruit), detached or not;
* ``stem_contacts``: ground-truth samples of the session that start a contact with a hard obstacle (the
  pole or a peduncle), i.e. contact episodes;
* ``map_error_mm_*``: the fruits on the plant paired one to one with the map's fruits
  (:func:`eyeinhand.world.score.score_map`, within config/world_model.yaml's ``score_gate_m``); median
  and p90 of the paired distances; ``fruits_unmapped`` the fruits without a pair, ``false_fruits`` the
  map fruits without one;
* ``harvested_again``: fruits picked on an earlier visit whose map record (paired alike with where it
  hung) is not ``harvested`` any more at the end (a session that selects a fruit marks it ``attempted``);
* ``time_per_fruit_s_*``: sim time from the session's start (its scan included) to the first harvest,
  and from each harvest to the next; ``session_time_s``: the session's start to its Ready.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from eyeinhand.eval.cycle_score import StateEvent, TruthSample, cycle_end, cycle_start
from eyeinhand.world.score import scene_truth, score_map

REACH_AZIMUTH_DEG = 45.0
REACH_STEP_DEG = 5.0
REACH_STANDOFF_M = 0.04
REACH_START_M = 0.20
REACH_CLEARANCE_M = 0.01
ATTEMPT_LATERAL_M = 0.03


@dataclass(frozen=True)
class HarvestEvent:
    """One call of the simulator's harvest action (/sim/harvest_events)."""

    time_s: float
    fruit: int | None
    kind: str
    lateral_m: float
    distance_m: float
    detached: bool


@dataclass(frozen=True)
class MappedFruit:
    """One fruit of the world model's map at the end of the session."""

    id: int
    position: np.ndarray
    ripeness: str
    status: str


def _segment_point_distance(a, b, p) -> float:
    a, b, p = (np.asarray(v, float) for v in (a, b, p))
    ab = b - a
    s = float(np.clip(np.dot(p - a, ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(a + s * ab - p))


def reference_point(scene) -> np.ndarray:
    """Where the straight-on approaches come from: the scene's robot_home, else the right shoulder (base, m)."""
    if scene.robot_home is not None:
        return np.asarray(scene.robot_home[:3], float)
    from eyeinhand import config

    return np.array([*config.defaults("application_control")["approach_origin_m"][:2], 0.0])


def reachable_fruits(scene, home_camera_position, kinematics) -> list[bool]:
    """Which fruits of ``scene`` are reachable (the module docstring's test), by scene index; the approaches
    are straight-on from ``home_camera_position``."""
    from eyeinhand.geometry import matrix_to_quat
    from eyeinhand.harvest.geometry import camera_looking_at

    pole = np.asarray(scene.plant.position, float)
    on_plant = [i for i in range(len(scene.fruits)) if i not in scene.harvested]
    out = []
    for index, fruit in enumerate(scene.fruits):
        centre = np.asarray(fruit.position, float)
        radius = 0.5 * fruit.diameter_m
        straight = centre[:2] - np.asarray(home_camera_position, float)[:2]
        straight /= max(np.linalg.norm(straight), 1e-9)
        ok = False
        steps = int(round(REACH_AZIMUTH_DEG / REACH_STEP_DEG))
        for k in sorted(range(-steps, steps + 1), key=abs):
            a = math.radians(k * REACH_STEP_DEG)
            d = np.array([straight[0] * math.cos(a) - straight[1] * math.sin(a),
                          straight[0] * math.sin(a) + straight[1] * math.cos(a), 0.0])
            start, end = centre - REACH_START_M * d, centre - (radius + REACH_STANDOFF_M) * d
            # the pole: the horizontal distance of the path from the stem axis
            if _segment_point_distance(start[:2], end[:2], pole[:2]) < scene.plant.stem_radius_m + REACH_CLEARANCE_M:
                continue
            if any(_segment_point_distance(start, end, scene.fruits[j].position)
                   < 0.5 * scene.fruits[j].diameter_m + REACH_CLEARANCE_M for j in on_plant if j != index):
                continue
            camera = camera_looking_at(end, centre)
            if kinematics.ik(camera[:3, 3], matrix_to_quat(camera[:3, :3]), link="eih_camera_optical").valid:
                ok = True
                break
        out.append(ok and index not in scene.harvested)
    return out


def session_end_s(states: Sequence[StateEvent], requested_s: float | None = None) -> float | None:
    """The stamp of the Ready that ends the session (:func:`score_session`'s), None while it has not ended."""
    first = cycle_start(states, requested_s)
    end = cycle_end(states, first) if first is not None else None
    return states[end].time_s if end is not None else None


def session_map(maps: Sequence[tuple[float, list[MappedFruit]]], states: Sequence[StateEvent],
                requested_s: float | None = None) -> list[MappedFruit]:
    """The map as the session left it: of the world model's map messages (stamp s, fruits), in the order they
    came, the last one stamped at or before the session's end (:func:`session_end_s`); the last one of all
    while the session has not ended; none without any."""
    end = session_end_s(states, requested_s)
    before = [fruits for stamp, fruits in maps if end is None or stamp <= end]
    return before[-1] if before else []


def _percentile(values: Sequence[float], q: float) -> float | None:
    return round(float(np.percentile(values, q)), 2) if len(values) else None


def score_session(scene, reachable: Sequence[bool], states: Sequence[StateEvent], events: Sequence[HarvestEvent],
                  truth: Sequence[TruthSample], mapped: Sequence[MappedFruit],
                  requested_s: float | None = None) -> dict:
    """The session's score (the module docstring's definitions) and a per-fruit list."""
    first = cycle_start(states, requested_s)
    end = cycle_end(states, first) if first is not None else None
    t0 = states[first].time_s if first is not None else math.nan
    t1 = states[end].time_s if end is not None else math.inf
    session = [] if first is None else states[first:] if end is None else states[first:end + 1]
    events = [e for e in events if t0 <= e.time_s <= t1]
    on_plant = [i for i in range(len(scene.fruits)) if i not in scene.harvested]
    ripe = [i for i in on_plant if scene.fruits[i].kind == "red"]
    reachable_ripe = [i for i in ripe if reachable[i]]
    harvested = {e.fruit: e.time_s for e in events if e.detached and e.fruit is not None}
    harvested_ripe = sorted(i for i in harvested if scene.fruits[i].kind == "red")
    unripe = [e for e in events if e.fruit is not None and scene.fruits[e.fruit].kind == "green"
              and (e.detached or e.lateral_m <= ATTEMPT_LATERAL_M)]
    contacts, before = 0, False
    for sample in truth:
        if t0 <= sample.time_s <= t1:
            contacts += sample.stem_contact and not before
            before = sample.stem_contact
    status = {m.id: m.status for m in mapped}
    paired = score_map(mapped, scene_truth(scene, on_plant))
    fruits = []
    for pair in paired.fruits:
        i = pair.index
        fruits.append({"index": i, "kind": scene.fruits[i].kind, "position": [round(v, 4) for v in pair.truth_m],
                       "reachable": bool(reachable[i]), "harvested": i in harvested,
                       "harvest_time_s": round(harvested[i] - t0, 2) if i in harvested else None,
                       "map_id": pair.fruit_id, "map_status": status.get(pair.fruit_id),
                       "map_ripeness": pair.ripeness,
                       "map_error_mm": None if pair.error_mm is None else round(pair.error_mm, 1)})
    picked = score_map(mapped, scene_truth(scene, scene.harvested)).fruits if scene.harvested else ()
    again = sum(p.fruit_id is not None and status[p.fruit_id] != "harvested" for p in picked)
    times, last = [], t0
    for t in sorted(harvested.values()):
        times.append(t - last)
        last = t
    complete = end is not None and not any(s.name == "Error" for s in session)
    return {
        "fruits_on_plant": len(on_plant),
        "fruits_ripe": len(ripe),
        "fruits_ripe_reachable": len(reachable_ripe),
        "fruits_harvested": len(harvested_ripe),
        "harvest_rate": round(len(set(harvested_ripe) & set(reachable_ripe)) / len(reachable_ripe), 3)
        if reachable_ripe else None,
        "harvested_unreachable": len(set(harvested_ripe) - set(reachable_ripe)),
        "unripe_attempts": len(unripe),
        "harvest_actions": len(events),
        "stem_contacts": int(contacts),
        "map_error_mm_median": _percentile(paired.errors_mm, 50),
        "map_error_mm_p90": _percentile(paired.errors_mm, 90),
        "fruits_unmapped": len(paired.missed),
        "false_fruits": len(paired.false_ids),
        "map_fruits": len(mapped),
        "harvested_again": again,
        "time_per_fruit_s": [round(t, 2) for t in times],
        "time_per_fruit_s_median": _percentile(times, 50),
        "session_time_s": round(t1 - t0, 2) if end is not None else None,
        "complete": complete,
        "failure": next((s.description for s in session if s.name == "Error"), None) if session else
        "the session never started",
        "states": [[s.name, round(s.time_s - t0, 2)] for s in session],  # lists, as its JSON reads back
        "fruits": fruits,
    }
