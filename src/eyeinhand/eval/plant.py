"""``eyeinhand harvest-plant``: whole-plant sessions on a seeded plant, scored from ground truth (issue 14).

``--visit N`` runs visits 1..N of the plant (:func:`run_visits`), each a session on its own ROS graph in a
process of its own (``harvest-plant --one-visit``, :mod:`eyeinhand.ros.plant_runner`; rospy joins one
master per process): the world model's map file persists from one visit to the next, the fruits
harvested on a visit are off the plant on the next, and fruits ripen by their ``ripens_at_visit``.
The JSON line is the last visit's score (:mod:`eyeinhand.eval.plant_score` defines every field) with a
summary of each visit under ``visits`` and, from visit 2 on, ``revisit_time_ratio`` (the last visit's
session time over the first's). ``--record DIR`` keeps a bag of each visit in DIR
(``<scene>_seed<N>_visit<V>.bag``, its path under the visit's ``bag``); ``eyeinhand score BAG`` re-scores
one to the visit's numbers.
"""
from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import yaml

from eyeinhand import config
from eyeinhand.errors import EyeInHandError, InputError
from eyeinhand.eval.harvest import add_timeout_argument, check_approach_speed, settings
from eyeinhand.processes import ProcessGroup, shielded

PLANT_SCENE = config.CONFIG_DIR / "scenes" / "plant" / "plant.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", default=str(PLANT_SCENE),
                        help="scene YAML (default: config/scenes/plant/plant.yaml)")
    parser.add_argument("--seed", type=int, default=None, help="the plant's seed (default: the scene's)")
    parser.add_argument("--visit", type=int, default=1,
                        help="run visits 1..N of the plant, report the last (default 1)")
    parser.add_argument("--approach-max-speed", type=float, default=None, metavar="MPS",
                        help="largest scheduled approach speed, m/s (default config/application_control.yaml)")
    parser.add_argument("--map-file", default=None, help="the world map file to start from and keep (default: a "
                        "fresh one for the run)")
    parser.add_argument("--one-visit", action="store_true", help="one session on the scene as it is (its visit and "
                        "harvested fields), on --map-file: what each visit of a run does in a process of its own")
    parser.add_argument("--record", metavar="DIR", default=None, help="record a bag of each visit into DIR "
                        "(with --one-visit: the bag file); `eyeinhand score BAG` re-scores it")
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


def visit_command(scene: Path, map_file: Path, args: argparse.Namespace) -> list[str]:
    """The ``harvest-plant --one-visit`` command line of one visit (scene file ``<name>_seed<N>_visit<V>.yaml``)."""
    cmd = [str(config.PACKAGE_ROOT / "scripts" / "eyeinhand"), "harvest-plant", "--one-visit", "--scene", str(scene),
           "--map-file", str(map_file), "--timeout", str(args.timeout), "--json"]
    if args.approach_max_speed is not None:
        cmd += ["--approach-max-speed", str(args.approach_max_speed)]
    if args.record:
        cmd += ["--record", str(Path(args.record).resolve() / f"{scene.stem}.bag")]
    return cmd + (["--keep-logs"] if args.keep_logs else [])


def run_visits(args: argparse.Namespace) -> dict:
    """Visits 1..``args.visit`` of one plant, each scored: the last visit's score, every visit's under ``visits``."""
    source = Path(args.scene)
    if not source.is_file():
        raise InputError(f"no scene file {source}")
    if args.seed is not None and args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    if not 1 <= args.visit <= 10:
        raise InputError(f"--visit must be in [1, 10], got {args.visit}")
    base = config.load_yaml(source)
    if args.seed is not None:
        base["seed"] = args.seed
    if args.record:
        Path(args.record).mkdir(parents=True, exist_ok=True)
    cfg = settings()
    t0 = time.monotonic()
    workdir = Path(tempfile.mkdtemp(prefix="eyeinhand-plant-"))
    map_file = Path(args.map_file).resolve() if args.map_file else workdir / "world_map.sqlite"
    results, harvested = [], set()
    try:
        for visit in range(1, args.visit + 1):
            path = workdir / f"{source.stem}_seed{base.get('seed', 0)}_visit{visit}.yaml"
            path.write_text(yaml.safe_dump({**base, "visit": visit, "harvested": sorted(harvested)}))
            group = ProcessGroup(workdir / f"visit{visit}")
            group.folder.mkdir()
            try:
                proc = group.start("harvest-plant", visit_command(path, map_file, args))
                deadline = time.monotonic() + args.timeout + cfg["ready_timeout_s"] + cfg["master_timeout_s"]
                while proc.poll() is None and time.monotonic() < deadline:
                    time.sleep(0.5)
            finally:
                with shielded():
                    group.stop(cfg["stop_grace_s"] + 3.0)  # its own stop takes up to stop_grace_s
            lines = [ln for ln in group.tail("harvest-plant", 400).splitlines() if ln.startswith("{")]
            if not lines:
                raise EyeInHandError(f"visit {visit} gave no result: {group.tail('harvest-plant', 3)}")
            result = json.loads(lines[-1])
            harvested |= {f["index"] for f in result["fruits"] if f["harvested"]}
            results.append(result)
    finally:
        if not args.keep_logs:
            shutil.rmtree(workdir, ignore_errors=True)
    out = dict(results[-1], visits=results)
    if args.visit > 1 and results[0].get("session_time_s") and results[-1].get("session_time_s") is not None:
        out["revisit_time_ratio"] = round(results[-1]["session_time_s"] / results[0]["session_time_s"], 3)
    out["total_wall_time_s"] = round(time.monotonic() - t0, 1)
    if args.keep_logs:
        out["logs"] = str(workdir)
    return out


def run(args: argparse.Namespace) -> int:
    check_approach_speed(args.approach_max_speed)
    if args.one_visit:
        if not args.map_file:
            raise InputError("--one-visit needs --map-file")
        from eyeinhand.ros.plant_runner import run_one_visit  # the ROS layer, only when a session is run

        result = run_one_visit(Path(args.scene), Path(args.map_file), args.timeout, args.approach_max_speed,
                               args.keep_logs, Path(args.record) if args.record else None)
    else:
        result = run_visits(args)
    print(json.dumps(result) if args.json else "\n".join(summary_lines(result)))
    return 0 if result.get("complete") else 1
