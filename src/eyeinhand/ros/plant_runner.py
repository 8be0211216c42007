"""One visit of ``eyeinhand harvest-plant``: one whole-plant session on its own ROS graph, scored.

Like :mod:`eyeinhand.ros.harvest_runner` (its Run, master, recorder and cleanup), with
``harvest_plant_sim.launch``: the world model keeps the plant's map in the given SQLite file, so the next
visit (another process, :func:`eyeinhand.eval.plant.run_visits`) starts from this one's map. Besides the
states and the ground truth it collects the simulator's harvest events and the world model's map
messages; :func:`eyeinhand.eval.plant_score.score_session` scores them with the map as the session left
it (:func:`~eyeinhand.eval.plant_score.session_map`). With ``record`` a bag holds the same records
(PLANT_RECORD_TOPICS, and the run info with the visit's scene) so that ``eyeinhand score BAG`` gives the
same score (:mod:`eyeinhand.eval.bag_rescore`).
"""
from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path

import yaml

from eyeinhand.errors import EyeInHandError
from eyeinhand.eval import messages, plant_score
from eyeinhand.eval.harvest import scene_launch_args, settings
from eyeinhand.processes import shielded
from eyeinhand.ros.harvest_runner import RECORD_TOPICS, Run, free_port, start_graph, start_recording

PLANT_RECORD_TOPICS = RECORD_TOPICS + (messages.HARVEST_EVENTS_TOPIC, messages.WORLD_MAP_TOPIC)
MAP_WAIT_S = 5.0  # wall clock to wait for a map message stamped after the session's end (all before it are in), s


def run_visit(scene_path: Path, workdir: Path, db_path: Path, timeout_s: float, approach_max_speed_mps=None,
              keep_logs: bool = False, record: Path | None = None) -> tuple[list, list, list, list, float | None,
                                                                             str | None]:
    """One session on ``scene_path``: (states, harvest events, truth, map fruits, requested_s, problem)."""
    from eyeinhand.sim.scene import Scene

    cfg = settings()
    scene = Scene.load(scene_path)
    logs = workdir / f"visit{scene.visit}"
    logs.mkdir(parents=True, exist_ok=True)
    run, node = None, False
    try:
        run = Run(free_port(), logs)
        launch_args, _ = scene_launch_args(scene_path, None, workdir)
        cmd = ["roslaunch", "-p", str(run.port), "eyeinhand", "harvest_plant_sim.launch", *launch_args,
               f"map_file:={db_path}", f"plant_id:={scene.name}"]
        if approach_max_speed_mps is not None:
            cmd.append(f"approach_max_speed:={approach_max_speed_mps:g}")
        launch = start_graph(run, cmd, cfg["master_timeout_s"], "eyeinhand_harvest_plant")
        node = True
        import rospy
        from std_msgs.msg import String

        from eyeinhand.msg import WorldMap
        from eyeinhand.ros.harvest_monitor import CycleMonitor

        monitor = CycleMonitor()
        events: list = []
        maps: list = []  # (stamp, fruits) of every map message, in the order they came
        rospy.Subscriber(messages.HARVEST_EVENTS_TOPIC, String,
                         lambda m: events.append(e) if (e := messages.harvest_event(m)) is not None else None,
                         queue_size=50)
        rospy.Subscriber(messages.WORLD_MAP_TOPIC, WorldMap, lambda m: maps.append(messages.world_map(m)),
                         queue_size=50)
        info = {"scene": scene.name, "seed": scene.seed, "visit": scene.visit, "plant": True,
                "scene_data": yaml.safe_load(scene_path.read_text())}
        if record is not None:
            start_recording(run, str(record), info, cfg["recorder_timeout_s"], topics=PLANT_RECORD_TOPICS)
        _, problem = monitor.run_cycle(ready_timeout_wall_s=cfg["ready_timeout_s"], cycle_timeout_wall_s=timeout_s,
                                       start_timeout_wall_s=cfg["start_timeout_s"])
        states = list(monitor.states)
        end = plant_score.session_end_s(states, monitor.requested_s)
        deadline = time.monotonic() + MAP_WAIT_S
        while end is not None and not any(stamp > end for stamp, _ in list(maps)) and time.monotonic() < deadline:
            time.sleep(0.05)
        if record is not None:  # the request's time, so that the bag's session is the live one's
            rospy.Publisher(messages.RUN_INFO_TOPIC, String, queue_size=1, latch=True).publish(
                String(data=json.dumps({**info, "requested_s": monitor.requested_s})))
            time.sleep(0.5)  # the recorder is subscribed: give the latched message its way to the bag
        mapped = plant_score.session_map(list(maps), states, monitor.requested_s)
        if not maps:
            problem = f"{problem + '; ' if problem else ''}no map on {messages.WORLD_MAP_TOPIC}"
        if problem is not None and launch.poll() is not None:
            problem += f" (roslaunch exited: {run.tail('roslaunch', 5)})"
        return states, list(events), list(monitor.truth), mapped, monitor.requested_s, problem
    finally:
        with shielded():
            if node:
                rospy.signal_shutdown("session done")
            if run is not None:
                run.stop(cfg["stop_grace_s"])
            if not keep_logs:
                shutil.rmtree(logs / "log", ignore_errors=True)


def run_one_visit(scene_path: Path, db_path: Path, timeout_s: float, approach_max_speed_mps=None,
                  keep_logs: bool = False, record: Path | None = None) -> dict:
    """One session on the scene as it is (its visit and harvested fruits set), on ``db_path``'s map; its score.

    rospy joins one master per process: every visit runs in a process of its own
    (:func:`eyeinhand.eval.plant.run_visits` starts them)."""
    from eyeinhand.sim.kinematics import Kinematics
    from eyeinhand.sim.scene import Scene

    if not scene_path.is_file():
        raise EyeInHandError(f"no scene file {scene_path}")
    t0 = time.monotonic()
    plant = Scene.load(scene_path)
    reachable = plant_score.reachable_fruits(plant, plant_score.reference_point(plant), Kinematics.from_urdf())
    workdir = Path(tempfile.mkdtemp(prefix="eyeinhand-plant-"))
    try:
        states, events, truth, mapped, requested, problem = run_visit(
            scene_path, workdir, db_path, timeout_s, approach_max_speed_mps, keep_logs, record)
    finally:
        if not keep_logs:
            shutil.rmtree(workdir, ignore_errors=True)
    result = plant_score.score_session(plant, reachable, states, events, truth, mapped, requested)
    result.update(scene=plant.name, seed=plant.seed, visit=plant.visit, wall_time_s=round(time.monotonic() - t0, 1))
    if problem and problem.removeprefix("Error: ") != result.get("failure"):
        result["failure"] = problem if not result.get("failure") else f"{problem}; {result['failure']}"
    result["complete"] = result["complete"] and not problem
    if record is not None:
        result["bag"] = str(record.resolve())
    if keep_logs:
        result["logs"] = str(workdir)
    return result
