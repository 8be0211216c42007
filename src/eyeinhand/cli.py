"""The ``eyeinhand`` command line: one entry point, one subcommand per job.

``scripts/eyeinhand`` enters the project environment (venv + catkin devel space) and calls
:func:`main`. Each subcommand lives in its own module, imported only when it is run, so that
``eyeinhand --help`` stays fast. A module provides ``add_arguments(parser)`` and ``run(args) -> int``.

Layers: these modules are the core and import no ROS package; a subcommand that runs a ROS graph
(``harvest``, ``demo``) imports its part of :mod:`eyeinhand.ros` inside its ``run``, where it is
dispatched. While a subcommand runs, SIGTERM, SIGINT and SIGHUP raise
:class:`eyeinhand.processes.Interrupted`, so its cleanup runs; the exit status is then 128 + the
signal number.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from eyeinhand.errors import EyeInHandError
from eyeinhand.processes import Interrupted, signals_interrupt

# name -> (module providing add_arguments/run, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "exec": ("eyeinhand.cli", "run CMD ARGS... inside the project environment (venv + catkin devel space)"),
    "demo": ("eyeinhand.demo", "run the main job: one simulated harvest cycle, headless"),
    "harvest": ("eyeinhand.eval.harvest", "one simulated harvest cycle on a scene, scored from ground truth (--json)"),
    "harvest-series": ("eyeinhand.eval.series", "harvest trials one after another in one ROS graph, the scene "
                       "and the state machine reset between them (one JSON line each)"),
    "harvest-plant": ("eyeinhand.eval.plant", "whole-plant sessions (visits 1..N) on a seeded plant, scored from "
                      "ground truth (--json)"),
    "score": ("eyeinhand.eval.bag_rescore",
              "re-score a recorded harvest cycle (.bag) offline, like the live run (--json)"),
    "detect": ("eyeinhand.detection.cli", "fruit features of image files (the paper's CIELab blob by default)"),
    "calibrate-detector": ("eyeinhand.detection.calibrate", "fit a detector's colour ranges to labelled pixels "
                           "(--mask or --roi), write a --params YAML"),
    "calibrate-gains": ("eyeinhand.camera.cli_gains", "colour gains from an image of a grey reference"),
    "calibrate-camera": ("eyeinhand.camera.cli_calibrate", "camera_info YAML from chessboard images"),
    "bench": ("eyeinhand.bench.cli", "the quantitative study: micro-benchmarks, harvest trials, report"),
    "servo-check": ("eyeinhand.servo.check", "check the ViSP IBVS binding against numpy; closed-loop convergence"),
    "slam-eval": ("eyeinhand.slam.evaluate", "run the semi-dense SLAM on a TUM-style folder: ATE, depth errors, fps"),
    "export-sequence": ("eyeinhand.slam.export", "render a simulated plant scan into a TUM-style folder"),
    "map": ("eyeinhand.world.cli", "show or clear a plant's world map (fruit hypotheses, stems) in the map file"),
}

USAGE = "usage: eyeinhand [-h] SUBCOMMAND [ARGS...]"


def _help() -> str:
    width = max(map(len, SUBCOMMANDS))
    lines = [
        USAGE,
        "",
        "Eye-in-hand sensing and visual servo control for harvesting robots (Barth et al. 2016).",
        "",
        "subcommands:",
    ]
    lines += [f"  {name:<{width}}  {text}" for name, (_, text) in SUBCOMMANDS.items()]
    lines += ["", "`eyeinhand SUBCOMMAND --help` describes one subcommand."]
    return "\n".join(lines)


# --- eyeinhand exec --------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("command", help="program to run")
    parser.add_argument("args", nargs=argparse.REMAINDER, help="its arguments")


def run(args: argparse.Namespace) -> int:
    try:
        os.execvp(args.command, [args.command, *args.args])
    except OSError as err:
        raise EyeInHandError(f"cannot run {args.command!r}: {err.strerror}") from None
    return 0  # not reached


# --------------------------------------------------------------------------------------------------
def main(argv: list[str]) -> int:
    """Run one subcommand; returns the process exit status. Errors are one line on stderr."""
    if not argv or argv[0] in ("-h", "--help"):
        print(_help(), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(f"{USAGE}\neyeinhand: unknown subcommand {name!r}; choose from {', '.join(SUBCOMMANDS)}",
              file=sys.stderr)
        return 2
    module_name, text = SUBCOMMANDS[name]
    try:
        module = importlib.import_module(module_name)
        parser = argparse.ArgumentParser(prog=f"eyeinhand {name}", description=text)
        module.add_arguments(parser)
        if name == "exec":
            # everything after CMD belongs to CMD, including options such as -c
            if not rest or rest[0] in ("-h", "--help"):
                parser.print_help(sys.stdout if rest else sys.stderr)
                return 0 if rest else 2
            args = argparse.Namespace(command=rest[0], args=rest[1:])
        else:
            args = parser.parse_args(rest)
        with signals_interrupt():
            return int(module.run(args) or 0)
    except EyeInHandError as err:
        print(f"eyeinhand {name}: {err}", file=sys.stderr)
        return 1
    except Interrupted as err:
        print(f"eyeinhand {name}: interrupted by {err}", file=sys.stderr)
        return err.exit_status
    except KeyboardInterrupt:
        print(f"eyeinhand {name}: interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # the CLI boundary: the user gets one line, developers can ask for more
        if os.environ.get("EYEINHAND_DEBUG"):
            raise
        print(f"eyeinhand {name}: internal error: {type(err).__name__}: {err} "
              "(set EYEINHAND_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1
