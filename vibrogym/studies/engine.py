"""The Dask engine behind sweeps and multi-seed training: clusters, clients, task maps.

This module owns how vibrogym spreads independent jobs over cores or machines:

* :func:`start_local_cluster` -- a ``LocalCluster`` of single-threaded worker processes
  whose environment (:data:`WORKER_ENV`, ``NUMBA_NUM_THREADS=1`` ...) is set before they
  import numba, so workers do not oversubscribe the cores;
* :func:`dask_client` -- a context manager giving a client of the scheduler at ``address``
  (``tcp://host:port``; started elsewhere with ``dask scheduler`` / ``dask worker``, which
  need vibrogym installed) or of a new local cluster, closed on exit;
* :func:`map_unordered` -- submit ``fn`` over items and yield results as they finish
  (pending futures are cancelled when the consumer stops);
* :func:`limit_numba_threads` -- called at the start of a job: inside a Dask worker it
  keeps numba's parallel regions to one thread (clusters started without WORKER_ENV).

Dask is the ``sweep`` extra (``pip install -e ".[sweep]"``); without it the functions that
need it raise ``ValueError`` saying so.
"""
from __future__ import annotations

import contextlib
import logging
import os
import sys
from typing import Callable, Iterable, Iterator

from .. import validation as V

__all__ = ["WORKER_ENV", "CONNECT_TIMEOUT", "default_workers", "start_local_cluster",
           "dask_client", "map_unordered", "limit_numba_threads"]

CONNECT_TIMEOUT = 20.0     # s, to reach the scheduler given by an address
# environment of every local worker process, set before it starts (numba reads it on import)
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "OPENBLAS_NUM_THREADS": "1"}


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:    # pragma: no cover  (macOS, Windows)
        return os.cpu_count() or 1


def _distributed():
    try:
        import dask.distributed as dd
    except ImportError:   # pragma: no cover
        raise ValueError("the Dask engine needs Dask: pip install 'vibrogym[sweep]' "
                         "(or run in-process with --workers 0)") from None
    return dd


def start_local_cluster(workers: int | None = None, **kwargs):
    """A Dask ``LocalCluster`` of ``workers`` single-threaded processes with :data:`WORKER_ENV`.

    ``NUMBA_NUM_THREADS=1`` etc. are passed as the workers' environment (set in
    each worker process before it imports numba), not in this process.
    """
    dd = _distributed()
    n = default_workers() if workers is None else \
        V.integer("workers", workers, "an integer >= 1", lambda v: v >= 1)
    opts = dict(n_workers=n, threads_per_worker=1, processes=True, env=dict(WORKER_ENV),
                dashboard_address=None, silence_logs=logging.WARNING)
    opts.update(kwargs)
    return dd.LocalCluster(**opts)


@contextlib.contextmanager
def dask_client(n_workers: int, address: str | None = None):
    """A client of the scheduler at ``address``, or of a new local cluster of ``n_workers``
    processes; client and cluster are closed when the block ends."""
    dd = _distributed()
    cluster = None
    if address:
        try:
            client = dd.Client(address, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"address = {address!r} is invalid: no Dask scheduler answered "
                             f"there within {CONNECT_TIMEOUT:g} s ({exc})") from None
    else:
        cluster = start_local_cluster(n_workers)
        try:
            client = dd.Client(cluster)
        except BaseException:
            cluster.close()
            raise
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def map_unordered(client, fn: Callable, items: Iterable) -> Iterator:
    """Submit ``fn(item)`` for every item (impure: always rerun); yield results as they
    complete.  Futures still pending when the consumer stops are cancelled."""
    dd = _distributed()
    futures = []
    try:
        futures = client.map(fn, list(items), pure=False)
        for fut in dd.as_completed(futures):
            yield fut.result()
    finally:
        for fut in futures:
            fut.cancel()


def limit_numba_threads() -> None:
    """Inside a Dask worker: keep this task's numba parallel regions to one thread
    (covers clusters started without :data:`WORKER_ENV`); a no-op elsewhere."""
    if "distributed" not in sys.modules:
        return
    try:
        from distributed import get_worker
        get_worker()
    except (ImportError, ValueError):
        return
    import numba
    numba.set_num_threads(1)
