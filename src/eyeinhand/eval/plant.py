"""``eyeinhand harvest-plant``: whole-plant sessions on a seeded plant, scored from ground truth (issue 14).

``--visit N`` runs visits 1..N of the plant, each a session on its own ROS graph
(:mod:`eyeinhand.ros.plant_runner`): the world model's map file persists from one visit to the next, the
fruits harvested on a visit are off the plant on the next, and fruits ripen by their ``ripens_at_visit``.
The JSON line is the last visit's score (:mod:`eyeinhand.eval.plant_score` defines every field) with a
summary of each visit under ``visits`` and, from visit 2 on, ``revisit_time_ratio`` (the last visit's
session time over the first's).
"""
from __future__ import annotations

import argparse
import json

from eyeinhand import config
from eyeinhand.eval.harvest import add_timeout_argument, check_approach_speed

PLANT_SCENE = config.CONFIG_DIR / "scenes" / "plant" / "plant.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default=str(PLANT_SCENE),
                        help="scene YAML (default: config/scenes/plant/plant.yaml)")
    parser.add_argument("--seed", type=int, default=None, help="the plant's seed (default: the scene's)")
    parser.add_argument("--visit", type=int, default=1,
                        help="run visits 1..N of the plant, report the last (default 1)")
    parser.add_argument("--approach-max-speed", type=float, default=None, metavar="MPS",
                        help="largest scheduled approach speed, m/s (default config/application_control.yaml)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_timeout_argument(parser)
    parser.add_argument("--keep-logs", action="store_true", help="keep the ROS log directory and print its path")


def summary_lines(result: dict) -> list[str]:
    lines = [f"plant {result.get('scene')} (seed {result.get('seed')}), visit {result.get('visit')}: "
             f"{'complete' if result.get('complete') else 'INCOMPLETE'}",
             f"  ripe fruits:       {result['fruits_ripe']} ({result['fruits_ripe_reachable']} reachable), "
             f"harvested {result['fruits_harvested']}, rate {result['harvest_rate']}",
             f"  unripe attempts:   {result['unripe_attempts']}, stem contacts {result['stem_contacts']}",
             f"  map error:         median {result['map_error_mm_median']} mm, p90 {result['map_error_mm_p90']} mm, "
             f"{result['fruits_unmapped']} fruits unmapped",
             f"  time per fruit:    median {result['time_per_fruit_s_median']} s, session {result['session_time_s']} s"]
    if result.get("revisit_time_ratio") is not None:
        lines.append(f"  revisit:           {result['revisit_time_ratio']} of the first visit's time")
    for fruit in result["fruits"]:
        lines.append(f"    fruit {fruit['index']} {fruit['kind']:<5} reachable {fruit['reachable']!s:<5} "
                     f"harvested {fruit['harvested']!s:<5} map {fruit['map_status']} ({fruit['map_error_mm']} mm)")
    if result.get("failure"):
        lines.append(f"  failure: {result['failure']}")
    return lines


def run(args: argparse.Namespace) -> int:
    from eyeinhand.ros.plant_runner import run_plant  # the ROS layer, only when a session is run

    check_approach_speed(args.approach_max_speed)
    result = run_plant(args.scene, args.seed, args.visit, args.timeout, args.approach_max_speed, args.keep_logs)
    print(json.dumps(result) if args.json else "\n".join(summary_lines(result)))
    return 0 if result.get("complete") else 1
