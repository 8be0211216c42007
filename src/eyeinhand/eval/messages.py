"""Message -> scoring records, duck-typed so that rospy messages and rosbags-deserialised ones both work."""
from __future__ import annotations

import json

import numpy as np

from eyeinhand.eval.cycle_score import FeatureSample, StateEvent, TruthSample
from eyeinhand.eval.plant_score import HarvestEvent, MappedFruit
from eyeinhand.geometry import pose_matrix

STATE_TOPIC = "/application_control_node/current_state"
TRUTH_TOPIC = "/sim/ground_truth"
CAMERA_INFO_TOPIC = "/camera/camera_info"
SERVO_RESULT_TOPIC = "/application_control_node/servo_result"
FEATURES_TOPIC = "/fruit_detection_node/features"
RUN_INFO_TOPIC = "/eyeinhand_harvest/run_info"  # std_msgs/String JSON (latched): scene, seed, strategy, push_cm
HARVEST_EVENTS_TOPIC = "/sim/harvest_events"    # std_msgs/String JSON: each call of the simulator's harvest action
WORLD_MAP_TOPIC = "/world_model/map"             # eyeinhand/WorldMap (latched): the plant's map after each change


def stamp_s(header) -> float:
    stamp = header.stamp
    secs = getattr(stamp, "secs", getattr(stamp, "sec", 0))
    nsecs = getattr(stamp, "nsecs", getattr(stamp, "nanosec", 0))
    return float(secs) + 1e-9 * float(nsecs)


def state_event(msg) -> StateEvent:
    """eyeinhand/State -> StateEvent."""
    return StateEvent(stamp_s(msg.header), str(msg.name), str(msg.description))


def truth_sample(msg) -> TruthSample:
    """eyeinhand/SimGroundTruth -> TruthSample."""
    c, p, q = msg.fruit_centre, msg.camera_pose.position, msg.camera_pose.orientation
    pose = pose_matrix([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])
    return TruthSample(stamp_s(msg.header), np.array([c.x, c.y, c.z]), float(msg.fruit_radius), pose,
                       bool(msg.stem_contact), float(msg.visible_fraction))


def feature_sample(msg) -> FeatureSample:
    """eyeinhand/FruitFeatures -> FeatureSample."""
    return FeatureSample(stamp_s(msg.header), bool(msg.found), int(msg.size_px))


def focal_lengths(msg) -> tuple[float, float]:
    """sensor_msgs/CameraInfo -> (fx, fy)."""
    k = list(msg.K if hasattr(msg, "K") else msg.k)
    return float(k[0]), float(k[4])


def servo_result(msg) -> dict | None:
    """std_msgs/String JSON of the application's ~servo_result -> dict (None if unreadable)."""
    try:
        value = json.loads(msg.data)
    except (TypeError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def harvest_event(msg) -> HarvestEvent | None:
    """std_msgs/String JSON of /sim/harvest_events -> HarvestEvent (None if unreadable)."""
    try:
        d = json.loads(msg.data)
        return HarvestEvent(float(d["time_s"]), None if d["fruit"] is None else int(d["fruit"]), str(d["kind"]),
                            float(d["lateral_m"]), float(d["distance_m"]), bool(d["detached"]))
    except (TypeError, ValueError, KeyError):
        return None


def world_map(msg) -> tuple[float, list[MappedFruit]]:
    """eyeinhand/WorldMap -> (its stamp, s; its fruits)."""
    return stamp_s(msg.header), [MappedFruit(int(f.id), np.array([f.position.x, f.position.y, f.position.z]),
                                             str(f.ripeness), str(f.status)) for f in msg.fruits]
