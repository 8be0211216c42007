"""Running the benchmark sections and collecting their numbers into one ``bench.json`` mapping.

The trials run as subprocesses from a thread pool (:func:`parallel_map`, :data:`CHILDREN`), or on a Dask
cluster's workers while :func:`eyeinhand.bench.cluster.connect` is open (``eyeinhand bench --scheduler``). On SIGTERM
or SIGINT (:class:`eyeinhand.processes.Interrupted` in the main thread) no further trial starts and
every running one gets SIGTERM, on which ``eyeinhand harvest`` stops its own ROS graph; what has not
exited after :func:`stop_grace_s` is killed.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from eyeinhand.config import PACKAGE_ROOT
from eyeinhand.errors import EyeInHandError
from eyeinhand.processes import shielded

EIH = str(PACKAGE_ROOT / "scripts" / "eyeinhand")


def stop_grace_s() -> float:
    """How long a child gets after SIGTERM, s: a trial (eyeinhand harvest) needs its own stop_grace_s of
    config/harvest.yaml to stop its graph, and a little more to kill what ignored SIGINT and exit."""
    from eyeinhand.eval.harvest import settings

    return settings()["stop_grace_s"] + 3.0


class Children:
    """The subprocesses the pool threads are running, stopped together (SIGTERM, then SIGKILL)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._procs: set[subprocess.Popen] = set()
        self.stopping = threading.Event()

    def run(self, args: list[str], timeout_s: float, **kwargs) -> subprocess.CompletedProcess:
        """Like ``subprocess.run(args, capture_output=True, text=True, timeout=timeout_s)``, but a child that
        times out gets SIGTERM (and :func:`stop_grace_s` to clean up) before it is killed."""
        with self._lock:
            if self.stopping.is_set():
                raise EyeInHandError("the bench is stopping")
            proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)
            self._procs.add(proc)
        try:
            out, err = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self._end(proc)
            raise
        except KeyboardInterrupt:  # the main thread was interrupted while it waited (a micro-benchmark)
            with shielded():
                self._end(proc)
            raise
        finally:
            with self._lock:
                self._procs.discard(proc)
        return subprocess.CompletedProcess(args, proc.returncode, out, err)

    @staticmethod
    def _end(proc: subprocess.Popen) -> None:
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(signal.SIGTERM)
        try:
            proc.communicate(timeout=stop_grace_s())
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()

    def stop(self) -> int:
        """No new child starts; every running one gets SIGTERM, then SIGKILL after :func:`stop_grace_s`.
        Returns how many were running."""
        with self._lock:
            self.stopping.set()
            procs = list(self._procs)
        for proc in procs:
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + stop_grace_s()
        for proc in procs:
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        return len(procs)


CHILDREN = Children()
# the cluster the trials go to (eyeinhand.bench.cluster.Cluster), None for the local thread pool
cluster = None


class Progress:
    """A text progress bar on stderr for the long sections: redrawn in a terminal, one line per step in a log."""

    def __init__(self, label: str, total: int, stream=sys.stderr):
        self.label, self.total, self.done, self.stream = label, max(total, 1), 0, stream
        self.start = time.monotonic()
        self.tty = stream.isatty()
        self._lock = threading.Lock()  # stepped from the pool threads
        self._draw()

    def step(self, note: str = "") -> None:
        with self._lock:
            self.done += 1
            self._draw(note)

    def _draw(self, note: str = "") -> None:
        frac = self.done / self.total
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        elapsed = time.monotonic() - self.start
        line = f"{self.label:<13} [{bar}] {self.done}/{self.total} {elapsed:6.0f}s {note}"
        if self.tty:
            self.stream.write("\r" + line[:120].ljust(120))
            if self.done >= self.total:
                self.stream.write("\n")
        else:  # a log file: one line per step
            self.stream.write(line + "\n")
        self.stream.flush()


@dataclass
class SectionResult:
    """What one section measured: flat bench.json keys, details for the report, and failures."""

    name: str
    values: dict = field(default_factory=dict)
    details: dict = field(default_factory=dict)
    error: str | None = None
    seconds: float = 0.0


def last_json_line(text: str, source: str) -> dict:
    """The JSON object printed as the last non-empty line of a benchmark's stdout."""
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                break
    raise EyeInHandError(f"{source} printed no JSON result line")


def run_script(args: list[str], timeout_s: float, source: str) -> dict:
    """Run one benchmark program inside the environment and return its JSON result line."""
    try:
        proc = CHILDREN.run(args, timeout_s, cwd=PACKAGE_ROOT)
    except subprocess.TimeoutExpired:
        raise EyeInHandError(f"{source} did not finish within {timeout_s:.0f} s") from None
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise EyeInHandError(f"{source} exited with {proc.returncode}: {tail}")
    return last_json_line(proc.stdout, source)


def parallel_map(func: Callable, items: Iterable, workers: int, progress: Progress | None = None) -> list:
    """``[func(item) ...]`` on a thread pool (the work itself runs in subprocesses, :data:`CHILDREN`), in input
    order. Interrupted, it starts no further item and stops the running ones before it re-raises. While a
    :data:`cluster` is connected, the items go to its workers instead (``workers`` is then the cluster's)."""
    if cluster is not None:
        return cluster.map(func, items, progress)
    items = list(items)
    results: list = [None] * len(items)

    def work(index_item):
        index, item = index_item
        if CHILDREN.stopping.is_set():
            return
        results[index] = func(item)
        if progress is not None:
            progress.step()

    pool = ThreadPoolExecutor(max_workers=max(1, workers))
    try:
        for future in [pool.submit(work, pair) for pair in enumerate(items)]:
            future.result()
    except KeyboardInterrupt:
        with shielded():
            CHILDREN.stop()
            pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown()
    return results


def cpu_workers() -> int:
    """Trials in parallel: one per core, at most."""
    return max(1, (os.cpu_count() or 1))
