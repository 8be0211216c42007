"""Message -> scoring records, duck-typed so that rospy messages and rosbags-deserialised ones both work."""
from __future__ import annotations

import numpy as np

from eyeinhand.eval.cycle_score import FeatureSample, StateEvent, TruthSample
from eyeinhand.geometry import pose_matrix

STATE_TOPIC = "/application_control_node/current_state"
TRUTH_TOPIC = "/sim/ground_truth"
CAMERA_INFO_TOPIC = "/camera/camera_info"
SERVO_RESULT_TOPIC = "/application_control_node/servo_result"
FEATURES_TOPIC = "/fruit_detection_node/features"
RUN_INFO_TOPIC = "/eyeinhand_harvest/run_info"  # std_msgs/String JSON (latched): scene, seed, strategy, push_cm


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
    import json

    try:
        value = json.loads(msg.data)
    except (TypeError, ValueError):
        return None
    return value if isinstance(value, dict) else None
