"""``eyeinhand harvest-series TRIALS.json``: harvest trials one after another in one ROS graph, reset between them.

TRIALS.json is a list of trials, each a mapping with ``scene`` (a scene YAML) and optionally ``seed``,
``record`` (a bag path, as ``eyeinhand harvest --record``), ``push_cm``, ``approach_max_speed_mps`` and
``track_target``, the options of ``eyeinhand harvest`` that a reset can change (the servo strategy only: another
transition table or SLAM needs a new launch). Each trial prints one JSON line as it ends, with the keys of
``eyeinhand harvest --json`` (its ``cpu_s`` and ``total_wall_time_s`` counted from the start of its reset) and
``series_index``, its place in the series. How the reset works: :mod:`eyeinhand.ros.trial_series`.

Exit status 0 when every trial ran (whatever their scores), 3 when the graph could not run the next trial
(one line on stderr says why; the trials after the last printed one did not run).
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from eyeinhand import config
from eyeinhand.errors import InputError
from eyeinhand.eval.harvest import MAX_APPROACH_SPEED_MPS, add_timeout_argument

KEYS = {"scene": str, "seed": int, "record": str, "push_cm": float, "approach_max_speed_mps": float,
        "track_target": bool}
KIND_NAMES = {str: "a string", int: "an integer", float: "a finite number", bool: "true or false"}
BROKEN_EXIT = 3


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trials", metavar="TRIALS.json", help="a JSON list of trials (see eyeinhand.eval.series)")
    add_timeout_argument(parser)
    parser.add_argument("--keep-logs", action="store_true", help="keep the ROS log directory")


def check_trials(data) -> list[dict]:
    """The trials of a TRIALS.json document, checked (InputError names the first bad one)."""
    if not isinstance(data, list) or not data:
        raise InputError("TRIALS.json must hold a non-empty list of trials")
    trials = []
    for index, trial in enumerate(data):
        where = f"trial {index}"
        if not isinstance(trial, dict) or "scene" not in trial:
            raise InputError(f"{where}: a mapping with at least 'scene' expected")
        unknown = sorted(set(trial) - set(KEYS))
        if unknown:
            raise InputError(f"{where}: unknown key(s) {', '.join(unknown)}; known: {', '.join(KEYS)}")
        out = {}
        for key, value in trial.items():
            kind = KEYS[key]
            ok = value is None and key != "scene" or (
                isinstance(value, bool) if kind is bool else
                isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
                if kind is float else isinstance(value, kind) and not isinstance(value, bool))
            if not ok:
                raise InputError(f"{where}: {key} must be {KIND_NAMES[kind]}, got {value!r}")
            out[key] = float(value) if kind is float and value is not None else value
        speed = out.get("approach_max_speed_mps")
        if speed is not None and not 0.0 <= speed <= MAX_APPROACH_SPEED_MPS:
            raise InputError(f"{where}: approach_max_speed_mps must be in [0, {MAX_APPROACH_SPEED_MPS:g}] m/s")
        trials.append(out)
    return trials


def run(args: argparse.Namespace) -> int:
    trials = check_trials(config.read_yaml(args.trials))  # YAML reads JSON; ConfigError names the file

    from eyeinhand.ros.trial_series import SeriesBroken, run_series  # the ROS layer, only when trials run

    def emit(result: dict) -> None:
        print(json.dumps(result), flush=True)

    try:
        run_series(trials, args.timeout, emit, args.keep_logs)
    except SeriesBroken as err:
        print(f"eyeinhand harvest-series: the series stopped: {err}", file=sys.stderr)
        return BROKEN_EXIT
    return 0
