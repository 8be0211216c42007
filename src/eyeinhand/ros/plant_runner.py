"""One visit of ``eyeinhand harvest-plant``: one whole-plant session on its own ROS graph, scored.

Like :mod:`eyeinhand.ros.harvest_runner` (its Run, master and cleanup), with ``harvest_plant_sim.launch``:
the world model keeps the plant's map in the given SQLite file, so the next visit (another process,
:func:`eyeinhand.eval.plant.run_visits`) starts from this one's map. Besides the states and the ground
truth it collects the simulator's harvest events and, at the end of the session, the map (the world
model's ~query); :func:`eyeinhand.eval.plant_score.score_session` scores them.
"""
from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from eyeinhand.errors import EyeInHandError
from eyeinhand.eval import plant_score
from eyeinhand.eval.harvest import scene_launch_args, settings
from eyeinhand.processes import shielded
from eyeinhand.ros.harvest_runner import Run, free_port, start_graph

HARVEST_EVENTS_TOPIC = "/sim/harvest_events"
MAP_QUERY_SERVICE = "/world_model/query"


def harvest_event(msg) -> plant_score.HarvestEvent | None:
    """std_msgs/String JSON of /sim/harvest_events -> HarvestEvent (None if unreadable)."""
    try:
        d = json.loads(msg.data)
        return plant_score.HarvestEvent(float(d["time_s"]), None if d["fruit"] is None else int(d["fruit"]),
                                        str(d["kind"]), float(d["lateral_m"]), float(d["distance_m"]),
                                        bool(d["detached"]))
    except (TypeError, ValueError, KeyError):
        return None


def run_visit(scene_path: Path, workdir: Path, db_path: Path, timeout_s: float, approach_max_speed_mps=None,
              keep_logs: bool = False) -> tuple[list, list, list, list, float | None, str | None]:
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

        from eyeinhand.ros.harvest_monitor import CycleMonitor
        from eyeinhand.srv import QueryWorldMap

        monitor = CycleMonitor()
        events: list = []
        rospy.Subscriber(HARVEST_EVENTS_TOPIC, String,
                         lambda m: events.append(e) if (e := harvest_event(m)) is not None else None, queue_size=50)
        _, problem = monitor.run_cycle(ready_timeout_wall_s=cfg["ready_timeout_s"], cycle_timeout_wall_s=timeout_s,
                                       start_timeout_wall_s=cfg["start_timeout_s"])
        mapped = []
        try:
            rospy.wait_for_service(MAP_QUERY_SERVICE, 5.0)
            response = rospy.ServiceProxy(MAP_QUERY_SERVICE, QueryWorldMap)([])
            mapped = [plant_score.MappedFruit(f.id, np.array([f.position.x, f.position.y, f.position.z]),
                                              f.ripeness, f.status) for f in response.fruits]
        except (rospy.ROSException, rospy.ServiceException) as err:
            problem = f"{problem + '; ' if problem else ''}no map from {MAP_QUERY_SERVICE}: {err}"
        if problem is not None and launch.poll() is not None:
            problem += f" (roslaunch exited: {run.tail('roslaunch', 5)})"
        states, truth = list(monitor.states), list(monitor.truth)
        return states, list(events), truth, mapped, monitor.requested_s, problem
    finally:
        with shielded():
            if node:
                rospy.signal_shutdown("session done")
            if run is not None:
                run.stop(cfg["stop_grace_s"])
            if not keep_logs:
                shutil.rmtree(logs / "log", ignore_errors=True)


def run_one_visit(scene_path: Path, db_path: Path, timeout_s: float, approach_max_speed_mps=None,
                  keep_logs: bool = False) -> dict:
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
            scene_path, workdir, db_path, timeout_s, approach_max_speed_mps, keep_logs)
    finally:
        if not keep_logs:
            shutil.rmtree(workdir, ignore_errors=True)
    result = plant_score.score_session(plant, reachable, states, events, truth, mapped, requested)
    result.update(scene=plant.name, seed=plant.seed, visit=plant.visit, wall_time_s=round(time.monotonic() - t0, 1))
    if problem and problem.removeprefix("Error: ") != result.get("failure"):
        result["failure"] = problem if not result.get("failure") else f"{problem}; {result['failure']}"
    result["complete"] = result["complete"] and not problem
    if keep_logs:
        result["logs"] = str(workdir)
    return result
