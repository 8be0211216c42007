"""``eyeinhand demo``: the main job. One full, headless harvest cycle on config/scenes/default.yaml.

It runs exactly what ``eyeinhand harvest`` runs (its own ROS master on a free port, the pybullet
Baxter shim, every node of the framework) and prints the summary: success, final centring error in
px and mm, stop distance to the fruit surface, cycle time in sim seconds and the time per state.
"""
from __future__ import annotations

import argparse
import json

from eyeinhand import config
from eyeinhand.eval.harvest import run_cycle, summary_lines


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    parser.add_argument("--timeout", type=float, default=420.0, help="wall-clock limit of the cycle, s")


def run(args: argparse.Namespace) -> int:
    scene = config.CONFIG_DIR / "scenes" / "default.yaml"
    print(f"eyeinhand demo: one harvest cycle on {scene.name} (simulated Baxter, headless); this takes a minute...",
          flush=True)
    result = run_cycle(str(scene), None, None, args.timeout)
    print(json.dumps(result) if args.json else "\n".join(summary_lines(result)))
    return 0 if result["success"] else 1
