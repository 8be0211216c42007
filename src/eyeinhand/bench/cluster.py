"""The benchmark's trials on a cluster, through Dask's distributed scheduler (``eyeinhand bench --scheduler``).

:func:`connect` attaches the bench to a running scheduler: while it is open, :func:`eyeinhand.bench.run.parallel_map`
sends every trial to the cluster's workers (:class:`Cluster`) instead of the local thread pool. A worker runs the
trial as the local pool does (``eyeinhand harvest`` in a subprocess, with its own roscore), so each worker needs
this package and its environment (start it with ``scripts/eyeinhand exec dask worker ...``) and the same
``--out`` folder for the bags (one machine, or a shared file system). How many trials run at once is the cluster's
number of worker threads.

On SIGTERM or SIGINT the futures are cancelled and every worker stops the trials it is running
(:func:`stop_trials`: SIGTERM, on which ``eyeinhand harvest`` stops its own graph, then SIGKILL after
:func:`eyeinhand.bench.run.stop_grace_s`); the workers stay up for the next run.
"""
from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable, Iterable, Iterator

from eyeinhand.bench import run
from eyeinhand.errors import EyeInHandError
from eyeinhand.processes import shielded


async def stop_trials() -> int:
    """On a worker: stop the trials its threads are running, then accept new ones; how many were stopped."""
    stopped = await asyncio.get_running_loop().run_in_executor(None, run.CHILDREN.stop)
    run.CHILDREN.stopping.clear()
    return stopped


class Cluster:
    """A connected ``distributed.Client``: maps trial functions over the cluster's workers."""

    def __init__(self, client):
        self.client = client

    def map(self, func: Callable, items: Iterable, progress: run.Progress | None = None) -> list:
        """``[func(item) ...]`` on the workers, in input order; an exception of ``func`` is re-raised here.
        Interrupted, it cancels every trial and has the workers stop the running ones before it re-raises."""
        from distributed import as_completed

        futures = [self.client.submit(func, item, pure=False) for item in items]
        try:
            for future in as_completed(futures, loop=self.client.loop):
                if future.status == "error":  # as in the local pool, the trial's own error; a worker's as one line
                    err = future.exception()
                    if isinstance(err, EyeInHandError):
                        raise err
                    raise EyeInHandError(f"a trial failed on the cluster: {type(err).__name__}: {err}")
                if progress is not None:
                    progress.step()
            return [future.result() for future in futures]
        except KeyboardInterrupt:
            with shielded():
                self.client.cancel(futures)
                self.client.run(stop_trials)
            raise


@contextlib.contextmanager
def connect(address: str, timeout_s: float) -> Iterator[Cluster]:
    """Attach to the scheduler at ``address`` (EyeInHandError if it cannot be reached within ``timeout_s``);
    trials go to its workers until the block is left."""
    from distributed import Client

    try:
        client = Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise EyeInHandError(f"cannot reach the Dask scheduler at {address}: {err}") from None
    try:
        if not client.scheduler_info()["workers"]:
            raise EyeInHandError(f"the Dask scheduler at {address} has no workers")
        cluster = Cluster(client)
        run.cluster = cluster
        yield cluster
    finally:
        run.cluster = None
        with shielded():
            client.close()
