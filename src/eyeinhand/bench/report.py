"""Writing ``bench.json``, ``report.md`` and its PNG plots from the sections' results."""
from __future__ import annotations

import dataclasses
import json
import platform
import time
from pathlib import Path

from eyeinhand.bench.run import SectionResult
from eyeinhand.errors import InputError

# published anchors the report compares against (from the benchmark issue and the paper)
ANCHORS = {
    "hemming2014_single_view": 0.69,
    "hemming2014_five_views": 0.90,
    "sweeper_success": 0.61,
    "sweeper_cycle_s": 24.0,
    "harvey_success": 0.58,
    "paper_cycle_s": 45.0,
}


RESULTS_FILE = "results.json"


def read_results(out_dir: Path) -> tuple[list[SectionResult], str, str]:
    """(section results, run label, date) stored by :func:`write` in ``out_dir``."""
    path = out_dir / RESULTS_FILE
    try:
        stored = json.loads(path.read_text())
        results = [SectionResult(**s) for s in stored["sections"]]
        return results, stored["run"], stored["date"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise InputError(f"{path}: not a stored benchmark run ({err})") from None


def nest(flat: dict) -> dict:
    """``{"harvest.trials": 3}`` -> ``{"harvest": {"trials": 3}}``."""
    out: dict = {}
    for key, value in flat.items():
        node = out
        *heads, last = key.split(".")
        for head in heads:
            node = node.setdefault(head, {})
        node[last] = value
    return out


def bench_json(results: list[SectionResult], run: str, date: str | None = None) -> dict:
    flat: dict = {}
    for res in results:
        flat.update(res.values)
    data = nest(flat)
    data["meta"] = {
        "quick": run.startswith("quick"),
        "run": run,
        "date": date or time.strftime("%Y-%m-%d %H:%M:%S"),
        "machine": f"{platform.machine()}, {platform.system()}, {__import__('os').cpu_count()} cores",
        "sections": {r.name: {"seconds": round(r.seconds, 1), "error": r.error} for r in results},
    }
    return data


def _fmt(value, digits: int = 3) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _plot_viewpoints(details: dict, path: Path) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    views = {k: v for k, v in details.get("viewpoints", {}).items() if v.get("trials")}
    if not views:
        return False
    levels = list(views)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    xs = range(len(levels))
    ax.bar([x - 0.2 for x in xs], [views[k]["single_rate"] for k in levels], 0.4, label="home view only")
    ax.bar([x + 0.2 for x in xs], [views[k]["multi_rate"] for k in levels], 0.4, label="after the scan")
    ax.axhline(ANCHORS["hemming2014_single_view"], ls="--", c="grey", label="Hemming 2014: best single view 69%")
    ax.axhline(ANCHORS["hemming2014_five_views"], ls=":", c="k", label="Hemming 2014: five views 90%")
    ax.set_xticks(list(xs), levels)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("fruit detection rate")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def _plot_hist(trials: list[dict], key: str, label: str, path: Path, limit: float | None = None) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    values = [float(t[key]) for t in trials if t.get(key) is not None]
    if not values:
        return False
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.hist(values, bins=min(20, max(5, len(values) // 3)))
    if limit is not None:
        ax.axvline(limit, c="r", ls="--", label=f"limit {limit:g}")
        ax.legend(fontsize=8)
    ax.set_xlabel(label)
    ax.set_ylabel("trials")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def _rescored(trials: list[dict], summary: dict) -> str:
    """One sentence: how many trials' bags re-score offline (``eyeinhand score``) to the live result."""
    if not summary.get("rescored"):
        return "No bag of these trials was re-scored."
    text = (f"Re-scored offline from their bags (`scripts/eyeinhand score BAG`): {summary['rescored_identical']} of "
            f"{summary['rescored']} identical to the live result.")
    odd = [f"{t['id']} ({', '.join(t['rescore_mismatch'])})" for t in trials if t.get("rescore_mismatch")]
    return text + (" Differing keys: " + "; ".join(odd) + "." if odd else "")


def _pct(value) -> str:
    return "n/a" if value is None else f"{value:.0%}"


def _launch_lines(launch: dict) -> list[str]:
    """The harvest trials run fresh (a new ROS graph each) and reset (one graph per worker), side by side."""
    per, values = launch["by_launch"], launch["values"]
    lines = ["", "### Fresh launch vs reset between trials", "",
             "The same scenes and seeds, each trial once in a new ROS graph (`eyeinhand harvest`) and once in a graph "
             "kept from the worker's previous trial with the scene and the state machine reset "
             "(`eyeinhand harvest-series`). CPU-s: the trial's whole process tree from its start (fresh, start-up "
             "included) or its reset to the cycle's end; wall s likewise.", "",
             "| launch | trials | success | lateral mm (median) | cycle s (median) | CPU-s per trial (mean / median) "
             "| wall s per trial (mean / median) |", "|---|---|---|---|---|---|---|"]
    for name, g in per.items():
        lines.append(f"| {name} | {g['trials']} | {g['success_rate']:.0%} | {_fmt(g['lateral_error_mm_median'])} | "
                     f"{_fmt(g['cycle_time_s_median'])} | {_fmt(g['cpu_s_mean'])} / {_fmt(g['cpu_s_median'])} | "
                     f"{_fmt(g['wall_s_mean'])} / {_fmt(g['wall_s_median'])} |")
    ratio = {k: _fmt(values[f"reset_over_fresh.{k}"]) for k in ("cpu_s", "wall_s", "cycle_time_s")}
    lines += ["", f"Reset over fresh: CPU {ratio['cpu_s']}, wall {ratio['wall_s']} (means), "
              f"cycle {ratio['cycle_time_s']}. "
              f"Success agrees in {_pct(values['success_agreement'])} of {values['pairs']} pairs; the lateral "
              f"errors differ by {_fmt(values['lateral_diff_mm_median'])} mm (median).", ""]
    return lines


def _trial_table(trials: list[dict]) -> list[str]:
    lines = ["| trial | scene | seed | launch | strategy | push cm | success | lateral mm | stop mm | cycle s | "
             "failure |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for t in trials:
        lines.append(f"| {t['id']} | {t['scene']} | {t['seed']} | {t.get('launch') or ''} | "
                     f"{t.get('strategy') or ''} | "
                     f"{_fmt(t.get('push_cm'))} | {t.get('success')} | {_fmt(t.get('lateral_error_mm'))} | "
                     f"{_fmt(t.get('stop_distance_mm'))} | {_fmt(t.get('cycle_time_s'))} | {t.get('failure') or ''} |")
    return lines + [""]


def _views_lines(details: dict, out_dir: Path) -> list[str]:
    """The views section: per split, scene kind and strategy, found / harvested / views / time; a plot of the test
    split's rates."""
    lines = ["## Active perception: fixed scan vs Move-To-See vs the view planner", "",
             "Severe-occlusion scenes (config/scenes/occlusion; `view`: a reachable view sees the fruit, `none`: none "
             "does). Found: the strategy handed a view of the fruit to VisualServo; harvested: the scored success; "
             "views: the search's moves (median over found trials); search s: sim time in PlanView / MoveToSee "
             "(median over found trials); gave up: the cycle ended in Error from the search.", "",
             "| split / kind | strategy | trials | found | harvested | views | search s | cycle s (median / max) | "
             "gave up |", "|---|---|---|---|---|---|---|---|---|"]
    for key, g in details["by_group"].items():
        split, kind, name = key.split("/")
        lines.append(f"| {split} / {kind} | {name} | {g['trials']} | {_fmt(g['found_rate'])} | "
                     f"{_fmt(g['harvest_rate'])} | {_fmt(g['views_median'])} | {_fmt(g['search_s_median'])} | "
                     f"{_fmt(g['cycle_time_s_median'])} / {_fmt(g['cycle_time_s_max'])} | {_fmt(g['gave_up_rate'])} |")
    lines += ["", "Every trial (rerun one with `scripts/eyeinhand harvest --scene SCENE --seed SEED --strategy "
              "servo|mts|views --json`):", ""]
    lines += _trial_table(details["trials"])
    if _plot_views(details, out_dir / "views.png"):
        lines += ["![found and harvested per strategy, test scenes with a reachable view](views.png)", ""]
    return lines


def _plot_views(details: dict, path: Path) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = {k.split("/")[2]: g for k, g in details["by_group"].items() if k.startswith("test/view/")}
    if not groups:
        return False
    names = list(groups)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    x = range(len(names))
    ax.bar([i - 0.2 for i in x], [groups[n]["found_rate"] or 0 for n in names], 0.4, label="found")
    ax.bar([i + 0.2 for i in x], [groups[n]["harvest_rate"] or 0 for n in names], 0.4, label="harvested")
    ax.set_xticks(list(x), names)
    ax.set_ylim(0, 1)
    ax.set_ylabel("rate (test scenes with a reachable view)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def _rescore(mismatch) -> str:
    """A visit's re-scoring: no bag, identical, or the keys that differ."""
    return "no bag" if mismatch is None else "identical" if not mismatch else ", ".join(mismatch)


def _plant_lines(details: dict) -> list[str]:
    """The plant section: how it was measured, the test and training groups, every session."""
    lines = ["## Whole-plant sessions (issue 14)", "",
             "Each trial is `scripts/eyeinhand harvest-plant --seed SEED --visit N --json` on "
             "config/scenes/plant/plant.yaml: visit 1 maps and harvests the plant, visit 2 finds the fruit that "
             "ripened, visit 3 finds nothing new. Scored from ground truth by src/eyeinhand/eval/plant_score.py "
             "(its docstring defines every number): the harvest rate pools the first visits' ripe fruit that the "
             "scorer's own IK test reaches; unripe attempts and stem contacts count every visit; the map error is "
             "each fruit's distance to the nearest map fruit at the end of visit 1; the time per fruit runs from "
             "the session's start (scan included) to each harvest; the revisit ratio is the last visit's session "
             "time over the first's. Each visit records a bag (bags/<trial>/); `scripts/eyeinhand score BAG` "
             "re-scores it, and the rescore column names the keys whose offline value differs (none: identical).",
             "",
             "| group | sessions | ripe reachable | harvested | rate | unripe attempts | stem contacts | "
             "map mm (median, p90) | s per fruit | session s | revisit ratio |", "|---" * 11 + "|"]
    for group, g in details["by_group"].items():
        lines.append(f"| {group} | {g['sessions']} | {g['fruits_ripe_reachable']} | {g['fruits_harvested']} | "
                     f"{_fmt(g['harvest_rate'])} | {g['unripe_attempts']} | {g['stem_contacts']} | "
                     f"{_fmt(g['map_error_mm_median'])}, {_fmt(g['map_error_mm_p90'])} | "
                     f"{_fmt(g['time_per_fruit_s_median'])} | {_fmt(g['session_time_s'])} | "
                     f"{_fmt(g['revisit_time_ratio'])} |")
    lines += ["", "| trial | visit | ripe | reachable | harvested | unripe | contacts | map mm | s per fruit | "
              "session s | rescore | failure |", "|---" * 12 + "|"]
    for t in details["trials"]:
        for v in t.get("visits") or [{}]:
            lines.append(f"| {t['id']} | {v.get('visit', '')} | {v.get('fruits_ripe', '')} | "
                         f"{v.get('fruits_ripe_reachable', '')} | {v.get('fruits_harvested', '')} | "
                         f"{v.get('unripe_attempts', '')} | {v.get('stem_contacts', '')} | "
                         f"{_fmt(v.get('map_error_mm_median'))} | {_fmt(v.get('time_per_fruit_s_median'))} | "
                         f"{_fmt(v.get('session_time_s'))} | {_rescore(v.get('rescore_mismatch'))} | "
                         f"{v.get('failure') or t.get('failure') or ''} |")
    return lines + [""]


def write(results: list[SectionResult], out_dir: Path, run: str, date: str | None = None) -> dict:
    """Write bench.json, report.md, the plots and results.json (every section's result, with the trials, for
    ``eyeinhand bench --rewrite``) into ``out_dir``; return the bench.json mapping."""
    out_dir.mkdir(parents=True, exist_ok=True)
    data = bench_json(results, run, date)
    (out_dir / "bench.json").write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    stored = {"run": run, "date": data["meta"]["date"], "sections": [dataclasses.asdict(r) for r in results]}
    (out_dir / RESULTS_FILE).write_text(json.dumps(stored, indent=1, sort_keys=True, default=str) + "\n")
    by_name = {r.name: r for r in results}
    lines = ["# eyeinhand benchmark report", "",
             f"{data['meta']['date']}, {data['meta']['machine']}, run: {run}. "
             "Every number below was measured by this run; `bench.json` holds them.", ""]
    lines += ["## Sections", "", "| section | seconds | status |", "|---|---|---|"]
    for r in results:
        lines.append(f"| {r.name} | {r.seconds:.0f} | {'error: ' + r.error if r.error else 'ok'} |")
    lines.append("")
    flat_rows = [(k, v) for r in results for k, v in r.values.items()]
    if flat_rows:
        lines += ["## Key numbers", "", "| key | value |", "|---|---|"]
        lines += [f"| `{k}` | {_fmt(v)} |" for k, v in flat_rows]
        lines.append("")
    harvest = by_name.get("harvest")
    if harvest and harvest.details:
        s = harvest.details["summary"]
        lines += ["## Harvest trials", "",
                  f"{s['trials']} trials, {s['successes']} successes ({100 * s['success_rate']:.0f}%). "
                  f"Anchors: SWEEPER {ANCHORS['sweeper_success']:.0%} / {ANCHORS['sweeper_cycle_s']:.0f} s, "
                  f"Harvey {ANCHORS['harvey_success']:.0%}, the paper ~{ANCHORS['paper_cycle_s']:.0f} s per cycle.",
                  "", "| occlusion | trials | success | cycle s (median / p90) | lateral mm (median / p90) | "
                  "stop mm (median) |", "|---|---|---|---|---|---|"]
        for level, g in [*harvest.details["by_occlusion"].items(), ("all", s)]:
            lines.append(f"| {level} | {g['trials']} | {g['success_rate']:.0%} | {_fmt(g['cycle_time_s_median'])} / "
                         f"{_fmt(g['cycle_time_s_p90'])} | {_fmt(g['lateral_error_mm_median'])} / "
                         f"{_fmt(g['lateral_error_mm_p90'])} | {_fmt(g['stop_distance_mm_median'])} |")
        lines += ["", "Failure causes:", "", "| cause | trials |", "|---|---|"]
        lines += [f"| {c} | {n} |" for c, n in s["failure_causes"].items()] or ["| none | 0 |"]
        own = [t for t in harvest.details["trials"] if not t.get("compared")]
        lines += ["", _rescored(own, s)]
        if harvest.details.get("launch"):
            lines += _launch_lines(harvest.details["launch"])
        lines += ["", "Every trial, with its seed (rerun one with "
                  "`scripts/eyeinhand harvest --scene SCENE --seed SEED --json`):", ""]
        lines += _trial_table(harvest.details["trials"])
        if _plot_viewpoints(harvest.details, out_dir / "viewpoints.png"):
            lines += ["## Viewpoints", "", "![detection rate: single vs multiple viewpoints](viewpoints.png)", ""]
        if _plot_hist(own, "lateral_error_mm", "final lateral error, mm",
                      out_dir / "lateral_error.png", 10.0):
            lines += ["![lateral error](lateral_error.png)", ""]
        if _plot_hist([t for t in own if t.get("success")], "cycle_time_s",
                      "cycle time (successful trials), sim s", out_dir / "cycle_time.png", ANCHORS["paper_cycle_s"]):
            lines += ["![cycle time](cycle_time.png)", ""]
    disp = by_name.get("displacement")
    if disp and disp.details:
        lines += ["## Fruit displacement: visual servo vs look-and-move", "",
                  "| strategy | trials | success | lateral mm (median / p90) |", "|---|---|---|---|"]
        for name, g in disp.details["by_strategy"].items():
            lines.append(f"| {name} | {g['trials']} | {g['success_rate']:.0%} | {_fmt(g['lateral_error_mm_median'])} / "
                         f"{_fmt(g['lateral_error_mm_p90'])} |")
        lines += ["", _rescored(disp.details["trials"], disp.details["summary"])]
        lines += ["", "Every trial (rerun one with `scripts/eyeinhand harvest --scene SCENE --seed SEED --strategy "
                  "STRATEGY --push-cm CM --json`):", ""]
        lines += _trial_table(disp.details["trials"])
    spd = by_name.get("speed")
    if spd and spd.details:
        lines += ["## Approach speed: cycle time vs centring and overshoot", "",
                  "Overshoot: how much nearer the servo stopped than at the slowest speed, same scene and seed.", "",
                  "| largest approach speed | trials | success | cycle s (median) | servo s (median) | "
                  "lateral mm (median / p90) | stop mm (median) | overshoot mm (median / max) |",
                  "|---|---|---|---|---|---|---|---|"]
        for name, g in spd.details["by_speed"].items():
            lines.append(f"| {name} | {g['trials']} | {g['success_rate']:.0%} | {_fmt(g['cycle_time_s_median'])} | "
                         f"{_fmt(g['servo_time_s_median'])} | {_fmt(g['lateral_error_mm_median'])} / "
                         f"{_fmt(g['lateral_error_mm_p90'])} | {_fmt(g['stop_distance_mm_median'])} | "
                         f"{_fmt(g['overshoot_mm_median'])} / {_fmt(g['overshoot_mm_max'])} |")
        lines += ["", "Every trial (rerun one with `scripts/eyeinhand harvest --scene SCENE --seed SEED "
                  "--approach-max-speed MPS --json`):", ""]
        lines += _trial_table(spd.details["trials"])
    light = by_name.get("harvest_light")
    if light and light.details:
        lines += ["## Harvest under dim and colour-cast light", "",
                  "Each scene of the set's split harvested with the default servo and with the baseline (no target "
                  "tracking).", "", "| variant | trials | success | lateral mm (median / p90) | by cast |",
                  "|---|---|---|---|---|"]
        for name, g in light.details["by_variant"].items():
            casts = ", ".join(f"{c} {v[name]:.0%}" for c, v in light.details["by_cast"].items())
            lines.append(f"| {name} | {g['trials']} | {g['success_rate']:.0%} | {_fmt(g['lateral_error_mm_median'])} / "
                         f"{_fmt(g['lateral_error_mm_p90'])} | {casts} |")
        lines += ["", "Every trial (rerun one with `scripts/eyeinhand harvest --scene SCENE --seed SEED "
                  "[--no-target-tracking] --json`; the scene files are in the run's folder):", ""]
        lines += _trial_table(light.details["trials"])
    vw = by_name.get("views")
    if vw and vw.details:
        lines += _views_lines(vw.details, out_dir)
    plant = by_name.get("plant")
    if plant and plant.details:
        lines += _plant_lines(plant.details)
    for name in ("detection", "ibvs", "sim", "slam"):
        r = by_name.get(name)
        if r and r.details:
            lines += [f"## {name} (raw result)", "", "```json", json.dumps(r.details, indent=2, sort_keys=True),
                      "```", ""]
    (out_dir / "report.md").write_text("\n".join(lines))
    return data
