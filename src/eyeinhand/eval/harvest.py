"""``eyeinhand harvest``: one simulated harvest cycle on a scene, scored from ground truth.

It starts its own ROS master on a free port (so several runs can go side by side), launches
``harvest_sim.launch`` for the scene, waits for Ready, sends ``start`` on /state_machine_start,
waits for the machine to come back to Ready, scores the cycle from ``/sim/ground_truth``
(:mod:`eyeinhand.eval.scoring`) and shuts everything down. With ``--record`` the topics the
scorer needs (and a few more: commands, tf, and the rectified camera images throttled to
``RECORD_IMAGE_HZ`` by topic_tools) go to a bag that :func:`eyeinhand.eval.bagscore.score_bag`
scores offline to the same numbers.

The control nodes only learn where the plant stands (``plant.position``) and the scene's home pose
(``robot_home``), what an operator places and tells the robot; the fruit's position stays in the
simulator and the scorer.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import yaml

from eyeinhand import config
from eyeinhand.errors import EyeInHandError, InputError

# the camera images go to the bag on this topic, throttled to RECORD_IMAGE_HZ (topic_tools throttle)
RECORD_IMAGE_TOPIC = "/camera/image_rect_color/throttled"
RECORD_IMAGE_HZ = 1.0
RECORD_TOPICS = ("/application_control_node/current_state", "/sim/ground_truth", "/camera/camera_info",
                 "/application_control_node/servo_result",
                 "/robot/limb/right/endpoint_state", "/fruit_detection_node/features", "/servo_set_goal",
                 "/robot/limb/right/joint_command", "/tf", "/tf_static", "/clock", "/rosout_agg",
                 "/eyeinhand_harvest/run_info", RECORD_IMAGE_TOPIC)


# approach strategy -> transition table under config/ (the states are re-routed in YAML, no code changes)
STRATEGIES = {"servo": "transitions.yaml", "look-and-move": "transitions_look_and_move.yaml"}
# the state that approaches the fruit in each strategy: --push-cm events start when it is entered
APPROACH_STATE = {"servo": "VisualServo", "look-and-move": "LookAndMove"}
MAX_PUSH_CM = 20.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default=str(config.CONFIG_DIR / "scenes" / "default.yaml"),
                        help="scene YAML (default: config/scenes/default.yaml)")
    parser.add_argument("--seed", type=int, default=None, help="override the scene's random seed")
    parser.add_argument("--record", metavar="FILE.bag", default=None, help="record the run to a bag")
    parser.add_argument("--strategy", choices=sorted(STRATEGIES), default="servo",
                        help="approach: visual servo (the paper) or look-and-move (one look, one open-loop move)")
    parser.add_argument("--push-cm", type=float, default=None, metavar="X",
                        help="push the target fruit X cm sideways (+y) during the approach (config/harvest.yaml)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--timeout", type=float, default=420.0, help="wall-clock limit of the cycle, s")
    parser.add_argument("--rviz", action="store_true", help="also start rviz (needs a display)")
    parser.add_argument("--keep-logs", action="store_true", help="keep the ROS log directory and print its path")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def push_event(push_cm: float, after_state: str, fruit: int) -> dict:
    """The scene event of ``--push-cm``: ``push_cm`` along config/harvest.yaml's direction after ``after_state``."""
    import math

    if not (math.isfinite(push_cm) and 0.0 < push_cm <= MAX_PUSH_CM):
        raise InputError(f"--push-cm must be in (0, {MAX_PUSH_CM:.0f}] cm, got {push_cm}")
    cfg = config.defaults("harvest")["push"]
    direction = [float(v) for v in cfg["direction"]]
    norm = math.sqrt(sum(v * v for v in direction))
    if len(direction) != 3 or norm == 0.0:
        raise InputError("config/harvest.yaml: push.direction must be a non-zero [dx, dy, dz]")
    offset = [round(push_cm / 100.0 * v / norm, 6) for v in direction]
    return {"type": "push_fruit", "fruit": fruit, "offset_m": offset, "after_state": after_state,
            "within_m": float(cfg["within_m"]), "delay_s": float(cfg["delay_s"]),
            "duration_s": float(cfg["duration_s"])}


def scene_launch_args(scene_path: Path, seed: int | None, workdir: Path, push_cm: float | None = None,
                      strategy: str = "servo") -> tuple[list[str], dict]:
    """Validate the scene (and write a per-run copy for --seed / --push-cm); roslaunch args and the summary."""
    from eyeinhand.sim.scene import Scene

    scene = Scene.load(scene_path)  # ConfigError names the bad field
    data = config.load_yaml(scene_path)
    if seed is not None or push_cm is not None:
        tag = scene_path.stem
        if seed is not None:
            if seed < 0:
                raise InputError(f"--seed must be >= 0, got {seed}")
            data["seed"] = seed
            tag += f"_seed{seed}"
        if push_cm is not None:
            event = push_event(push_cm, APPROACH_STATE[strategy], scene.target_index)
            data["events"] = list(data.get("events") or []) + [event]
            tag += f"_push{push_cm:g}cm_{strategy}"
        scene_path = workdir / f"{tag}.yaml"
        scene_path.write_text(yaml.safe_dump(data))
        scene = Scene.load(scene_path)
    args = [f"scene:={scene_path.resolve()}",
            f"plant_position:=[{scene.plant.position[0]:.6f}, {scene.plant.position[1]:.6f}]"]
    if scene.robot_home is not None:
        args.append("home_pose:=[" + ", ".join(f"{v:.7f}" for v in scene.robot_home) + "]")
    return args, {"scene": scene.name, "seed": scene.seed}


class Run:
    """The processes of one run: roslaunch (with its master) and an optional recorder."""

    def __init__(self, port: int, workdir: Path):
        self.port = port
        self.workdir = workdir
        self.env = dict(os.environ)
        self.env.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOSTNAME="127.0.0.1",
                        ROS_LOG_DIR=str(workdir / "log"), ROS_HOME=str(workdir))
        self.env.pop("ROS_IP", None)
        self.procs: list[tuple[str, subprocess.Popen]] = []

    def start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        log = open(self.workdir / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
        proc = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        self.procs.append((name, proc))
        return proc

    def tail(self, name: str, lines: int = 15) -> str:
        path = self.workdir / f"{name}.log"
        if not path.exists():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])

    def stop_all(self) -> None:
        for name, proc in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    continue
                try:
                    proc.wait(timeout=20.0 if name == "roslaunch" else 10.0)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait(timeout=5.0)


def wait_master(run: Run, proc: subprocess.Popen, timeout_s: float) -> None:
    import rosgraph

    master = rosgraph.Master("/eyeinhand_harvest", master_uri=run.env["ROS_MASTER_URI"])
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise EyeInHandError(f"roslaunch exited with {proc.returncode}:\n{run.tail('roslaunch')}")
        try:
            if master.hasParam("/use_sim_time"):
                return
        except OSError:
            pass
        time.sleep(0.2)
    raise EyeInHandError(f"no ROS master with /use_sim_time on port {run.port} after {timeout_s:.0f} s")


def wait_subscribed(run: Run, node_prefix: str, topics: tuple[str, ...], timeout_s: float) -> bool:
    import rosgraph

    master = rosgraph.Master("/eyeinhand_harvest", master_uri=run.env["ROS_MASTER_URI"])
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        _, subscribers, _ = master.getSystemState()
        subs = {topic: nodes for topic, nodes in subscribers}
        if all(any(n.startswith(node_prefix) for n in subs.get(t, [])) for t in topics):
            return True
        time.sleep(0.2)
    return False


def run_cycle(scene: str, seed: int | None, record: str | None, timeout_s: float, rviz: bool = False,
              keep_logs: bool = False, strategy: str = "servo", push_cm: float | None = None) -> dict:
    """Run one cycle and return its score (plus scene, seed, and where the logs are when kept)."""
    scene_path = Path(scene)
    if not scene_path.is_file():
        raise InputError(f"no scene file {scene_path}")
    if strategy not in STRATEGIES:
        raise InputError(f"unknown strategy {strategy!r}; known: {', '.join(sorted(STRATEGIES))}")
    workdir = Path(tempfile.mkdtemp(prefix="eyeinhand-harvest-"))
    launch_args, summary = scene_launch_args(scene_path, seed, workdir, push_cm, strategy)
    port = free_port()
    run = Run(port, workdir)
    t0 = time.monotonic()
    result: dict = {}
    try:
        cmd = ["roslaunch", "-p", str(port), "eyeinhand", "harvest_sim.launch",
               *launch_args, f"transitions:={STRATEGIES[strategy]}", f"rviz:={'true' if rviz else 'false'}"]
        launch = run.start("roslaunch", cmd)
        wait_master(run, launch, 60.0)
        os.environ.update({k: run.env[k] for k in ("ROS_MASTER_URI", "ROS_HOSTNAME", "ROS_LOG_DIR", "ROS_HOME")})
        import rospy

        from eyeinhand.ros.harvest_monitor import CycleMonitor

        rospy.init_node("eyeinhand_harvest", anonymous=True, disable_signals=True)
        monitor = CycleMonitor()
        if record:
            from std_msgs.msg import String

            from eyeinhand.eval import messages

            info = rospy.Publisher(messages.RUN_INFO_TOPIC, String, queue_size=1, latch=True)
            info.publish(String(data=json.dumps({**summary, "strategy": strategy, "push_cm": push_cm})))
            record_path = Path(record).resolve()
            record_path.parent.mkdir(parents=True, exist_ok=True)
            run.start("throttle", ["rosrun", "topic_tools", "throttle", "messages", "/camera/image_rect_color",
                                   str(RECORD_IMAGE_HZ), RECORD_IMAGE_TOPIC, "__name:=harvest_image_throttle"])
            run.start("rosbag", ["rosbag", "record", "-O", str(record_path), "__name:=harvest_recorder",
                                 *RECORD_TOPICS])
            if not (wait_subscribed(run, "/harvest_recorder", RECORD_TOPICS[:2], 30.0)
                    and wait_subscribed(run, "/harvest_image_throttle", ("/camera/image_rect_color",), 30.0)):
                raise EyeInHandError("rosbag record or the image throttle did not subscribe within 30 s")
        score, problem = monitor.run_cycle(ready_timeout_wall_s=180.0, cycle_timeout_wall_s=timeout_s)
        if problem is not None:
            score["success"] = False
            score["failure"] = problem if not score.get("failure") else f"{problem}; {score['failure']}"
            if launch.poll() is not None:
                score["failure"] += f" (roslaunch exited: {run.tail('roslaunch', 5)})"
        result = score
        rospy.signal_shutdown("cycle done")
    finally:
        run.stop_all()
    result.update(summary)
    result["strategy"] = strategy
    result["push_cm"] = push_cm
    result["total_wall_time_s"] = round(time.monotonic() - t0, 1)
    if record:
        result["bag"] = str(Path(record).resolve())
    if keep_logs:
        result["logs"] = str(workdir)
    else:
        import shutil

        shutil.rmtree(workdir, ignore_errors=True)
    return result


def summary_lines(result: dict) -> list[str]:
    def fmt(value, unit):
        return "n/a" if value is None else f"{value} {unit}"

    lines = [f"scene {result.get('scene')} (seed {result.get('seed')}): "
             f"{'SUCCESS' if result['success'] else 'FAILURE'}",
             f"  strategy:            {result.get('strategy', 'servo')}, push {fmt(result.get('push_cm'), 'cm')}, "
             f"fruit moved {fmt(result.get('fruit_displacement_mm'), 'mm')} during the cycle",
             f"  reached the fruit:   {result['reached']}",
             f"  centring error:      {fmt(result['pixel_error_px'], 'px')}, "
             f"{fmt(result['lateral_error_mm'], 'mm')} (fruit centre to the optical axis)",
             f"  stop distance:       {fmt(result['stop_distance_mm'], 'mm')} (camera to fruit surface)",
             f"  stem contact:        {result.get('stem_contact')}",
             f"  cycle time:          {fmt(result['cycle_time_s'], 's')} sim, {fmt(result['wall_time_s'], 's')} wall",
             "  time per state (sim s):"]
    lines += [f"    {name:<12} {seconds:7.2f}" for name, seconds in result["states"]]
    if result.get("failure"):
        lines.append(f"  failure: {result['failure']}")
    return lines


def run(args: argparse.Namespace) -> int:
    result = run_cycle(args.scene, args.seed, args.record, args.timeout, args.rviz, args.keep_logs, args.strategy,
                       args.push_cm)
    if args.json:
        print(json.dumps(result))
    else:
        print("\n".join(summary_lines(result)))
    return 0 if result["success"] else 1
