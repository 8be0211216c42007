#!/usr/bin/env python3
"""Benchmark of the simulator's IK service: the solver of 845f9ea (the baseline) against this one, same run.

The baseline is the solver file of commit 845f9ea (``git show``), loaded as a module; "new" is
eyeinhand.sim.kinematics, and "service" is the real handler of baxter_sim (``BaxterSimNode._on_ik``)
with its IK child process and the configured ik_budget_s / ik_max_poses, called without a ROS master.
Prints and ends with one JSON line:
  unreachable_ms   wall time of one unreachable pose (1.6, -0.5, 0.2), SEED_AUTO: old, new, service
  inside_ms        ... of poses inside the reach shell that no joint angles reach (the budget's case)
  request_200_s    a 200-pose request of unreachable poses (150 far, 50 inside the shell): service; old
                   extrapolated from its first 10 poses (the whole would take minutes)
  reachable        80 reachable poses (40 anywhere, 40 near untuck): total s old / new, the largest
                   joint difference of the solutions, rad, and how many answers differ
  sim_loop         a simulator loop paced like baxter_sim's (real time, no camera): real-time
                   factor and p95 lateness of its wake-ups, alone, while the old solver runs unreachable
                   poses in a thread of the same process (the service of 845f9ea), and while the
                   service solves them in its child process

Run: scripts/eyeinhand exec python bench/bench_ik.py [--seconds S]
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import rospy
from baxter_core_msgs.srv import SolvePositionIKRequest

from eyeinhand import config
from eyeinhand.config import PACKAGE_ROOT
from eyeinhand.ros.baxter_sim import BaxterSimNode
from eyeinhand.ros.conversions import arrays_to_pose_stamped
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.ik_process import IKProcess
from eyeinhand.sim.kinematics import Kinematics, quat_to_matrix

BASELINE = "845f9ea"
UNTUCK = np.array([0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.5])
FORWARD = (0.0, 0.7071068, 0.0, 0.7071068)
FAR = (1.6, -0.5, 0.2)


def baseline_module():
    source = subprocess.run(["git", "show", f"{BASELINE}:src/eyeinhand/sim/kinematics.py"], cwd=PACKAGE_ROOT,
                            check=True, capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "kinematics_845f9ea.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("kinematics_845f9ea", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def service(kin: Kinematics, solver) -> BaxterSimNode:
    node = BaxterSimNode.__new__(BaxterSimNode)  # the handler and what it reads; no simulator, no master
    node._lock, node._q_snapshot, node._warned = threading.Lock(), UNTUCK.copy(), {}
    node.params = config.defaults("baxter_sim")
    node.ik_solver = solver
    return node


def request(poses) -> SolvePositionIKRequest:
    req = SolvePositionIKRequest(seed_mode=SolvePositionIKRequest.SEED_AUTO)
    req.pose_stamp = [arrays_to_pose_stamped(p, q, "base", rospy.Time()) for p, q in poses]
    return req


def wall(fn, repeat=1) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def unreachable_poses(kin: Kinematics, rng, far: int, inside: int) -> list:
    """``far`` poses outside the reach shell and ``inside`` poses inside it that no solver reaches."""
    poses = []
    while len(poses) < far:
        p = rng.uniform([-1.5, -2.0, -1.0], [2.0, 1.0, 2.0])
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        if kin.outside_reach(p, quat_to_matrix(q)) is not None:
            poses.append((p, q))
    inside_poses = [((0.12 + 0.02 * k, -0.3, 0.25), FORWARD) for k in range(5)]  # (0.10, -0.3, 0.25) is reachable
    return poses + [inside_poses[k % len(inside_poses)] for k in range(inside)]


def paced_loop(seconds: float, load=None) -> dict:
    """A simulator loop paced at real time as baxter_sim paces it (step, then sleep until the wall clock
    catches up; no camera, so that it has time to sleep on a loaded machine), with ``load`` running in a
    thread meanwhile: its real-time factor and how late it woke from its sleeps (95th percentile, ms; a
    thread of the same process that computes holds the GIL for up to the 5 ms switch interval)."""
    sim = Simulator(Scene.load(None), {"real_time_factor": 1.0})
    stop = threading.Event()
    worker = None
    if load is not None:
        worker = threading.Thread(target=lambda: [load() for _ in iter(stop.is_set, True)], daemon=True)
        worker.start()
    try:
        dt, wall0, sim0, late = sim.params["step_s"], time.monotonic(), sim.time_s, []
        while time.monotonic() - wall0 < seconds:
            sim.step(dt)
            wake = wall0 + (sim.time_s - sim0)
            if wake > time.monotonic():
                time.sleep(wake - time.monotonic())
                late.append(time.monotonic() - wake)
        return {"rtf": (sim.time_s - sim0) / (time.monotonic() - wall0),
                "late_p95_ms": 1000 * float(np.percentile(late, 95)) if late else float("nan")}
    finally:
        stop.set()
        if worker is not None:
            worker.join()
        sim.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0, help="wall seconds per step-rate run (default 8)")
    args = parser.parse_args()
    old_module = baseline_module()
    old, new = old_module.Kinematics.from_urdf(), Kinematics.from_urdf()
    solver = IKProcess(new)
    try:
        node = service(new, solver)
        node._on_ik(request([(FAR, FORWARD)]))  # the child's first answer includes its start-up
        rng = np.random.default_rng(1)
        out = {}
        inside = unreachable_poses(new, rng, 0, 5)
        out["unreachable_ms"] = {
            "old": 1000 * wall(lambda: old.ik(FAR, FORWARD, current=UNTUCK)),
            "new": 1000 * wall(lambda: new.ik(FAR, FORWARD, current=UNTUCK), 20),
            "service": 1000 * wall(lambda: node._on_ik(request([(FAR, FORWARD)])), 20)}
        out["inside_ms"] = {
            "old": 1000 * statistics.median(wall(lambda p=p, q=q: old.ik(p, q, current=UNTUCK)) for p, q in inside),
            "new": 1000 * statistics.median(wall(lambda p=p, q=q: new.ik(p, q, current=UNTUCK)) for p, q in inside),
            "service": 1000 * statistics.median(wall(lambda p=p, q=q: node._on_ik(request([(p, q)])))
                                                for p, q in inside)}
        flood = unreachable_poses(new, rng, 150, 50)
        rng.shuffle(flood)
        old_10 = wall(lambda: [old.ik(p, q, current=UNTUCK) for p, q in flood[:10]])
        resp_t = time.perf_counter()
        resp = node._on_ik(request(flood))
        out["request_200_s"] = {"old_extrapolated": old_10 * 20, "service": time.perf_counter() - resp_t,
                                "valid": int(sum(resp.isValid)), "cap": node.params["ik_max_poses"]}
        cases = []
        for k in range(80):
            q = rng.uniform(new.lower, new.upper) if k < 40 else np.clip(UNTUCK + rng.normal(0, 0.3, 7), new.lower,
                                                                          new.upper)
            cases.append(new.fk(q))
        t_old = wall(lambda: [old.ik(p, q, current=UNTUCK) for p, q in cases])
        t_new = wall(lambda: [new.ik(p, q, current=UNTUCK) for p, q in cases])
        diff, differ = 0.0, 0
        for p, q in cases:
            a, b = old.ik(p, q, current=UNTUCK), new.ik(p, q, current=UNTUCK)
            if a.valid != b.valid or a.result_type != b.result_type:
                differ += 1
            elif a.valid:
                diff = max(diff, float(np.abs(a.q - b.q).max()))
        out["reachable"] = {"old_s": t_old, "new_s": t_new, "max_joint_diff_rad": diff, "answers_differ": differ,
                            "poses": len(cases)}
        out["sim_loop"] = {
            "alone": paced_loop(args.seconds),
            "old_in_thread": paced_loop(args.seconds, lambda: old.ik(*inside[0], current=UNTUCK)),
            "service_child": paced_loop(args.seconds, lambda: node._on_ik(request([inside[0]])))}
    finally:
        solver.close()
    u, i, r, f, s = out["unreachable_ms"], out["inside_ms"], out["request_200_s"], out["reachable"], out["sim_loop"]
    print(f"unreachable pose: old {u['old']:.0f} ms, new {u['new']:.2f} ms, service {u['service']:.2f} ms")
    print(f"inside the shell, unreachable: old {i['old']:.0f} ms, new {i['new']:.0f} ms, service {i['service']:.0f} ms")
    print(f"200-pose request: service {r['service']:.2f} s ({r['valid']} valid, cap {r['cap']}); "
          f"old about {r['old_extrapolated']:.0f} s (10 poses x 20)")
    print(f"80 reachable poses: old {f['old_s']:.2f} s, new {f['new_s']:.2f} s; solutions differ by at most "
          f"{f['max_joint_diff_rad']:.1e} rad, {f['answers_differ']} answers differ")
    for key, what in (("alone", "alone"), ("old_in_thread", "old solver in a thread"),
                      ("service_child", "service, child process")):
        print(f"simulator loop, {what}: real-time factor {s[key]['rtf']:.2f}, "
              f"wakes late by {s[key]['late_p95_ms']:.1f} ms (p95)")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
