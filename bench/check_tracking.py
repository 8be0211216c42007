#!/usr/bin/env python3
"""Target tracking on rendered approaches (eyeinhand.eval.tracking_check): a JSON line per scene, then the totals.

Run: scripts/eyeinhand exec python bench/check_tracking.py [--frames N] [--provoke] SCENE.yaml...
"""
from __future__ import annotations

import argparse
import json
import sys

from eyeinhand.config import load_yaml
from eyeinhand.detection import default_detector
from eyeinhand.eval.tracking_check import check, provoked
from eyeinhand.harvest import settings
from eyeinhand.sim import Scene


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+", help="scene YAML files")
    parser.add_argument("--frames", type=int, default=60, help="frames per approach (default 60)")
    parser.add_argument("--provoke", action="store_true", help="also run each scene as the issue's dim-light case")
    args = parser.parse_args(argv)
    detector = default_detector()
    detector.prepare()
    cfg = settings.defaults()
    totals = {"frames": 0, "found": 0, "wrong": 0, "wrong_refused": 0, "false_refusals": 0}
    for path in args.scenes:
        data = load_yaml(path)
        for variant in ([data, provoked(data)] if args.provoke else [data]):
            counts = check(Scene.from_dict(variant, source=path), args.frames, detector, cfg)
            print(json.dumps(counts), flush=True)
            for key in totals:
                totals[key] += counts[key]
    print(json.dumps({"totals": totals}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
