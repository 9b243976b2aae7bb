"""Where chunks of work run: in this process, or on a Dask distributed cluster (docs/theory.md §8, "Sweeps on Dask").

Two engines with one interface, :meth:`Engine.map`: a stream of ``(key, args)`` items is evaluated as
``fn(*args)`` and every result is handed to ``on_result(key, result)`` in this process as it arrives (in any
order), so the caller writes it to disk before the next one comes and nothing is held in memory.

* :class:`InProcess` (``workers = 1``, the default): the items run one after the other in the caller, with no
  cluster to start (the main job on a 2-core machine stays as light and fast as before).
* :class:`DaskEngine`: a ``distributed.Client`` on a cluster jaxbeam starts itself (:func:`engine` with
  ``workers > 1``: a ``LocalCluster`` of ``workers`` processes, one thread each, dashboard on a free port) or on an
  existing one (``scheduler="tcp://host:8786"``: a ``dask scheduler`` with ``dask worker`` processes started by
  hand, by dask-jobqueue on SLURM/PBS, or by dask-kubernetes; README "Sweeps on a cluster"). Every worker of a
  cluster jaxbeam starts gets :data:`WORKER_ENV` (one XLA CPU device and one BLAS thread per process) through the
  nanny's pre-spawn environment (``distributed.nanny.pre-spawn-environ``), set before the worker process exists,
  so no library has read the old values yet. Workers of an existing cluster should be started with the same
  variables (README).

Nothing is lost (:meth:`DaskEngine.map`):

* a worker that dies (``kill -9``, out of memory) has its chunks recomputed by Dask on the others (the nanny
  restarts it); when Dask gives a chunk up (``KilledWorker`` after its allowed failures) the chunk is submitted
  again, up to ``retries`` times;
* a chunk that hangs (a stopped or deadlocked worker) is timed out on the client side — Dask has no per-task
  timeout — ``chunk_timeout`` seconds after it could start on a free worker; the worker that held it is
  restarted through its nanny and the chunk submitted again, up to ``retries`` times, then reported
  (:class:`ChunkFailed`);
* an error raised by the model itself is not retried (it would fail again): :class:`ChunkFailed` names the chunk;
* Ctrl-C (``KeyboardInterrupt``) cancels what is in flight and leaves :meth:`map` at once; the context manager
  of :func:`engine` shuts a cluster it started down (workers, nannies, scheduler), so no process outlives the
  command. Every result handed to ``on_result`` before that is the caller's (written to disk).

At most ``2 × workers`` chunks are in flight, so the client holds at most that many results and the workers
never wait for work.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

#: thread and device variables of every worker process jaxbeam starts: one XLA CPU device, one BLAS/OpenMP thread
#: (each worker is one core; several threads per worker oversubscribe the cores the other workers use)
WORKER_ENV = {
    "PJRT_NPROC": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
}

#: default seconds a chunk may run on a worker before it is called hung ([run] chunk_timeout)
DEFAULT_CHUNK_TIMEOUT = 600.0
#: default times a lost or hung chunk is submitted again before it is reported ([run] retries)
DEFAULT_RETRIES = 3
#: seconds to wait for an existing cluster's scheduler to answer
CONNECT_TIMEOUT = 15


class ChunkFailed(RuntimeError):
    """A chunk that could not be computed: the model raised, or it was lost or hung more than ``retries`` times."""

    def __init__(self, key, reason: str):
        super().__init__(f"chunk {key} failed: {reason}")
        self.key, self.reason = key, reason


class Engine:
    """Interface of the engines: :attr:`n_workers` and :meth:`map`."""

    n_workers: int = 1
    description: str = ""

    def map(self, fn: Callable, items: Iterable[tuple[Any, tuple]], on_result: Callable[[Any, Any], None], *,
            chunk_timeout: float | None = None, retries: int | None = None, stats: dict | None = None) -> None:
        """``on_result(key, fn(*args))`` for every ``(key, args)`` of ``items``; ``chunk_timeout`` (s, default
        :data:`DEFAULT_CHUNK_TIMEOUT`) and ``retries`` (default :data:`DEFAULT_RETRIES`) as the module docstring says;
        ``stats`` receives ``computed`` (items run) and ``retried`` (items submitted again, with why)."""
        raise NotImplementedError


class InProcess(Engine):
    """Every item in this process, in order (no timeout: a hung model hangs the caller, as any function call)."""

    n_workers = 1
    description = "in this process"

    def map(self, fn, items, on_result, *, chunk_timeout=None, retries=None, stats=None):
        for key, args in items:
            try:
                result = fn(*args)
            except Exception as err:  # the model's error, named as on a cluster (not the caller's own errors)
                raise ChunkFailed(key, f"{type(err).__name__}: {err}") from err
            on_result(key, result)
            if stats is not None:
                stats["computed"] = stats.get("computed", 0) + 1


def _n_workers(dask_scheduler=None) -> int:  # runs on the scheduler
    return len(dask_scheduler.workers)


def _processing_on(key: str, dask_scheduler=None):  # runs on the scheduler: (address, pid) of the worker running ``key``
    ts = dask_scheduler.tasks.get(key)
    if ts is None or ts.processing_on is None:
        return None, None
    return ts.processing_on.address, ts.processing_on.pid


async def _remove_worker(address: str, dask_scheduler=None):  # runs on the scheduler
    # close=False: a closed worker tells its nanny to stop too, and the cluster would lose the process for good
    await dask_scheduler.remove_worker(address=address, stimulus_id="jaxbeam-chunk-timeout", close=False)


class DaskEngine(Engine):
    """Items as Dask tasks on ``client``'s cluster (see the module docstring for what is retried and when)."""

    def __init__(self, client, description: str = "", local: bool = False):
        self.client, self.local = client, local
        self.description = description or f"Dask cluster at {client.scheduler.address}"
        self._count, self._counted_at = 0, -1e9

    def workers_now(self) -> int:
        """Workers connected to the scheduler (asked at most every 2 s: a cluster may grow while a sweep runs)."""
        now = time.monotonic()
        if now - self._counted_at > 2.0:
            count = _bounded(lambda: self.client.run_on_scheduler(_n_workers), 10.0)
            if count is not None:
                self._count = int(count)
            self._counted_at = now
        return self._count

    @property
    def n_workers(self) -> int:
        return max(1, self.workers_now())

    def map(self, fn, items, on_result, *, chunk_timeout=None, retries=None, stats=None):
        from distributed import wait
        from distributed.client import FutureCancelledError

        chunk_timeout = DEFAULT_CHUNK_TIMEOUT if chunk_timeout is None else chunk_timeout
        retries = DEFAULT_RETRIES if retries is None else retries
        if chunk_timeout <= 0:
            raise ValueError(f"chunk_timeout={chunk_timeout!r} must be > 0 s")
        if retries < 0:
            raise ValueError(f"retries={retries!r} must be >= 0")
        stats = {} if stats is None else stats
        stats.setdefault("computed", 0)
        stats.setdefault("retried", [])
        client = self.client
        source: Iterator = iter(items)
        pending: dict = {}  # future -> [key, args, attempt, started_at | None]
        exhausted, waited, t_wait = False, False, time.monotonic()

        def submit(key, args, attempt):
            fut = client.submit(fn, *args, pure=False, key=f"jaxbeam-{key}-{attempt}-{os.getpid()}-{time.monotonic_ns()}")
            pending[fut] = [key, args, attempt, None]
            start_clocks()

        def again(fut, why: str):
            key, args, attempt, _ = pending.pop(fut)
            if attempt >= retries:
                raise ChunkFailed(key, f"{why}; gave up after {attempt + 1} attempts")
            stats["retried"].append({"chunk": key, "attempt": attempt + 1, "why": why})
            submit(key, args, attempt + 1)

        def start_clocks():
            """Chunks are timed from when one can run: as many clocks as workers (none while there are none)."""
            free = self.workers_now() - sum(p[3] is not None for p in pending.values())
            for p in pending.values():
                if free <= 0:
                    break
                if p[3] is None:
                    p[3], free = time.monotonic(), free - 1


        try:
            while True:
                window = 2 * max(1, self.workers_now())  # follows a cluster that grows or shrinks
                while not exhausted and len(pending) < window:
                    try:
                        key, args = next(source)
                    except StopIteration:
                        exhausted = True
                        break
                    submit(key, args, 0)
                if not pending:
                    return
                now = time.monotonic()
                deadlines = [p[3] + chunk_timeout for p in pending.values() if p[3] is not None]
                poll = max(0.05, min([1.0] + [d - now for d in deadlines]))
                try:
                    done, _ = wait(list(pending), timeout=poll, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                for fut in done:
                    status = fut.status
                    if status == "finished":
                        key = pending.pop(fut)[0]
                        result = fut.result()
                        fut.release()
                        on_result(key, result)
                        stats["computed"] += 1
                        start_clocks()
                    elif status == "error":
                        err = fut.exception()
                        if type(err).__name__ == "KilledWorker":  # the worker(s) running it died: submit again
                            again(fut, "its worker died")
                        else:
                            raise ChunkFailed(pending[fut][0], f"{type(err).__name__}: {err}") from err
                    elif status == "cancelled":  # e.g. the scheduler restarted
                        again(fut, "cancelled by the cluster")
                now = time.monotonic()
                hung = [f for f, p in pending.items() if p[3] is not None and now - p[3] > chunk_timeout]
                for fut in hung:
                    self._abandon(fut)
                    again(fut, f"timed out after {chunk_timeout:g} s")
                if hung:  # the hung worker's other chunks were moved to the others: every clock starts again
                    for p in pending.values():
                        p[3] = None
                    self._counted_at = -1e9
                    start_clocks()
                elif not any(p[3] is not None for p in pending.values()):
                    start_clocks()  # workers may have joined since
                    if self.workers_now() == 0 and not waited and now - t_wait > 30:
                        print(f"jaxbeam: note: waiting for workers to join {self.description}", file=sys.stderr)
                        waited = True
        except (KeyboardInterrupt, FutureCancelledError):
            self._cancel(pending)
            raise
        except BaseException:
            self._cancel(pending)
            raise

    def _abandon(self, fut) -> None:
        """Cancel a hung chunk and take the worker that holds it out. On a cluster started here its process is
        killed (a stopped process cannot be asked to stop): its connections close, so the scheduler drops it and
        gives its other chunks to the other workers at once, and its nanny starts a fresh process. On another
        cluster its nanny restarts it, or, without a nanny, the scheduler stops giving it work. Every call to the
        scheduler here has a timeout: a hung worker must not hang the client too."""
        where, pid = _bounded(lambda: self.client.run_on_scheduler(_processing_on, fut.key), 20.0) or (None, None)
        fut.cancel()
        if where is None:
            return
        if self.local and pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
            return
        restarted = _bounded(lambda: self.client.restart_workers([where], timeout=30, raise_for_error=True), 40.0)
        if restarted is None:  # no nanny, or it did not answer
            _bounded(lambda: self.client.run_on_scheduler(_remove_worker, where), 20.0)

    def _cancel(self, pending: dict) -> None:
        with contextlib.suppress(Exception):
            self.client.cancel(list(pending), force=True)
        pending.clear()


def _bounded(call: Callable, timeout: float):
    """``call()`` in a daemon thread, waited for at most ``timeout`` s; its result, or ``None`` when it raised or
    did not answer in time (the thread is left to finish on its own)."""
    import threading

    box: list = []

    def run():
        with contextlib.suppress(Exception):
            box.append(call())

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout)
    return box[0] if box else None


def _quiet_dask_logs() -> None:
    """Dask's own log lines (worker restarts, closed comms at shutdown) are not the user's business: errors only."""
    for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker",
                 "distributed.core", "distributed.comm", "distributed.client", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


@contextlib.contextmanager
def engine(workers: int = 1, scheduler: str | None = None, *, memory_limit: str | None = None) -> Iterator[Engine]:
    """The engine of one command or one notebook session.

    Args:
        workers: processes of a ``LocalCluster`` started here (``> 1``); ``1`` without ``scheduler``: :class:`InProcess`.
        scheduler: address of an existing cluster (``"tcp://host:8786"``); ``workers`` is then ignored.
        memory_limit: per-worker memory limit of a local cluster (Dask's syntax, e.g. ``"4GiB"``; default: the
            machine's memory divided among the workers).

    Yields an :class:`Engine`; a cluster started here is shut down when the block ends (also on Ctrl-C or an
    error), a client of an existing cluster is closed and the cluster left running. Keep the block open in a
    notebook to keep the workers, and the functions they compiled, warm between calls.

    A script that starts a local cluster must guard its entry point (``if __name__ == "__main__":``): the worker
    processes are spawned and import the main module.
    """
    if scheduler is None and workers <= 1:
        if workers < 1:
            raise ValueError(f"workers={workers!r} must be >= 1")
        yield InProcess()
        return
    import dask
    from distributed import Client, LocalCluster

    _quiet_dask_logs()
    cluster = client = None
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": WORKER_ENV,
                              "distributed.worker.preload": ["optimize._dask_preload"],
                              "distributed.admin.system-monitor.gil.enabled": False}):
            if scheduler is not None:
                try:
                    client = Client(scheduler, timeout=CONNECT_TIMEOUT)
                except OSError as err:  # a wrong address or a scheduler not (yet) running: bad input, not a crash
                    raise ValueError(f"cannot reach the Dask scheduler at {scheduler} ({err}); is it running?") from None
                desc = f"Dask cluster at {scheduler}"
            else:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.CRITICAL,
                                       memory_limit=memory_limit or "auto")
                client = Client(cluster)
                desc = f"local Dask cluster, {workers} worker processes"
        yield DaskEngine(client, desc, local=cluster is not None)
    finally:
        _shutdown(client, cluster)


def _shutdown(client, cluster) -> None:
    """Close the client and a cluster started here, each with a timeout, saying nothing of Dask's shutdown chatter."""
    stderr = sys.stderr
    try:
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - Dask prints closed-comm tracebacks while shutting down
        if client is not None:
            with contextlib.suppress(BaseException):
                client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(BaseException):
                cluster.close(timeout=20)
    finally:
        sys.stderr.close()
        sys.stderr = stderr
