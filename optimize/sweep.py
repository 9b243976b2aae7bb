"""Batched design sweeps: full-factorial grids and Latin hypercubes, evaluated in fixed-size chunks with
``vmap``, on one process or spread over worker processes, with progress and CSV/NPZ output.

Why this shape (docs/theory.md §8):

* **Chunks of one fixed size.** A jitted, vmapped function recompiles for every new batch size, and
  ``vmap`` over 10⁶ designs does not fit in memory; every chunk is padded to ``chunk`` designs (the last
  one repeats its final design) so one compiled function serves the whole sweep, and memory is bounded by
  one chunk's intermediates plus the (small) outputs.
* **Worker processes, not in-process sharding.** A vmapped pipeline uses one core. On the 2-core CPU
  host, sharding over host devices hung or failed in most configurations, while two worker processes with
  ``PJRT_NPROC=1`` and ``OPENBLAS_NUM_THREADS=1`` each were reliable (1.9×). Workers are started with
  the ``spawn`` method and inherit those variables; each compiles once and evaluates many chunks.
* **One compiled function per spec, in every process.** The compiled function is cached per
  :class:`SweepSpec`, a value: its model is a value-hashable object (a bound method is turned into an
  :class:`~optimize.callables.Method`), so the spec a worker unpickles for its second chunk equals the first
  and nothing is traced or compiled again (each worker reports its compilations per chunk; see
  ``stats`` of :func:`evaluate`).
* **Accelerators.** On a machine with several accelerator devices, :func:`evaluate` with
  ``devices="all"`` shards each chunk's batch axis over ``jax.devices()`` with a 1-D
  ``jax.sharding.Mesh``/``NamedSharding`` (chunk rounded to a multiple of the device count). The same code
  runs multi-host: call ``jax.distributed.initialize()`` on every host first, then every process runs the
  same sweep and ``jax.devices()`` spans all hosts (each process feeds its addressable shards).
"""

from __future__ import annotations

import csv
import dataclasses
import os
import sys
import time
from collections.abc import Callable
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam import status as design_status

from .callables import as_value

#: per-design outputs every sweep keeps when the model gives them (:mod:`jaxbeam.status`), whatever the keys
STATUS_KEYS = ("status", "invalid_reason")

_COMPILATIONS = [0]  # lowerings to XLA in this process (a new compilation, or a persistent-cache load)
_LISTENING = [False]


def compilations() -> int:
    """How many functions this process has lowered for compilation so far (JAX's
    ``/jax/core/compile/jaxpr_to_mlir_module_duration`` events; counted from the first call)."""
    if not _LISTENING[0]:
        def count(name, *_, **__):
            if name == "/jax/core/compile/jaxpr_to_mlir_module_duration":
                _COMPILATIONS[0] += 1

        jax.monitoring.register_event_duration_secs_listener(count)
        _LISTENING[0] = True
    return _COMPILATIONS[0]


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """What to evaluate (picklable, hashable): ``model`` maps a name → value dict to outputs (e.g. a
    :class:`~optimize.model.WingModel`'s ``outputs``), ``variables`` name the sample columns, ``fixed``
    adds constant values, ``output_keys`` select the outputs kept."""

    model: Callable
    variables: tuple[str, ...]
    output_keys: tuple[str, ...] = ("frequencies",)
    fixed: tuple[tuple[str, float], ...] = ()
    chunk: int = 1024

    def __post_init__(self):
        object.__setattr__(self, "model", as_value(self.model))
        if self.chunk < 1:
            raise ValueError(f"chunk={self.chunk!r} must be >= 1")
        if not self.variables:
            raise ValueError("a sweep needs at least one variable")


@lru_cache(maxsize=16)
def _batched(spec: SweepSpec, sharded: bool = False):
    names = spec.variables
    fixed = {k: jnp.asarray(v, jnp.float64) for k, v in spec.fixed}

    def one(x):
        vals = dict(fixed)
        vals.update({n: x[i] for i, n in enumerate(names)})
        out = spec.model(vals)
        return {k: out[k] for k in spec.output_keys + tuple(k for k in STATUS_KEYS if k in out and k not in spec.output_keys)}

    f = jax.vmap(one)
    if not sharded:
        return jax.jit(f), None
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    mesh = Mesh(np.array(jax.devices()), ("batch",))
    sharding = NamedSharding(mesh, PartitionSpec("batch"))
    return jax.jit(f, in_shardings=sharding), sharding


def _evaluate_chunk(spec: SweepSpec, x: np.ndarray) -> dict[str, np.ndarray]:
    """Evaluate one chunk (padded to ``spec.chunk``); runs in the caller or in a worker process."""
    f, _ = _batched(spec)
    n = x.shape[0]
    pad = np.concatenate([x, np.repeat(x[-1:], spec.chunk - n, axis=0)]) if n < spec.chunk else x
    out = f(jnp.asarray(pad))
    return {k: np.asarray(v)[:n] for k, v in out.items()}


class _Progress:
    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.done, self.t0, self.last = total, enabled, 0, time.perf_counter(), 0.0

    def update(self, n: int):
        self.done += n
        now = time.perf_counter()
        if self.enabled and (now - self.last > 0.5 or self.done == self.total):
            rate = self.done / max(now - self.t0, 1e-9)
            bar = "#" * int(30 * self.done / self.total)
            print(f"\rsweep [{bar:<30}] {self.done}/{self.total} designs, {rate:,.0f}/s", end="", file=sys.stderr, flush=True)
            self.last = now
            if self.done == self.total:
                print(file=sys.stderr)


def evaluate(
    spec: SweepSpec,
    samples: np.ndarray,
    *,
    workers: int = 1,
    devices: str | None = None,
    progress: bool = False,
    timeout: float | None = None,
    stats: dict | None = None,
) -> dict[str, np.ndarray]:
    """Evaluate ``samples`` (N, len(variables)) in chunks; returns output key → (N, …) numpy arrays.

    ``workers`` > 1 spreads chunks over that many ``spawn``-ed processes (each with ``PJRT_NPROC=1``,
    ``OPENBLAS_NUM_THREADS=1``); ``timeout`` (s) bounds the wait for each chunk. ``devices="all"`` shards
    each chunk over every JAX device (accelerator hosts). ``stats``, a dict, receives ``chunks`` (how many)
    and ``compilations``: per process that evaluated chunks (``"main"`` or ``"worker 0"``, …), the number of
    functions compiled while evaluating each of its chunks, in order (after the first chunk: zeros).
    """
    x = np.asarray(samples, np.float64)
    if x.ndim != 2 or x.shape[1] != len(spec.variables):
        raise ValueError(f"samples have shape {x.shape}; expected (N, {len(spec.variables)}) for {spec.variables}")
    if x.shape[0] == 0:
        raise ValueError("samples are empty")
    if not np.all(np.isfinite(x)):
        raise ValueError("samples contain NaN or inf")
    if workers < 1:
        raise ValueError(f"workers={workers!r} must be >= 1")
    starts = range(0, x.shape[0], spec.chunk)
    prog = _Progress(x.shape[0], progress)
    parts: list[dict[str, np.ndarray]] = []
    if devices == "all":
        nd = jax.device_count()
        sspec = dataclasses.replace(spec, chunk=int(np.ceil(spec.chunk / nd) * nd))
        f, sharding = _batched(sspec, sharded=True)
        for s in range(0, x.shape[0], sspec.chunk):
            xc = x[s : s + sspec.chunk]
            n = xc.shape[0]
            pad = np.concatenate([xc, np.repeat(xc[-1:], sspec.chunk - n, axis=0)]) if n < sspec.chunk else xc
            out = f(jax.device_put(jnp.asarray(pad), sharding))
            parts.append({k: np.asarray(v)[:n] for k, v in out.items()})
            prog.update(n)
    elif workers == 1:
        per_chunk = []
        for s in starts:
            before = compilations()
            parts.append(_evaluate_chunk(spec, x[s : s + spec.chunk]))
            per_chunk.append(compilations() - before)
            prog.update(parts[-1][spec.output_keys[0]].shape[0])
        counts = {"main": per_chunk}
    else:
        chunks = [x[s : s + spec.chunk] for s in starts]
        counts = {}
        for out, (who, n_compiled) in _run_workers(spec, chunks, workers, timeout):
            parts.append(out)
            counts.setdefault(f"worker {who}", []).append(n_compiled)
            prog.update(out[spec.output_keys[0]].shape[0])
    if stats is not None:
        stats.update(chunks=len(parts), compilations=counts if devices != "all" else {})
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _run_workers(spec: SweepSpec, chunks: list[np.ndarray], workers: int, timeout: float | None):
    """Evaluate chunks on ``workers`` ``python -m optimize._worker`` processes; yields (result, (worker
    index, compilations during that chunk)) in chunk order.

    Each worker gets whole chunks round-robin from a shared queue; a worker that exceeds ``timeout`` (s)
    on one chunk is killed and ``TimeoutError`` raised, so a sweep can never hang.
    """
    import subprocess
    import threading

    from ._worker import read_message, write_message

    env = dict(os.environ, PJRT_NPROC="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    procs = [
        subprocess.Popen([sys.executable, "-m", "optimize._worker"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        for _ in range(min(workers, len(chunks)))
    ]
    results: list = [None] * len(chunks)
    next_index = [0]
    lock = threading.Lock()

    def serve(k, proc):
        while True:
            with lock:
                i = next_index[0]
                next_index[0] += 1
            if i >= len(chunks):
                return
            write_message(proc.stdin, (spec, chunks[i]))
            msg = read_message(proc.stdout)
            if msg is None:
                msg = ("error", f"worker exited with code {proc.poll()}", 0)
            results[i] = (*msg, k)

    threads = [threading.Thread(target=serve, args=(k, p), daemon=True) for k, p in enumerate(procs)]
    try:
        for t in threads:
            t.start()
        deadline = None if timeout is None else time.monotonic() + timeout * (len(chunks) / len(procs) + 1)
        for i in range(len(chunks)):
            while results[i] is None:
                if deadline is not None and time.monotonic() > deadline:
                    raise TimeoutError(f"sweep workers did not finish within {timeout} s per chunk")
                if not any(t.is_alive() for t in threads) and results[i] is None:
                    raise RuntimeError("sweep workers stopped before finishing")
                time.sleep(0.01)
            status, payload, n_compiled, who = results[i]
            if status != "ok":
                raise RuntimeError(f"sweep worker failed on chunk {i}: {payload}")
            results[i] = ("done", None)
            yield payload, (who, n_compiled)
    finally:
        for p in procs:
            try:
                p.stdin.close()
            except OSError:
                pass
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


# --- output --------------------------------------------------------------------------------------------


def _columns(variables, samples, results):
    cols = {n: samples[:, i] for i, n in enumerate(variables)}
    for k, v in results.items():
        v = np.asarray(v)
        if v.ndim == 1:
            cols[k] = v
        else:
            flat = v.reshape(v.shape[0], -1)
            for j in range(flat.shape[1]):
                cols[f"{k}_{j + 1}"] = flat[:, j]
    return cols


def save_csv(path, variables, samples, results) -> None:
    """One row per design: the variables, then every output (vector outputs as ``key_1``, ``key_2``…);
    ``status`` as its name (``ok``/``unstable``/``invalid``), ``invalid_reason`` as its integer bits."""
    cols = _columns(variables, np.asarray(samples), results)
    if "status" in cols:  # right after the variables: the first thing to read about a row
        front = list(variables) + [k for k in STATUS_KEYS if k in cols]
        cols = {k: cols[k] for k in front + [k for k in cols if k not in front]}
        cols["status"] = design_status.names(cols["status"])
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for row in zip(*cols.values()):
            w.writerow([_cell(k, v) for k, v in zip(cols, row)])


def _cell(key: str, value) -> str:
    """One CSV cell: numbers as repr (round-trip exact), the status name as is, the reason bits as an integer."""
    if key == "status":
        return str(value)
    return str(int(value)) if key == "invalid_reason" else repr(float(value))


def save_npz(path, variables, samples, results) -> None:
    np.savez(path, variables=np.array(variables), samples=np.asarray(samples), **{k: np.asarray(v) for k, v in results.items()})


# --- mode tracking along a 1-D sweep -------------------------------------------------------------------


def track_modes(values: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Order modes along a 1-D sweep by eigenvector continuity (:func:`jaxbeam.dynamics.tracking.track`).

    Args:
        values: (S, k) per-point mode quantities (e.g. frequencies) in solver order.
        vectors: (S, n, k) the matching eigenvectors (columns).

    Returns:
        (S, k) permutation indices: ``values[s, perm[s]]`` follows each branch of point 0 through the sweep.
    """
    from jaxbeam.dynamics.tracking import track

    if np.shape(values)[:1] != np.shape(vectors)[:1] or np.shape(values)[1] != np.shape(vectors)[2]:
        raise ValueError(f"values {np.shape(values)} and vectors {np.shape(vectors)} do not match (S, k) / (S, n, k)")
    return track(vectors)
