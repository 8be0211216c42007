"""``eyeinhand harvest``: one simulated harvest cycle on a scene, scored from ground truth.

It starts its own ROS master on a free port (so several runs can go side by side), launches
``harvest_sim.launch`` for the scene, waits for Ready, sends ``start`` on /state_machine_start,
waits for the machine to come back to Ready, scores the cycle from ``/sim/ground_truth``
(:mod:`eyeinhand.eval.cycle_score`) and shuts everything down. With ``--record`` the topics the
scorer needs (and a few more: commands, tf, and the rectified camera images throttled to
``RECORD_IMAGE_HZ`` by topic_tools) go to a bag that :func:`eyeinhand.eval.bag_rescore.score_bag`
scores offline to the same numbers.

The control nodes only learn where the plant stands (``plant.position``) and the scene's home pose
(``robot_home``), what an operator places and tells the robot; the fruit's position stays in the
simulator and the scorer.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml

from eyeinhand import config
from eyeinhand.errors import InputError

# approach strategy -> transition table under config/ (the states are re-routed in YAML, no code changes)
STRATEGIES = {"servo": "transitions.yaml", "look-and-move": "transitions_look_and_move.yaml",
              "views": "transitions_views.yaml", "mts": "transitions_mts.yaml"}
# the state that approaches the fruit in each strategy: --push-cm events start when it is entered
APPROACH_STATE = {"servo": "VisualServo", "look-and-move": "LookAndMove", "views": "VisualServo", "mts": "VisualServo"}
# strategies that need kinematic SLAM running (the view planner's map)
SLAM_STRATEGIES = ("views",)
MAX_PUSH_CM = 20.0
MAX_APPROACH_SPEED_MPS = 0.5  # the range of approach_max_speed_mps (harvest/settings.py)

SPEC = [
    config.Param("cycle_timeout_s", float, "wall-clock limit of one cycle, s", 1.0, 86400.0),
    config.Param("master_timeout_s", float, "wall clock for the master to come up, s", 1.0, 3600.0),
    config.Param("ready_timeout_s", float, "wall clock for the state machine to reach Ready, s", 1.0, 3600.0),
    config.Param("start_timeout_s", float, "wall clock from 'start' to the cycle's start event, s", 1.0, 3600.0),
    config.Param("recorder_timeout_s", float, "wall clock for the recorder to subscribe, s", 1.0, 3600.0),
    config.Param("stop_grace_s", float, "how long the run's processes get to exit after SIGINT, s", 0.5, 6.0),
    config.Param("push", dict, "the --push-cm event: direction, within_m, delay_s, duration_s"),
]


def settings() -> dict:
    """config/harvest.yaml, checked."""
    return config.check(SPEC, config.defaults("harvest"), where="config/harvest.yaml")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default=str(config.CONFIG_DIR / "scenes" / "default.yaml"),
                        help="scene YAML (default: config/scenes/default.yaml)")
    parser.add_argument("--seed", type=int, default=None, help="override the scene's random seed")
    parser.add_argument("--record", metavar="FILE.bag", default=None, help="record the run to a bag")
    parser.add_argument("--strategy", choices=sorted(STRATEGIES), default="servo",
                        help="approach: visual servo after the fixed scan (the paper), look-and-move (one look, one "
                             "open-loop move), views (the next-best-view planner before the servo, with kinematic "
                             "SLAM) or mts (the Move-To-See style baseline before the servo)")
    parser.add_argument("--push-cm", type=float, default=None, metavar="X",
                        help="push the target fruit X cm sideways (+y) during the approach (config/harvest.yaml)")
    parser.add_argument("--approach-max-speed", type=float, default=None, metavar="MPS",
                        help="largest scheduled approach speed, m/s (forward_speed_mps, 0.03, gives the paper's "
                             "constant speed; default config/application_control.yaml)")
    parser.add_argument("--no-target-tracking", action="store_true",
                        help="VisualServo and RecoverView take the largest region whatever it is (track_target false "
                             "in config/application_control.yaml: the servo without target tracking)")
    parser.add_argument("--exposure-control", action="store_true",
                        help="image_acquisition keeps the median brightness in a band by the simulator's exposure "
                             "(exposure_control in config/image_acquisition.yaml; default off: a fixed exposure)")
    parser.add_argument("--renderer", choices=("auto", "egl", "tiny", "gl"), default=None,
                        help="the simulator's camera renderer (config/baxter_sim.yaml says what each is; "
                             "default: harvest_sim.launch's, auto)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_timeout_argument(parser)
    parser.add_argument("--rviz", action="store_true", help="also start rviz (needs a display)")
    parser.add_argument("--keep-logs", action="store_true", help="keep the ROS log directory and print its path")


def add_timeout_argument(parser: argparse.ArgumentParser) -> None:
    limit = settings()["cycle_timeout_s"]
    parser.add_argument("--timeout", type=float, default=limit,
                        help=f"wall-clock limit of the cycle, s (default {limit:g}, config/harvest.yaml)")


def push_event(push_cm: float, after_state: str, fruit: int) -> dict:
    """The scene event of ``--push-cm``: ``push_cm`` along config/harvest.yaml's direction after ``after_state``."""
    import math

    if not (math.isfinite(push_cm) and 0.0 < push_cm <= MAX_PUSH_CM):
        raise InputError(f"--push-cm must be in (0, {MAX_PUSH_CM:.0f}] cm, got {push_cm}")
    cfg = settings()["push"]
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


def check_approach_speed(speed: float | None) -> None:
    """InputError unless --approach-max-speed (None = not given) is in [0, MAX_APPROACH_SPEED_MPS] m/s."""
    if speed is not None and not 0.0 <= speed <= MAX_APPROACH_SPEED_MPS:
        raise InputError(f"--approach-max-speed must be in [0, {MAX_APPROACH_SPEED_MPS:g}] m/s, got {speed}")


def run(args: argparse.Namespace) -> int:
    from eyeinhand.ros.harvest_runner import run_cycle  # the ROS layer, only when a cycle is run

    check_approach_speed(args.approach_max_speed)

    result = run_cycle(args.scene, args.seed, args.record, args.timeout, args.rviz, args.keep_logs, args.strategy,
                       args.push_cm, args.approach_max_speed, args.renderer, track_target=not args.no_target_tracking,
                       exposure_control=args.exposure_control)
    if args.json:
        print(json.dumps(result))
    else:
        print("\n".join(summary_lines(result)))
    return 0 if result["success"] else 1
