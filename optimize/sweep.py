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

import contextlib
import dataclasses
import sys
from collections.abc import Callable
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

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


#: (unit, long name) of each output a sweep can keep, for the store's attributes and the CSV's ``# units:`` line
OUTPUT_DESCRIPTIONS = {
    "frequencies": ("rad/s", "natural frequency (undamped, open loop)"),
    "damping": ("-", "damping factor of the closed-loop mode"),
    "damped_frequencies": ("rad/s", "damped frequency of the closed-loop mode"),
    "max_real_part": ("1/s", "largest real part of the closed-loop eigenvalues"),
    "mass": ("kg", "structural mass of the wing"),
    "tip_twist": ("rad", "static tip twist under [model] tip_load"),
    "mode_vectors": ("-", "mode shape (Galerkin coordinates, mass-normalised)"),
    "objective": ("-", "objective as the driver minimises it"),
    "violation": ("-", "largest constraint violation max(g, 0)"),
    "status": ("-", "design status: 0 ok, 1 unstable, 2 invalid (jaxbeam.status)"),
    "invalid_reason": ("-", "bits of the reasons a design is invalid (jaxbeam.status.REASONS)"),
}


def output_layout(spec: SweepSpec) -> dict[str, dict]:
    """Shape, dtype, unit, long name and tail dimension names of every output a chunk of ``spec`` returns, from
    ``jax.eval_shape`` of its compiled function (traced, not run: the layout of the sweep's store)."""
    f, _ = _batched(spec)
    shapes = f.eval_shape(jax.ShapeDtypeStruct((spec.chunk, len(spec.variables)), jnp.float64))
    layout = {}
    for k, sds in shapes.items():
        tail = tuple(sds.shape[1:])
        dims = {0: (), 1: ("mode",), 2: ("dof", "mode")}.get(len(tail))
        if dims is None:
            raise ValueError(f"output {k!r} has {len(tail)} dimensions per design; a sweep keeps at most 2")
        unit, long_name = OUTPUT_DESCRIPTIONS.get(k, ("-", k))
        dtype = "int8" if k == "status" else ("int32" if k == "invalid_reason" else np.dtype(sds.dtype).name)
        layout[k] = {"shape": tail, "dtype": dtype, "unit": unit, "long_name": long_name, "dims": dims}
    return layout


def progress_bar(total: int, *, enabled: bool, initial: int = 0, desc: str = "sweep", unit: str = "design"):
    """A tqdm bar on stderr (designs done, designs/s, ETA), off when ``enabled`` is false or stderr is not a
    terminal (``disable=None``), so logs and pipes stay clean."""
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit=unit, unit_scale=True, dynamic_ncols=True,
                disable=None if enabled else True, file=sys.stderr, smoothing=0.1)


def _who() -> str:
    """The worker evaluating a chunk: its Dask worker name, or ``"main"`` in the caller's process."""
    if "distributed" not in sys.modules:  # not on a Dask worker (and no reason to import Dask in this process)
        return "main"
    try:
        from distributed import get_worker

        return f"worker {get_worker().name}"
    except ValueError:
        return "main"


def evaluate_task(spec: SweepSpec, source, start: int, stop: int):
    """One chunk, where an engine runs it (:mod:`optimize.engine`): designs ``start:stop`` of ``source``, a sampler
    (:mod:`optimize.sampling`: the samples are drawn here, on the worker) or the chunk's own (m, d) samples.
    Returns (samples, outputs, functions compiled while evaluating it, the worker's name)."""
    x = source.chunk(start, stop) if hasattr(source, "chunk") else np.asarray(source, np.float64)
    before = compilations()
    out = _evaluate_chunk(spec, x)
    return x, out, compilations() - before, _who()


def _check_samples(spec: SweepSpec, x: np.ndarray) -> None:
    if x.ndim != 2 or x.shape[1] != len(spec.variables):
        raise ValueError(f"samples have shape {x.shape}; expected (N, {len(spec.variables)}) for {spec.variables}")
    if x.shape[0] == 0:
        raise ValueError("samples are empty")
    if not np.all(np.isfinite(x)):
        raise ValueError("samples contain NaN or inf")


def evaluate(
    spec: SweepSpec,
    samples: np.ndarray,
    *,
    workers: int = 1,
    engine=None,
    devices: str | None = None,
    progress: bool = False,
    chunk_timeout: float | None = None,
    retries: int | None = None,
    stats: dict | None = None,
) -> dict[str, np.ndarray]:
    """Evaluate ``samples`` (N, len(variables)) in chunks; returns output key → (N, …) numpy arrays, in memory
    (for sweeps too large for memory, stream to a store: :func:`run_to_store`).

    ``engine`` (:func:`optimize.engine.engine`) runs the chunks: in this process, or as Dask tasks (a notebook
    keeps one open so its workers stay warm); without one, ``workers`` > 1 starts a local Dask cluster for this
    call (each worker one process with ``PJRT_NPROC=1`` and one BLAS thread) and shuts it down after.
    ``chunk_timeout`` (s) and ``retries``: see :meth:`optimize.engine.DaskEngine.map`. ``devices="all"`` shards
    each chunk over every JAX device (accelerator hosts). ``stats``, a dict, receives ``chunks`` (how many),
    ``retried`` (chunks submitted again, and why) and ``compilations``: per process that evaluated chunks
    (``"main"`` or ``"worker 0"``, …), the number of functions compiled while evaluating each of its chunks, in
    order (after the first chunk: zeros).
    """
    from .engine import engine as open_engine

    x = np.asarray(samples, np.float64)
    _check_samples(spec, x)
    if workers < 1:
        raise ValueError(f"workers={workers!r} must be >= 1")
    n = x.shape[0]
    if devices == "all":
        return _evaluate_sharded(spec, x, progress, stats)
    results: dict[str, np.ndarray] = {}
    counts: dict[str, list[int]] = {}
    run_stats: dict = {}
    bar = progress_bar(n, enabled=progress)

    def keep(i, reply):
        xc, out, n_compiled, who = reply
        s = i * spec.chunk
        for k, v in out.items():
            if k not in results:
                results[k] = np.empty((n, *v.shape[1:]), v.dtype)
            results[k][s : s + v.shape[0]] = v
        counts.setdefault(who, []).append(n_compiled)
        bar.update(xc.shape[0])

    items = ((i, (spec, x[s : s + spec.chunk], s, min(s + spec.chunk, n))) for i, s in enumerate(range(0, n, spec.chunk)))
    ctx = contextlib.nullcontext(engine) if engine is not None else open_engine(workers)
    try:
        with ctx as eng:
            eng.map(evaluate_task, items, keep, chunk_timeout=chunk_timeout, retries=retries, stats=run_stats)
    finally:
        bar.close()
    if stats is not None:
        stats.update(chunks=run_stats.get("computed", 0), compilations=counts, retried=run_stats.get("retried", []))
    return results


def _evaluate_sharded(spec: SweepSpec, x: np.ndarray, progress: bool, stats: dict | None) -> dict[str, np.ndarray]:
    """Each chunk's batch axis sharded over every JAX device (``devices="all"``; chunk rounded up to a multiple of
    the device count)."""
    nd = jax.device_count()
    sspec = dataclasses.replace(spec, chunk=int(np.ceil(spec.chunk / nd) * nd))
    f, sharding = _batched(sspec, sharded=True)
    parts = []
    with progress_bar(x.shape[0], enabled=progress) as bar:
        for s in range(0, x.shape[0], sspec.chunk):
            xc = x[s : s + sspec.chunk]
            n = xc.shape[0]
            pad = np.concatenate([xc, np.repeat(xc[-1:], sspec.chunk - n, axis=0)]) if n < sspec.chunk else xc
            out = f(jax.device_put(jnp.asarray(pad), sharding))
            parts.append({k: np.asarray(v)[:n] for k, v in out.items()})
            bar.update(n)
    if stats is not None:
        stats.update(chunks=len(parts), compilations={}, retried=[])
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def run_to_store(spec: SweepSpec, sampler, store, *, engine, progress: bool = False,
                 chunk_timeout: float | None = None, retries: int | None = None, stats: dict | None = None) -> None:
    """Evaluate every chunk of ``sampler`` (:mod:`optimize.sampling`) that ``store`` (:class:`optimize.store.SweepStore`)
    does not hold yet, on ``engine``, writing each chunk to the store as it arrives (samples drawn on the worker;
    memory: a few chunks, whatever the sweep's size). A finished chunk is on disk before the next is handed over,
    so an interrupted sweep resumes from the store's completion markers.

    ``stats`` receives ``computed`` (chunks computed in this call, their indices in ``computed_chunks``),
    ``resumed`` (chunks the store already held), ``retried`` and ``compilations`` (as :func:`evaluate`); it is
    filled also when the call is interrupted."""

    from .store import StoreWriteError

    if store.chunk != spec.chunk or store.n_designs != sampler.n:
        raise ValueError(f"the store holds {store.n_designs} designs in chunks of {store.chunk}; the sweep has "
                         f"{sampler.n} in chunks of {spec.chunk}")
    missing = store.missing_chunks()
    counts: dict[str, list[int]] = {}
    done_chunks: list[int] = []
    run_stats: dict = {}
    already = sampler.n - sum(min(spec.chunk, sampler.n - i * spec.chunk) for i in missing)
    bar = progress_bar(sampler.n, enabled=progress, initial=already)

    def write(i, reply):
        x, out, n_compiled, who = reply
        try:
            store.write_chunk(i, x, out)
        except OSError as err:
            raise StoreWriteError(err.errno, err.strerror or str(err), err.filename) from err
        done_chunks.append(i)
        counts.setdefault(who, []).append(n_compiled)
        if run_stats.get("retried"):
            bar.set_postfix(retried=len(run_stats["retried"]), refresh=False)
        bar.update(x.shape[0])

    items = ((i, (spec, sampler, *store.chunk_bounds(i))) for i in missing)
    try:
        engine.map(evaluate_task, items, write, chunk_timeout=chunk_timeout, retries=retries, stats=run_stats)
    finally:
        bar.close()
        if stats is not None:
            stats.update(computed=len(done_chunks), computed_chunks=sorted(done_chunks),
                         resumed=store.n_chunks - len(missing), retried=run_stats.get("retried", []),
                         compilations=counts)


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
