"""The run of ``eyeinhand harvest-plant``: one whole-plant session per visit, each on its own ROS graph.

Like :mod:`eyeinhand.ros.harvest_runner` (its Run, master and cleanup), with ``harvest_plant_sim.launch``:
the world model keeps the plant's map in an SQLite file of the run's folder, so visit 2 starts from
visit 1's map. Besides the states and the ground truth it collects the simulator's harvest events and,
at the end of the session, the map (the world model's ~query); :func:`eyeinhand.eval.plant_score.score_session`
scores them.
"""
from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from eyeinhand import config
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


def run_plant(scene: str, seed: int | None, visits: int, timeout_s: float, approach_max_speed_mps=None,
              keep_logs: bool = False) -> dict:
    """Visits 1..``visits`` of one plant, each scored: the last visit's score, every visit's under ``visits``."""
    from eyeinhand.sim.kinematics import Kinematics
    from eyeinhand.sim.scene import Scene

    source = Path(scene)
    if not source.is_file():
        raise EyeInHandError(f"no scene file {source}")
    base = config.load_yaml(source)
    if seed is not None:
        if seed < 0:
            raise EyeInHandError(f"--seed must be >= 0, got {seed}")
        base["seed"] = seed
    if not 1 <= visits <= 10:
        raise EyeInHandError(f"--visit must be in [1, 10], got {visits}")
    t_wall = time.monotonic()
    workdir = Path(tempfile.mkdtemp(prefix="eyeinhand-plant-"))
    kinematics = Kinematics.from_urdf()
    results, harvested = [], set()
    try:
        for visit in range(1, visits + 1):
            data = {**base, "visit": visit, "harvested": sorted(harvested)}
            path = workdir / f"{source.stem}_seed{data.get('seed', 0)}_visit{visit}.yaml"
            path.write_text(yaml.safe_dump(data))
            plant = Scene.load(path)
            reachable = plant_score.reachable_fruits(plant, plant_score.reference_point(plant), kinematics)
            t0 = time.monotonic()
            states, events, truth, mapped, requested, problem = run_visit(
                path, workdir, workdir / "world_map.sqlite", timeout_s, approach_max_speed_mps, keep_logs)
            result = plant_score.score_session(plant, reachable, states, events, truth, mapped, requested)
            result.update(scene=plant.name, seed=plant.seed, visit=visit, wall_time_s=round(time.monotonic() - t0, 1))
            if problem and problem.removeprefix("Error: ") != result.get("failure"):
                result["failure"] = problem if not result.get("failure") else f"{problem}; {result['failure']}"
            result["complete"] = result["complete"] and not problem
            harvested |= {f["index"] for f in result["fruits"] if f["harvested"]}
            results.append(result)
    finally:
        if not keep_logs:
            shutil.rmtree(workdir, ignore_errors=True)
    out = dict(results[-1])
    out["visits"] = results
    if visits > 1 and results[0]["session_time_s"]:
        last = results[-1]["session_time_s"]
        out["revisit_time_ratio"] = round(last / results[0]["session_time_s"], 3) if last is not None else None
    out["total_wall_time_s"] = round(time.monotonic() - t_wall, 1)
    if keep_logs:
        out["logs"] = str(workdir)
    return out
