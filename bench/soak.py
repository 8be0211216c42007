#!/usr/bin/env python3
"""Soak test (`make soak`, not part of `make test`): many cycles in one launch, then back-to-back runs.

1. ``cycles`` harvest cycles in one ``harvest_sim.launch`` (its own master). After every cycle each of
   the launch's processes (roslaunch, the master, rosout, every node) is sampled from /proc: resident
   memory (VmRSS), open file descriptors and threads. A node is flat when the median of its last
   ``window`` samples is within ``growth_limit`` of the median of its first ``window`` samples from
   cycle ``warmup_cycles`` on. A cycle that does not end within ``cycle_timeout_s`` is a stuck state.
2. ``runs`` back-to-back ``eyeinhand harvest --json`` runs, each with TMPDIR in the soak folder so that
   its processes (marked EYEINHAND_RUN=<its temp folder>, src/eyeinhand/processes.py) and temp folders
   are told apart from anything else on the machine. During a run its processes are sampled every
   ``sample_period_s`` (the peak of their summed memory, files and threads); after it, any process
   still marked or temp folder still there is a leak.

Writes report.md and soak.json to --out (default bench/out/soak). Exit status 1 when a cycle or run
failed, got stuck or leaked, or a node did not stay flat. Defaults: config/soak.yaml.

Run: scripts/eyeinhand exec python bench/soak.py [--cycles N] [--runs M] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from eyeinhand import config
from eyeinhand.config import PACKAGE_ROOT
from eyeinhand.eval.harvest import scene_launch_args
from eyeinhand.eval.harvest import settings as harvest_settings
from eyeinhand.processes import Interrupted, marked, signals_interrupt

SPEC = [
    config.Param("cycles", int, "cycles in one launch", 0, 100000),
    config.Param("runs", int, "back-to-back eyeinhand harvest runs", 0, 100000),
    config.Param("warmup_cycles", int, "the growth is measured from this cycle on", 0, 1000),
    config.Param("window", int, "samples whose median is compared at each end", 1, 1000),
    config.Param("growth_limit", float, "largest growth that counts as flat, fraction", 0.0, 10.0),
    config.Param("cycle_timeout_s", float, "wall clock per cycle in the launch, s", 1.0, 86400.0),
    config.Param("run_timeout_s", float, "wall clock per harvest run, s", 1.0, 86400.0),
    config.Param("sample_period_s", float, "sampling period during a run, s", 0.05, 60.0),
]
METRICS = ("rss_kb", "fds", "threads")


def process_name(pid: int) -> str | None:
    """The ROS name of a process (``__name:=``), else its program's name; None when it is gone."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
    except OSError:
        return None
    for arg in argv:
        if arg.startswith("__name:="):
            return arg.split(":=", 1)[1]
    if len(argv) > 2 and argv[1] == "-m":  # python -m MODULE
        return argv[2]
    program = [a for a in argv[:2] if a and not os.path.basename(a).startswith("python")]
    return os.path.basename(program[0]) if program else os.path.basename(argv[0])


def usage(pid: int) -> dict | None:
    """Resident memory (kB), open file descriptors and threads of ``pid``; None when it is gone."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
        fds = len(os.listdir(f"/proc/{pid}/fd"))
    except OSError:
        return None
    fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
    return {"rss_kb": int(fields.get("VmRSS", "0 kB").split()[0]), "fds": fds,
            "threads": int(fields.get("Threads", "0").split()[0])}


def sample(pids: list[int]) -> dict[str, dict]:
    """``{name: usage}`` of the processes ``pids`` (pid included), the ones that exited left out."""
    out = {}
    for pid in pids:
        name, use = process_name(pid), usage(pid)
        if name is not None and use is not None:
            out[f"{name}" if name not in out else f"{name}#{pid}"] = {**use, "pid": pid}
    return out


def growth(series: list[float], window: int) -> float:
    """Median of the last ``window`` values against the median of the first ``window``, as a fraction."""
    first, last = statistics.median(series[:window]), statistics.median(series[-window:])
    return (last - first) / first if first else (0.0 if last == first else float("inf"))


def warmup(samples: list, cfg: dict) -> int:
    """How many samples the warm-up skips: warmup_cycles, at most half of them (a short soak keeps its second half)."""
    return min(cfg["warmup_cycles"], len(samples) // 2)


def flatness(samples: list[dict[str, dict]], cfg: dict) -> dict[str, dict]:
    """Per process and metric: first and last medians and growth over the samples after the warm-up."""
    kept = samples[warmup(samples, cfg):]
    window = min(cfg["window"], max(1, len(kept) // 2))
    names = sorted({name for s in kept for name in s})
    out = {}
    for name in names:
        present = [s[name] for s in kept if name in s]
        row = {"samples": len(present), "restarted": len({s["pid"] for s in present}) > 1}
        for metric in METRICS:
            series = [s[metric] for s in present]
            row[metric] = {"first": statistics.median(series[:window]), "last": statistics.median(series[-window:]),
                           "growth": growth(series, window)} if series else None
        row["flat"] = bool(present) and not row["restarted"] and all(
            row[m]["growth"] <= cfg["growth_limit"] for m in METRICS)
        out[name] = row
    return out


def soak_cycles(cfg: dict, scene: Path, folder: Path) -> dict:
    """Phase 1: cfg['cycles'] cycles in one launch, every process sampled after each."""
    import rospy

    from eyeinhand.ros.harvest_monitor import CycleMonitor
    from eyeinhand.ros.harvest_runner import ROS_ENV, Run, free_port, wait_master

    hcfg = harvest_settings()
    workdir = folder / "launch"
    workdir.mkdir()
    run = Run(free_port(), workdir)
    cycles, samples, stuck = [], [], None
    try:
        launch_args, _ = scene_launch_args(scene, None, workdir)
        launch = run.start("roslaunch", ["roslaunch", "-p", str(run.port), "eyeinhand", "harvest_sim.launch",
                                         *launch_args])
        wait_master(run, launch, hcfg["master_timeout_s"])
        os.environ.update({k: run.env[k] for k in ROS_ENV})
        rospy.init_node("eyeinhand_soak", anonymous=True, disable_signals=True)
        monitor = CycleMonitor()
        for i in range(cfg["cycles"]):
            t0 = time.monotonic()
            score, problem = monitor.run_cycle(ready_timeout_wall_s=hcfg["ready_timeout_s"],
                                               cycle_timeout_wall_s=cfg["cycle_timeout_s"],
                                               start_timeout_wall_s=hcfg["start_timeout_s"])
            ok = problem is None and bool(score.get("success"))
            cycles.append({"cycle": i + 1, "success": ok, "problem": problem or score.get("failure"),
                           "wall_s": round(time.monotonic() - t0, 1)})
            samples.append(sample(marked(str(workdir))))
            print(f"soak: cycle {i + 1}/{cfg['cycles']}: {'success' if ok else 'FAILED'} "
                  f"({cycles[-1]['wall_s']} s){'' if ok else ': ' + str(cycles[-1]['problem'])}", flush=True)
            if problem is not None and ("did not end" in problem or "did not reach Ready" in problem
                                        or "did not start" in problem):
                stuck = f"cycle {i + 1}: {problem}"
                break
    finally:
        if rospy.core.is_initialized():
            rospy.signal_shutdown("soak done")
        killed = run.stop(hcfg["stop_grace_s"])
    return {"cycles": cycles, "samples": samples, "stuck": stuck, "killed_at_stop": len(killed),
            "left_after_stop": len(marked(str(workdir))), "flatness": flatness(samples, cfg)}


def soak_runs(cfg: dict, scene: Path, folder: Path) -> dict:
    """Phase 2: cfg['runs'] `eyeinhand harvest --json` runs back to back, each checked for leaks."""
    tmp = folder / "runs"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    cmd = [str(PACKAGE_ROOT / "scripts" / "eyeinhand"), "harvest", "--json", "--scene", str(scene),
           "--timeout", str(cfg["run_timeout_s"])]
    runs = []
    for i in range(cfg["runs"]):
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        peak = {m: 0 for m in METRICS} | {"processes": 0}
        try:
            while proc.poll() is None:
                now = sample(marked(str(tmp), prefix=True) + [proc.pid])
                peak["processes"] = max(peak["processes"], len(now))
                for metric in METRICS:
                    peak[metric] = max(peak[metric], sum(u[metric] for u in now.values()))
                time.sleep(cfg["sample_period_s"])
        except Interrupted:
            proc.terminate()  # eyeinhand harvest stops its own processes and folder on SIGTERM (within 10 s)
            proc.wait(timeout=15.0)
            raise
        out = proc.stdout.read()
        try:
            result = json.loads(out.strip().splitlines()[-1])
        except (IndexError, ValueError):
            result = {"success": False, "failure": f"no JSON from eyeinhand harvest (exit {proc.returncode})"}
        leaked = sample(marked(str(tmp), prefix=True))
        left = sorted(p.name for p in tmp.iterdir())
        runs.append({"run": i + 1, "success": bool(result.get("success")), "failure": result.get("failure"),
                     "exit": proc.returncode, "wall_s": round(time.monotonic() - t0, 1), "peak": peak,
                     "leaked": sorted(leaked), "left_files": left})
        print(f"soak: run {i + 1}/{cfg['runs']}: {'success' if runs[-1]['success'] else 'FAILED'} "
              f"({runs[-1]['wall_s']} s), peak {peak['rss_kb'] / 1024:.0f} MB in {peak['processes']} processes, "
              f"{peak['fds']} files; leaked {len(leaked)} processes, {len(left)} temp entries", flush=True)
        for name in left:  # one run's leftovers must not be counted again in the next
            shutil.rmtree(tmp / name, ignore_errors=True)
    peaks = [r["peak"] for r in runs]
    window = min(cfg["window"], max(1, len(peaks) // 2))
    trend = {m: growth([p[m] for p in peaks], window) for m in METRICS} if peaks else {}
    return {"runs": runs, "peak_growth": trend}


def verdict(cycles: dict | None, runs: dict | None, cfg: dict) -> list[str]:
    """What went wrong, one line each (empty: the soak passed)."""
    problems = []
    if cycles is not None:
        failed = [c["cycle"] for c in cycles["cycles"] if not c["success"]]
        if failed:
            problems.append(f"launch: cycles {failed} failed")
        if cycles["stuck"]:
            problems.append(f"launch: stuck: {cycles['stuck']}")
        if cycles["left_after_stop"]:
            problems.append(f"launch: {cycles['left_after_stop']} processes left after the stop")
        problems += [f"launch: {name} not flat" + (" (restarted)" if row["restarted"] else "")
                     for name, row in cycles["flatness"].items() if not row["flat"]]
    if runs is not None:
        for r in runs["runs"]:
            if not r["success"]:
                problems.append(f"run {r['run']}: failed: {r['failure']}")
            if r["leaked"] or r["left_files"]:
                problems.append(f"run {r['run']}: leaked processes {r['leaked']}, temp entries {r['left_files']}")
        problems += [f"runs: peak {m} grew {g:+.1%}" for m, g in runs["peak_growth"].items()
                     if g > cfg["growth_limit"]]
    return problems


def report(cycles: dict | None, runs: dict | None, cfg: dict, problems: list[str]) -> str:
    lines = ["# Soak report", "", f"{time.strftime('%Y-%m-%d %H:%M:%S')}; config: {json.dumps(cfg)}", ""]
    if cycles is not None:
        ok = sum(c["success"] for c in cycles["cycles"])
        lines += [f"## {len(cycles['cycles'])} cycles in one launch: {ok} succeeded", "",
                  f"stuck: {cycles['stuck'] or 'none'}; processes killed at the stop: {cycles['killed_at_stop']}, "
                  f"left after it: {cycles['left_after_stop']}", "",
                  f"From cycle {warmup(cycles['samples'], cfg) + 1} on, median of the first and last samples "
                  f"(flat: within {cfg['growth_limit']:.0%}):", "",
                  "| process | RSS MB first -> last | fds | threads | flat |", "|---|---|---|---|---|"]
        for name, row in cycles["flatness"].items():
            cells = []
            for metric, scale in (("rss_kb", 1024.0), ("fds", 1), ("threads", 1)):
                v = row[metric]
                cells.append(f"{v['first'] / scale:.1f} -> {v['last'] / scale:.1f} ({v['growth']:+.1%})" if v else "-")
            lines.append(f"| {name} | {' | '.join(cells)} | {'yes' if row['flat'] else 'NO'} |")
        lines.append("")
    if runs is not None:
        ok = sum(r["success"] for r in runs["runs"])
        lines += [f"## {len(runs['runs'])} back-to-back `eyeinhand harvest` runs: {ok} succeeded", "",
                  "| run | result | wall s | peak RSS MB | peak fds | peak threads | processes | leaked | temp left |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in runs["runs"]:
            p = r["peak"]
            lines.append(f"| {r['run']} | {'success' if r['success'] else 'FAILED'} | {r['wall_s']} | "
                         f"{p['rss_kb'] / 1024:.0f} | {p['fds']} | {p['threads']} | {p['processes']} | "
                         f"{len(r['leaked'])} | {len(r['left_files'])} |")
        lines += ["", "Peak growth, last runs against the first: " + ", ".join(
            f"{m} {g:+.1%}" for m, g in runs["peak_growth"].items()), ""]
    lines += ["## Verdict", ""] + ([f"- {p}" for p in problems] or ["- passed: no failure, stuck state or leak"])
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    cfg = config.check(SPEC, config.defaults("soak"), where="config/soak.yaml")
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--cycles", type=int, default=cfg["cycles"], help="cycles in one launch (0: skip)")
    parser.add_argument("--runs", type=int, default=cfg["runs"], help="back-to-back harvest runs (0: skip)")
    parser.add_argument("--scene", default=str(config.CONFIG_DIR / "scenes" / "default.yaml"))
    parser.add_argument("--out", default=str(PACKAGE_ROOT / "bench" / "out" / "soak"))
    args = parser.parse_args(argv)
    cfg = config.check(SPEC, {**cfg, "cycles": args.cycles, "runs": args.runs}, where="soak arguments")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix="eyeinhand-soak-"))
    scene = Path(args.scene).resolve()
    try:
        with signals_interrupt():  # SIGTERM/SIGINT: the launch or the running harvest is stopped, the folder removed
            cycles = soak_cycles(cfg, scene, folder) if cfg["cycles"] else None
            runs = soak_runs(cfg, scene, folder) if cfg["runs"] else None
    except Interrupted as err:
        print(f"soak: interrupted ({err})", file=sys.stderr)
        return err.exit_status
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    problems = verdict(cycles, runs, cfg)
    (out / "soak.json").write_text(json.dumps({"config": cfg, "cycles": cycles, "runs": runs, "problems": problems},
                                              indent=1))
    (out / "report.md").write_text(report(cycles, runs, cfg, problems))
    print(f"soak: {'passed' if not problems else 'FAILED: ' + '; '.join(problems)}; report {out / 'report.md'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
