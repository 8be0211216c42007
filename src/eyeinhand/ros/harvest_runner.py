"""The run of ``eyeinhand harvest`` (and ``eyeinhand demo``): one cycle on its own ROS graph.

It starts roslaunch with its own master on a free port, in a temporary folder that holds the logs and
the per-run scene, all as one :class:`eyeinhand.processes.ProcessGroup`; waits for the master, starts
the cycle through :class:`eyeinhand.ros.harvest_monitor.CycleMonitor`, optionally records it, and
stops everything. However the run ends (done, an error, SIGTERM or SIGINT as
:class:`eyeinhand.processes.Interrupted`), every process of the group is stopped within
``stop_grace_s`` of config/harvest.yaml (SIGINT, then SIGKILL) and the folder is removed (unless
``--keep-logs``).

The control nodes only learn where the plant stands (``plant.position``) and the scene's home pose
(``robot_home``), what an operator places and tells the robot; the fruit's position stays in the
simulator and the scorer.
"""
from __future__ import annotations

import json
import os
import shutil
import socket
import tempfile
import time
import xmlrpc.client
from pathlib import Path

import rosgraph

from eyeinhand.errors import EyeInHandError, InputError
from eyeinhand.eval import messages
from eyeinhand.eval.harvest import SLAM_STRATEGIES, STRATEGIES, scene_launch_args, settings
from eyeinhand.processes import ProcessGroup, shielded

# the camera images go to the bag on this topic, throttled to RECORD_IMAGE_HZ (topic_tools throttle)
RECORD_IMAGE_TOPIC = "/camera/image_rect_color/throttled"
RECORD_IMAGE_HZ = 1.0
RECORD_TOPICS = (messages.STATE_TOPIC, messages.TRUTH_TOPIC, messages.CAMERA_INFO_TOPIC, messages.SERVO_RESULT_TOPIC,
                 "/robot/limb/right/endpoint_state", messages.FEATURES_TOPIC, "/servo_set_goal",
                 "/robot/limb/right/joint_command", "/tf", "/tf_static", "/rosout_agg",
                 messages.RUN_INFO_TOPIC, RECORD_IMAGE_TOPIC)
# no /clock: `rosbag play --clock` makes its own from the bag's times, and a recorded one would
# interleave with it and run time backwards (tf2 listeners clear their buffers on that)
ROS_ENV = ("ROS_MASTER_URI", "ROS_HOSTNAME", "ROS_LOG_DIR", "ROS_HOME")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class Run(ProcessGroup):
    """The processes of one run: roslaunch (with its master) and an optional recorder, on ``port``."""

    def __init__(self, port: int, workdir: Path):
        env = dict(os.environ)
        env.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOSTNAME="127.0.0.1",
                   ROS_LOG_DIR=str(workdir / "log"), ROS_HOME=str(workdir))
        env.pop("ROS_IP", None)
        super().__init__(workdir, env)
        self.port = port
        self.master = rosgraph.Master("/eyeinhand_harvest", master_uri=env["ROS_MASTER_URI"])


def wait_master(run: Run, proc, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise EyeInHandError(f"roslaunch exited with {proc.returncode}:\n{run.tail('roslaunch')}")
        try:
            if run.master.hasParam("/use_sim_time"):
                return
        except OSError:
            pass
        time.sleep(0.2)
    raise EyeInHandError(f"no ROS master with /use_sim_time on port {run.port} after {timeout_s:.0f} s")


def start_graph(run: Run, cmd: list[str], master_timeout_s: float, node_name: str):
    """Start roslaunch ``cmd`` in ``run``, wait for its master, and make this process node ``node_name`` of it;
    returns the roslaunch process."""
    launch = run.start("roslaunch", cmd)
    wait_master(run, launch, master_timeout_s)
    os.environ.update({k: run.env[k] for k in ROS_ENV})
    import rospy

    rospy.init_node(node_name, anonymous=True, disable_signals=True)
    return launch


def wait_subscribed(run: Run, node_prefix: str, topics: tuple[str, ...], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        _, subscribers, _ = run.master.getSystemState()
        subs = {topic: nodes for topic, nodes in subscribers}
        if all(any(n.startswith(node_prefix) for n in subs.get(t, [])) for t in topics):
            return True
        time.sleep(0.2)
    return False


def wait_connected(run: Run, node: str, topics: tuple[str, ...], timeout_s: float) -> bool:
    """Wait until node ``node`` has an inbound connection on each of ``topics`` (its bus info: the master lists a
    subscriber before its connection is up, and a latched message such as the current state arrives only then)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            code, _, info = xmlrpc.client.ServerProxy(run.master.lookupNode(node)).getBusInfo("/eyeinhand_harvest")
            inbound = {i[4] for i in info if i[2] == "i" and (len(i) < 6 or i[5])}
            if code == 1 and all(t in inbound for t in topics):
                return True
        except (OSError, rosgraph.MasterError, xmlrpc.client.Error):
            pass  # not registered or not answering yet
        time.sleep(0.2)
    return False


def record_command(path: Path, name: str, topics: tuple[str, ...] = RECORD_TOPICS) -> list[str]:
    """The ``rosbag record`` command line that writes ``topics`` to ``path`` as node ``name``."""
    return ["rosbag", "record", "-O", str(path), f"__name:={name}", *topics]


def start_recording(run: Run, record: str, info: dict, timeout_s: float, name: str = "harvest_recorder",
                    topics: tuple[str, ...] = RECORD_TOPICS) -> None:
    """Publish the run info (latched) and record ``topics`` to ``record`` as node ``name``, images throttled
    (the throttle is started once per run)."""
    import rospy
    from std_msgs.msg import String

    publisher = rospy.Publisher(messages.RUN_INFO_TOPIC, String, queue_size=1, latch=True)
    publisher.publish(String(data=json.dumps(info)))
    record_path = Path(record).resolve()
    record_path.parent.mkdir(parents=True, exist_ok=True)
    if "throttle" not in run.procs:
        run.start("throttle", ["rosrun", "topic_tools", "throttle", "messages", "/camera/image_rect_color",
                               str(RECORD_IMAGE_HZ), RECORD_IMAGE_TOPIC, "__name:=harvest_image_throttle"])
    run.start(name, record_command(record_path, name, topics))
    if not (wait_connected(run, f"/{name}", RECORD_TOPICS[:2], timeout_s)
            and wait_subscribed(run, "/harvest_image_throttle", ("/camera/image_rect_color",), timeout_s)):
        raise EyeInHandError(f"rosbag record or the image throttle did not subscribe within {timeout_s:.0f} s")


def launch_command(port: int, launch_args: list[str], strategy: str = "servo", rviz: bool = False,
                   approach_max_speed_mps: float | None = None, track_target: bool = True,
                   exposure_control: bool = False, renderer: str | None = None) -> list[str]:
    """The roslaunch command of harvest_sim.launch for one run on ``port``."""
    cmd = ["roslaunch", "-p", str(port), "eyeinhand", "harvest_sim.launch",
           *launch_args, f"transitions:={STRATEGIES[strategy]}", f"rviz:={'true' if rviz else 'false'}",
           f"slam:={'true' if strategy in SLAM_STRATEGIES else 'false'}"]
    if approach_max_speed_mps is not None:
        cmd.append(f"approach_max_speed:={approach_max_speed_mps:g}")
    if not track_target:
        cmd.append("track_target:=false")
    if exposure_control:
        cmd.append("exposure_control:=true")
    if renderer is not None:
        cmd.append(f"renderer:={renderer}")
    return cmd


def score_cycle_run(monitor, run: Run, launch, cfg: dict, timeout_s: float) -> dict:
    """Run one cycle through ``monitor`` and return its score, the problem (if any) in ``failure``."""
    result, problem = monitor.run_cycle(ready_timeout_wall_s=cfg["ready_timeout_s"], cycle_timeout_wall_s=timeout_s,
                                        start_timeout_wall_s=cfg["start_timeout_s"])
    if problem is not None and problem not in (result.get("failure") or ""):
        result["success"] = False
        result["failure"] = problem if not result.get("failure") else f"{problem}; {result['failure']}"
        if launch.poll() is not None:
            result["failure"] += f" (roslaunch exited: {run.tail('roslaunch', 5)})"
    return result


def check_trial(scene: str, strategy: str) -> Path:
    scene_path = Path(scene)
    if not scene_path.is_file():
        raise InputError(f"no scene file {scene_path}")
    if strategy not in STRATEGIES:
        raise InputError(f"unknown strategy {strategy!r}; known: {', '.join(sorted(STRATEGIES))}")
    return scene_path


def finish(result: dict, summary: dict, strategy: str, push_cm, t0: float, cpu_s, record: str | None) -> dict:
    """``result`` with the keys every trial reports besides its score (scene, seed, wall and CPU, bag)."""
    result.update(summary)
    result["strategy"] = strategy
    result["push_cm"] = push_cm
    result["total_wall_time_s"] = round(time.monotonic() - t0, 1)
    result["cpu_s"] = cpu_s
    if record:
        result["bag"] = str(Path(record).resolve())
    return result


def run_cycle(scene: str, seed: int | None, record: str | None, timeout_s: float, rviz: bool = False,
              keep_logs: bool = False, strategy: str = "servo", push_cm: float | None = None,
              approach_max_speed_mps: float | None = None, renderer: str | None = None, track_target: bool = True,
              exposure_control: bool = False) -> dict:
    """Run one cycle and return its score (plus scene, seed, and where the logs are when kept)."""
    scene_path = check_trial(scene, strategy)
    cfg = settings()
    t0 = time.monotonic()
    cpu0 = time.process_time()
    workdir = Path(tempfile.mkdtemp(prefix="eyeinhand-harvest-"))
    run, node, cpu_s = None, False, None
    try:
        launch_args, summary = scene_launch_args(scene_path, seed, workdir, push_cm, strategy)
        run = Run(free_port(), workdir)
        cmd = launch_command(run.port, launch_args, strategy, rviz, approach_max_speed_mps, track_target,
                             exposure_control, renderer)
        launch = start_graph(run, cmd, cfg["master_timeout_s"], "eyeinhand_harvest")
        node = True
        import rospy

        from eyeinhand.ros.harvest_monitor import CycleMonitor

        monitor = CycleMonitor()
        if record:
            start_recording(run, record, {**summary, "strategy": strategy, "push_cm": push_cm},
                            cfg["recorder_timeout_s"])
        result = score_cycle_run(monitor, run, launch, cfg, timeout_s)
    finally:
        with shielded():  # a signal now is raised after the cleanup, not in the middle of it
            if run is not None:  # the cycle's CPU, before the shut-down: the graph's processes and this one
                cpu_s = round(run.cpu_s() + time.process_time() - cpu0, 1)
            if node:
                rospy.signal_shutdown("cycle done")
            if run is not None:
                run.stop(cfg["stop_grace_s"])
            if not keep_logs:
                shutil.rmtree(workdir, ignore_errors=True)
    result = finish(result, summary, strategy, push_cm, t0, cpu_s, record)
    if keep_logs:
        result["logs"] = str(workdir)
    return result
