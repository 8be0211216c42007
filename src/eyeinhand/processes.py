"""Stopping what a run started, however it ends: a marked process group, and signals as an exception.

roslaunch starts the master and every node in a session of its own, so a run's processes share no
process group; they share their environment. :class:`ProcessGroup` starts its children with
``EYEINHAND_RUN=<its folder>`` in the environment, which every descendant inherits, and
:meth:`ProcessGroup.stop` ends every process carrying that mark (SIGINT, then SIGKILL after a grace
period), even one whose parent has already gone.

:func:`signals_interrupt` turns SIGTERM, SIGINT and SIGHUP into :class:`Interrupted` (a
KeyboardInterrupt, so no ``except Exception`` swallows it), raised once, in the main thread, so that
the ``finally`` of a runner stops its processes and removes its temporary folder; inside
:func:`shielded` (the cleanup itself) a signal is only remembered. The exit status of an interrupted
command is 128 + the signal number.

``python -m eyeinhand.processes stop FOLDER [GRACE_S]`` stops the processes marked with FOLDER (for
the shell launchers under tools/).
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

MARK = "EYEINHAND_RUN"
SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """The process got SIGTERM, SIGINT or SIGHUP."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


class _Signals:
    installed = 0
    shielded = 0
    pending: int | None = None  # the first signal received
    raised = False


def _on_signal(signum, frame) -> None:
    if _Signals.pending is not None:
        return  # already interrupted: the cleanup under way is bounded, let it finish
    _Signals.pending = signum
    if not _Signals.shielded:
        _Signals.raised = True
        raise Interrupted(signum)


@contextlib.contextmanager
def signals_interrupt():
    """Within the block (main thread only), SIGTERM, SIGINT and SIGHUP raise :class:`Interrupted` once."""
    previous = {sig: signal.signal(sig, _on_signal) for sig in SIGNALS}
    _Signals.installed += 1
    try:
        yield
    finally:
        _Signals.installed -= 1
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if not _Signals.installed:
            _Signals.pending, _Signals.raised = None, False


@contextlib.contextmanager
def shielded():
    """Cleanup that must run to its end: a signal arriving inside is raised when the block is left."""
    _Signals.shielded += 1
    try:
        yield
    finally:
        _Signals.shielded -= 1
    if not _Signals.shielded and _Signals.pending is not None and not _Signals.raised:
        _Signals.raised = True
        raise Interrupted(_Signals.pending)


def marked(value: str, prefix: bool = False) -> list[int]:
    """The processes (other than this one) whose environment holds ``EYEINHAND_RUN=value`` (``prefix``: a
    value starting with ``value``)."""
    needle = f"{MARK}={value}".encode() + (b"" if prefix else b"\0")
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environ = (entry / "environ").read_bytes() + b"\0"
        except OSError:  # gone, or not ours
            continue
        if (b"\0" + needle) in (b"\0" + environ) and not _is_zombie(entry):
            pids.append(int(entry.name))
    return pids


def _is_zombie(entry: Path) -> bool:
    try:
        return entry.joinpath("stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except (OSError, IndexError):
        return True


def _signal(pids: list[int], sig: int) -> None:
    for pid in pids:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, sig)


def stop_marked(value: str, grace_s: float, children: list[subprocess.Popen] = ()) -> list[int]:
    """Stop every process marked ``value``: SIGINT to the process groups of ``children`` (roslaunch then
    stops its nodes and the master in order), or to every marked process when no children are given;
    SIGKILL to whatever is still there after ``grace_s``.

    Returns the pids that had to be killed. Waits for ``children`` so that none stays a zombie.
    """
    deadline = time.monotonic() + grace_s
    if children:
        for proc in children:
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(proc.pid, signal.SIGINT)
    else:
        _signal(marked(value), signal.SIGINT)
    while time.monotonic() < deadline and (marked(value) or any(p.poll() is None for p in children)):
        time.sleep(0.05)
    killed = marked(value) + [p.pid for p in children if p.poll() is None]
    _signal(killed, signal.SIGKILL)
    for proc in children:
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=2.0)
    deadline = time.monotonic() + 2.0
    while marked(value) and time.monotonic() < deadline:
        time.sleep(0.05)
    return sorted(set(killed))


class ProcessGroup:
    """The processes of one run, marked with its folder (their logs go there too)."""

    def __init__(self, folder: Path, env: dict | None = None):
        self.folder = Path(folder)
        self.env = dict(os.environ if env is None else env)
        self.env[MARK] = str(self.folder)
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        """Start ``cmd`` in a session of its own, output to FOLDER/name.log."""
        with open(self.folder / f"{name}.log", "wb") as log:
            proc = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
        self.procs[name] = proc
        return proc

    def tail(self, name: str, lines: int = 15) -> str:
        path = self.folder / f"{name}.log"
        if not path.exists():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])

    def cpu_s(self) -> float:
        """CPU seconds (user + system) so far of the run's live processes and of the children they reaped."""
        total = 0
        for pid in marked(str(self.folder)):
            try:
                fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:  # gone meanwhile
                continue
            total += sum(int(v) for v in fields[11:15])  # utime, stime, cutime, cstime (clock ticks)
        return total / os.sysconf("SC_CLK_TCK")

    def end(self, name: str, grace_s: float) -> None:
        """Stop the process started as ``name`` and its session (SIGINT, then SIGKILL after ``grace_s``)."""
        proc = self.procs.pop(name)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()

    def stop(self, grace_s: float) -> list[int]:
        """Stop every process of the run (see :func:`stop_marked`); the pids that had to be killed."""
        return stop_marked(str(self.folder), grace_s, list(self.procs.values()))


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3) or argv[0] != "stop":
        print("usage: python -m eyeinhand.processes stop FOLDER [GRACE_S]", file=sys.stderr)
        return 2
    killed = stop_marked(argv[1], float(argv[2]) if len(argv) == 3 else 5.0)
    if killed:
        print(f"eyeinhand.processes: killed {len(killed)} process(es) that ignored SIGINT", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
