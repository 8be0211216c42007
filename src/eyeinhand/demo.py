"""``eyeinhand demo``: the main job. One full, headless harvest cycle on config/scenes/default.yaml.

It runs exactly what ``eyeinhand harvest`` runs (:func:`eyeinhand.ros.harvest_runner.run_cycle`: its
own ROS master on a free port, the pybullet Baxter shim, every node of the framework; stopped within
10 s on SIGTERM or SIGINT) and prints the summary: success, final centring error in
px and mm, stop distance to the fruit surface, cycle time in sim seconds and the time per state.
"""
from __future__ import annotations

import argparse
import json

from eyeinhand import config
from eyeinhand.eval.harvest import add_timeout_argument, summary_lines


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    add_timeout_argument(parser)


def run(args: argparse.Namespace) -> int:
    from eyeinhand.ros.harvest_runner import run_cycle  # the ROS layer, only when a cycle is run

    scene = config.CONFIG_DIR / "scenes" / "default.yaml"
    print(f"eyeinhand demo: one harvest cycle on {scene.name} (simulated Baxter, headless); this takes a minute...",
          flush=True)
    result = run_cycle(str(scene), None, None, args.timeout)
    print(json.dumps(result) if args.json else "\n".join(summary_lines(result)))
    return 0 if result["success"] else 1
