r"""Benchmarks on the Dask engine (:mod:`optimize.engine`): the two-worker throughput rows, the engine's overhead
at chunk 4096, and the 10⁶-design sweep streamed to a Zarr store.

Every figure runs on ``optimize.engine.engine(2)``: a ``LocalCluster`` of two worker processes, one thread each,
``PJRT_NPROC=1`` and one BLAS thread (the nanny's pre-spawn environment). Work reaches the workers in two ways:

* :func:`on_workers` — ``Client.run`` of one function on every worker at once, executed in the worker's task
  thread (its event loop stays free for heartbeats), with per-worker state in :data:`_STATE` of the worker
  process (this module is imported there once, so the state outlives one call). The call returns when every
  worker has answered: "two processes started together, throughput = designs / wall time of both". A call not
  answered within ``timeout`` seconds raises :class:`TimeoutError`; the caller's ``with engine(2)`` block then
  shuts the cluster down (workers, nannies, scheduler), so a benchmark never hangs;
* :meth:`optimize.engine.DaskEngine.map` — chunks as Dask tasks (at most 2 × workers in flight), each result
  handed to the client as it arrives and written to an :class:`optimize.store.SweepStore` before the next: the
  path of ``jaxbeam sweep``.

**Samples** (:func:`sampler`, :func:`designs`): a Latin hypercube (:class:`optimize.sampling.LatinHypercubeSampler`,
drawn per chunk where the chunk is evaluated) over the benchmark's box :data:`benchmarks.BOUNDS`, with K_v
stratified in log K_v (log-uniform, as :func:`benchmarks.sample_designs` draws it). Every chunk is padded to the
chunk size (the last design repeated), so one compiled function serves a sweep.

**Engine overhead** (:func:`overhead_section`). On the same two workers, the same 2K chunks of ``chunk`` designs:
(a) each worker evaluates its K chunks in a plain loop in its own process (:func:`plain_loop`, one
:func:`on_workers` call), measured before and after (b); (b) the 2K chunks as engine tasks, every result written
by the client into a store on local disk (a temporary folder). With the rates ``r = 2K·chunk / wall``,

.. math::

    \text{overhead} = 1 - r_b / \bar r_a, \qquad \bar r_a = 2K\cdot\text{chunk} / \tfrac12 (t_{a,1} + t_{a,2}),

and (b)'s per-chunk results must equal (a)'s (the same compiled function on the same designs). Dask's own cost
per task comes from trivial tasks through the same :meth:`~optimize.engine.DaskEngine.map`.

**Sweep** (:func:`sweep_section`). ``n`` designs in chunks of ``chunk`` on two fresh workers, streamed into a
store: wall time (workers started and compiled, as the old subprocess pool's figure :data:`OLD_POOL_SWEEP`),
designs/s, each worker's peak RSS (``VmHWM``) and the peak summed RSS of every process of the run
(:class:`RssMonitor`). The runner calls it through :func:`sweep_in_fresh_process`: the client is a new Python
process, as a user's sweep is, so its memory holds the sweep's client and scheduler, not this benchmark's earlier
sections (the runner reached ~0.9 GiB in ``--quick`` mode before its sweep).
"""

from __future__ import annotations

import asyncio
import functools
import json
import math
import os
import resource
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import benchmarks as bm  # imports jaxbeam first (float64)
from optimize.sampling import LatinHypercubeSampler

#: Dask worker processes of every figure here
WORKERS = 2
#: the repository root (``benchmarks`` and ``optimize`` import from there)
ROOT = str(Path(__file__).resolve().parents[1])

#: the old home-made subprocess pool's best 10⁶-design sweep, the reference of :func:`sweep_section`: two fresh
#: ``python -m benchmarks --worker`` processes, chunk 1024, samples drawn in the workers, outputs kept in their
#: memory (no store); benchmarks/RESULTS.md at commit af0c314 ("1,000,000-design chunked sweep (2 fresh workers,
#: chunk 1024) | 125 s, 7,972 designs/s"; peak RSS 342 MiB per worker)
#: The machine is shared and its speed drifts between days (the same two-process forward row at batch 1024 was
#: 8,954 designs/s in that run): the ratio is also given scaled by this run's two-process forward rate over that one.
OLD_POOL_SWEEP = {"n": 1_000_000, "chunk": 1024, "designs_per_s": 7972.0, "wall_s": 1_000_000 / 7972.0,
                  "worker_peak_rss_mib": [342.0, 342.0], "two_process_forward_1024_designs_per_s": 8954.0,
                  "source": "benchmarks/RESULTS.md at commit af0c314"}

#: targets of issue 12 (checked, not asserted): engine overhead at chunk 4096, and the 10⁶-design sweep
OVERHEAD_MAX = 0.10
WORKER_RSS_MAX_MIB = 1024.0
TOTAL_RSS_MAX_MIB = 2.5 * 1024.0
WALL_OVER_OLD_POOL_MAX = 1.10

#: state of a worker process between :func:`on_workers` calls (empty in the runner)
_STATE: dict = {}

_KV = bm.VARIABLES.index("kv_s")


def peak_rss_mib() -> float:
    """This process's peak resident memory, MiB: ``VmHWM`` (``ru_maxrss`` is carried across fork/exec on
    Linux, so a process started by a large parent would report the parent's peak)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# --- running one function on every worker ----------------------------------------------------------------


async def _in_task_thread(fn, kwargs: dict, dask_worker=None):
    """On a worker (``Client.run``): ``fn(worker_index, **kwargs)`` in the worker's task thread; (index, result)."""
    index = int(dask_worker.name)
    loop = asyncio.get_running_loop()
    result = await loop.run_in_executor(dask_worker.executors["default"], functools.partial(fn, index, **kwargs))
    return index, result


def on_workers(client, fn, timeout: float, **kwargs) -> tuple[list, float]:
    """``fn(i, **kwargs)`` on every worker ``i`` of ``client``'s cluster at once; (results by worker index, wall
    time s of all of them, measured here). ``TimeoutError`` when not every worker answered within ``timeout``
    seconds, ``RuntimeError`` naming ``fn`` when one raised."""
    if not timeout > 0:
        raise ValueError(f"timeout={timeout!r} must be > 0 s")
    box: dict = {}

    def call():
        try:
            box["result"] = client.run(_in_task_thread, fn, kwargs)
        except BaseException as err:  # noqa: BLE001 - handed to the caller's thread
            box["error"] = err

    t0 = time.perf_counter()
    thread = threading.Thread(target=call, name=f"benchmark-{fn.__name__}", daemon=True)
    thread.start()
    thread.join(timeout)
    wall = time.perf_counter() - t0
    if thread.is_alive():
        raise TimeoutError(f"benchmark workers gave no answer to {fn.__name__} within {timeout:g} s")
    if "error" in box:
        err = box["error"]
        raise RuntimeError(f"a benchmark worker failed in {fn.__name__}: {type(err).__name__}: {err}") from err
    replies = sorted(box["result"].values(), key=lambda r: r[0])
    return [r for _, r in replies], wall


def _first_call(f, *a) -> float:
    t = time.perf_counter()
    jax.block_until_ready(f(*a))
    return time.perf_counter() - t


# --- the two-worker rows (worker side) ---------------------------------------------------------------------


def setup_rows(index: int, *, n_terms: int, n_modes: int, n_static: int, n_designs: int, seed: int, batches,
               names, grad_batches) -> dict:
    """Worker ``index``: its designs (seed ``seed + index``), the standard-form matrices of each batch, and the
    first call (compile + one run, s) of every function ``names`` (and ``grad`` at ``grad_batches``)."""
    fns = bm.make_functions(n_terms, n_modes, n_static)
    X = bm.sample_designs(n_designs, seed + index)
    _STATE.update(fns=fns, X=X)
    compile_s = {}
    for B in batches:
        x = jnp.asarray(X[:B])
        A = fns["standard_form"](x)
        _STATE[("A", B)] = A
        for name in tuple(names) + (("grad",) if B in grad_batches else ()):
            compile_s[f"{name}@{B}"] = _first_call(fns[name], A if name == "bound" else x)
    return {"compile_s": compile_s}


def timed_run(index: int, *, batch: int, name: str, reps: int) -> dict:
    """Worker ``index``: ``reps`` calls of function ``name`` on its first ``batch`` designs (after
    :func:`setup_rows`); every call's time and the wall time of all, s."""
    f = _STATE["fns"][name]
    args = (_STATE[("A", batch)],) if name == "bound" else (jnp.asarray(_STATE["X"][:batch]),)
    times = []
    t0 = time.perf_counter()
    for _ in range(reps):
        times.append(_first_call(f, *args))
    return {"times": times, "wall": time.perf_counter() - t0}


# --- chunks of designs -------------------------------------------------------------------------------------


def sampler(n: int, seed: int) -> LatinHypercubeSampler:
    """Latin hypercube of ``n`` designs over :data:`benchmarks.BOUNDS` (column K_v in log K_v: :func:`designs`)."""
    lo = [float(np.log(bm.BOUNDS[k][0])) if k == "kv_s" else bm.BOUNDS[k][0] for k in bm.VARIABLES]
    hi = [float(np.log(bm.BOUNDS[k][1])) if k == "kv_s" else bm.BOUNDS[k][1] for k in bm.VARIABLES]
    return LatinHypercubeSampler(tuple(lo), tuple(hi), n, seed)


def designs(s: LatinHypercubeSampler, start: int, stop: int) -> np.ndarray:
    """Designs ``start … stop-1`` of :func:`sampler` ``s``: (m, 6), K_v in s."""
    x = s.chunk(start, stop)
    x[:, _KV] = np.exp(x[:, _KV])
    return x


def _forward(model: tuple[int, int, int]):
    """The benchmark's reduced forward (:func:`benchmarks.make_functions`, cached per process) of
    ``model = (n_terms, n_modes, n_static)``."""
    return bm.make_functions(*model)["forward"]


def evaluate_chunk(model: tuple[int, int, int], s: LatinHypercubeSampler, chunk: int, start: int,
                   stop: int) -> tuple[np.ndarray, np.ndarray]:
    """Designs ``start … stop-1`` drawn here and their damping factors ((m, 6), (m, 3)), evaluated padded to
    ``chunk`` designs: the engine task of :func:`overhead_section` and :func:`sweep_section`, and the body of
    :func:`plain_loop`."""
    x = designs(s, start, stop)
    m = x.shape[0]
    pad = x if m == chunk else np.concatenate([x, np.repeat(x[-1:], chunk - m, axis=0)])
    return x, np.asarray(_forward(model)(jnp.asarray(pad)))[:m]


def _bounds(i: int, chunk: int, n: int) -> tuple[int, int]:
    return i * chunk, min(n, (i + 1) * chunk)


def warm(index: int, *, model, s: LatinHypercubeSampler, chunk: int) -> float:
    """Worker ``index``: compile the forward at ``chunk`` designs (first call); then the time of one chunk, s."""
    evaluate_chunk(model, s, chunk, *_bounds(0, chunk, s.n))
    i = index if index * chunk < s.n else 0
    t = time.perf_counter()
    evaluate_chunk(model, s, chunk, *_bounds(i, chunk, s.n))
    return time.perf_counter() - t


def plain_loop(index: int, *, model, s: LatinHypercubeSampler, chunk: int, k: int) -> dict:
    """Worker ``index``: chunks ``index·k … index·k + k − 1`` of ``s`` one after the other in this process;
    the wall time (s) and, per chunk, the sum of its damping factors."""
    sums = {}
    t0 = time.perf_counter()
    for i in range(index * k, (index + 1) * k):
        _, d = evaluate_chunk(model, s, chunk, *_bounds(i, chunk, s.n))
        sums[i] = float(d.sum())
    return {"wall": time.perf_counter() - t0, "sums": sums}


def noop(i):
    """A trivial task (Dask's per-task cost)."""
    return i


def worker_memory(index: int, *, model) -> dict:
    """Worker ``index``: its peak RSS (``VmHWM`` and ``ru_maxrss``, MiB), its RSS now, and how many versions of
    the forward it compiled (1: no recompilation). The nanny forks the worker from the client process before the
    exec, so ``ru_maxrss`` is at least the client's RSS at that moment (kept to show it; ``VmHWM`` is the worker's
    own)."""
    import psutil

    return {"peak_rss_mib": peak_rss_mib(),
            "ru_maxrss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "rss_mib": psutil.Process().memory_info().rss / 2**20,
            "compiled_versions": int(_forward(model)._cache_size())}


# --- memory of all processes of a run ----------------------------------------------------------------------


class RssMonitor:
    """Peak over time of the RSS summed over this process and all its descendants (the client with its
    in-process scheduler, the nannies, the workers), sampled every ``interval`` s in a thread. Shared pages
    count in every process that maps them: an upper bound of the memory in use."""

    def __init__(self, interval: float = 0.2):
        if not interval > 0:
            raise ValueError(f"interval={interval!r} must be > 0 s")
        import psutil

        self.interval, self._me = interval, psutil.Process()
        self._stop, self._thread = threading.Event(), None
        self.peak, self.runner_at_peak, self.processes_at_peak, self.samples = 0, 0, 0, 0
        self.runner_at_start = self._me.memory_info().rss

    def sample(self) -> int:
        import psutil

        procs = [self._me, *self._me.children(recursive=True)]
        total = own = 0
        for p in procs:
            try:
                rss = p.memory_info().rss
            except (psutil.NoSuchProcess, psutil.AccessDenied):
                continue
            total += rss
            own = rss if p is self._me else own
        self.samples += 1
        if total > self.peak:
            self.peak, self.runner_at_peak, self.processes_at_peak = total, own, len(procs)
        return total

    def _loop(self):
        while not self._stop.wait(self.interval):
            self.sample()

    def __enter__(self) -> RssMonitor:
        self.sample()
        self._thread = threading.Thread(target=self._loop, name="benchmark-rss", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> dict:
        """Stop sampling (idempotent); the peak total, the runner's share at that moment and at the start, MiB."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(5)
            self._thread = None
            self.sample()
        mib = 2.0**-20
        return {"peak_total_mib": self.peak * mib, "runner_at_peak_mib": self.runner_at_peak * mib,
                "runner_at_start_mib": self.runner_at_start * mib, "processes_at_peak": self.processes_at_peak,
                "samples": self.samples, "interval_s": self.interval}

    def __exit__(self, *exc) -> None:
        self.stop()


# --- the store ---------------------------------------------------------------------------------------------


_UNITS = {"deg": "deg", "s": "s", "m": "m"}


def new_store(path, n: int, chunk: int):
    """An empty :class:`optimize.store.SweepStore` for ``n`` designs of the benchmark family: the six design
    variables and ``damping`` (n, 3)."""
    from optimize.store import SweepStore

    variables = [(k, _UNITS[k.rsplit("_", 1)[1]], f"design variable {k}") for k in bm.VARIABLES]
    outputs = {"damping": {"shape": (bm.N_KEEP,), "dtype": "float64", "unit": "-", "dims": ("mode",),
                           "long_name": "damping factor of the closed-loop mode (reduced forward)"}}
    return SweepStore.create(path, n_designs=n, chunk=chunk, variables=variables, outputs=outputs,
                             attrs={"title": "benchmarks/engine.py"})


def _disk_bytes(path) -> int:
    return sum(e.stat().st_size for e in Path(path).rglob("*") if e.is_file())


def _stream(eng, model, s, store, timeout: float) -> dict:
    """Every chunk of ``store`` as an engine task, each result written into ``store`` as it arrives; the wall
    time, the client's time writing, and running checks of the results (no array of ``n`` designs kept)."""
    acc = {"write_s": 0.0, "finite": 0, "xi1": [np.inf, -np.inf], "sums": {}}

    def write(i, reply):
        x, d = reply
        t = time.perf_counter()
        store.write_chunk(i, x, {"damping": d})
        acc["write_s"] += time.perf_counter() - t
        acc["finite"] += int(np.isfinite(d).all(axis=1).sum())
        acc["xi1"] = [min(acc["xi1"][0], float(np.nanmin(d[:, 0]))), max(acc["xi1"][1], float(np.nanmax(d[:, 0])))]
        acc["sums"][i] = float(d.sum())

    items = ((i, (model, s, store.chunk, *store.chunk_bounds(i))) for i in range(store.n_chunks))
    stats: dict = {}
    t0 = time.perf_counter()
    eng.map(evaluate_chunk, items, write, chunk_timeout=timeout, retries=0, stats=stats)
    acc["wall_s"] = time.perf_counter() - t0
    acc["retried"] = stats.get("retried", [])
    acc["missing_chunks"] = len(store.missing_chunks())
    return acc


# --- the sections ------------------------------------------------------------------------------------------


def overhead_section(eng, model: tuple[int, int, int], *, chunk: int, k_min: int, target_s: float,
                     n_trivial: int, timeout: float, log=print) -> dict:
    """(a) plain loops against (b) engine tasks streamed to a store, on ``eng``'s workers (module docstring).
    K = max(``k_min``, ⌈``target_s`` / one chunk's time⌉) chunks per worker, so that (a) runs ≥ ``target_s``."""
    client = eng.client
    t_chunk = max(on_workers(client, warm, timeout, model=model, s=sampler(WORKERS * chunk, 3), chunk=chunk)[0])
    k = max(int(k_min), math.ceil(target_s / t_chunk) if target_s > 0 else 0)
    n = WORKERS * k * chunk
    s = sampler(n, 3)
    log(f"  one chunk of {chunk}: {t_chunk:.2f} s; K = {k} chunks per worker ({n:,} designs)")

    def loop():
        replies, wall = on_workers(client, plain_loop, timeout, model=model, s=s, chunk=chunk, k=k)
        return wall, {i: v for r in replies for i, v in r["sums"].items()}

    wall_a1, sums_a = loop()
    log(f"  (a) plain loops: {n / wall_a1:,.0f} designs/s ({wall_a1:.1f} s)")
    with tempfile.TemporaryDirectory(prefix="jaxbeam-bench-") as tmp:
        store = new_store(Path(tmp) / "overhead.zarr", n, chunk)
        b = _stream(eng, model, s, store, timeout)
        disk = _disk_bytes(store.path)
    log(f"  (b) engine tasks -> Zarr store: {n / b['wall_s']:,.0f} designs/s ({b['wall_s']:.1f} s, "
        f"{b['write_s']:.1f} s of it writing in the client)")
    wall_a2, sums_a2 = loop()
    log(f"  (a) plain loops again: {n / wall_a2:,.0f} designs/s ({wall_a2:.1f} s)")
    a1, a2, bb = (np.array([v[i] for i in range(WORKERS * k)]) for v in (sums_a, sums_a2, b["sums"]))
    diff = float(np.nanmax(np.where(np.isnan(a1) & np.isnan(bb), 0.0, np.abs(a1 - bb))))
    if not np.array_equal(a1, a2, equal_nan=True) or not diff < 1e-9 or b["missing_chunks"]:
        raise AssertionError(f"engine overhead: (b) differs from (a) (max per-chunk |Δ sum| = {diff:.2e}, "
                             f"{b['missing_chunks']} chunks missing from the store)")
    t0 = time.perf_counter()
    eng.map(noop, ((i, (i,)) for i in range(n_trivial)), lambda key, r: None, chunk_timeout=timeout, retries=0)
    per_task = (time.perf_counter() - t0) / n_trivial
    rate_a = n / (0.5 * (wall_a1 + wall_a2))
    rate_b = n / b["wall_s"]
    out = {"chunk": chunk, "k": k, "designs": n, "chunk_s": t_chunk, "wall_a_s": [wall_a1, wall_a2],
           "wall_b_s": b["wall_s"], "designs_per_s_a": rate_a, "designs_per_s_b": rate_b,
           "overhead": 1.0 - rate_b / rate_a, "overhead_max": OVERHEAD_MAX, "store_write_s": b["write_s"],
           "store_bytes": disk, "retried": len(b["retried"]), "max_abs_diff": diff, "finite": b["finite"],
           "trivial_tasks": n_trivial, "per_task_s": per_task}
    out["met"] = bool(out["overhead"] <= OVERHEAD_MAX)
    log(f"  overhead 1 - b/a = {100 * out['overhead']:.1f} % (target <= {100 * OVERHEAD_MAX:.0f} %); "
        f"trivial tasks {1e3 * per_task:.1f} ms each")
    return out


def sweep_section(model: tuple[int, int, int], *, n: int, chunk: int, timeout: float, log=print) -> dict:
    """``n`` designs in chunks of ``chunk`` on two fresh workers, streamed into a store in a temporary folder
    (module docstring): wall time, designs/s, peak RSS per worker and of all processes, checks of the store."""
    from optimize.engine import engine

    s = sampler(n, 1)
    with RssMonitor(0.2) as monitor:
        t0 = time.perf_counter()
        with engine(WORKERS) as eng, tempfile.TemporaryDirectory(prefix="jaxbeam-bench-") as tmp:
            t_cluster = time.perf_counter() - t0
            on_workers(eng.client, warm, timeout, model=model, s=s, chunk=chunk)
            t_warm = time.perf_counter() - t0 - t_cluster
            store = new_store(Path(tmp) / "sweep.zarr", n, chunk)
            res = _stream(eng, model, s, store, timeout)
            mem, _ = on_workers(eng.client, worker_memory, timeout, model=model)
            rss = monitor.stop()  # the run ends here: reading the store back is a check, not part of it
            d = store.dataset()["damping"].values
            stored_finite = int(np.isfinite(d).all(axis=1).sum())
            disk = _disk_bytes(store.path)
            n_chunks = store.n_chunks
    if res["missing_chunks"] or stored_finite != res["finite"] or d.shape != (n, bm.N_KEEP):
        raise AssertionError(f"sweep: the store holds {d.shape} damping factors, {stored_finite} designs finite, "
                             f"{res['missing_chunks']} chunks missing; {res['finite']} finite were streamed")
    wall = res["wall_s"]
    out = {"n": n, "chunk": chunk, "chunks": n_chunks, "wall_s": wall, "designs_per_s": n / wall,
           "startup_s": {"cluster": t_cluster, "compile": t_warm},
           "worker_peak_rss_mib": [m["peak_rss_mib"] for m in mem],
           "worker_ru_maxrss_mib": [m["ru_maxrss_mib"] for m in mem],
           "workers_total_peak_rss_mib": float(sum(m["peak_rss_mib"] for m in mem)),
           "all_processes_peak_rss_mib": rss["peak_total_mib"], "rss_monitor": rss,
           "compiled_versions": [m["compiled_versions"] for m in mem], "finite": res["finite"],
           "xi1_range": res["xi1"], "store_write_s": res["write_s"], "store_bytes": disk,
           "retried": len(res["retried"])}
    out["wall_over_old_pool"] = OLD_POOL_SWEEP["designs_per_s"] / out["designs_per_s"]  # = wall ratio at n = 10⁶
    out["machine_speed_vs_reference"] = out["wall_over_old_pool_same_machine"] = None  # set by the runner
    out["met"] = {"worker_rss": max(out["worker_peak_rss_mib"]) < WORKER_RSS_MAX_MIB,
                  "total_rss": out["all_processes_peak_rss_mib"] < TOTAL_RSS_MAX_MIB,
                  "wall": out["wall_over_old_pool"] <= WALL_OVER_OLD_POOL_MAX}
    log(f"  {out['designs_per_s']:,.0f} designs/s ({wall:.1f} s; {out['wall_over_old_pool']:.2f}x the old pool's "
        f"recorded wall), worker peak RSS {', '.join(f'{v:.0f}' for v in out['worker_peak_rss_mib'])} MiB, all processes "
        f"{out['all_processes_peak_rss_mib']:.0f} MiB")
    return out


def sweep_in_fresh_process(model: tuple[int, int, int], *, n: int, chunk: int, timeout: float,
                           total_timeout: float) -> dict:
    """:func:`sweep_section` in a new Python process (its own session, its log lines on this stderr), which
    starts the cluster itself; its result. ``TimeoutError`` after ``total_timeout`` s, ``RuntimeError`` when it
    fails; either way, or on Ctrl-C, the process and its workers (its process group) are killed."""
    if not total_timeout > 0:
        raise ValueError(f"total_timeout={total_timeout!r} must be > 0 s")
    code = ("import json, sys\n"
            "from benchmarks.engine import sweep_section\n"
            f"r = sweep_section({tuple(int(v) for v in model)!r}, n={int(n)}, chunk={int(chunk)}, "
            f"timeout={float(timeout)!r}, log=lambda *a: print(*a, file=sys.stderr, flush=True))\n"
            "print(json.dumps(r))\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (ROOT, os.environ.get("PYTHONPATH")) if p))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env, cwd=ROOT,
                            start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=total_timeout)
    except subprocess.TimeoutExpired:
        raise TimeoutError(f"the sweep of {n} designs (chunk {chunk}) did not finish within {total_timeout:g} s") \
            from None
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    if proc.returncode != 0:
        raise RuntimeError(f"the sweep of {n} designs (chunk {chunk}) failed (exit {proc.returncode}; its error above)")
    return json.loads(out.strip().splitlines()[-1])


# --- report ------------------------------------------------------------------------------------------------


def _yes(ok) -> str:
    return "–" if ok is None else ("yes" if ok else "**no**")


def markdown(r: dict) -> list[str]:
    """The "Engine overhead" and "sweep on the engine" sections of RESULTS.md (``r``: the runner's results)."""
    quick = r["config"]["quick"]
    L = []
    ov = r.get("engine_overhead")
    if ov:
        L.append(f"## Engine overhead at chunk {ov['chunk']}\n")
        L.append(f"On the {WORKERS} Dask workers of the 2p rows, the same {WORKERS}K = {WORKERS * ov['k']} chunks of "
                 f"{ov['chunk']} designs (Latin hypercube of the benchmark's box, K_v log-uniform, drawn per chunk "
                 "where it is evaluated; `benchmarks/engine.py`), the reduced forward of the 1p rows. (a) Each "
                 f"worker evaluates its K = {ov['k']} chunks in a plain loop in its own process (`Client.run`), "
                 "run before and after (b); (b) the chunks as engine tasks through `DaskEngine.map` (at most "
                 f"{2 * WORKERS} in flight), every result written by the client into a `SweepStore` (Zarr, local "
                 "disk) before the next. (b)'s results equal (a)'s.\n")
        L.append("| quantity | measured | target | met |\n|---|---|---|---|")
        L.append(f"| (a) plain loop in each worker, {WORKERS} workers | {ov['designs_per_s_a']:,.0f} designs/s "
                 f"({ov['wall_a_s'][0]:.1f} s, {ov['wall_a_s'][1]:.1f} s) | | |")
        L.append(f"| (b) engine tasks streamed to the store | {ov['designs_per_s_b']:,.0f} designs/s "
                 f"({ov['wall_b_s']:.1f} s; {ov['store_write_s']:.1f} s of client time writing "
                 f"{ov['store_bytes'] / 1e6:.1f} MB) | | |")
        L.append(f"| overhead 1 − b/a | {100 * ov['overhead']:.1f} % | ≤ {100 * ov['overhead_max']:.0f} % | "
                 f"{_yes(None if quick else ov['met'])} |")
        L.append(f"| Dask's cost per task ({ov['trivial_tasks']} trivial tasks through `DaskEngine.map`) | "
                 f"{1e3 * ov['per_task_s']:.1f} ms (one chunk: {ov['chunk_s']:.2f} s on a worker) | | |")
        L.append(f"| (b) vs (a), max per-chunk \\|Δ Σξ\\| | {ov['max_abs_diff']:.1e} | | |")
        if quick:
            L.append("\n(`--quick`: a tiny version, not the benchmark's chunk size; the target is not judged.)")
        L.append("")
    sweeps = r.get("sweeps") or {}
    if sweeps:
        first = sweeps[min(sweeps, key=lambda c: abs(int(c) - OLD_POOL_SWEEP["chunk"]))]
        old = OLD_POOL_SWEEP
        L.append(f"## {first['n']:,}-design sweep on the engine\n")
        L.append("Each row in a fresh Python process (the client, as in a user's sweep: none of this benchmark's "
                 f"earlier sections in its memory) that starts {WORKERS} fresh Dask workers "
                 f"(`optimize.engine.engine({WORKERS})`); samples drawn per chunk on the workers (as above), the "
                 "reduced forward, every chunk streamed by the client into a `SweepStore` (Zarr, local disk) as it "
                 "arrives. Wall: from the first task to the last chunk on disk, workers started and compiled (as the "
                 "old pool's figure); start-up listed apart. Peak RSS per worker: `VmHWM` (`getrusage`'s "
                 "`ru_maxrss` would report the client's RSS, from which the nanny forks the worker). All processes: "
                 "the client (with the in-process scheduler and nannies) and the workers, RSS summed every 0.2 s "
                 "(shared pages count in each process: an upper bound), maximum over the run; the client alone "
                 f"held {first['rss_monitor']['runner_at_start_mib']:.0f} MiB at the start.\n")
        L.append("| chunk | chunks | wall | designs/s | start-up: cluster, compile | peak RSS per worker | "
                 "all processes, peak | client time writing the store | store on disk |")
        L.append("|---|---|---|---|---|---|---|---|---|")
        for sw in sweeps.values():
            L.append(f"| {sw['chunk']} | {sw['chunks']:,} | {sw['wall_s']:.1f} s | {sw['designs_per_s']:,.0f} | "
                     f"{sw['startup_s']['cluster']:.1f} s, {sw['startup_s']['compile']:.1f} s | "
                     f"{', '.join(f'{v:.0f}' for v in sw['worker_peak_rss_mib'])} MiB | "
                     f"{sw['all_processes_peak_rss_mib']:.0f} MiB | {sw['store_write_s']:.1f} s | "
                     f"{sw['store_bytes'] / 1e6:.1f} MB |")
        m = first["met"]
        L.append(f"\nTargets (chunk {first['chunk']}; the old pool: {old['wall_s']:.0f} s, "
                 f"{old['designs_per_s']:,.0f} designs/s for {old['n']:,} designs at chunk {old['chunk']}, "
                 f"{old['source']}):\n")
        L.append("| quantity | measured | target | met |\n|---|---|---|---|")
        L.append(f"| peak RSS per worker | {max(first['worker_peak_rss_mib']):.0f} MiB | < "
                 f"{WORKER_RSS_MAX_MIB / 1024:g} GiB | {_yes(m['worker_rss'])} |")
        L.append(f"| peak RSS of all processes of the run | {first['all_processes_peak_rss_mib']:.0f} MiB | < "
                 f"{TOTAL_RSS_MAX_MIB / 1024:g} GiB | {_yes(m['total_rss'])} |")
        same = first.get("wall_over_old_pool_same_machine")
        L.append(f"| wall / the old pool's recorded wall | {first['wall_over_old_pool']:.2f}× | | |")
        if same is not None:
            L.append(f"| the same, scaled to this run's machine speed (two-process forward at batch 1024: "
                     f"{first['machine_speed_vs_reference']:.2f}× of the recorded run's) | {same:.2f}× | "
                     f"≤ {WALL_OVER_OLD_POOL_MAX:.2f}× | {_yes(None if quick else m['wall'])} |")
        L.append(f"| forward versions compiled per worker | {', '.join(map(str, first['compiled_versions']))} | 1 | "
                 f"{_yes(all(c == 1 for c in first['compiled_versions']))} |")
        L.append(f"| designs with finite damping | {first['finite']:,} of {first['n']:,} | | |")
        if quick:
            L.append("\n(`--quick`: not the benchmark's size; the wall ratio compares designs/s and is not judged.)")
        L.append("")
    return L
