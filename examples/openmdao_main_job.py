"""The main job of ``jaxbeam optimize`` as an OpenMDAO model, solved by OpenMDAO's ScipyOptimizeDriver.

The built-in problem ``optimize/problems/default.toml``: the thesis's diamond wing (sec. 3.4) with its default PZT-4
layout; variables the CUS ply angle θ (0..45 deg) and the velocity gain K_v of both channels (0..0.2 s); objective the
smooth minimum (τ = 1e-4) of the damping factors of modes 1-2, maximised; subject to ω1 >= 175 rad/s. The model is
one :class:`optimize.openmdao.WingComponent` (exact JAX partials) built from that file exactly as
``jaxbeam optimize`` builds its model; the objective output is jaxbeam's own (``optimize.objectives``: −smin_τ ξ);
the constraint is ``wing.frequencies[0] >= 175`` rad/s; design variables and responses are scaled by
:func:`optimize.openmdao.recommended_scaling` (θ and K_v onto [0, 1], ω1 by its floor).

Run ``python examples/openmdao_main_job.py`` (needs ``pip install 'jaxbeam[openmdao]'``). It prints the optimum and
writes nothing into the working directory: OpenMDAO's work directory is a temporary folder, removed afterwards,
unless ``--out DIR`` is given, where ``optimum.json`` (and OpenMDAO's own output folder) are written.
``--problem PROBLEM.toml`` runs another problem file the same way.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

import jaxbeam  # noqa: F401  (before JAX: float64, the compilation cache, one BLAS thread)


def build(problem=None, *, optimizer: str | None = None, maxiter: int | None = None, tol: float = 1e-10,
          scaling: bool = True):
    """The OpenMDAO problem (not yet set up) of ``problem`` (a PROBLEM.toml path, ``None`` for the main job, or
    a loaded :class:`~optimize.config.ProblemConfig`):
    a ``wing`` :class:`~optimize.openmdao.WingComponent`, its design variables, objective and constraints
    (:func:`~optimize.openmdao.declare_problem`), and a ScipyOptimizeDriver (``optimizer``: ``"SLSQP"`` or
    ``"trust-constr"``; ``maxiter`` per start, default the problem's ``[driver] steps``; ``tol`` as jaxbeam's
    scipy drivers). Returns ``(om_problem, component)``."""
    import openmdao.api as om

    from optimize.openmdao import declare_problem, load, wing_component

    cfg = problem if hasattr(problem, "driver") else load(problem)
    maxiter = cfg.driver.steps if maxiter is None else maxiter
    optimizer = optimizer or default_optimizer(cfg)
    comp = wing_component(cfg)
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("wing", comp)
    declare_problem(prob.model, comp, "wing", scaling=scaling)
    prob.driver = om.ScipyOptimizeDriver(optimizer=optimizer, maxiter=maxiter, tol=tol, disp=False)
    return prob, comp


def default_optimizer(cfg) -> str:
    """The problem's ``[driver] method`` when ScipyOptimizeDriver has it with constraints (``scipy:SLSQP``,
    ``scipy:trust-constr``), else SLSQP."""
    kind, _, method = cfg.driver.method.partition(":")
    return method if kind == "scipy" and method in ("SLSQP", "trust-constr") else "SLSQP"


def starts(spec, n_starts: int, seed: int):
    """The start designs of ``jaxbeam optimize``'s scipy multi-start: the problem's initial design, then
    ``n_starts - 1`` Latin-hypercube points (``[driver] seed``): the same starts, in the same order."""
    sp = spec.problem.space
    xs = [sp.initial] + list(sp.latin_hypercube(n_starts - 1, seed=seed)) if n_starts > 1 else [sp.initial]
    return [dict(zip(sp.names, map(float, x))) for x in xs]


def _run_one(prob, comp, x0: dict) -> dict:
    for n, v in x0.items():
        prob.set_val(f"wing.{n}", v)
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):  # ScipyOptimizeDriver prints "Optimization FAILED." itself
        prob.run_driver()
    spec = comp.spec
    maximize = bool(getattr(spec.problem.objective, "maximize", False))
    f = float(prob.get_val("wing.objective")[0])
    sr = getattr(prob.driver, "_scipy_optimize_result", None) or {}
    out = {
        "start": x0,
        "design": {n: float(prob.get_val(f"wing.{n}")[0]) for n in spec.inputs},
        "objective": -f if maximize else f,
        "minimized_objective": f,
        "sense": "maximize" if maximize else "minimize",
        "frequencies_rad_s": prob.get_val("wing.frequencies").tolist(),
        "mass_kg": float(prob.get_val("wing.mass")[0]),
        "success": bool(prob.driver.result.success),
        "message": str(sr.get("message", "")),
        "model_evaluations": int(prob.driver.result.model_evals),
        "iterations": int(sr.get("nit", -1)),
        "wall_time_s": time.perf_counter() - t0,
    }
    if spec.model.piezo:
        out["damping"] = prob.get_val("wing.damping").tolist()
    if spec.problem.constraints:
        g = prob.get_val("wing.constraints")
        out["constraints"] = g.tolist()
        out["success"] = out["success"] and float(max(g)) <= spec.problem.constraint_tol  # jaxbeam's feasibility
    return out


def solve(problem=None, *, n_starts: int | None = None, seed: int | None = None, **kw) -> dict:
    """Build and set up the model, then run the driver from every start of :func:`starts` (``n_starts`` and
    ``seed`` default to the problem's ``[driver]``, as ``jaxbeam optimize``) and keep the best successful,
    feasible end point, as ``jaxbeam optimize`` does. Returns it as a dict: ``design`` (name → value, SI / deg),
    ``objective`` (the quantity as jaxbeam reports it: maximised ones positive), ``frequencies_rad_s``,
    ``damping``, ``mass_kg``, ``constraints`` (g <= 0), ``success``, ``message``, ``iterations`` (the optimizer's),
    ``model_evaluations``, ``wall_time_s`` of that start, plus ``runs`` (every start's) and ``total_wall_time_s``
    (set-up and compilation included)."""
    from optimize.openmdao import load

    t0 = time.perf_counter()
    cfg = problem if hasattr(problem, "driver") else load(problem)
    prob, comp = build(cfg, **kw)
    prob.setup()
    n = cfg.driver.n_starts if n_starts is None else n_starts
    runs = [_run_one(prob, comp, x0) for x0 in starts(comp.spec, n, cfg.driver.seed if seed is None else seed)]
    prob.cleanup()
    ok = [r for r in runs if r["success"]]
    best = min(ok or runs, key=lambda r: r["minimized_objective"])
    return {**best, "optimizer": prob.driver.options["optimizer"], "best_start": runs.index(best) + 1, "runs": runs,
            "total_wall_time_s": time.perf_counter() - t0}


def _fmt(design: dict) -> str:
    return ", ".join(f"{k} = {v:.6f}" for k, v in design.items())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problem", default=None, help="PROBLEM.toml (default: the built-in main job)")
    ap.add_argument("--optimizer", default=None, choices=("SLSQP", "trust-constr"),
                    help="default: the problem's [driver] method where it is one of these (the main job: trust-constr)")
    ap.add_argument("--no-scaling", action="store_true", help="no ref/ref0 (to see why scaling matters)")
    ap.add_argument("--maxiter", type=int, default=None, help="per start (default: the problem's [driver] steps)")
    ap.add_argument("--starts", type=int, default=None, help="multi-start count (default: [driver] n_starts)")
    ap.add_argument("--out", default=None, help="write optimum.json and OpenMDAO's files here (default: nothing)")
    args = ap.parse_args(argv)
    # at the main job's initial design (theta = 0) d omega_1 / d(theta, K_v) = 0: OpenMDAO warns that the frequency
    # floor "cannot be impacted"; the start's own line below says how it ended
    warnings.filterwarnings("ignore", message=r"\s*The following constraints or objectives cannot be impacted")
    before = os.environ.get("OPENMDAO_WORKDIR")
    with tempfile.TemporaryDirectory(prefix="jaxbeam-openmdao-") as tmp:
        work = Path(args.out) if args.out else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        os.environ["OPENMDAO_WORKDIR"] = str(work.resolve())  # OpenMDAO's output folders go here, not into the cwd
        try:
            res = solve(args.problem, optimizer=args.optimizer, maxiter=args.maxiter, n_starts=args.starts,
                        scaling=not args.no_scaling)
        finally:
            if before is None:
                os.environ.pop("OPENMDAO_WORKDIR", None)
            else:
                os.environ["OPENMDAO_WORKDIR"] = before
    for k, r in enumerate(res["runs"]):
        print(f"  start {k + 1}/{len(res['runs'])} from {_fmt(r['start'])}: objective {r['objective']:.8f} at "
              f"{_fmt(r['design'])}, {r['iterations']} iterations" + ("" if r["success"] else f" (not successful: "
              f"{r['message'] or 'infeasible'})"))
    print(f"OpenMDAO ScipyOptimizeDriver ({res['optimizer']}), best of {len(res['runs'])} starts (start "
          f"{res['best_start']}): {'success' if res['success'] else 'FAILED'}: {res['message']}")
    print(f"  optimum: {_fmt(res['design'])}")
    print(f"  objective ({res['sense']}d): {res['objective']:.8f}")
    print(f"  frequencies: {', '.join(f'{w:.4f}' for w in res['frequencies_rad_s'])} rad/s; mass {res['mass_kg']:.4f} kg")
    if "damping" in res:
        print(f"  damping factors: {', '.join(f'{x:.6f}' for x in res['damping'])}")
    print(f"  {res['iterations']} optimizer iterations, {res['model_evaluations']} model evaluations in that start; "
          f"{sum(r['model_evaluations'] for r in res['runs'])} in all; {res['total_wall_time_s']:.1f} s in all")
    if args.out:
        (Path(args.out) / "optimum.json").write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {Path(args.out) / 'optimum.json'}")
    return 0 if res["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
