"""Command-line front end of :mod:`optimize` (registered into ``jaxbeam``'s parser): ``optimize``,
``sweep`` and ``sensitivity``. No numerics here: every number comes from the library."""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np


def _say(args, text):
    if not getattr(args, "quiet", False):
        print(text, flush=True)


def default_problem_path() -> Path:
    return Path(str(resources.files("optimize").joinpath("problems", "default.toml")))


def run_optimize(args) -> int:
    from jaxbeam.io.toml import read_toml

    from .config import check_scheduler, check_workers, load_problem
    from .drivers import minimize_optax
    from .engine import ChunkFailed, engine
    from .outputs import prepare

    t_run = time.perf_counter()
    if args.json:  # stdout is the report's JSON alone; warnings stay on stderr
        args.quiet = True
    check_workers("--workers", args.workers, args.force)
    scheduler = check_scheduler("--scheduler", args.scheduler) if args.scheduler else None
    path = Path(args.problem) if args.problem else default_problem_path()
    cfg = _with_overrides(load_problem(path), getattr(args, "solver", None), getattr(args, "theory", None))
    prob, drv = cfg.problem, cfg.driver
    overrides = {"theory": getattr(args, "theory", None), "solver": getattr(args, "solver", None)}
    run = prepare(args.out, command="optimize", spec_hash=spec_hash("optimize", read_toml(path), cfg.model,
                                                                            overrides),
                  spec_summary=str(path), resume=args.resume, overwrite=args.overwrite)
    for note in run.notes:
        _say(args, note)
    if run.already_complete:
        if args.json:
            print((run.out / "report.json").read_text().strip())
        return 0 if json.loads((run.out / "report.json").read_text()).get("success") else 1
    _say(args, f"problem: {path if args.problem else 'built-in default (' + str(path.name) + ')'}")
    _say(args, prob.describe())
    _say(args, f"variables: {', '.join(f'{v.name} in [{v.lower:g}, {v.upper:g}] {v.unit}' for v in prob.space.variables)}")
    _say(args, f"model: {cfg.model.model}, n_terms = {cfg.model.n_terms}, {cfg.model.theory} section" + (f", {_solver_text(cfg.model)}" if cfg.model.piezo else ""))
    kind, method = drv.method.split(":")
    verbose = not args.quiet
    try:
        with engine(args.workers, scheduler) as eng:
            if kind == "scipy":
                res = _scipy_starts(args, prob, method, drv, eng, run, verbose)
            else:
                res = minimize_optax(prob, method, n_starts=drv.n_starts, steps=drv.steps,
                                     learning_rate=drv.learning_rate, seed=drv.seed, verbose=verbose)
            _say(args, res.summary())
            grid = _grid_check(args, cfg, res, eng, verbose)
    except ValueError:  # e.g. no scheduler at --scheduler: a run that never started leaves nothing behind
        if not any(run.path("starts").glob("start_*.pkl")):
            _discard_unstarted(run)
        raise
    except KeyboardInterrupt:
        if kind != "scipy":  # optax's multi-start is one batched run: nothing of it to keep
            shutil.rmtree(run.work, ignore_errors=True)
            print("jaxbeam: interrupted (optax's multi-start runs as one batch: nothing to resume)", file=sys.stderr)
            return 130
        saved = len(list(run.path("starts").glob("start_*.pkl"))) if run.path("starts").exists() else 0
        print(f"jaxbeam: interrupted: {saved} of {drv.n_starts} starts are saved in {run.path('starts')}; continue "
              f"with `{_resume_command()}`", file=sys.stderr)
        return 130
    except ChunkFailed as err:
        print(f"jaxbeam: error: optimize: {err}; finished starts are saved in {run.path('starts')} (rerun with "
              "--resume)", file=sys.stderr)
        return 1
    return _finish_optimize(args, cfg, res, grid, run, path, t_run)


def _scipy_starts(args, prob, method, drv, eng, run, verbose):
    """The scipy multi-start (:func:`optimize.multistart.run_starts`), each finished start saved in OUT.partial/starts."""
    from .multistart import run_starts

    def said(k, r):
        if k > 0:
            _say(args, f"  start {k + 1}/{drv.n_starts}: objective {r.physical(r.objective):.6g} at "
                       f"{np.round(r.x, 5).tolist()}" + ("" if r.success else f" ({r.message})"))

    stats: dict = {}
    res = run_starts(prob, method, n_starts=drv.n_starts, seed=drv.seed, maxiter=drv.steps, engine=eng,
                     folder=run.path("starts"), on_start=said, progress=verbose, stats=stats)
    if stats.get("resumed"):
        _say(args, f"resumed: {stats['resumed']} of {drv.n_starts} starts were already saved; ran {stats['computed']}")
    return res


def _grid_check(args, cfg, res, eng, verbose):
    """The brute-force grid over the problem's variables (its best feasible point against the gradient optimum), or
    ``None`` (no ``[grid]`` or ``--no-grid``)."""
    from .report import grid_objective, physical_objective

    prob = cfg.problem
    if cfg.grid_levels is None or args.no_grid:
        return None
    _say(args, f"brute-force grid {'x'.join(map(str, cfg.grid_levels))} for the check and the objective map …")
    grid_stats: dict = {}
    pts, axes, vals, viol, grid_status = grid_objective(prob, cfg.grid_levels, engine=eng,
                                                        progress=verbose, stats=grid_stats)
    feasible = viol <= prob.constraint_tol
    masked = np.where(feasible, vals, np.inf)
    k = int(np.argmin(masked))
    steps = np.array([(a[1] - a[0]) if len(a) > 1 else 0.0 for a in axes])
    within = bool(np.all(np.abs(res.x - pts[k]) <= steps + 1e-12)) and res.objective <= masked[k] + 1e-12
    phys = lambda v: physical_objective(prob, v)[0]  # noqa: E731
    summary = (
        f"best feasible of {pts.shape[0]} grid points: objective {phys(masked[k]):.6g} at "
        f"{np.round(pts[k], 6).tolist()}; gradient optimum {phys(res.objective):.6g} at {np.round(res.x, 6).tolist()}: "
        + ("within one grid step and at least as good" if within else "NOT within one grid step of the grid optimum")
    )
    _say(args, summary)
    grid = {"levels": list(cfg.grid_levels), "best_x": pts[k].tolist(), "best_objective": float(masked[k]),
            "grid_step": steps.tolist(), "agrees": within, "summary": summary,
            "compilations_per_chunk": grid_stats.get("compilations", {}),
            "_map": (axes, vals, viol, pts[k], grid_status)}
    return grid


def _finish_optimize(args, cfg, res, grid, run, path, t_run) -> int:
    """The optimum's reports and plots, written into the staging folder and moved into --out at the end."""
    from jaxbeam.provenance import provenance

    from .report import plot_convergence, plot_objective_map, write_report

    prob = cfg.problem
    notes = _optimum_closed_loop(cfg, res) if cfg.model.piezo else {}
    labels = notes.pop("mode_labels", None)
    work = run.work
    grid_map = grid.pop("_map") if grid is not None else None
    if not args.no_plots:
        plot_convergence(work / "convergence.png", res, prob)
        if grid_map is not None:
            axes, vals, viol, best, grid_status = grid_map
            plot_objective_map(work / "objective_map.png", prob, axes, vals, viol, res, best, status=grid_status)
        _damping_plots(work, cfg, res, args, labels)
    write_optimum(work / "optimum.toml", cfg, res)
    optimum = run.final_path("optimum.toml")
    extra = {
        "problem_file": str(path),
        "optimum_file": str(optimum),
        "total_wall_time_s": time.perf_counter() - t_run,
        "solver": cfg.model.solver_choice.as_table() if cfg.model.piezo else None,
        "provenance": provenance("jaxbeam optimize", model=cfg.model.model, n_terms=cfg.model.n_terms, theory=cfg.model.theory,
                                 design=cfg.model.source, problem=str(path),
                                 **({"solver": cfg.model.solver} if cfg.model.piezo else {})),
    }
    extra.update(notes)
    rep = write_report(work, prob, res, grid=grid, title="jaxbeam optimize", extra=extra)
    out = run.finish()
    for f in (out / "starts").glob("start_*.pkl"):  # kept for --resume only; starts/*.json stay as the record
        f.unlink()
    if args.json:
        print(json.dumps(rep, allow_nan=False))
    num = lambda v: "nan" if v is None else f"{v:.6g}"  # noqa: E731  (report.json writes NaN as null)
    _say(args, f"optimum: {json.dumps(rep['design'])}; objective {num(rep['objective'])} ({rep['sense']}), "
               f"initial {num(rep['initial_objective'])}")
    _say(args, f"wrote {out / 'report.json'}, {out / 'report.md'}, {optimum}" + ("" if args.no_plots else " and plots")
         + (f" (previous run kept in {run.prev})" if run.prev is not None and run.prev.exists() else ""))
    if not res.success:  # said even with --quiet: the exit status alone is easy to miss
        state = "infeasible" if "infeasible" in res.message else "not successful"
        print(f"jaxbeam: warning: optimize: the result is {state} ({res.message}); exit status 1", file=sys.stderr)
    elif int(np.max(res.outputs.get("status", 0))) == 1:
        print(f"jaxbeam: warning: optimize: the closed loop is UNSTABLE at the optimum (max Re λ = "
              f"{float(np.max(res.outputs['max_real_part'])):.6g} 1/s)", file=sys.stderr)
    return 0 if res.success else 1


def _optimum_closed_loop(cfg, res) -> dict:
    """The optimum's concrete closed loop, for what the traced optimizer cannot say, from one assembled structure
    (:func:`jaxbeam.control.closed_loop.modal_report`): a warning line per channel whose C is negative
    (:func:`~jaxbeam.control.closed_loop.warn_negative_coupling`), a note naming the real poles that the oscillatory
    mode numbering skips (:func:`~jaxbeam.control.closed_loop.real_poles_below`; docs/theory.md §5.1), and the
    mode labels of the plots. Returns the report entries ``sensor_coefficients_N_m_per_rad`` and
    ``real_poles_below_modes_1_per_s``, and ``mode_labels`` (popped by the caller)."""
    from jaxbeam.control.closed_loop import modal_report, real_poles_below, warn_negative_coupling
    from jaxbeam.structure.assembled import assemble_structure

    model = cfg.model
    beam, layout, g = model.parts({**dict(cfg.problem.space.fixed), **res.design})
    structure = assemble_structure(beam, layout, discretisation=model.discretisation)
    labels, lam_all, listed = modal_report(structure, g, max(model.n_frequencies, 2), model=model.model)
    warn_negative_coupling(structure.c, structure.coefficients.present, where="optimize: at the optimum")
    below = real_poles_below(lam_all, listed)
    if below.size:
        print(f"jaxbeam: note: optimize: {below.size} real (overdamped or creeping) pole(s) at "
              f"{', '.join(f'{v:.4g}' for v in below)} 1/s lie below the listed oscillatory modes at the optimum; "
              "mode numbers count oscillatory modes (docs/theory.md §5.1)", file=sys.stderr)
    return {"sensor_coefficients_N_m_per_rad": np.asarray(structure.c).tolist(),
            "real_poles_below_modes_1_per_s": below.tolist(), "mode_labels": labels}


def write_optimum(path: Path, cfg, res) -> Path:
    """``optimum.toml``: a complete DESIGN.toml of the optimum (fixed values and the optimum's variables
    written in, with the discretisation it was optimized with), readable by every other command."""
    import tomli_w

    from jaxbeam.design.parameters import design_table

    model = cfg.model
    values = model.expand({**dict(cfg.problem.space.fixed), **res.design})
    table = design_table(model._design(), values, analysis=model.discretisation,
                         solver=model.solver_choice if model.piezo else None)
    order = ("materials", "section", "laminate", "beam", "piezo", "control", "analysis")
    table = {k: table[k] for k in sorted(table, key=lambda k: order.index(k) if k in order else len(order))}
    head = (f"# optimum of {cfg.source} ({res.driver}; {'success' if res.success else 'NOT successful'}): "
            f"objective {res.physical(res.objective)!r}\n")
    from jaxbeam.io.atomic import atomic_write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, head + tomli_w.dumps(table))
    return path


def _damping_plots(out: Path, cfg, res, args, labels=None) -> None:
    """Damping vs K_v at the optimum and the impulse response before/after (damping problems only)."""
    model = cfg.model
    if not model.piezo:
        return
    try:
        from .plots import plot_damping_vs_kv, plot_impulse_before_after
    except ImportError:
        return
    from .report import damping_vs_kv

    sp = cfg.problem.space
    opt_values = {**dict(sp.fixed), **res.design}
    init_values = {**dict(sp.fixed), **sp.as_dict(sp.initial)}
    kvs, xi, kv_status = damping_vs_kv(cfg.problem, opt_values)
    plot_damping_vs_kv(out / "damping_vs_kv.png", model, opt_values, kvs, xi, names=sp.names, status=kv_status,
                       mode_labels=labels)
    plot_impulse_before_after(out / "impulse_response.png", model, init_values, opt_values, names=sp.names)


def _solver_text(model) -> str:
    if model.solver == "full":
        return "full closed loop (2N states)"
    return (f"reduced closed loop ({model.retained_modes} modes + {model.static_orders} static-correction orders, "
            f"{2 * model.retained_modes + 4 * model.static_orders} states)")


def _with_overrides(cfg, solver: str | None, theory: str | None = None):
    """``cfg`` with its model's closed-loop solver replaced by ``--solver`` and its section theory by ``--theory``
    (when given)."""
    model = cfg.model
    if theory is not None and theory != model.theory:
        model = dataclasses.replace(model, theory=theory)
    if solver is not None and solver != model.solver:
        model = dataclasses.replace(model, solver=solver, retained_modes=None, static_orders=None)
    if model is cfg.model:
        return cfg
    if hasattr(cfg, "problem"):
        return dataclasses.replace(cfg, model=model, problem=dataclasses.replace(cfg.problem, model=model))
    return dataclasses.replace(cfg, model=model)


def spec_hash(kind: str, spec: dict, model, overrides: dict) -> str:
    """SHA-256 (hex) of what decides a run's results: the file's content (``spec``, without its ``[run]`` table),
    the text of the DESIGN.toml its model reads (when it reads one), the command-line overrides and the jaxbeam
    version. Equal hashes: the same results, so a rerun may replace them and ``--resume`` may continue them."""
    import hashlib

    from jaxbeam.provenance import provenance

    source = getattr(model, "source", None)
    design_text = Path(source).read_text() if source and Path(str(source)).is_file() else None
    payload = {"kind": kind, "spec": spec, "design_file": design_text, "overrides": overrides,
               "jaxbeam": provenance("")["versions"]["jaxbeam"]}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def _resume_command() -> str:
    """The command line that was run, with ``--resume`` (and without ``--overwrite``): what continues it."""
    import shlex

    argv = [a for a in sys.argv[1:] if a not in ("--overwrite", "--resume")]
    return "jaxbeam " + " ".join(shlex.quote(a) for a in argv) + " --resume"


def _discard_unstarted(run) -> None:
    """Remove the staging folder of a run refused or failed before it computed anything (a resumed run keeps it)."""
    if not run.resumed:
        shutil.rmtree(run.work, ignore_errors=True)


#: a sweep's CSV export is written when it is at most this large (estimated); bigger sweeps are read from the store
CSV_MAX_BYTES = 2 * 2**30


def run_sweep(args) -> int:
    from jaxbeam.provenance import provenance

    from .config import check_scheduler, check_workers, load_sweep
    from .engine import ChunkFailed, engine
    from .outputs import atomic_write_json, prepare
    from .store import (
        StoreWriteError,
        SweepStore,
        check_fits,
        check_memory,
        csv_bytes_estimate,
        estimate_bytes,
        export_csv,
    )
    from .sweep import SweepSpec, output_layout, run_to_store, track_modes

    if args.workers is not None:
        check_workers("--workers", args.workers, args.force)
    scheduler = check_scheduler("--scheduler", args.scheduler) if args.scheduler else None
    # [run] workers is checked unless --workers replaces it
    cfg = _with_overrides(load_sweep(args.sweep, force=args.force or args.workers is not None),
                          getattr(args, "solver", None), getattr(args, "theory", None))
    run_cfg = cfg.run
    scheduler = scheduler or run_cfg.scheduler
    workers = args.workers or run_cfg.workers
    if args.json:  # stdout is sweep.json's object alone
        args.quiet = True
    overrides = {"theory": getattr(args, "theory", None), "solver": getattr(args, "solver", None)}
    digest = spec_hash("sweep", {**cfg.spec, "sampler": cfg.sampler.describe()}, cfg.model, overrides)
    n = cfg.n_designs
    run = prepare(args.out, command="sweep", spec_hash=digest, spec_summary=f"{args.sweep}, {n} designs",
                  resume=args.resume, overwrite=args.overwrite)
    for note in run.notes:
        _say(args, note)
    if run.already_complete:
        meta = json.loads((run.out / "sweep.json").read_text())
        if args.json:
            print(json.dumps(meta, allow_nan=False))
        return 0
    where = f"Dask cluster at {scheduler}" if scheduler else (f"{workers} workers (local Dask cluster)" if workers > 1
                                                             else "in this process")
    _say(args, f"sweep: {n:,} designs over {', '.join(cfg.space.names)}; chunk {cfg.chunk}, {where}"
         + (f"; {_solver_text(cfg.model)}" if cfg.model.piezo else ""))
    keys = cfg.output_keys + (("mode_vectors",) if cfg.track and "mode_vectors" not in cfg.output_keys else ())
    spec = SweepSpec(cfg.model, cfg.space.names, keys, cfg.space.fixed, chunk=cfg.chunk)
    layout = output_layout(spec)
    widths = {k: (int(np.prod(v["shape"], dtype=np.int64)), np.dtype(v["dtype"]).itemsize) for k, v in layout.items()}
    n_columns = len(cfg.space.names) + sum(w for k, (w, _) in widths.items() if k != "mode_vectors")
    csv_size = csv_bytes_estimate(n, n_columns)
    small = csv_size <= CSV_MAX_BYTES
    store_path = run.path("sweep.zarr")
    try:
        # refused before anything is computed: the store (and the CSV export) on disk, and what is held in memory at once
        # (the chunks in flight, and for 1-D grids, tracked or plotted, every design); a resumed sweep needs room for
        # its missing chunks only
        todo = (len(SweepStore.open(store_path).missing_chunks()) / max(1, -(-n // cfg.chunk))
                if run.resumed and store_path.exists() else 1.0)
        check_fits(run.work, int(todo * estimate_bytes(n, len(cfg.space.names), widths, chunk=cfg.chunk))
                   + (csv_size if small else 0),
                   f"the sweep's {n:,} designs" + (" and their CSV export" if small else ""))
        per_design = 8 * len(cfg.space.names) + sum(w * size for w, size in widths.values())
        whole = cfg.track or (not args.no_plots and cfg.axes is not None and len(cfg.space.names) == 1)
        # the client fetches one finished chunk at a time (the others wait on their workers): a few chunks at once
        check_memory(per_design * (3 * cfg.chunk + (n if whole else 0)),
                     f"the sweep's results ({cfg.chunk:,}-design chunks" + (", every design of the 1-D grid)"
                                                                            if whole else ")"))
    except ValueError:  # refused: a run that never started leaves nothing behind
        _discard_unstarted(run)
        raise
    if run.resumed and store_path.exists():
        store = SweepStore.open(store_path)
        if store.spec_hash != digest:
            raise ValueError(f"{store_path} holds a different sweep (spec {str(store.spec_hash)[:12]}…); "
                             "pass --overwrite to start again")
        _say(args, f"resuming: {int(store.completed().sum())} of {store.n_chunks} chunks already in {store_path}")
    else:
        units = {v.name: v.unit for v in cfg.space.variables}
        attrs = {"title": f"jaxbeam sweep of {cfg.source}", "spec": cfg.spec, "spec_hash": digest,
                 "overrides": overrides, "sampler": cfg.sampler.describe(),
                 "provenance": provenance("jaxbeam sweep", model=cfg.model.model, n_terms=cfg.model.n_terms,
                                          theory=cfg.model.theory, design=cfg.model.source)}
        store = SweepStore.create(
            store_path, n_designs=n, chunk=cfg.chunk,
            variables=[(v.name, units[v.name], f"design variable {v.name}") for v in cfg.space.variables],
            outputs=layout, attrs=json.loads(json.dumps(attrs, default=str)),
            grid_axes=cfg.axes if cfg.axes is not None else None)
    stats: dict = {}
    t0 = time.perf_counter()
    try:
        with engine(workers, scheduler) as eng:
            run_to_store(spec, cfg.sampler, store, engine=eng, progress=not args.quiet,
                         chunk_timeout=run_cfg.chunk_timeout, retries=run_cfg.retries, stats=stats)
    except ValueError:  # e.g. no scheduler at --scheduler: a run that never started leaves nothing behind
        if not store.completed().any():
            _discard_unstarted(run)
        raise
    except KeyboardInterrupt:
        done = int(store.completed().sum())
        print(f"jaxbeam: interrupted: {done} of {store.n_chunks} chunks are saved in {store_path}; continue with "
              f"`{_resume_command()}`", file=sys.stderr)
        return 130
    except ChunkFailed as err:
        done = int(store.completed().sum())
        print(f"jaxbeam: error: sweep: {err}; {done} of {store.n_chunks} chunks are saved in {store_path} "
              "(rerun with --resume to compute the rest)", file=sys.stderr)
        return 1
    except StoreWriteError as err:
        done = int(store.completed().sum())
        print(f"jaxbeam: error: cannot write the sweep's results: {err.strerror or err}"
              f"{' (' + str(err.filename) + ')' if err.filename else ''}; {done} of {store.n_chunks} chunks are "
              f"saved in {store_path}; free space and rerun with --resume", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    for r in stats.get("retried", []):
        print(f"jaxbeam: note: sweep: chunk {r['chunk']} was computed again ({r['why']})", file=sys.stderr)
    counts = store.status_counts() if "status" in layout else None
    if counts is not None:
        if counts.get("ok", 0) != n:
            print(f"jaxbeam: warning: sweep: {', '.join(f'{v:,} {k}' for k, v in counts.items() if v)} of {n:,} "
                  "designs (status column; invalid_reason says why)", file=sys.stderr)
        else:
            _say(args, f"all {n:,} designs ok")
    files = {"store": str(run.final_path("sweep.zarr"))}
    if cfg.track and "tracked_order" not in store.outputs:  # once: a resumed run may have done it already
        ds = store.dataset().load()
        if counts is not None and counts.get("invalid", 0):
            print("jaxbeam: warning: mode tracking skipped: invalid designs (NaN mode vectors) break the chain",
                  file=sys.stderr)
        else:
            perm = track_modes(ds["frequencies"].values, ds["mode_vectors"].values)
            # tracked_order is added only after the frequencies are reordered: its presence says they are
            store.replace_output("frequencies", np.take_along_axis(ds["frequencies"].values, perm, axis=1))
            store.add_output("tracked_order", perm, unit="-", dims=("mode",),
                             long_name="solver index of each tracked branch (eigenvector continuity)")
            _say(args, "modes tracked by eigenvector continuity (tracked_order holds the solver index of each branch)")
    if cfg.track and "mode_vectors" in store.outputs and "mode_vectors" not in cfg.output_keys:
        store.drop_output("mode_vectors")
    if small:
        export_csv(store, run.path("sweep.csv"))
        files["csv"] = str(run.final_path("sweep.csv"))
    else:
        _say(args, f"sweep.csv not written (~{csv_size / 2**30:.1f} GiB); read {files['store']} with xarray.open_zarr")
    if not args.no_plots and cfg.axes is not None and len(cfg.space.names) == 1:
        from .plots import plot_sweep_1d

        ds = store.dataset().load()
        res = {k: ds[k].values for k in store.outputs if k != "mode_vectors"}
        plot_sweep_1d(run.path("sweep.png"), cfg.space.variables[0], ds[cfg.space.names[0]].values, res)
        files["plot"] = str(run.final_path("sweep.png"))
    meta = provenance("jaxbeam sweep", model=cfg.model.model, n_terms=cfg.model.n_terms, theory=cfg.model.theory,
                      design=cfg.model.source,
                      sweep=str(args.sweep), designs=n, variables=list(cfg.space.names),
                      units=[v.unit for v in cfg.space.variables], fixed=dict(cfg.space.fixed),
                      outputs=list(cfg.output_keys), workers=workers, scheduler=scheduler, chunk=cfg.chunk,
                      spec_hash=digest,
                      **({"solver": cfg.model.solver_choice.as_table()} if cfg.model.piezo else {}),
                      chunks={"total": store.n_chunks, "computed_this_run": stats.get("computed", 0),
                              "resumed": stats.get("resumed", 0), "retried": stats.get("retried", [])},
                      wall_time_s=wall, compilations_per_chunk=stats.get("compilations", {}),
                      **({"status_counts": counts} if counts is not None else {}))
    meta["files"] = files
    store.consolidate()
    atomic_write_json(run.path("sweep.json"), meta)
    run.finish()
    if args.json:
        print(json.dumps(meta, allow_nan=False))
    _say(args, f"wrote {', '.join(files.values())} and {run.out / 'sweep.json'}"
         + (f" (previous run kept in {run.prev})" if run.prev is not None and run.prev.exists() else ""))
    return 0


def run_sensitivity(args) -> int:
    from jaxbeam.cli.main import discretisation_from_args, load_design_from_args
    from jaxbeam.provenance import provenance

    from .sensitivity import design_sensitivity

    d = load_design_from_args(args)
    disc = discretisation_from_args(args, d)
    tab = design_sensitivity(d, n_terms=disc.n_terms, n_modes=args.modes, model=disc.model,
                             variables=args.variables, solver=args.solver, theory=disc.theory)
    what = "frequencies (rad/s)" + (", damping factors and damped frequencies" if d.piezo is not None else "")
    tab = tab.select(outputs=args.outputs)
    if args.csv:
        print(tab.to_csv(), end="")
    elif args.json:
        out = tab.as_dict()
        out["provenance"] = provenance("jaxbeam sensitivity", model=disc.model, n_terms=disc.n_terms, design=d.source,
                                       theory=disc.theory,
                                       **({"solver": tab.solver} if tab.solver else {}))
        print(json.dumps(out))
    else:
        print(f"{d.source}: sensitivities of the {args.modes} lowest {what}; {disc.model} model, n_terms = {disc.n_terms}"
              + (f", {tab.solver} closed loop" if tab.solver else ""))
        print(tab.format())
    return 0


def register(sub) -> None:
    from jaxbeam.cli.main import ANGLE, COUNT, WORKERS, Number, add_theory_arg  # checked before any model is built

    p = sub.add_parser(
        "optimize", help="the main job: tailor ply angle and gains (default: diamond wing, max damping)",
        epilog="exit status: 0 when the optimum is successful (converged and feasible), 1 when it is not (infeasible "
               "constraints or targets, or no convergence: a warning line on stderr says why, also with --quiet), "
               "2 for bad input",
    )
    p.add_argument("problem", nargs="?", help="PROBLEM.toml (default: the built-in diamond-wing damping problem)")
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.add_argument("--workers", type=WORKERS, default=1,
                   help="worker processes for the scipy starts and the brute-force grid (default 1: in this process; "
                        "more: a local Dask cluster)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the starts and the grid on an existing Dask cluster (e.g. tcp://10.0.0.5:8786)")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run in OUT.partial/ (finished starts are kept; refused if the problem "
                        "changed)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace results of a different problem in --out (the old ones are kept as OUT.prev/)")
    p.add_argument("--force", action="store_true", help="allow --workers above the CPU core count")
    p.add_argument("--no-grid", action="store_true", help="skip the brute-force grid check and map")
    add_theory_arg(p)
    p.add_argument("--solver", choices=["reduced", "full"], default=None,
                   help="closed-loop solver (default [model] solver, else reduced: 2m + 4p states; full: 2N states)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--json", action="store_true", help="print report.json's object on stdout (implies --quiet)")
    p.set_defaults(func=run_optimize)

    p = sub.add_parser("sweep", help="batched design sweep (grid or Latin hypercube) to a Zarr store and CSV",
                       epilog="exit status: 0 done (or already complete with --resume), 1 a chunk failed after its "
                              "retries, 2 bad input or an output that cannot be written, 130 interrupted (every "
                              "finished chunk is kept: continue with --resume)")
    p.add_argument("sweep", help="SWEEP.toml")
    p.add_argument("--out", default="results-sweep", help="output folder (default results-sweep/)")
    p.add_argument("--workers", type=WORKERS, default=None,
                   help="override [run] workers (1: in this process; more: a local Dask cluster)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster (e.g. tcp://10.0.0.5:8786; overrides [run] scheduler)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep in OUT.partial/ (refused if "
                                                        "the sweep file changed)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace results of a different sweep in --out (the old ones are kept as OUT.prev/)")
    add_theory_arg(p)
    p.add_argument("--force", action="store_true", help="allow workers above the CPU core count (each is a ~500 MB "
                                                        "JAX process)")
    p.add_argument("--solver", choices=["reduced", "full"], default=None,
                   help="closed-loop solver (default [model] solver, else reduced: 2m + 4p states; full: 2N states)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--json", action="store_true", help="print sweep.json's object (provenance, status counts, files) "
                                                     "on stdout (implies --quiet)")
    p.set_defaults(func=run_sweep)

    p = sub.add_parser("sensitivity", help="d ln(omega) / d ln(x) of the lowest frequencies w.r.t. every design variable")
    p.add_argument("design", nargs="?", help="DESIGN.toml")
    p.add_argument("--example", choices=["box-beam", "diamond-wing"])
    p.add_argument("--ply-angle", type=ANGLE, default=None, metavar="DEG")
    p.add_argument("--n-terms", type=Number(int), default=None, help="Galerkin terms per field (default [analysis], else 10)")
    p.add_argument("--model", default=None, choices=["shearable", "unshearable", "extension-twist", "full"])
    add_theory_arg(p)
    p.add_argument("--modes", type=COUNT, default=4)
    p.add_argument("--solver", choices=["full", "reduced"], default=None,
                   help="closed-loop solver of the damping outputs (default: the design's [analysis] solver, else full)")
    p.add_argument("--variables", nargs="+", metavar="NAME",
                   help="variables to differentiate by (default every independent one; see `jaxbeam variables`)")
    p.add_argument("--outputs", nargs="+", metavar="NAME",
                   help="outputs shown: families (frequencies, damping, damped_frequencies) or labels (damping_1); "
                        "default all")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="strict JSON on stdout: values, jacobian, normalised, units")
    fmt.add_argument("--csv", action="store_true",
                     help="CSV on stdout: one row per variable, d ln y / d ln x and d y / d x per output")
    p.set_defaults(func=run_sensitivity)


def main(argv=None) -> int:  # pragma: no cover - convenience
    parser = argparse.ArgumentParser(prog="optimize")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
