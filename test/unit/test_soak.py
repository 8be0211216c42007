"""bench/soak.py's ROS-free parts: reading a process from /proc, and what counts as a leak."""
from __future__ import annotations

import importlib.util
import os
import threading

from eyeinhand import config
from eyeinhand.config import PACKAGE_ROOT

spec = importlib.util.spec_from_file_location("soak", PACKAGE_ROOT / "bench" / "soak.py")
soak = importlib.util.module_from_spec(spec)
spec.loader.exec_module(soak)
CFG = config.check(soak.SPEC, config.defaults("soak"), where="config/soak.yaml")


def test_usage_reads_memory_files_and_threads_of_a_live_process():
    before = soak.usage(os.getpid())
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    read, write = os.pipe()
    try:
        during = soak.usage(os.getpid())
    finally:
        stop.set()
        worker.join()
        os.close(read)
        os.close(write)
    assert before["rss_kb"] > 0
    assert during["threads"] == before["threads"] + 1 and during["fds"] == before["fds"] + 2
    assert soak.usage(2 ** 22 + 12345) is None  # no such process


def test_a_node_that_grows_is_not_flat_one_that_stays_is():
    cfg = dict(CFG, warmup_cycles=2, window=3, growth_limit=0.05)
    flat = {"rss_kb": 100_000, "fds": 40, "threads": 12, "pid": 7}
    samples = [{"steady": dict(flat), "leaky": dict(flat, fds=40 + 2 * i)} for i in range(12)]
    samples[0]["steady"]["rss_kb"] = 10  # the warm-up does not count
    result = soak.flatness(samples, cfg)
    assert result["steady"]["flat"] and result["steady"]["rss_kb"]["growth"] == 0.0
    assert not result["leaky"]["flat"] and result["leaky"]["fds"]["growth"] > 0.05
    samples[-1]["steady"]["pid"] = 8  # restarted: not flat, whatever its numbers
    assert not soak.flatness(samples, cfg)["steady"]["flat"]


def test_the_verdict_names_failures_stuck_cycles_and_leaks():
    cycles = {"cycles": [{"cycle": 1, "success": True}, {"cycle": 2, "success": False}], "stuck": None,
              "left_after_stop": 0, "flatness": {}}
    runs = {"runs": [{"run": 1, "success": True, "failure": None, "leaked": ["rosmaster"], "left_files": []}],
            "peak_growth": {"rss_kb": 0.0, "fds": 0.0, "threads": 0.0}}
    problems = soak.verdict(cycles, runs, CFG)
    assert any("cycles [2] failed" in p for p in problems) and any("rosmaster" in p for p in problems)
    assert soak.verdict(dict(cycles, cycles=cycles["cycles"][:1]), dict(runs, runs=[dict(
        runs["runs"][0], leaked=[])]), CFG) == []
