"""The benchmark sections. Each takes the run's options and returns a SectionResult.

Micro-benchmarks are the programs under ``bench/``; harvest-level sections run their trials as subprocesses,
so a crash in one trial is a counted failure, never a dropped trial. A trial section's ``launch`` in
config/bench.yaml says how: ``fresh``, each trial an ``eyeinhand harvest`` run with its own roscore on a free
port (the baseline), or ``reset``, the servo trials split over the section's workers and each worker's run by
one ``eyeinhand harvest-series`` (one launch, the scene and the state machine reset between trials); a trial
that needs another launch (another strategy) runs fresh either way.
"""
from __future__ import annotations

import glob
import itertools
import json
import re
import statistics
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import yaml

from eyeinhand.bench.run import CHILDREN, EIH, PACKAGE_ROOT, Progress, SectionResult, parallel_map, run_script
from eyeinhand.errors import EyeInHandError

PYTHON = sys.executable


@dataclass(frozen=True)
class Options:
    quick: bool
    out_dir: Path
    settings: dict  # config/bench.yaml
    seeds: tuple | None = None  # --seeds: replaces the trial sections' seed lists

    def label(self) -> str:
        """What kind of run this is, for the report: quick, full, or full with the seeds given."""
        kind = "quick" if self.quick else "full"
        return kind if self.seeds is None else f"{kind} (seeds {', '.join(map(str, self.seeds))})"


def _micro(name: str, keys: dict[str, str], opts: Options) -> SectionResult:
    """Run bench/bench_<name>.py and pick ``keys`` (bench.json key -> key in its JSON line)."""
    cfg = opts.settings["micro"]
    args = [PYTHON, str(PACKAGE_ROOT / "bench" / f"bench_{name}.py")]
    if opts.quick:
        args += [str(a) for a in cfg["quick_args"].get(name, [])]
    data = run_script(args, cfg["timeout_s"], f"bench/bench_{name}.py")
    values = {}
    for out_key, in_key in keys.items():
        value = data.get(in_key, data.get(out_key))
        if value is None and "." in in_key:  # nested form, e.g. slam.pose_hz
            head, tail = in_key.split(".", 1)
            value = (data.get(head) or {}).get(tail)
        if value is None:
            raise EyeInHandError(f"bench/bench_{name}.py did not report {in_key!r}")
        values[out_key] = value
    return SectionResult(name, values=values, details=data)


def detection(opts: Options) -> SectionResult:
    return _micro("detection", {k: k for k in (
        "detection_ms", "detection_speedup_vs_reference", "detection_speedup_vs_skimage")}, opts)


def ibvs(opts: Options) -> SectionResult:
    return _micro("ibvs", {k: k for k in ("ibvs_us_visp", "ibvs_us_numpy", "ibvs_max_abs_diff")}, opts)


def sim(opts: Options) -> SectionResult:
    return _micro("sim", {"sim_rtf": "sim_rtf", "render_ms": "render_ms"}, opts)


def render(opts: Options) -> SectionResult:
    return _micro("render", {k: k for k in (
        "render_cpu_ms_pybullet", "render_cpu_ms_gl", "render_speedup_vs_pybullet", "seg_agreement_min")}, opts)


def services(opts: Options) -> SectionResult:
    return _micro("services", {k: k for k in (
        "call_ms_plain", "call_ms_persistent", "cpu_ms_plain", "cpu_ms_persistent", "persistent_speedup")}, opts)


def perception(opts: Options) -> SectionResult:
    return _micro("perception", {f"perception.{k}": f"perception.{k}" for k in (
        "precision", "recall", "wrong_object_frames", "baseline_precision", "baseline_recall",
        "baseline_wrong_object_frames", "detection_ms", "baseline_detection_ms")}, opts)


def slam(opts: Options) -> SectionResult:
    names = ["pose_hz", "keyframe_hz", "ate_pct_path", "depth_abs_rel_mono", "depth_abs_rel_kinematic",
             "ate_pct_path_random", "depth_abs_rel_mono_random", "pose_hz_kinematic", "density_kinematic",
             "depth_abs_rel_kinematic_viewer", "density_kinematic_viewer", "speedup_kinematic_vs_rev"]
    sequences = opts.settings["slam"]["sequences"]
    if sequences:
        names += [f"sequences_{k}" for k in ("depth_abs_rel_kinematic_max", "density_kinematic_min",
                                             "depth_abs_rel_kinematic_viewer_max", "density_kinematic_viewer_min")]
    for name in sequences:
        names += [f"{name}_{k}" for k in ("depth_abs_rel_kinematic", "density_kinematic",
                                          "depth_abs_rel_kinematic_viewer", "density_kinematic_viewer")]
    return _micro("slam", {f"slam.{k}": f"slam_{k}" for k in names}, opts)


# --- harvest trials --------------------------------------------------------------------------------
def scene_files(pattern: str) -> list[Path]:
    files = sorted(Path(p) for p in glob.glob(str(PACKAGE_ROOT / pattern)))
    if not files:
        raise EyeInHandError(f"no scene files match {pattern!r}")
    return files


def scene_occlusion(path: Path) -> str:
    """The scene's occlusion level (its ``occlusion`` field, else a low/medium/high word in its name)."""
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError):
        data = {}
    level = data.get("occlusion") if isinstance(data, dict) else None
    if isinstance(level, dict):
        level = level.get("level")
    if isinstance(level, str):
        return level
    for word in ("low", "medium", "high"):
        if word in path.stem:
            return word
    return "unknown"


def run_json(args: list[str], timeout_s: float, result: dict) -> dict:
    """``result`` updated with the last JSON line the command ``args`` prints; a crash, a timeout or malformed
    JSON sets its ``failure`` instead."""
    try:
        proc = CHILDREN.run(args, timeout_s, cwd=PACKAGE_ROOT)
        lines = [ln for ln in proc.stdout.strip().splitlines() if ln.startswith("{")]
        if lines:
            result.update(json.loads(lines[-1]))
        else:
            tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            result["failure"] = f"crashed (exit {proc.returncode}): {tail}"
    except subprocess.TimeoutExpired:
        result["failure"] = f"trial timed out after {timeout_s:.0f} s"
    except json.JSONDecodeError:
        result["failure"] = "trial printed malformed JSON"
    return result


def run_trial(trial: dict, timeout_s: float) -> dict:
    """One ``eyeinhand harvest`` run; any crash or timeout is returned as a failed trial with its cause."""
    args = [EIH, "harvest", "--scene", trial["scene"], "--seed", str(trial["seed"]), "--json"]
    if trial.get("bag"):
        args += ["--record", trial["bag"]]
    args += trial.get("extra_args", [])
    started = time.monotonic()
    result = run_json(args, timeout_s, {"success": False, "reached": False, "failure": None})
    result.setdefault("wall_time_s", time.monotonic() - started)
    return trial_result(trial, result, "fresh")


def trial_result(trial: dict, result: dict, launch: str) -> dict:
    """The trial's record: the run's result, its bag re-scored, and the trial's own fields (scene path, seed,
    variant), which win over the run's echo of them; ``launch`` says how it ran (fresh or reset)."""
    if trial.get("bag") and "cycle_time_s" in result:  # the live run scored the cycle: so must its bag
        result["rescore_mismatch"] = rescore(trial["bag"], result)
    return {**result, **{k: v for k, v in trial.items() if k != "extra_args"}, "launch": launch}


# eyeinhand harvest options -> the key of an eyeinhand harvest-series trial (with how many values they take)
SERIES_OPTIONS = {"--approach-max-speed": ("approach_max_speed_mps", float), "--push-cm": ("push_cm", float),
                  "--no-target-tracking": ("track_target", None), "--strategy": ("strategy", str)}
SERIES_GRACE_S = 60.0  # wall clock a series gets beyond its trials' limits (its launch's start and stop), s


def series_trial(trial: dict) -> dict | None:
    """The trial as an ``eyeinhand harvest-series`` entry, or None when it needs a launch of its own (another
    strategy than servo, or an option a reset cannot change)."""
    out = {"scene": str(PACKAGE_ROOT / trial["scene"]), "seed": trial["seed"], "record": trial.get("bag")}
    args = list(trial.get("extra_args", []))
    while args:
        option = args.pop(0)
        if option not in SERIES_OPTIONS:
            return None
        key, kind = SERIES_OPTIONS[option]
        value = False if kind is None else kind(args.pop(0))
        if key == "strategy":
            if value != "servo":
                return None
            continue
        out[key] = value
    return out


def run_chunk(chunk: list[dict], timeout_s: float, progress: Progress | None) -> list[dict]:
    """The trials of one worker, run by ``eyeinhand harvest-series`` in one launch; a series that stops early is
    followed by a new one for the rest, and a series that ran nothing makes its first trial a failure with the
    cause (so every trial is counted)."""
    results: list[dict] = []
    remaining = list(chunk)
    while remaining:
        entries = [series_trial(t) for t in remaining]
        path = Path(remaining[0]["bag"]).parent.parent / "series" / f"{remaining[0]['id']}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(entries))
        lines, failure = [], None
        try:
            proc = CHILDREN.run([EIH, "harvest-series", str(path)], timeout_s * len(remaining) + SERIES_GRACE_S,
                                cwd=PACKAGE_ROOT)
            lines = [json.loads(ln) for ln in proc.stdout.strip().splitlines() if ln.startswith("{")]
            if len(lines) < len(remaining):
                tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
                failure = f"crashed (exit {proc.returncode}): {tail}"
        except subprocess.TimeoutExpired:
            failure = f"trial series timed out after {timeout_s * len(remaining) + SERIES_GRACE_S:.0f} s"
        except json.JSONDecodeError:
            failure = "trial series printed malformed JSON"
        for trial, result in zip(remaining, lines):
            results.append(trial_result(trial, result, "reset"))
            if progress is not None:
                progress.step()
        remaining = remaining[len(lines):]
        if remaining and not lines:  # nothing ran: the first trial is a failure with the cause
            results.append(trial_result(remaining.pop(0), {"success": False, "reached": False, "failure": failure},
                                        "reset"))
            if progress is not None:
                progress.step()
    return results


def launch_items(trials: list[dict], launch: str, chunks: int) -> list[tuple[str, list[dict]]]:
    """The pool's work for ``trials`` launched as ``launch``: with ``reset``, the series trials in ``chunks``
    series (every chunks-th trial), the others one fresh run each."""
    if launch not in ("fresh", "reset"):
        raise EyeInHandError(f"config/bench.yaml: launch must be fresh or reset, got {launch!r}")
    series = [t for t in trials if launch == "reset" and series_trial(t) is not None]
    groups = [series[k::chunks] for k in range(max(1, chunks)) if series[k::chunks]]
    return [("series", g) for g in groups] + [("fresh", [t]) for t in trials if t not in series]


def run_items(items: list[tuple[str, list[dict]]], cfg: dict, progress: Progress | None) -> list[dict]:
    """Run the work of :func:`launch_items` on the section's workers; the trials' results, each once."""
    def work(item):
        kind, group = item
        if kind == "series":
            return run_chunk(group, cfg["trial_timeout_s"], progress)
        result = run_trial(group[0], cfg["trial_timeout_s"])
        if progress is not None:
            progress.step()
        return [result]

    return [r for done in parallel_map(work, items, cfg["workers"]) for r in done or []]


def in_order(trials: list[dict], results: list[dict]) -> list[dict]:
    by_id = {r["id"]: r for r in results}
    return [by_id[t["id"]] for t in trials if t["id"] in by_id]


def run_trials(trials: list[dict], cfg: dict, progress: Progress | None, launch: str | None = None) -> list[dict]:
    """Every trial of a section, in input order, launched as ``launch`` (default: the section's ``launch``)."""
    items = launch_items(trials, launch or cfg["launch"], max(1, cfg["workers"]))
    return in_order(trials, run_items(items, cfg, progress))


def rescore(bag: str, live: dict) -> list[str] | None:
    """Re-score a trial's bag offline (``eyeinhand score``): the keys whose value differs from the live run,
    [] when every key the bag can give is identical, None when there is no bag to score."""
    from eyeinhand.eval.bag_rescore import score

    if not Path(bag).is_file():
        return None
    try:
        offline = score(bag)
    except EyeInHandError as err:
        return [f"unscorable: {err}"]
    return sorted(k for k, v in offline.items() if k != "bag" and live.get(k) != v)


def _percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    values = sorted(values)
    pos = (len(values) - 1) * q
    lo, hi = int(pos), min(int(pos) + 1, len(values) - 1)
    return values[lo] + (values[hi] - values[lo]) * (pos - lo)


def failure_cause(trial: dict) -> str:
    """A trial's failure as a category: the scorer's reasons without their numbers, and how the approach ended."""
    text = re.sub(r"-?\d+(\.\d+)? mm (>|outside)", r"\2", trial.get("failure") or "unknown")
    reason = (trial.get("servo_result") or {}).get("reason")
    return f"{text} ({reason})" if reason and not text.startswith(("crashed", "timed out")) else text


def summarise(trials: list[dict]) -> dict:
    """Success rate and distributions over trials; every trial counts, failures as failures."""
    ok = [t for t in trials if t.get("success")]
    reached = [t for t in trials if t.get("lateral_error_mm") is not None]
    lateral = [float(t["lateral_error_mm"]) for t in reached]
    cycle = [float(t["cycle_time_s"]) for t in ok if t.get("cycle_time_s") is not None]
    cpu = [float(t["cpu_s"]) for t in trials if t.get("cpu_s") is not None]
    stop = [float(t["stop_distance_mm"]) for t in reached if t.get("stop_distance_mm") is not None]
    causes = Counter(failure_cause(t) for t in trials if not t.get("success"))
    rescored = [t for t in trials if t.get("rescore_mismatch") is not None]
    return {
        "trials": len(trials),
        "rescored": len(rescored),
        "rescored_identical": sum(not t["rescore_mismatch"] for t in rescored),
        "successes": len(ok),
        "success_rate": len(ok) / len(trials) if trials else 0.0,
        "cycle_time_s_median": statistics.median(cycle) if cycle else None,
        "cycle_time_s_p90": _percentile(cycle, 0.9),
        "lateral_error_mm_median": statistics.median(lateral) if lateral else None,
        "lateral_error_mm_p90": _percentile(lateral, 0.9),
        "stop_distance_mm_median": statistics.median(stop) if stop else None,
        "cpu_s_median": statistics.median(cpu) if cpu else None,  # the trial's whole process tree, CPU s
        "failure_causes": dict(causes.most_common()),
    }


def _trials(opts: Options, section: str, variants: Callable[[int, int], list[tuple[str, list[str]]]],
            files: list[Path] | None = None) -> list[dict]:
    """Every scene x seed x variant of ``section``; ``variants(seed, k)`` gives (name, extra harvest args) for
    the k-th scene of the section's whole set (``files``, else the section's ``scenes`` glob)."""
    cfg = opts.settings[section]
    scenes = list(enumerate(files or scene_files(cfg["scenes"])))
    seeds = opts.seeds or (cfg["quick_seeds"] if opts.quick else cfg["seeds"])
    if opts.quick:
        scenes = scenes[:: max(1, len(scenes) // cfg["quick_scenes"])][: cfg["quick_scenes"]]
    bag_dir = opts.out_dir / "bags"
    bag_dir.mkdir(parents=True, exist_ok=True)
    trials = []
    for k, scene in scenes:
        for seed in seeds:
            for variant, extra in variants(seed, k):
                tag = f"{section}-{scene.stem}-s{seed}" + (f"-{variant}" if variant else "")
                where = scene.relative_to(PACKAGE_ROOT) if scene.is_relative_to(PACKAGE_ROOT) else scene
                trials.append({"id": tag, "scene": str(where), "seed": seed,
                               "variant": variant, "occlusion": scene_occlusion(scene),
                               "bag": str(bag_dir / f"{tag}.bag"), "extra_args": extra})
    return trials


def _run(opts: Options, section: str, variants, files: list[Path] | None = None) -> list[dict]:
    """:func:`_trials` of ``section``, run as its ``launch`` says."""
    trials = _trials(opts, section, variants, files)
    return run_trials(trials, opts.settings[section], Progress(section, len(trials)))


def harvest(opts: Options) -> SectionResult:
    """The paper's scenes; with ``compare_launch`` the same trials also run the other way (fresh against reset) at
    the same time, reported side by side and kept apart (``compared``) from the section's own numbers."""
    cfg = opts.settings["harvest"]
    trials = _trials(opts, "harvest", lambda seed, k: [("", [])])
    if not cfg["compare_launch"]:
        return harvest_result(run_trials(trials, cfg, Progress("harvest", len(trials))))
    # both ways at once, half the workers each, so that both see the same load on the machine
    other = "fresh" if cfg["launch"] == "reset" else "reset"
    copies = [{**t, "id": f"{t['id']}-{other}", "bag": t["bag"].replace(".bag", f"-{other}.bag"), "compared": True}
              for t in trials]
    half = max(1, cfg["workers"] // 2)
    mine, theirs = launch_items(trials, cfg["launch"], half), launch_items(copies, other, half)
    items = [item for pair in itertools.zip_longest(mine, theirs) for item in pair if item is not None]
    results = run_items(items, cfg, Progress("harvest", 2 * len(trials)))
    return harvest_result(in_order(trials + copies, results))


def harvest_result(all_trials: list[dict]) -> SectionResult:
    """The harvest section's numbers from its trials (also when re-rendering a stored run); the trials run the
    other way for the comparison (``compared``) only give ``harvest.launch.*`` (:func:`launch_comparison`)."""
    trials = [t for t in all_trials if not t.get("compared")]
    summary = summarise(trials)
    values = {f"harvest.{k}": summary[k] for k in (
        "trials", "success_rate", "cycle_time_s_median", "lateral_error_mm_median", "lateral_error_mm_p90",
        "cpu_s_median")}
    values["harvest.rescored_identical_rate"] = (summary["rescored_identical"] / summary["rescored"]
                                                 if summary["rescored"] else None)
    by_level = {}
    for level in sorted({t["occlusion"] for t in trials}):
        by_level[level] = summarise([t for t in trials if t["occlusion"] == level])
    # viewpoints come from the same trials: was the fruit seen from home, and after the whole scan?
    views = {}
    for level in sorted({t["occlusion"] for t in trials}) + ["all"]:
        group = [t for t in trials if level == "all" or t["occlusion"] == level]
        known = [t for t in group if t.get("detected_home") is not None and t.get("detected_scan") is not None]
        views[level] = {
            "trials": len(known),
            "single_rate": sum(bool(t["detected_home"]) for t in known) / len(known) if known else None,
            "multi_rate": sum(bool(t["detected_scan"]) for t in known) / len(known) if known else None,
        }
    values["viewpoints.single_rate"] = views["all"]["single_rate"]
    values["viewpoints.multi_rate"] = views["all"]["multi_rate"]
    details = {"summary": summary, "by_occlusion": by_level, "viewpoints": views, "trials": all_trials}
    compared = [t for t in all_trials if t.get("compared")]
    if compared:
        details["launch"] = launch_comparison(trials + compared)
        values.update({f"harvest.launch.{k}": v for k, v in details["launch"]["values"].items()})
    return SectionResult("harvest", values=values, details=details)


LAUNCH_KEYS = ("success_rate", "lateral_error_mm_median", "cycle_time_s_median", "cpu_s_median", "cpu_s_mean",
               "wall_s_median", "wall_s_mean")


def launch_comparison(trials: list[dict]) -> dict:
    """The same scenes and seeds run fresh (a new ROS graph each) and reset (one graph per worker): per launch
    the success, lateral error, cycle time, CPU-s and wall seconds per trial (``total_wall_time_s``: start or
    reset to the cycle's end; median, and mean: a series' first trial carries its launch's start-up), the reset's
    ratios to fresh (of the means for CPU and wall, of the medians for the cycle time), and how the pairs agree
    (success alike, the median |difference| of the lateral error)."""
    per = {}
    for launch in ("fresh", "reset"):
        group = [t for t in trials if t.get("launch") == launch]
        summary = summarise(group)
        cpu = [float(t["cpu_s"]) for t in group if t.get("cpu_s") is not None]
        wall = [float(t["total_wall_time_s"]) for t in group if t.get("total_wall_time_s") is not None]
        summary["cpu_s_mean"] = statistics.mean(cpu) if cpu else None
        summary["wall_s_median"] = statistics.median(wall) if wall else None
        summary["wall_s_mean"] = statistics.mean(wall) if wall else None
        per[launch] = summary
    values = {f"{launch}.{k}": per[launch][k] for launch in per for k in LAUNCH_KEYS}
    for name, key in (("cpu_s", "cpu_s_mean"), ("wall_s", "wall_s_mean"), ("cycle_time_s", "cycle_time_s_median")):
        fresh, reset = per["fresh"][key], per["reset"][key]
        values[f"reset_over_fresh.{name}"] = reset / fresh if fresh and reset else None
    pairs = {}
    for t in trials:
        pairs.setdefault((t["scene"], t["seed"], t.get("variant")), {})[t.get("launch")] = t
    both = [p for p in pairs.values() if "fresh" in p and "reset" in p]
    diffs = [abs(float(p["fresh"]["lateral_error_mm"]) - float(p["reset"]["lateral_error_mm"])) for p in both
             if p["fresh"].get("lateral_error_mm") is not None and p["reset"].get("lateral_error_mm") is not None]
    values["pairs"] = len(both)
    values["success_agreement"] = (sum(bool(p["fresh"].get("success")) == bool(p["reset"].get("success"))
                                       for p in both) / len(both)) if both else None
    values["lateral_diff_mm_median"] = statistics.median(diffs) if diffs else None
    return {"by_launch": per, "values": values}


def displacement(opts: Options) -> SectionResult:
    pushes = opts.settings["displacement"]["push_cm"]

    def variants(seed: int, k: int) -> list[tuple[str, list[str]]]:
        # the same push for both strategies; scenes (and seeds) cycle through the configured push sizes
        push = ["--push-cm", str(pushes[(k + seed) % len(pushes)])]
        return [(name, ["--strategy", name, *push]) for name in ("servo", "look-and-move")]

    return displacement_result(_run(opts, "displacement", variants))


def displacement_result(trials: list[dict]) -> SectionResult:
    """The displacement section's numbers from its trials (also when re-rendering a stored run)."""
    per = {name: summarise([t for t in trials if t["variant"] == name]) for name in ("servo", "look-and-move")}
    values = {"displacement.servo_success": per["servo"]["success_rate"],
              "displacement.look_and_move_success": per["look-and-move"]["success_rate"]}
    return SectionResult("displacement", values=values, details={"by_strategy": per, "summary": summarise(trials),
                                                                "trials": trials})


def speed(opts: Options) -> SectionResult:
    speeds = opts.settings["speed"]["approach_max_speeds_mps"]
    return speed_result(_run(opts, "speed", lambda seed, k: [
        (f"{v:g}mps", ["--approach-max-speed", str(v)]) for v in speeds]))


def speed_result(trials: list[dict]) -> SectionResult:
    """Cycle time, centring and stop distance against the approach speed (also when re-rendering a stored run).

    The overshoot of a speed is how much nearer than at the slowest speed its servo stopped, on the same scene and
    seed (the first variant is the slowest: the paper's constant speed when it is forward_speed_mps).
    """
    variants = list(dict.fromkeys(t["variant"] for t in trials))
    stop = {(t["scene"], t["seed"], t["variant"]): t.get("stop_distance_mm") for t in trials}
    per, values = {}, {}
    for name in variants:
        group = [t for t in trials if t["variant"] == name]
        summary = summarise(group)
        servo_s = [float(t["servo_result"]["servo_time_s"]) for t in group
                   if t.get("success") and t.get("servo_result")]
        pairs = [(stop[(t["scene"], t["seed"], variants[0])], t.get("stop_distance_mm")) for t in group]
        nearer = [slow - this for slow, this in pairs if slow is not None and this is not None]
        summary["servo_time_s_median"] = statistics.median(servo_s) if servo_s else None
        summary["overshoot_mm_median"] = statistics.median(nearer) if nearer else None
        summary["overshoot_mm_max"] = max(nearer) if nearer else None
        per[name] = summary
        for key in ("success_rate", "cycle_time_s_median", "servo_time_s_median", "lateral_error_mm_median",
                    "overshoot_mm_max", "cpu_s_median"):
            values[f"speed.{name}.{key}"] = summary[key]
    return SectionResult("speed", values=values, details={"by_speed": per, "trials": trials})


def harvest_light(opts: Options) -> SectionResult:
    """Harvests of a scene set's split under dim and colour-cast light (config/scenes/sets/), each scene with
    every configured variant (name: extra harvest arguments; "default" none, "baseline" the servo without
    target tracking)."""
    from eyeinhand.sim import scene_sets

    cfg = opts.settings["harvest_light"]
    try:
        files = scene_sets.write(cfg["set"], cfg["split"], opts.out_dir / f"scenes_{cfg['set']}_{cfg['split']}")
    except EyeInHandError as err:
        raise EyeInHandError(f"harvest_light: {err}") from None
    lights = {label: light for label, _, light in scene_sets.variants(cfg["set"], cfg["split"])}
    variants = [(name, [str(a) for a in args]) for name, args in cfg["variants"].items()]
    trials = _run(opts, "harvest_light", lambda seed, k: variants, files)
    for trial in trials:
        trial["light"] = lights.get(Path(trial["scene"]).stem)
    return harvest_light_result(trials)


def harvest_light_result(trials: list[dict]) -> SectionResult:
    """Success of each variant (default, baseline, ...) on the light variants, overall and per colour cast."""
    per = {name: summarise([t for t in trials if t["variant"] == name]) for name in dict.fromkeys(
        t["variant"] for t in trials)}
    casts = sorted({(t.get("light") or {}).get("cast", "unknown") for t in trials})
    by_cast = {cast: {name: summarise([t for t in trials if t["variant"] == name
                                       and (t.get("light") or {}).get("cast", "unknown") == cast])["success_rate"]
                      for name in per} for cast in casts}
    values = {}
    for name, summary in per.items():
        prefix = "harvest_light." if name == "default" else f"harvest_light.{name}_"
        values[prefix + "success_rate"] = summary["success_rate"]
        values[prefix + "trials"] = summary["trials"]
        values[prefix + "lateral_error_mm_median"] = summary["lateral_error_mm_median"]
    return SectionResult("harvest_light", values=values,
                         details={"by_variant": per, "by_cast": by_cast, "trials": trials})


# --- active perception: fixed scan vs Move-To-See vs the view planner on the severe-occlusion set ----------------
VIEW_STRATEGIES = {"servo": "fixed", "mts": "mts", "views": "planner"}  # --strategy -> name in bench.json
SEARCH_STATES = ("PlanView", "MoveToSee")


def views(opts: Options) -> SectionResult:
    """Every scene of config/scenes/occlusion (test and train seeds; --quick: the first few of each kind) with
    each strategy of config/bench.yaml's views.strategies, each scene with its own seed (--seeds does not apply)."""
    from eyeinhand.sim import occlusion

    cfg = opts.settings["views"]
    seeds = occlusion.load_seeds()
    trials = []
    for split in ("test", "train"):
        for kind in ("view", "none"):
            chosen = seeds[split][kind][: cfg["quick_scenes"][split][kind]] if opts.quick else seeds[split][kind]
            for seed in chosen:
                scene = occlusion.scene_path(split, seed).relative_to(PACKAGE_ROOT)
                for strategy in cfg["strategies"]:
                    trials.append({"id": f"views-{split}-s{seed:03d}-{strategy}", "scene": str(scene), "seed": seed,
                                   "variant": VIEW_STRATEGIES[strategy], "split": split, "kind": kind,
                                   "occlusion": "severe",
                                   "extra_args": ["--strategy", strategy, "--timeout", str(cfg["cycle_timeout_s"])]})
    progress = Progress("views", len(trials))
    return views_result(parallel_map(lambda t: run_trial(t, cfg["trial_timeout_s"]), trials, cfg["workers"], progress))


def view_trial_facts(trial: dict) -> dict:
    """found: the strategy handed a view of the fruit to VisualServo; harvested: the scored success; views: the
    search's moves (0 for the fixed scan; None when the search's count was not published: it comes with the
    servo's result); search_s: sim time in PlanView / MoveToSee; gave_up: the cycle ended in Error from the search."""
    states = [s[0] for s in trial.get("states") or []]
    search = ((trial.get("servo_result") or {}).get("view_search") or {})
    search_s = sum(float(d) for name, d in trial.get("states") or [] if name in SEARCH_STATES)
    gave_up = any(a in SEARCH_STATES and b == "Error" for a, b in zip(states, states[1:]))
    views_taken = 0 if trial.get("variant") == "fixed" else search.get("views")
    return {"found": "VisualServo" in states, "harvested": bool(trial.get("success")), "views": views_taken,
            "search_s": search_s, "gave_up": gave_up, "reason": end_reason(trial) if gave_up else None}


def end_reason(trial: dict) -> str:
    """Why a cycle ended in Error: the search's logged cause (the ``Error: ...`` part of the trial's failure),
    with its numbers replaced by N so that the same reason counts once."""
    failure = trial.get("failure") or ""
    cause = failure.split("Error: ", 1)[1] if "Error: " in failure else failure
    cause = cause.split("; the fruit was not reached", 1)[0]
    return re.sub(r"\d+(\.\d+)?", "N", cause)


def views_group(trials: list[dict]) -> dict:
    facts = [view_trial_facts(t) for t in trials]
    found = [f for f in facts if f["found"]]
    cycle = [float(t["cycle_time_s"]) for t in trials if t.get("cycle_time_s") is not None]
    counted = [f["views"] for f in found if f["views"] is not None]
    ended = [float(t["cycle_time_s"]) for t, f in zip(trials, facts)
             if f["gave_up"] and t.get("cycle_time_s") is not None]
    return {"trials": len(trials),
            "found_rate": len(found) / len(trials) if trials else None,
            "harvest_rate": sum(f["harvested"] for f in facts) / len(trials) if trials else None,
            "views_median": statistics.median(counted) if counted else None,
            "search_s_median": statistics.median([f["search_s"] for f in found]) if found else None,
            "cycle_time_s_median": statistics.median(cycle) if cycle else None,
            "cycle_time_s_max": max(cycle) if cycle else None,
            "gave_up_rate": sum(f["gave_up"] for f in facts) / len(trials) if trials else None,
            "gave_up_cycle_s_median": statistics.median(ended) if ended else None,
            "gave_up_reasons": dict(Counter(f["reason"] for f in facts if f["gave_up"]).most_common()),
            "failure_causes": dict(Counter(failure_cause(t) for t in trials if not t.get("success")).most_common())}


def views_result(trials: list[dict]) -> SectionResult:
    """The views section's numbers from its trials (also when re-rendering a stored run): per split, scene kind
    (a reachable view sees the fruit, or none does) and strategy."""
    table = {}
    for split in ("test", "train"):
        for kind in ("view", "none"):
            for name in VIEW_STRATEGIES.values():
                group = [t for t in trials if t["split"] == split and t["kind"] == kind and t["variant"] == name]
                if group:
                    table[f"{split}/{kind}/{name}"] = views_group(group)
    values = {}
    for split, prefix in (("test", "views"), ("train", "views.train")):
        for name in VIEW_STRATEGIES.values():
            g = table.get(f"{split}/view/{name}") or {}
            values[f"{prefix}.{name}_found_rate"] = g.get("found_rate")
            values[f"{prefix}.{name}_harvest_rate"] = g.get("harvest_rate")
        planner = table.get(f"{split}/view/planner") or {}
        values[f"{prefix}.extra_views_median"] = planner.get("views_median")
        values[f"{prefix}.extra_time_s_median"] = planner.get("search_s_median")
        none = table.get(f"{split}/none/planner") or {}
        values[f"{prefix}.noview_gave_up_rate"] = none.get("gave_up_rate")
        values[f"{prefix}.noview_cycle_time_s_max"] = none.get("cycle_time_s_max")
        # sim time from the cycle's start to Error with the reason, on the scenes no reachable view sees into
        values[f"{prefix}.none_end_s_median"] = none.get("gave_up_cycle_s_median")
        reasons = none.get("gave_up_reasons") or {}
        values[f"{prefix}.none_end_reason"] = next(iter(reasons), None)
    return SectionResult("views", values=values, details={"by_group": table, "trials": trials})


# --- whole-plant sessions (issue 14) ----------------------------------------------------------------
PLANT_GRACE_S = 120.0  # wall clock a plant trial gets beyond its visits' limits (start-up, stops), s
PLANT_KEYS = ("fruits_ripe", "fruits_ripe_reachable", "fruits_harvested", "harvest_rate", "unripe_attempts",
              "stem_contacts", "map_error_mm_median", "map_error_mm_p90", "time_per_fruit_s_median",
              "session_time_s", "revisit_time_ratio", "revisit_harvested_again", "sessions", "complete_sessions",
              "bags_rescored", "rescore_mismatches")


def run_plant_trial(trial: dict, timeout_s: float) -> dict:
    """One ``eyeinhand harvest-plant`` run (visits 1..N), a bag per visit in ``trial['bags']``, each re-scored
    (``rescore_mismatch`` of each visit); a crash or timeout is a failed trial with its cause."""
    args = [EIH, "harvest-plant", "--scene", trial["scene"], "--seed", str(trial["seed"]), "--visit",
            str(trial["visit_count"]), "--json", "--timeout", str(timeout_s), "--record", trial["bags"]]
    # each visit has its own limit (harvest-plant --timeout); this one only catches a hung run
    result = run_json(args, timeout_s * trial["visit_count"] + PLANT_GRACE_S, {"complete": False, "failure": None,
                                                                          "visits": []})
    for visit in result.get("visits") or []:
        if visit.get("bag"):
            visit["rescore_mismatch"] = rescore(visit["bag"], visit)
    return {**result, **trial}


def plant_summary(trials: list[dict]) -> dict:
    """PLANT_KEYS over the trials: counts summed, the rate pooled over fruits, medians over fruits or sessions.

    The harvest, map and time numbers are of each trial's first visit; ``revisit_time_ratio`` is the median
    over trials of the last visit's session time over the first's (the last visit finds nothing newly ripe:
    the scenes ripen their fruit by visit 2); ``revisit_harvested_again`` sums the later visits'
    ``harvested_again`` (fruits picked earlier whose map record is not harvested any more); ``bags_rescored``
    counts the visits whose bag was re-scored, ``rescore_mismatches`` those whose offline score differs."""
    firsts = [t["visits"][0] for t in trials if t.get("visits")]
    reachable = sum(v["fruits_ripe_reachable"] for v in firsts)
    harvested_reachable = sum(sum(f["harvested"] and f["reachable"] and f["kind"] == "red" for f in v["fruits"])
                              for v in firsts)
    errors = [f["map_error_mm"] for v in firsts for f in v["fruits"] if f["map_error_mm"] is not None]
    times = [x for v in firsts for x in v.get("time_per_fruit_s", [])]
    sessions = [v["session_time_s"] for v in firsts if v.get("session_time_s") is not None]
    ratios = [t["revisit_time_ratio"] for t in trials if t.get("revisit_time_ratio") is not None]
    again = sum(v.get("harvested_again", 0) for t in trials for v in t.get("visits", [])[1:])
    rescored = [v["rescore_mismatch"] for t in trials for v in t.get("visits", []) if v.get("rescore_mismatch")
                is not None]
    return {
        "sessions": len(trials), "complete_sessions": sum(bool(t.get("visits")) and all(
            v.get("complete") for v in t["visits"]) for t in trials),
        "fruits_ripe": sum(v["fruits_ripe"] for v in firsts), "fruits_ripe_reachable": reachable,
        "fruits_harvested": sum(v["fruits_harvested"] for v in firsts),
        "harvest_rate": harvested_reachable / reachable if reachable else None,
        "unripe_attempts": sum(v["unripe_attempts"] for t in trials for v in t.get("visits", [])),
        "stem_contacts": sum(v["stem_contacts"] for t in trials for v in t.get("visits", [])),
        "map_error_mm_median": statistics.median(errors) if errors else None,
        "map_error_mm_p90": _percentile(errors, 0.9),
        "time_per_fruit_s_median": statistics.median(times) if times else None,
        "session_time_s": statistics.median(sessions) if sessions else None,
        "revisit_time_ratio": statistics.median(ratios) if ratios else None,
        "revisit_harvested_again": again,
        "bags_rescored": len(rescored), "rescore_mismatches": sum(bool(m) for m in rescored),
    }


def plant(opts: Options) -> SectionResult:
    """Whole-plant sessions on the test seeds of the plant scene (train reported apart), visits 1..N each."""
    cfg = opts.settings["plant"]
    from eyeinhand.sim.scene import Scene

    scene = PACKAGE_ROOT / cfg["scene"]
    seeds = Scene.load(scene).seeds
    if not seeds.get("test") or not seeds.get("train"):
        raise EyeInHandError(f"{cfg['scene']}: needs seeds.train and seeds.test")
    groups = {"test": opts.seeds or seeds["test"], "train": seeds["train"]}
    if opts.quick:
        groups = {"test": groups["test"][:cfg["quick_test_seeds"]], "train": groups["train"][:cfg["quick_train_seeds"]]}
    bag_dir = opts.out_dir / "bags"
    trials = [{"id": f"plant-{group}-s{seed}", "group": group, "scene": cfg["scene"], "seed": seed,
               "visit_count": cfg["visits"], "bags": str(bag_dir / f"plant-{group}-s{seed}")}
              for group, values in groups.items() for seed in values]
    progress = Progress("plant", len(trials))
    return plant_result(parallel_map(lambda t: run_plant_trial(t, cfg["session_timeout_s"]), trials, cfg["workers"],
                                     progress))


def plant_result(trials: list[dict]) -> SectionResult:
    """The plant section's numbers from its trials (also when re-rendering a stored run)."""
    per = {group: plant_summary([t for t in trials if t["group"] == group]) for group in ("test", "train")}
    values = {f"plant.{k}": per["test"][k] for k in PLANT_KEYS}
    values.update({f"plant.train.{k}": per["train"][k] for k in PLANT_KEYS})
    return SectionResult("plant", values=values, details={"by_group": per, "trials": trials})


# sections whose result is computed from stored trials by ``eyeinhand bench --rewrite``
FROM_TRIALS = {"harvest": harvest_result, "displacement": displacement_result, "speed": speed_result,
               "harvest_light": harvest_light_result,
               "views": views_result,
               "plant": plant_result}

SECTIONS = {
    "detection": detection,
    "ibvs": ibvs,
    "sim": sim,
    "render": render,
    "services": services,
    "harvest": harvest,
    "displacement": displacement,
    "speed": speed,
    "slam": slam,
    "perception": perception,
    "harvest_light": harvest_light,
    "views": views,
    "plant": plant,
}
