#!/usr/bin/env python3
"""Benchmark of the 20 Hz service calls: a plain rospy.ServiceProxy (the baseline) against PersistentService.

On a private ROS master (rosmaster on a free port, started and stopped here) this process serves
eyeinhand's RequestServoVelocityVector with a handler that only fills the answer, and calls it
``--calls`` times through each client, alternating blocks of 50 calls so that both see the same load.
The plain proxy asks the master for the service's address and connects for every call; the persistent
one does both once. Prints and ends with one JSON line:
  call_ms_plain, call_ms_persistent      median wall time of one call, ms
  cpu_ms_plain, cpu_ms_persistent        CPU of this process (client and server) plus the master's, per call
  persistent_speedup                     call_ms_plain / call_ms_persistent

Run: scripts/eyeinhand exec python bench/bench_services.py [--calls N]
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import time
from pathlib import Path

SERVICE = "/bench_servo_velocity"


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def cpu_s(pid: int) -> float:
    """utime + stime of process ``pid``, s (from /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=1000, help="calls per client (default 1000)")
    args = parser.parse_args()
    port = free_port()
    os.environ.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOSTNAME="127.0.0.1")
    master = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        import rosgraph
        import rospy

        from eyeinhand.ros.services import PersistentService
        from eyeinhand.srv import RequestServoVelocityVector, RequestServoVelocityVectorResponse

        deadline = time.monotonic() + 30.0
        while not rosgraph.is_master_online(f"http://127.0.0.1:{port}"):
            if time.monotonic() > deadline:
                raise SystemExit("bench_services: rosmaster did not come up within 30 s")
            time.sleep(0.1)
        rospy.init_node("bench_services", disable_signals=True)
        rospy.Service(SERVICE, RequestServoVelocityVector, lambda req: RequestServoVelocityVectorResponse(
            initialized=True, found_vector=True, servo_velocity_vector=[req.feature_x, req.feature_y, 0, 0, 0, 0]))
        rospy.wait_for_service(SERVICE, timeout=30.0)
        clients = {"plain": rospy.ServiceProxy(SERVICE, RequestServoVelocityVector),
                   "persistent": PersistentService(SERVICE, RequestServoVelocityVector)}
        times = {name: [] for name in clients}
        cpu = dict.fromkeys(clients, 0.0)
        for _ in range(max(1, args.calls // 50)):
            for name, client in clients.items():
                c0 = time.process_time() + cpu_s(master.pid)
                for k in range(50):
                    t0 = time.perf_counter()
                    client(request_message="cycle", feature_x=float(k), feature_y=1.0, depth=0.3)
                    times[name].append(time.perf_counter() - t0)
                cpu[name] += time.process_time() + cpu_s(master.pid) - c0
        clients["persistent"].close()
        rospy.signal_shutdown("done")
    finally:
        master.terminate()
        master.wait(timeout=10)
    out = {}
    for name in clients:
        out[f"call_ms_{name}"] = round(1000 * statistics.median(times[name]), 3)
        out[f"cpu_ms_{name}"] = round(1000 * cpu[name] / len(times[name]), 3)
        print(f"{name}: {out[f'call_ms_{name}']:.3f} ms per call (median of {len(times[name])}), "
              f"{out[f'cpu_ms_{name}']:.3f} CPU-ms per call with the master's")
    out["persistent_speedup"] = round(out["call_ms_plain"] / out["call_ms_persistent"], 2)
    out["load_average"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
