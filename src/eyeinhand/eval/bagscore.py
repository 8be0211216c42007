"""Score a recorded harvest cycle offline from a ROS 1 bag, read with rosbags (no ROS needed).

``eyeinhand harvest --record FILE.bag`` records the topics used here; :func:`score_bag` feeds them
to :func:`eyeinhand.eval.scoring.score_cycle`, exactly as the live run does (same records, same
function), so the offline score equals the live one (except ``wall_time_s``, which a bag does not hold).
"""
from __future__ import annotations

from pathlib import Path

from eyeinhand.errors import InputError
from eyeinhand.eval import messages
from eyeinhand.eval.scoring import score_cycle

TOPICS = (messages.STATE_TOPIC, messages.TRUTH_TOPIC, messages.CAMERA_INFO_TOPIC, messages.SERVO_RESULT_TOPIC)


def read_records(path: str | Path):
    """(state events, truth samples, (fx, fy) or None, last servo result or None) from the bag at ``path``."""
    from rosbags.rosbag1 import Reader, ReaderError
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no bag file {path}")
    store = get_typestore(Stores.ROS1_NOETIC)
    states, truth, focal, servo = [], [], None, None
    try:
        with Reader(path) as reader:
            connections = [c for c in reader.connections if c.topic in TOPICS]
            for conn in connections:
                if conn.msgtype not in store.types:
                    store.register(get_types_from_msg(conn.msgdef, conn.msgtype))
            for conn, _, raw in reader.messages(connections=connections):
                msg = store.deserialize_ros1(raw, conn.msgtype)
                if conn.topic == messages.STATE_TOPIC:
                    states.append(messages.state_event(msg))
                elif conn.topic == messages.TRUTH_TOPIC:
                    truth.append(messages.truth_sample(msg))
                elif conn.topic == messages.SERVO_RESULT_TOPIC:
                    servo = messages.servo_result(msg)
                elif focal is None:
                    focal = messages.focal_lengths(msg)
    except ReaderError as err:
        raise InputError(f"cannot read bag {path}: {err}") from None
    return states, truth, focal, servo


def score_bag(path: str | Path, fx: float | None = None, fy: float | None = None) -> dict:
    """The score of the first cycle recorded in the bag."""
    states, truth, focal, servo = read_records(path)
    if fx is None or fy is None:
        if focal is None:
            raise InputError(f"{path}: no {messages.CAMERA_INFO_TOPIC} recorded; pass fx and fy")
        fx, fy = focal
    out = score_cycle(states, truth, fx, fy)
    out["servo_result"] = servo
    return out
