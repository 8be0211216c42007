"""``eyeinhand map show PLANT [--db F] [--json]``, ``eyeinhand map clear PLANT [--db F]``: read, reset a plant's map.

``show`` lists the plant's fruits (id, status, ripeness, position in base in mm, the largest
standard deviation in mm, radius, times seen, views, whether config/world_model.yaml's settings confirm
it) and stems; ``--json`` prints one JSON object
(plant, fruits, stems) on one line. ``clear`` deletes the plant's map in one transaction. The map
file defaults to config/world_model.yaml's ``db_path``; a missing, corrupt or newer file is one error line.
"""
from __future__ import annotations

import argparse
import json

from eyeinhand import config
from eyeinhand.world.model import WorldModel
from eyeinhand.world.store import MapStore


def add_arguments(parser: argparse.ArgumentParser) -> None:
    commands = parser.add_subparsers(dest="action", required=True, metavar="{show,clear}")
    for name, text in (("show", "list a plant's fruits and stems"), ("clear", "delete a plant's map")):
        sub = commands.add_parser(name, help=text, description=text)
        sub.add_argument("plant", help="plant id (the world_model node's plant_id)")
        sub.add_argument("--db", help="the map file (default: db_path of config/world_model.yaml)")
        if name == "show":
            sub.add_argument("--json", action="store_true", help="one JSON object on one line")


def _fruit_dict(fruit, confirmed: bool) -> dict:
    return {"id": fruit.id, "status": fruit.status, "reason": fruit.reason, "ripeness": fruit.ripeness,
            "confirmed": confirmed,
            "position_m": [round(float(v), 6) for v in fruit.position],
            "covariance_m2": [float(v) for v in fruit.covariance.ravel()], "sigma_mm": round(1000 * fruit.sigma_m, 3),
            "radius_m": round(float(fruit.radius_m), 6), "times_seen": fruit.times_seen, "views": len(fruit.views),
            "last_update_s": fruit.last_update_s}


def run(args: argparse.Namespace) -> int:
    path = args.db or config.defaults("world_model")["db_path"]
    with MapStore(path, create=False) as store:
        if args.action == "clear":
            count = store.clear(args.plant)
            print(f"plant {args.plant}: map cleared ({count} fruits) in {store.path}")
            return 0
        fruits, stems = store.load(args.plant)
        known = store.plants()
    confirms = WorldModel().confirms
    if args.json:
        print(json.dumps({"plant": args.plant, "fruits": [_fruit_dict(f, confirms(f)) for f in fruits],
                          "stems": [{"id": s.id, "start_m": list(map(float, s.start)), "end_m": list(map(float, s.end)),
                                     "radius_m": s.radius_m} for s in stems]}))
        return 0
    if args.plant not in known:
        print(f"plant {args.plant}: no map in {path} (plants: {', '.join(known) or 'none'})")
        return 0
    print(f"plant {args.plant}: {len(fruits)} fruits, {len(stems)} stems")
    print(f"{'id':>4}  {'status':<12} {'ripeness':<9} {'x_mm':>8} {'y_mm':>8} {'z_mm':>8} {'sigma_mm':>8} "
          f"{'radius_mm':>9} {'seen':>5} {'views':>5} {'confirmed':>9}  reason")
    for f in fruits:
        x, y, z = (1000 * f.position).tolist()
        print(f"{f.id:>4}  {f.status:<12} {f.ripeness:<9} {x:>8.1f} {y:>8.1f} {z:>8.1f} {1000 * f.sigma_m:>8.1f} "
              f"{1000 * f.radius_m:>9.1f} {f.times_seen:>5} {len(f.views):>5} {'yes' if confirms(f) else 'no':>9}  "
              f"{f.reason}")
    for s in stems:
        print(f"stem {s.id}: {(1000 * s.start).round(1).tolist()} -> {(1000 * s.end).round(1).tolist()} mm, "
              f"radius {1000 * s.radius_m:.1f} mm")
    return 0
