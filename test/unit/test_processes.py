"""Stopping what a run started: the marked process group, and signals as Interrupted (eyeinhand.processes)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from eyeinhand.processes import Interrupted, ProcessGroup, marked, shielded, signals_interrupt

# a child that ignores SIGINT, and a grandchild in a session of its own (as roslaunch starts nodes)
STUBBORN = "trap '' INT; setsid sleep 60 & sleep 60 & wait"


def test_stop_ends_every_marked_process_even_in_another_session(tmp_path):
    group = ProcessGroup(tmp_path)
    group.start("stubborn", ["bash", "-c", STUBBORN])
    deadline = time.monotonic() + 10.0
    while len(marked(str(tmp_path))) < 3 and time.monotonic() < deadline:  # bash and its two sleeps
        time.sleep(0.02)
    before = marked(str(tmp_path))
    assert len(before) == 3
    t0 = time.monotonic()
    killed = group.stop(grace_s=0.5)
    assert time.monotonic() - t0 < 5.0
    assert marked(str(tmp_path)) == [] and set(killed) <= set(before) and killed
    assert group.procs["stubborn"].poll() is not None


def test_cpu_s_counts_the_live_processes_and_the_children_they_reaped(tmp_path):
    """A child that burns CPU in a grandchild it waits for, then idles: the group's CPU holds the grandchild's."""
    group = ProcessGroup(tmp_path)
    burn = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.4:\n    pass"
    group.start("parent", ["bash", "-c", f"{sys.executable} -c '{burn}'; echo burnt; sleep 60"])
    deadline = time.monotonic() + 30.0
    while group.tail("parent") != "burnt" and time.monotonic() < deadline:
        time.sleep(0.02)
    try:
        assert 0.4 <= group.cpu_s() < 5.0
    finally:
        group.stop(grace_s=1.0)


def test_stop_lets_a_process_that_obeys_sigint_exit_by_itself(tmp_path):
    group = ProcessGroup(tmp_path)
    code = "import time\ntry:\n    print('ready', flush=True)\n    time.sleep(60)\nexcept KeyboardInterrupt:\n    pass"
    group.start("polite", [sys.executable, "-c", code])
    deadline = time.monotonic() + 10.0
    while group.tail("polite") != "ready" and time.monotonic() < deadline:  # inside the try: SIGINT is caught
        time.sleep(0.02)
    assert group.stop(grace_s=5.0) == []
    assert group.procs["polite"].returncode == 0


def test_a_signal_raises_interrupted_once_and_is_deferred_inside_shielded():
    with signals_interrupt():
        with pytest.raises(Interrupted) as caught:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5.0)  # the handler raises here, in the main thread
        assert caught.value.exit_status == 143
        os.kill(os.getpid(), signal.SIGTERM)  # a second signal during the cleanup is ignored
    with signals_interrupt():
        done = []
        with pytest.raises(Interrupted):
            with shielded():
                os.kill(os.getpid(), signal.SIGINT)
                done.append("cleanup ran to its end")
        assert done == ["cleanup ran to its end"]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_the_shell_entry_stops_a_marked_folder(tmp_path):
    env = {**os.environ, "EYEINHAND_RUN": str(tmp_path)}
    proc = subprocess.Popen(["bash", "-c", STUBBORN], env=env, start_new_session=True)
    deadline = time.monotonic() + 10.0
    while len(marked(str(tmp_path))) < 3 and time.monotonic() < deadline:
        time.sleep(0.02)
    out = subprocess.run([sys.executable, "-m", "eyeinhand.processes", "stop", str(tmp_path), "0.5"],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 0 and "killed 3 process(es)" in out.stderr
    proc.wait(timeout=5)
    assert marked(str(tmp_path)) == []


def test_a_tools_launcher_stops_its_processes_and_folder_on_sigterm(tmp_path):
    """tools/process_group.sh, as the launchers under tools/ use it: SIGTERM while a command runs."""
    from eyeinhand.config import PACKAGE_ROOT

    script = tmp_path / "launcher.sh"
    script.write_text(f'source {PACKAGE_ROOT}/tools/process_group.sh\necho "$EYEINHAND_RUN"\n'
                      f'bash -c "{STUBBORN}" &\nwait $!\necho "not reached"\n')
    proc = subprocess.Popen(["bash", str(script)], stdout=subprocess.PIPE, text=True)
    folder = proc.stdout.readline().strip()
    deadline = time.monotonic() + 10.0
    while len(marked(folder)) < 3 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert len(marked(folder)) == 3 and os.path.isdir(folder)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=10.0)
    assert time.monotonic() - t0 < 10.0
    assert proc.returncode == 143 and "not reached" not in out
    assert marked(folder) == [] and not os.path.exists(folder)
