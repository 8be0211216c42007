"""``eyeinhand score BAG``: re-score a recorded harvest cycle offline (no ROS master), like the live run.

Reads the bag that ``eyeinhand harvest --record`` wrote with rosbags and prints the keys of
``eyeinhand harvest --json`` except the wall-clock ones (``wall_time_s``, ``total_wall_time_s``),
which a bag does not hold. Exit status 0 for a successful cycle, 1 for a failed one; a bag that
cannot be scored (missing, not a bag, no harvest topics) is one line on stderr and a non-zero status.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from eyeinhand.eval.bagscore import score_bag

WALL_CLOCK_KEYS = ("wall_time_s", "total_wall_time_s")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="BAG", help="a .bag recorded by eyeinhand harvest --record")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def score(path: str) -> dict:
    """The offline result of the bag at ``path`` (InputError for a missing, unreadable or foreign bag)."""
    result = score_bag(path, run_info=True)
    for key in WALL_CLOCK_KEYS:
        result.pop(key, None)
    result["bag"] = str(Path(path).resolve())
    return result


def run(args: argparse.Namespace) -> int:
    from eyeinhand.eval.harvest import summary_lines

    result = score(args.bag)
    if args.json:
        print(json.dumps(result))
    else:
        print("\n".join(summary_lines({**result, "wall_time_s": None})))
    return 0 if result["success"] else 1
