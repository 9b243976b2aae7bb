"""Multi-start scipy optimization as engine tasks (:mod:`optimize.engine`): every start one task, in this
process or spread over Dask workers, each finished start saved as it arrives so an interrupted run resumes.

Start 0 is the problem's initial design; starts 1 … n−1 are its Latin hypercube (``seed``), as ``jaxbeam
optimize`` has always drawn them, so a run on one process and on a cluster give the same starts and the same
optimum. The best start is the successful one with the lowest driver objective (the first such start on ties);
when none succeeds, start 0 is reported with its message.

A worker compiles the problem's functions once (:func:`optimize.drivers.evaluator` is cached per problem
value) and reuses them for every start it gets.
"""

from __future__ import annotations

import pickle
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .drivers import OptimizeResult, Problem, minimize_scipy

#: seconds one start may run on a worker before it is called hung (a start is one scipy minimisation: seconds to
#: minutes; the limit only catches a stopped or deadlocked worker)
START_TIMEOUT = 3600.0


def start_points(problem: Problem, n_starts: int, seed: int) -> list[np.ndarray | None]:
    """The ``n_starts`` start designs: ``None`` (the initial design), then Latin-hypercube points."""
    extra = problem.space.latin_hypercube(n_starts - 1, seed=seed) if n_starts > 1 else []
    return [None, *[np.asarray(x, np.float64) for x in extra]]


def start_task(problem: Problem, method: str, x0, maxiter: int) -> OptimizeResult:
    """One start, where an engine runs it."""
    return minimize_scipy(problem, method, x0=x0, maxiter=maxiter)


def start_entry(r: OptimizeResult) -> dict:
    """A start as report.json lists it."""
    return {"x": r.x.tolist(), "objective": r.objective, "success": r.success, "message": r.message,
            "iterations": r.iterations, "evaluations": r.evaluations, "wall_time_s": r.wall_time_s}


def load_finished(folder: Path) -> dict[int, OptimizeResult]:
    """The starts already saved in ``folder`` (``start_NNN.pkl``, written by :func:`save_finished`)."""
    done = {}
    for f in sorted(Path(folder).glob("start_*.pkl")):
        done[int(f.stem.split("_")[1])] = pickle.loads(f.read_bytes())
    return done


def save_finished(folder: Path, k: int, r: OptimizeResult) -> None:
    """Start ``k``'s result, written atomically (pickle for resuming, JSON for reading)."""
    from .outputs import atomic_write_bytes, atomic_write_json

    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_json(folder / f"start_{k:03d}.json", {"start": k, **start_entry(r)})
    atomic_write_bytes(folder / f"start_{k:03d}.pkl", pickle.dumps(r, protocol=pickle.HIGHEST_PROTOCOL))


def best_start(results: list[OptimizeResult]) -> OptimizeResult:
    """The successful start with the lowest objective (start 0 when none succeeds)."""
    best = results[0]
    for r in results[1:]:
        if r.success and (not best.success or r.objective < best.objective):
            best = r
    return best


def run_starts(problem: Problem, method: str, *, n_starts: int, seed: int, maxiter: int, engine,
               folder: Path | None = None, on_start: Callable[[int, OptimizeResult], None] | None = None,
               chunk_timeout: float | None = None, retries: int | None = None, progress: bool = False,
               stats: dict | None = None) -> OptimizeResult:
    """Run every start not yet saved in ``folder`` on ``engine``; returns the best (:func:`best_start`) with
    ``starts`` listing every start's end point.

    ``folder``: where finished starts are saved as they arrive and found again on a resumed run (``None``: kept in
    memory only). ``on_start(k, result)``: called for each start finished in this call (progress lines).
    ``stats`` receives ``computed`` (starts run in this call) and ``resumed`` (starts found in ``folder``)."""
    from tqdm import tqdm

    from .sweep import progress_bar

    if n_starts < 1:
        raise ValueError(f"n_starts={n_starts!r} must be >= 1")
    points = start_points(problem, n_starts, seed)
    results: dict[int, OptimizeResult] = load_finished(folder) if folder is not None and folder.exists() else {}
    results = {k: r for k, r in results.items() if k < n_starts}
    resumed = len(results)
    bar = progress_bar(n_starts, enabled=progress, initial=resumed, desc="multi-start", unit="start")

    def keep(k, r):
        if folder is not None:
            save_finished(folder, k, r)
        results[k] = r
        bar.update(1)
        if on_start is not None:
            with tqdm.external_write_mode(file=sys.stderr):  # a line of ours, not one torn through the bar
                on_start(k, r)

    items = ((k, (problem, method, points[k], maxiter)) for k in range(n_starts) if k not in results)
    run_stats: dict = {}
    try:
        engine.map(start_task, items, keep, chunk_timeout=START_TIMEOUT if chunk_timeout is None else chunk_timeout,
                   retries=retries, stats=run_stats)
    finally:
        bar.close()
        if stats is not None:
            stats.update(computed=len(results) - resumed, resumed=resumed, retried=run_stats.get("retried", []))
    ordered = [results[k] for k in range(n_starts)]
    best = best_start(ordered)
    if n_starts > 1:
        best.starts = [start_entry(r) for r in ordered]
    return best
