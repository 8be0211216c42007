"""``eyeinhand bench [--quick] [--only SECTION] [--seeds N...] [--out DIR] [--json] [--rewrite]``: the quantitative
study."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from eyeinhand import config
from eyeinhand.bench import report
from eyeinhand.bench.sections import FROM_TRIALS, SECTIONS, Options
from eyeinhand.errors import EyeInHandError

# viewpoint rates come from the harvest trials themselves
ALIASES = {"viewpoints": "harvest"}

SPEC = [
    config.Param("micro", dict, "micro-benchmark settings: timeout_s"),
    config.Param("harvest", dict, "harvest trials: scenes (glob), seeds, quick_seeds, quick_scenes, workers, "
                 "trial_timeout_s"),
    config.Param("displacement", dict, "push trials: the harvest keys plus push_cm"),
]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="fewer trials and seeds (fits in ~10 minutes)")
    parser.add_argument("--only", action="append", choices=sorted(SECTIONS) + sorted(ALIASES), metavar="SECTION",
                        help=f"run only this section (repeatable): {', '.join(list(SECTIONS) + list(ALIASES))}")
    parser.add_argument("--seeds", type=int, nargs="+", metavar="N",
                        help="the trial sections (harvest, displacement) use these seeds instead of "
                             "config/bench.yaml's (with every scene unless --quick)")
    parser.add_argument("--out", type=Path, default=config.PACKAGE_ROOT / "bench" / "out",
                        help="output folder for report.md, plots and bench.json (default bench/out/)")
    parser.add_argument("--json", action="store_true", help="print bench.json to stdout at the end")
    parser.add_argument("--rewrite", action="store_true",
                        help="run nothing: re-render report.md, the plots and bench.json from DIR/results.json of an "
                             "earlier run (the trial sections' numbers are recomputed from its stored trials)")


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
    if args.rewrite:
        out_dir = args.out.resolve()
        try:
            results, label, date = rewrite(out_dir)
        except EyeInHandError as err:
            print(f"eyeinhand bench: {err}", file=sys.stderr)
            return 2
        data = report.write(results, out_dir, label, date)
        print(f"bench: rewrote {out_dir / 'report.md'} and {out_dir / 'bench.json'} from {report.RESULTS_FILE}")
        if args.json:
            print(json.dumps(data, sort_keys=True))
        return 0
    settings = config.check(SPEC, config.defaults("bench"), where="config/bench.yaml")
    names = [ALIASES.get(n, n) for n in (args.only or SECTIONS)]
    names = [n for n in SECTIONS if n in names]
    opts = Options(quick=args.quick, out_dir=args.out.resolve(), settings=settings,
                   seeds=tuple(args.seeds) if args.seeds else None)
    results = []
    for name in names:
        started = time.monotonic()
        try:
            res = SECTIONS[name](opts)
        except EyeInHandError as err:
            res = report.SectionResult(name, error=str(err))
        res.seconds = time.monotonic() - started
        print(f"bench: {name}: {'error: ' + res.error if res.error else 'done'} ({res.seconds:.0f} s)", flush=True)
        results.append(res)
    data = report.write(results, opts.out_dir, opts.label())
    print(f"bench: wrote {opts.out_dir / 'report.md'} and {opts.out_dir / 'bench.json'}")
    if args.json:
        print(json.dumps(data, sort_keys=True))
    return 1 if any(r.error for r in results) else 0
