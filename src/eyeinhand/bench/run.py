"""Running the benchmark sections and collecting their numbers into one ``bench.json`` mapping."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from eyeinhand.config import PACKAGE_ROOT
from eyeinhand.errors import EyeInHandError

EIH = str(PACKAGE_ROOT / "scripts" / "eyeinhand")


class Progress:
    """A text progress bar on stderr for the long sections: redrawn in a terminal, one line per step in a log."""

    def __init__(self, label: str, total: int, stream=sys.stderr):
        self.label, self.total, self.done, self.stream = label, max(total, 1), 0, stream
        self.start = time.monotonic()
        self.tty = stream.isatty()
        self._draw()

    def step(self, note: str = "") -> None:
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
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s, cwd=PACKAGE_ROOT)
    except subprocess.TimeoutExpired:
        raise EyeInHandError(f"{source} did not finish within {timeout_s:.0f} s") from None
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise EyeInHandError(f"{source} exited with {proc.returncode}: {tail}")
    return last_json_line(proc.stdout, source)


def parallel_map(func: Callable, items: Iterable, workers: int, progress: Progress | None = None) -> list:
    """``[func(item) ...]`` on a thread pool (the work itself runs in subprocesses), in input order."""
    items = list(items)
    results: list = [None] * len(items)

    def work(index_item):
        index, item = index_item
        results[index] = func(item)
        if progress is not None:
            progress.step()

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        list(pool.map(work, enumerate(items)))
    return results


def cpu_workers() -> int:
    """Trials in parallel: one per core, at most."""
    return max(1, (os.cpu_count() or 1))
