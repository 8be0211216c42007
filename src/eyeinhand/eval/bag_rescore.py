"""Re-scoring a recorded harvest cycle offline from a ROS 1 bag, read with rosbags (no ROS needed),
and the ``eyeinhand score BAG`` command that prints it.

``eyeinhand harvest --record FILE.bag`` records the topics used here; :func:`score_bag` feeds them
to :func:`eyeinhand.eval.cycle_score.score_cycle`, exactly as the live run does (same records, same
function), so the offline score equals the live one (except ``wall_time_s``, which a bag does not hold).

``eyeinhand score BAG`` prints the keys of ``eyeinhand harvest --json`` except the wall-clock ones
(``wall_time_s``, ``total_wall_time_s``) and the run's CPU time (``cpu_s``), which a bag does not hold.
Exit status 0 for a successful cycle, 1 for a failed one; a bag that cannot be scored (missing, not a
bag, no harvest topics) is one line on stderr and a non-zero status.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from eyeinhand.errors import InputError
from eyeinhand.eval import messages
from eyeinhand.eval.cycle_score import score_cycle

TOPICS = (messages.STATE_TOPIC, messages.TRUTH_TOPIC, messages.CAMERA_INFO_TOPIC, messages.SERVO_RESULT_TOPIC,
          messages.FEATURES_TOPIC, messages.RUN_INFO_TOPIC)
# a bag without these cannot be scored (camera_info only when fx, fy are not given; servo_result is optional)
REQUIRED_TOPICS = (messages.STATE_TOPIC, messages.TRUTH_TOPIC, messages.FEATURES_TOPIC)
WALL_CLOCK_KEYS = ("wall_time_s", "total_wall_time_s")


def read_records(path: str | Path):
    """(states, truth samples, (fx, fy) or None, servo result or None, feature samples, run info) from ``path``.

    ``run info`` is the JSON dict that ``eyeinhand harvest`` publishes on RUN_INFO_TOPIC (scene, seed,
    strategy, push_cm), or {"scene": <name in the ground truth>} for a bag without it.

    A bag lacking one of REQUIRED_TOPICS is an InputError naming them.
    """
    from rosbags.rosbag1 import Reader, ReaderError
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no bag file {path}")
    store = get_typestore(Stores.ROS1_NOETIC)
    states, truth, focal, servo, features, info = [], [], None, None, [], None
    scene = None
    try:
        with Reader(path) as reader:
            connections = [c for c in reader.connections if c.topic in TOPICS]
            missing = [t for t in REQUIRED_TOPICS if not any(c.topic == t for c in connections)]
            if missing:
                raise InputError(f"{path}: not a harvest recording: no {', '.join(missing)} in the bag")
            for conn in connections:
                if conn.msgtype not in store.types:
                    store.register(get_types_from_msg(conn.msgdef, conn.msgtype))
            for conn, _, raw in reader.messages(connections=connections):
                msg = store.deserialize_ros1(raw, conn.msgtype)
                if conn.topic == messages.STATE_TOPIC:
                    states.append(messages.state_event(msg))
                elif conn.topic == messages.TRUTH_TOPIC:
                    truth.append(messages.truth_sample(msg))
                    scene = scene or str(msg.scene)
                elif conn.topic == messages.SERVO_RESULT_TOPIC:
                    servo = messages.servo_result(msg)
                elif conn.topic == messages.FEATURES_TOPIC:
                    features.append(messages.feature_sample(msg))
                elif conn.topic == messages.RUN_INFO_TOPIC:
                    info = messages.servo_result(msg)  # the same JSON-dict decoding
                elif focal is None:
                    focal = messages.focal_lengths(msg)
    except ReaderError as err:
        raise InputError(f"cannot read bag {path}: {err}") from None
    if info is None:  # recorded before run_info existed: the scene from the ground truth, the strategy from the states
        names = {s.name for s in states}
        strategy = "look-and-move" if "LookAndMove" in names else "servo" if "VisualServo" in names else None
        info = {"scene": scene, "strategy": strategy}
    return states, truth, focal, servo, features, info


def score_bag(path: str | Path, fx: float | None = None, fy: float | None = None, run_info: bool = False) -> dict:
    """The score of the first cycle recorded in the bag (with ``run_info``: plus scene, seed, strategy, push_cm)."""
    states, truth, focal, servo, features, info = read_records(path)
    if fx is None or fy is None:
        if focal is None:
            raise InputError(f"{path}: no {messages.CAMERA_INFO_TOPIC} recorded; pass fx and fy")
        fx, fy = focal
    out = score_cycle(states, truth, fx, fy, features=features)
    out["servo_result"] = servo
    if run_info:
        for key in ("scene", "seed", "strategy", "push_cm"):
            out[key] = info.get(key)
    return out


# --- eyeinhand score BAG ---------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="BAG", help="a .bag recorded by eyeinhand harvest --record")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def score(path: str) -> dict:
    """The offline result of the bag at ``path`` (InputError for a missing, unreadable or foreign bag)."""
    result = score_bag(path, run_info=True)
    for key in WALL_CLOCK_KEYS:
        result.pop(key, None)
    result["bag"] = str(Path(path).resolve())
    return result


def run(args: argparse.Namespace) -> int:
    from eyeinhand.eval.harvest import summary_lines

    result = score(args.bag)
    if args.json:
        print(json.dumps(result))
    else:
        print("\n".join(summary_lines({**result, "wall_time_s": None})))
    return 0 if result["success"] else 1
