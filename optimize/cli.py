"""Command-line front end of :mod:`optimize` (registered into ``jaxbeam``'s parser): ``optimize``,
``sweep`` and ``sensitivity``. No numerics here: every number comes from the library."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from importlib import resources
from pathlib import Path

import numpy as np


def _say(args, text):
    if not getattr(args, "quiet", False):
        print(text, flush=True)


def default_problem_path() -> Path:
    return Path(str(resources.files("optimize").joinpath("problems", "default.toml")))


def run_optimize(args) -> int:
    import time

    from jaxbeam.provenance import provenance

    from .config import check_workers, load_problem
    from .drivers import minimize_optax, minimize_scipy
    from .report import grid_objective, physical_objective, plot_convergence, plot_objective_map, write_report

    t_run = time.perf_counter()
    if args.json:  # stdout is the report's JSON alone; warnings stay on stderr
        args.quiet = True
    check_workers("--workers", args.workers, args.force)
    path = Path(args.problem) if args.problem else default_problem_path()
    cfg = _with_overrides(load_problem(path), getattr(args, "solver", None), getattr(args, "theory", None))
    prob, drv = cfg.problem, cfg.driver
    out = Path(args.out)
    _say(args, f"problem: {path if args.problem else 'built-in default (' + str(path.name) + ')'}")
    _say(args, prob.describe())
    _say(args, f"variables: {', '.join(f'{v.name} in [{v.lower:g}, {v.upper:g}] {v.unit}' for v in prob.space.variables)}")
    _say(args, f"model: {cfg.model.model}, n_terms = {cfg.model.n_terms}, {cfg.model.theory} section" + (f", {_solver_text(cfg.model)}" if cfg.model.piezo else ""))
    kind, method = drv.method.split(":")
    verbose = not args.quiet
    if kind == "scipy":
        res = minimize_scipy(prob, method, maxiter=drv.steps, verbose=verbose)
        entry = lambda r: {"x": r.x.tolist(), "objective": r.objective, "success": r.success,  # noqa: E731
                           "iterations": r.iterations, "evaluations": r.evaluations, "wall_time_s": r.wall_time_s}
        if drv.n_starts > 1:
            # multi-start for scipy: the initial design, then Latin-hypercube starts; best feasible result kept
            starts = [entry(res)]
            for k, x0 in enumerate(prob.space.latin_hypercube(drv.n_starts - 1, seed=drv.seed)):
                r = minimize_scipy(prob, method, x0=x0, maxiter=drv.steps)
                starts.append(entry(r))
                _say(args, f"  start {k + 2}/{drv.n_starts}: objective {r.physical(r.objective):.6g} at "
                     f"{np.round(r.x, 5).tolist()}" + ("" if r.success else f" ({r.message})"))
                if r.success and (not res.success or r.objective < res.objective):
                    res = r
            res.starts = starts
    else:
        res = minimize_optax(prob, method, n_starts=drv.n_starts, steps=drv.steps, learning_rate=drv.learning_rate,
                             seed=drv.seed, verbose=verbose)
    _say(args, res.summary())

    grid = None
    if cfg.grid_levels is not None and not args.no_grid:
        _say(args, f"brute-force grid {'x'.join(map(str, cfg.grid_levels))} for the check and the objective map …")
        grid_stats: dict = {}
        pts, axes, vals, viol, grid_status = grid_objective(prob, cfg.grid_levels, workers=args.workers,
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
                "compilations_per_chunk": grid_stats.get("compilations", {})}
    notes = _optimum_closed_loop(cfg, res) if cfg.model.piezo else {}
    labels = notes.pop("mode_labels", None)
    out.mkdir(parents=True, exist_ok=True)
    if not args.no_plots:
        plot_convergence(out / "convergence.png", res, prob)
        if grid is not None:
            plot_objective_map(out / "objective_map.png", prob, axes, vals, viol, res, pts[k], status=grid_status)
        _damping_plots(out, cfg, res, args, labels)
    optimum = write_optimum(out / "optimum.toml", cfg, res)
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
    rep = write_report(out, prob, res, grid=grid, title="jaxbeam optimize", extra=extra)
    if args.json:
        print(json.dumps(rep, allow_nan=False))
    num = lambda v: "nan" if v is None else f"{v:.6g}"  # noqa: E731  (report.json writes NaN as null)
    _say(args, f"optimum: {json.dumps(rep['design'])}; objective {num(rep['objective'])} ({rep['sense']}), "
               f"initial {num(rep['initial_objective'])}")
    _say(args, f"wrote {out / 'report.json'}, {out / 'report.md'}, {optimum}" + ("" if args.no_plots else " and plots"))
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
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(head + tomli_w.dumps(table))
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
    import dataclasses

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


def run_sweep(args) -> int:
    from .config import check_workers, load_sweep
    from .sweep import SweepSpec, evaluate, save_csv, save_npz, track_modes

    if args.workers is not None:
        check_workers("--workers", args.workers, args.force)
    # [run] workers is checked unless --workers replaces it
    cfg = _with_overrides(load_sweep(args.sweep, force=args.force or args.workers is not None),
                          getattr(args, "solver", None), getattr(args, "theory", None))
    workers = args.workers or cfg.workers
    if args.json:  # stdout is sweep.json's object alone
        args.quiet = True
    _say(args, f"sweep: {cfg.samples.shape[0]} designs over {', '.join(cfg.space.names)}; chunk {cfg.chunk}, {workers} worker(s)"
         + (f"; {_solver_text(cfg.model)}" if cfg.model.piezo else ""))
    keys = cfg.output_keys + (("mode_vectors",) if cfg.track and "mode_vectors" not in cfg.output_keys else ())
    spec = SweepSpec(cfg.model, cfg.space.names, keys, cfg.space.fixed, chunk=cfg.chunk)
    stats: dict = {}
    res = evaluate(spec, cfg.samples, workers=workers, progress=not args.quiet, stats=stats)
    from jaxbeam import status as design_status

    status, reason = res.get("status"), res.get("invalid_reason")
    if status is not None and not design_status.warn(status, reason):  # one warning line when any is not ok
        _say(args, design_status.summary(status, reason))
    if cfg.track and status is not None and np.any(status == design_status.INVALID):
        cfg = dataclasses.replace(cfg, track=False)
        print("jaxbeam: warning: mode tracking skipped: invalid designs (NaN mode vectors) break the chain",
              file=sys.stderr)
    if cfg.track:
        perm = track_modes(res["frequencies"], res["mode_vectors"])
        res["frequencies"] = np.take_along_axis(res["frequencies"], perm, axis=1)
        res["tracked_order"] = perm
        _say(args, "modes tracked by eigenvector continuity (tracked_order holds the solver index of each branch)")
    if "mode_vectors" not in cfg.output_keys:
        res.pop("mode_vectors", None)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    save_csv(out / "sweep.csv", cfg.space.names, cfg.samples, res)
    save_npz(out / "sweep.npz", cfg.space.names, cfg.samples, res)
    if not args.no_plots and cfg.axes is not None and len(cfg.space.names) == 1:
        from .plots import plot_sweep_1d

        plot_sweep_1d(out / "sweep.png", cfg.space.variables[0], cfg.samples[:, 0], res)
    from jaxbeam.provenance import provenance

    meta = provenance("jaxbeam sweep", model=cfg.model.model, n_terms=cfg.model.n_terms, theory=cfg.model.theory,
                      design=cfg.model.source,
                      sweep=str(args.sweep), designs=int(cfg.samples.shape[0]), variables=list(cfg.space.names),
                      units=[v.unit for v in cfg.space.variables], fixed=dict(cfg.space.fixed),
                      outputs=list(cfg.output_keys), workers=workers, chunk=cfg.chunk,
                      **({"solver": cfg.model.solver_choice.as_table()} if cfg.model.piezo else {}),
                      compilations_per_chunk=stats.get("compilations", {}),
                      **({"status_counts": design_status.counts(status)} if status is not None else {}))
    meta["files"] = {"csv": str(out / "sweep.csv"), "npz": str(out / "sweep.npz")}
    (out / "sweep.json").write_text(json.dumps(meta, indent=2, allow_nan=False))
    if args.json:
        print(json.dumps(meta, allow_nan=False))
    _say(args, f"wrote {out / 'sweep.csv'}, {out / 'sweep.npz'} and {out / 'sweep.json'}")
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
    p.add_argument("--workers", type=WORKERS, default=1, help="worker processes for the brute-force grid (default 1)")
    p.add_argument("--force", action="store_true", help="allow --workers above the CPU core count")
    p.add_argument("--no-grid", action="store_true", help="skip the brute-force grid check and map")
    add_theory_arg(p)
    p.add_argument("--solver", choices=["reduced", "full"], default=None,
                   help="closed-loop solver (default [model] solver, else reduced: 2m + 4p states; full: 2N states)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--json", action="store_true", help="print report.json's object on stdout (implies --quiet)")
    p.set_defaults(func=run_optimize)

    p = sub.add_parser("sweep", help="batched design sweep (grid or Latin hypercube) to CSV/NPZ")
    p.add_argument("sweep", help="SWEEP.toml")
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.add_argument("--workers", type=WORKERS, default=None, help="override [run] workers")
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
