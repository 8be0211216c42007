"""eyeinhand bench --scheduler: trials on a local two-worker Dask cluster (processes, 127.0.0.1 only) give the
same results as the local pool, and SIGTERM stops the trials running on the workers."""
import functools
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from distributed import Client, LocalCluster

from eyeinhand.bench import cluster, run
from eyeinhand.errors import EyeInHandError

# a cheap trial: a subprocess (as eyeinhand harvest is) that prints its JSON result line and its parent's pid
TRIAL = "import json, os, sys; n = int(sys.argv[1]); print(json.dumps({'n': n, 'square': n * n, 'ppid': os.getppid()}))"
cheap_trial = functools.partial(run.run_script, timeout_s=60, source="cheap trial")


@pytest.fixture(scope="module")
def local_cluster():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as lc:
        yield lc


def worker_pids(address: str) -> set[int]:
    with Client(address, set_as_default=False) as client:
        return set(client.run(os.getpid).values())


def test_cluster_and_local_pool_give_the_same_results(local_cluster):
    items = [[sys.executable, "-c", TRIAL, str(n)] for n in (3, 7)]
    local = run.parallel_map(cheap_trial, items, workers=2)
    with cluster.connect(local_cluster.scheduler_address, timeout_s=10):
        remote = run.parallel_map(cheap_trial, items, workers=2)
    assert run.cluster is None  # the local pool again after the block
    assert {r["ppid"] for r in local} == {os.getpid()}
    assert {r["ppid"] for r in remote} <= worker_pids(local_cluster.scheduler_address)
    strip = [{k: v for k, v in r.items() if k != "ppid"} for r in local]
    assert strip == [{k: v for k, v in r.items() if k != "ppid"} for r in remote] == [
        {"n": 3, "square": 9}, {"n": 7, "square": 49}]


def test_a_failing_trial_is_an_error_not_a_hang(local_cluster):
    with cluster.connect(local_cluster.scheduler_address, timeout_s=10), \
            pytest.raises(EyeInHandError, match="exited with 3"):
        run.parallel_map(cheap_trial, [[sys.executable, "-c", "raise SystemExit(3)"]], workers=1)


def test_an_unreachable_scheduler_is_one_clear_error():
    with pytest.raises(EyeInHandError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        with cluster.connect("tcp://127.0.0.1:9", timeout_s=2):
            pass


# the bench's main loop on the cluster path: two trials that sleep; their pids go to files
BENCH = textwrap.dedent("""
    import functools, sys
    from eyeinhand.bench import cluster, run
    from eyeinhand.processes import Interrupted, signals_interrupt
    address, folder = sys.argv[1:3]
    trial = "import os, sys, time; open(sys.argv[1], 'w').write(str(os.getpid())); time.sleep(300)"
    items = [[sys.executable, "-c", trial, f"{folder}/trial{i}.pid"] for i in range(2)]
    try:
        with signals_interrupt(), cluster.connect(address, 10):
            run.parallel_map(functools.partial(run.run_script, timeout_s=600, source="sleeper"), items, 2)
    except Interrupted as err:
        sys.exit(err.exit_status)
""")


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_sigterm_stops_the_trials_on_the_workers(local_cluster, tmp_path):
    bench = subprocess.Popen([sys.executable, "-c", BENCH, local_cluster.scheduler_address, str(tmp_path)])
    pid_files = [tmp_path / f"trial{i}.pid" for i in range(2)]
    try:
        deadline = time.monotonic() + 60
        while not all(p.is_file() and p.read_text() for p in pid_files):
            assert time.monotonic() < deadline, "the two trials did not start on the workers within 60 s"
            assert bench.poll() is None, f"the bench exited with {bench.returncode} before its trials started"
            time.sleep(0.1)
        pids = [int(p.read_text()) for p in pid_files]
        assert all(alive(pid) for pid in pids)
        bench.send_signal(signal.SIGTERM)
        assert bench.wait(timeout=run.stop_grace_s() + 20) == 128 + signal.SIGTERM
    finally:
        if bench.poll() is None:
            bench.kill()
            bench.wait()
    assert not any(alive(pid) for pid in pids)  # stopped (and reaped) by the workers
    # the workers take new trials afterwards
    with cluster.connect(local_cluster.scheduler_address, timeout_s=10):
        assert run.parallel_map(cheap_trial, [[sys.executable, "-c", TRIAL, "4"]], workers=1)[0]["square"] == 16
