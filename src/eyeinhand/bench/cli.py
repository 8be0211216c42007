"""``eyeinhand bench [--quick] [--only SECTION] [--seeds N...] [--out DIR] [--json] [--rewrite | --update]
[--scheduler ADDRESS]``: the quantitative study."""
from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

from eyeinhand import config
from eyeinhand.bench import cluster, report
from eyeinhand.bench.sections import FROM_TRIALS, SECTIONS, Options
from eyeinhand.errors import EyeInHandError

# viewpoint rates come from the harvest trials themselves
ALIASES = {"viewpoints": "harvest"}

SPEC = [
    config.Param("micro", dict, "micro-benchmark settings: timeout_s"),
    config.Param("slam", dict, "bench_slam.py: sequences (name: scene, frames, back_m), compare_rev"),
    config.Param("harvest", dict, "harvest trials: scenes (glob), seeds, quick_seeds, quick_scenes, workers, "
                 "trial_timeout_s, launch (fresh or reset), compare_launch"),
    config.Param("displacement", dict, "push trials: the harvest keys plus push_cm"),
    config.Param("cluster", dict, "--scheduler: connect_timeout_s"),
    config.Param("speed", dict, "approach speed trials: the harvest keys plus approach_max_speeds_mps"),
    config.Param("harvest_light", dict, "light-variant trials: set, split, variants and the harvest keys but scenes"),
    config.Param("views", dict, "active perception trials: strategies, quick_scenes per split and kind, workers, "
                 "trial_timeout_s, cycle_timeout_s"),
    config.Param("plant", dict, "whole-plant sessions: scene, visits, quick_test_seeds, quick_train_seeds, workers, "
                 "session_timeout_s"),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="fewer trials and seeds (fits in ~10 minutes)")
    parser.add_argument("--only", action="append", choices=sorted(SECTIONS) + sorted(ALIASES), metavar="SECTION",
                        help=f"run only this section (repeatable): {', '.join(list(SECTIONS) + list(ALIASES))}")
    parser.add_argument("--seeds", type=int, nargs="+", metavar="N",
                        help="the trial sections (harvest, displacement, speed) use these seeds instead of "
                             "config/bench.yaml's (with every scene unless --quick)")
    parser.add_argument("--out", type=Path, default=config.PACKAGE_ROOT / "bench" / "out",
                        help="output folder for report.md, plots and bench.json (default bench/out/)")
    parser.add_argument("--json", action="store_true", help="print bench.json to stdout at the end")
    parser.add_argument("--rewrite", action="store_true",
                        help="run nothing: re-render report.md, the plots and bench.json from DIR/results.json of an "
                             "earlier run (the trial sections' numbers are recomputed from its stored trials)")
    parser.add_argument("--update", action="store_true",
                        help="run the --only sections and replace just them in DIR's stored run (results.json), "
                             "keeping the other sections; the report names the sections re-run and when")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the harvest and displacement trials on the workers of the Dask scheduler at ADDRESS "
                             "(e.g. tcp://127.0.0.1:8786), each trial with its own roscore; default: local processes")


def rewrite(out_dir: Path) -> tuple[list, str, str]:
    """The stored sections of the run in ``out_dir``, trial sections recomputed from their trials."""
    results, label, date = report.read_results(out_dir)
    for i, res in enumerate(results):
        if res.name in FROM_TRIALS and "trials" in res.details:
            fresh = FROM_TRIALS[res.name](res.details["trials"])
            fresh.seconds, fresh.error = res.seconds, res.error
            results[i] = fresh
    return results, label, date


def run(args: argparse.Namespace) -> int:
    out_dir = args.out.resolve()
    if args.update and not args.only:
        print("eyeinhand bench: --update needs --only SECTION (which sections to re-run)", file=sys.stderr)
        return 2
    stored = None
    if args.rewrite or args.update:
        try:
            stored = rewrite(out_dir)
        except EyeInHandError as err:
            print(f"eyeinhand bench: {err}", file=sys.stderr)
            return 2
    if args.rewrite:
        results, label, date = stored
    else:
        try:
            results, names, label = run_sections(args, out_dir)
        except EyeInHandError as err:  # the cluster could not be reached
            print(f"eyeinhand bench: {err}", file=sys.stderr)
            return 2
        date = None
        if stored is not None:  # --update: the fresh sections replace theirs in the stored run
            previous, previous_label, date = stored
            fresh = {r.name: r for r in results}
            results = [fresh.pop(r.name, r) for r in previous] + list(fresh.values())
            label = relabel(previous_label, names, time.strftime('%Y-%m-%d %H:%M:%S'))
    data = report.write(results, out_dir, label, date)
    print(f"bench: wrote {out_dir / 'report.md'} and {out_dir / 'bench.json'}"
          + (f" from {report.RESULTS_FILE}" if args.rewrite else ""))
    if args.json:
        print(json.dumps(data, sort_keys=True))
    return 1 if any(r.error for r in results) and not args.rewrite else 0


def relabel(label: str, names: list[str], when: str) -> str:
    """A run's label after ``names`` were re-run at ``when``: an earlier re-run note of the same sections goes."""
    note = f"{', '.join(names)} re-run on "
    return "; ".join([part for part in label.split("; ") if not part.startswith(note)] + [note + when])


def run_sections(args: argparse.Namespace, out_dir: Path) -> tuple[list, list[str], str]:
    """Run the chosen sections (all by default, in their fixed order); (results, section names, run label)."""
    settings = config.check(SPEC, config.defaults("bench"), where="config/bench.yaml")
    names = [ALIASES.get(n, n) for n in (args.only or SECTIONS)]
    names = [n for n in SECTIONS if n in names]
    opts = Options(quick=args.quick, out_dir=out_dir, settings=settings,
                   seeds=tuple(args.seeds) if args.seeds else None)
    results = []
    with contextlib.ExitStack() as stack:
        if args.scheduler:
            stack.enter_context(cluster.connect(args.scheduler, settings["cluster"]["connect_timeout_s"]))
        for name in names:
            results.append(run_section(name, opts))
    return results, names, opts.label()


def run_section(name: str, opts: Options) -> report.SectionResult:
    """One section's result, timed; its EyeInHandError becomes the section's error."""
    started = time.monotonic()
    try:
        res = SECTIONS[name](opts)
    except EyeInHandError as err:
        res = report.SectionResult(name, error=str(err))
    res.seconds = time.monotonic() - started
    print(f"bench: {name}: {'error: ' + res.error if res.error else 'done'} ({res.seconds:.0f} s)", flush=True)
    return res
