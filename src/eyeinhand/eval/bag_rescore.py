"""Re-scoring a recorded harvest cycle or plant session offline from a ROS 1 bag, read with rosbags (no ROS
needed), and the ``eyeinhand score BAG`` command that prints it.

``eyeinhand harvest --record FILE.bag`` records the topics used here; :func:`score_bag` feeds them
to :func:`eyeinhand.eval.cycle_score.score_cycle`, exactly as the live run does (same records, same
function), so the offline score equals the live one (except ``wall_time_s``, which a bag does not hold).
``eyeinhand harvest-plant --record DIR`` records one bag per visit (its run info says ``plant`` and holds
the visit's scene); :func:`score_plant_bag` feeds its states, ground truth, harvest events and map
messages to :func:`eyeinhand.eval.plant_score.score_session` as the live visit does.

``eyeinhand score BAG`` prints the keys of ``eyeinhand harvest --json`` (of ``harvest-plant --one-visit
--json`` for a plant bag) except the wall-clock ones (``wall_time_s``, ``total_wall_time_s``) and the
run's CPU time (``cpu_s``), which a bag does not hold. Exit status 0 for a successful cycle or a complete
session, 1 otherwise; a bag that cannot be scored (missing, not a bag, no harvest topics) is one line on
stderr and a non-zero status.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from eyeinhand.errors import InputError
from eyeinhand.eval import messages
from eyeinhand.eval.cycle_score import score_cycle

TOPICS = (messages.STATE_TOPIC, messages.TRUTH_TOPIC, messages.CAMERA_INFO_TOPIC, messages.SERVO_RESULT_TOPIC,
          messages.FEATURES_TOPIC, messages.RUN_INFO_TOPIC, messages.HARVEST_EVENTS_TOPIC, messages.WORLD_MAP_TOPIC)
# a bag without these cannot be scored (camera_info only when fx, fy are not given; servo_result is optional)
REQUIRED_TOPICS = (messages.STATE_TOPIC, messages.TRUTH_TOPIC, messages.FEATURES_TOPIC)
WALL_CLOCK_KEYS = ("wall_time_s", "total_wall_time_s")


def read_messages(path: str | Path, topics: tuple[str, ...] = TOPICS,
                  required: tuple[str, ...] = REQUIRED_TOPICS) -> dict[str, list]:
    """Every message of ``topics`` in ``path``, deserialised, by topic, in the bag's order (InputError for a
    missing or unreadable bag, or one lacking a topic of ``required``)."""
    from rosbags.rosbag1 import Reader, ReaderError
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no bag file {path}")
    store = get_typestore(Stores.ROS1_NOETIC)
    out: dict[str, list] = {topic: [] for topic in topics}
    try:
        with Reader(path) as reader:
            connections = [c for c in reader.connections if c.topic in topics]
            missing = [t for t in required if not any(c.topic == t for c in connections)]
            if missing:
                raise InputError(f"{path}: not a harvest recording: no {', '.join(missing)} in the bag")
            if not connections:
                return out  # (rosbags reads every connection when given none)
            for conn in connections:
                if conn.msgtype not in store.types:
                    store.register(get_types_from_msg(conn.msgdef, conn.msgtype))
            for conn, _, raw in reader.messages(connections=connections):
                out[conn.topic].append(store.deserialize_ros1(raw, conn.msgtype))
    except ReaderError as err:
        raise InputError(f"cannot read bag {path}: {err}") from None
    return out


def read_records(path: str | Path):
    """(states, truth samples, (fx, fy) or None, servo result or None, feature samples, run info) from ``path``.

    ``run info`` is the last JSON dict that ``eyeinhand harvest`` (or ``harvest-plant``) published on
    RUN_INFO_TOPIC (scene, seed, strategy, push_cm; a plant visit's: plant, visit, scene_data,
    requested_s), or {"scene": <name in the ground truth>} for a bag without it.

    A bag lacking one of REQUIRED_TOPICS is an InputError naming them.
    """
    bag = read_messages(path)
    states = [messages.state_event(m) for m in bag[messages.STATE_TOPIC]]
    truth = [messages.truth_sample(m) for m in bag[messages.TRUTH_TOPIC]]
    focal = next((messages.focal_lengths(m) for m in bag[messages.CAMERA_INFO_TOPIC]), None)
    servo = messages.servo_result(bag[messages.SERVO_RESULT_TOPIC][-1]) if bag[messages.SERVO_RESULT_TOPIC] else None
    features = [messages.feature_sample(m) for m in bag[messages.FEATURES_TOPIC]]
    info = messages.servo_result(bag[messages.RUN_INFO_TOPIC][-1]) if bag[messages.RUN_INFO_TOPIC] else None
    if info is None:  # recorded before run_info existed: the scene from the ground truth, the strategy from the states
        names = {s.name for s in states}
        strategy = "look-and-move" if "LookAndMove" in names else "servo" if "VisualServo" in names else None
        scene = str(bag[messages.TRUTH_TOPIC][0].scene) if bag[messages.TRUTH_TOPIC] else None
        info = {"scene": scene, "strategy": strategy}
    return states, truth, focal, servo, features, info


def score_plant_bag(path: str | Path) -> dict:
    """The score of the plant session recorded in the bag (``harvest-plant --one-visit --json``'s keys but the
    wall-clock ones); InputError for a bag that is no plant visit."""
    from eyeinhand.eval import plant_score
    from eyeinhand.sim.kinematics import Kinematics
    from eyeinhand.sim.scene import Scene

    bag = read_messages(path)
    info = messages.servo_result(bag[messages.RUN_INFO_TOPIC][-1]) if bag[messages.RUN_INFO_TOPIC] else None
    if not info or not info.get("plant") or not isinstance(info.get("scene_data"), dict):
        raise InputError(f"{path}: not a plant session recording (its run info has no plant scene)")
    scene = Scene.from_dict(info["scene_data"], source=f"{path}: run info scene")
    states = [messages.state_event(m) for m in bag[messages.STATE_TOPIC]]
    events = [e for m in bag[messages.HARVEST_EVENTS_TOPIC] if (e := messages.harvest_event(m)) is not None]
    truth = [messages.truth_sample(m) for m in bag[messages.TRUTH_TOPIC]]
    requested = info.get("requested_s")
    mapped = plant_score.session_map([messages.world_map(m) for m in bag[messages.WORLD_MAP_TOPIC]], states,
                                     requested)
    reachable = plant_score.reachable_fruits(scene, plant_score.reference_point(scene), Kinematics.from_urdf())
    result = plant_score.score_session(scene, reachable, states, events, truth, mapped, requested)
    result.update(scene=scene.name, seed=scene.seed, visit=scene.visit)
    return result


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
    parser.add_argument("bag", metavar="BAG", help="a .bag recorded by eyeinhand harvest --record or harvest-plant "
                        "--record")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def is_plant_bag(path: str | Path) -> bool:
    """Whether the bag at ``path`` records a plant session (its run info says so)."""
    infos = read_messages(path, (messages.RUN_INFO_TOPIC,), ())[messages.RUN_INFO_TOPIC]
    return bool(infos and (messages.servo_result(infos[-1]) or {}).get("plant"))


def score(path: str) -> dict:
    """The offline result of the bag at ``path`` (InputError for a missing, unreadable or foreign bag)."""
    result = score_plant_bag(path) if is_plant_bag(path) else score_bag(path, run_info=True)
    for key in WALL_CLOCK_KEYS:
        result.pop(key, None)
    result["bag"] = str(Path(path).resolve())
    return result


def run(args: argparse.Namespace) -> int:
    from eyeinhand.eval import harvest, plant

    result = score(args.bag)
    if args.json:
        print(json.dumps(result))
    elif "fruits_ripe" in result:
        print("\n".join(plant.summary_lines(result)))
    else:
        print("\n".join(harvest.summary_lines({**result, "wall_time_s": None})))
    return 0 if result.get("success", result.get("complete")) else 1
