"""Reports of an optimisation run: report.json, report.md and plots (matplotlib Figures, no backend chosen).

Plots: convergence history; the objective over the first two design variables (a brute-force grid
evaluated with :func:`optimize.sweep.evaluate`) with the optimum marked; for damping problems the
damping factor against K_v at the optimum and the tip impulse response before and after (when
:mod:`jaxbeam.control.response` is available).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from jaxbeam import status as design_status
from jaxbeam.io.atomic import atomic_write_json, atomic_write_text

from .callables import unwrap
from .drivers import OptimizeResult, Problem, evaluator, objective_terms


def physical_objective(problem: Problem, value: float) -> tuple[float, str, str]:
    """(value, sense, description) of the objective as a user reads it (a maximised damping factor is
    reported positive)."""
    o = problem.objective
    if getattr(o, "maximize", False):
        return -float(value), "maximize", o.describe()
    return float(value), "minimize", o.describe() if hasattr(o, "describe") else repr(o)


#: designs per compiled batch of the grid map and the damping-vs-K_v curve (one compiled function serves both)
GRID_CHUNK = 256


def grid_spec(problem: Problem):
    """The sweep of the problem's own variables behind the objective map and the damping-vs-K_v curve:
    outputs ``objective``, ``violation`` (max(g, 0) over the constraints) and, with piezo, ``damping``; one
    chunk size, so one compiled function (in this process or each worker) serves every use."""
    from .sweep import SweepSpec

    sp = problem.space
    keys = ("objective", "violation") + (("damping",) if getattr(unwrap(problem.model), "piezo", False) else ())
    return SweepSpec(GridObjective(problem), sp.names, keys, tuple(sp.fixed), chunk=GRID_CHUNK)


def grid_objective(problem: Problem, levels, workers: int = 1, progress: bool = False, stats: dict | None = None,
                   engine=None):
    """Brute-force map: (points, axes, objective, constraint violation, status) on a full-factorial grid of the
    design space (status: :mod:`jaxbeam.status` codes, zeros for a model without one); ``engine`` or ``workers``:
    where the chunks run (:func:`optimize.sweep.evaluate`)."""
    from .sweep import evaluate

    pts, axes = problem.space.grid(levels)
    out = evaluate(grid_spec(problem), pts, workers=workers, engine=engine, progress=progress, stats=stats)
    return pts, axes, out["objective"], out["violation"], out.get("status", np.zeros(len(pts), int))


def damping_vs_kv(problem: Problem, values: dict, kv_max: float | None = None, n: int = 60):
    """(K_v grid (n,) s, damping factors (n, n_frequencies), status (n,): :mod:`jaxbeam.status`) at ``values``
    with K_v swept on both channels,
    up to ``kv_max`` (default 3× the design's K_v, at least 0.2 s). Served by the grid's compiled function
    when ``kv`` is a variable of the problem; otherwise by a sweep of ``kv`` alone (one more compilation)."""
    from .sweep import SweepSpec, evaluate

    sp = problem.space
    kv_opt = next((float(values[k]) for k in ("kv", "kv_flap", "kv_chord") if k in values), None)
    kv_max = kv_max or max(3.0 * (kv_opt or 0.1), 0.2)
    kvs = np.linspace(0.0, kv_max, n)
    if "kv" in sp.names and not any(k in values for k in ("kv_flap", "kv_chord")):
        pts = np.tile([float(values[name]) for name in sp.names], (n, 1))
        pts[:, sp.names.index("kv")] = kvs
        out = evaluate(grid_spec(problem), pts)
    else:
        fixed = tuple((k, float(v)) for k, v in values.items() if not k.startswith("kv"))
        out = evaluate(SweepSpec(problem.model, ("kv",), ("damping",), fixed, chunk=GRID_CHUNK), kvs[:, None])
    return kvs, out["damping"], out.get("status", np.zeros(n, int))


@dataclasses.dataclass(frozen=True)
class GridObjective:
    """values → {objective, violation, damping (with piezo)} of a problem (a picklable value, for grid sweeps)."""

    problem: Problem

    def __call__(self, values):
        import jax
        import jax.numpy as jnp

        f, _, g, out = objective_terms(self.problem, values)
        res = {"objective": f, "violation": jnp.max(jax.nn.relu(g), initial=0.0)}
        for k in ("damping", "status"):
            if k in out:
                res[k] = out[k]
        return res


def _finite_or_none(o):
    """The report's JSON without NaN/inf (not JSON): a non-finite number becomes null."""
    if isinstance(o, float):
        return o if np.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite_or_none(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite_or_none(v) for v in o]
    return o


def _output_line(k, v) -> str:
    """One 'Outputs' bullet of report.md: status as its name, invalid reasons as text, numbers as arrays."""
    if k == "status":
        return f"- status: {', '.join(design_status.names(np.atleast_1d(v)))}"
    if k == "invalid_reason":
        why = design_status.reasons(int(np.max(v)))
        return f"- invalid_reason: {'; '.join(why) if why else 'none'}"
    return f"- {k}: {np.array2string(np.asarray(v), precision=6)}"


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot serialise {type(o).__name__}")


def write_report(
    out_dir, problem: Problem, result: OptimizeResult, *, grid=None, extra: dict | None = None, title: str = ""
) -> dict:
    """Write report.json and report.md to ``out_dir``; returns the JSON object."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    obj, sense, desc = physical_objective(problem, result.objective)
    obj0, _, _ = physical_objective(problem, result.initial_objective)
    rep = {
        "design": result.design,
        "objective": obj,
        "initial_objective": obj0,
        "sense": sense,
        "objective_description": desc,
        "success": bool(result.success),
        "message": result.message,
        "iterations": int(result.iterations),
        "evaluations": int(result.evaluations),
        "driver": result.driver,
        "constraint_violation": result.constraint_violation,
        "initial_design": problem.space.as_dict(problem.space.initial),
        "initial_outputs": {k: v.tolist() for k, v in evaluator(problem)(problem.space.initial).outputs.items()},
        "outputs": {k: np.asarray(v).tolist() for k, v in (result.outputs or {}).items()},
        "wall_time_s": result.wall_time_s,
    }
    rep["history"] = [physical_objective(problem, h)[0] for h in result.history]
    if result.starts is not None:
        # driver values are minimised internally; every objective in the report has the user's sign
        rep["starts"] = [{**s, "objective": physical_objective(problem, s["objective"])[0],
                          **({"penalised": float(s["penalised"])} if "penalised" in s else {})} for s in result.starts]
        rep["totals"] = {
            "starts": len(result.starts),
            "iterations": int(sum(s.get("iterations", 0) for s in result.starts)),
            "evaluations": int(sum(s.get("evaluations", 0) for s in result.starts)),
        }
    if grid is not None:
        rep["grid_check"] = {**grid, "best_objective": physical_objective(problem, grid["best_objective"])[0]}
    if extra:
        rep.update(extra)
    rep = _finite_or_none(json.loads(json.dumps(rep, default=_json_default)))
    atomic_write_json(out / "report.json", rep)
    lines = [f"# {title or 'jaxbeam optimisation report'}", "", f"**Problem.** {problem.describe()}", ""]
    lines += [f"**Result.** {'success' if result.success else 'NOT successful'}: {result.message}", ""]
    lines += ["| variable | initial | optimum | unit |", "|---|---|---|---|"]
    for v in problem.space.variables:
        lines.append(f"| {v.name} | {rep['initial_design'][v.name]:.6g} | {result.design[v.name]:.6g} | {v.unit} |")
    gain = obj - obj0
    lines += ["", f"Objective ({sense}): {desc}", "",
              f"- initial: {obj0:.6g}", f"- optimum: {obj:.6g} (change {gain:+.6g}"
              + (f", {100 * gain / abs(obj0):+.1f} %" if obj0 else "") + ")",
              f"- {result.iterations} iterations, {result.evaluations} evaluations, driver {result.driver}, "
              f"{result.wall_time_s:.1f} s"]
    e0 = evaluator(problem)(problem.space.initial)
    g0 = e0.constraints
    if g0.size and np.max(g0) > problem.constraint_tol:
        lines += ["", "The initial design violates: " + "; ".join(
            c.describe() for c, g in zip(problem.constraints, g0) if g > problem.constraint_tol
        ) + " — the optimum is both better and feasible."]
    if grid is not None:
        lines += ["", "**Brute-force check.** " + grid["summary"]]
    out0 = e0.outputs
    lines += ["", "Outputs at the initial design:", ""]
    lines += [_output_line(k, v) for k, v in out0.items()]
    if result.outputs:
        lines += ["", "Outputs at the optimum:", ""]
        lines += [_output_line(k, v) for k, v in result.outputs.items()]
    for name in ("convergence.png", "objective_map.png", "damping_vs_kv.png", "impulse_response.png"):
        if (out / name).exists():
            lines += ["", f"![{name}]({name})"]
    atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
    return rep


def plot_convergence(path, result: OptimizeResult, problem: Problem, *, ax=None):
    """The objective per iteration as the user reads it (:func:`optimize.plots.objective_quantity`: the
    physical quantity with its unit, the sign the report prints), feasible iterates filled, infeasible ones
    (a constraint violated beyond ``constraint_tol``, or an invalid design) hollow grey, and the reported optimum
    starred with a dotted line at its value. Feasibility needs the design per iterate (``result.history_x``);
    without it the title says it is not recorded. Returns the Figure (saved to ``path`` if given)."""
    from matplotlib.ticker import MaxNLocator

    from jaxbeam.plotting import new_axes, save

    from .plots import iterate_history, objective_quantity

    label, quantity = objective_quantity(problem)
    h, feasible, physical = iterate_history(problem, result)
    if not physical:
        label = "driver objective (normalised) [–]"
    best = quantity(result.objective, result.outputs) if physical else float(result.objective)
    fig, ax = new_axes(ax, figsize=(6.0, 3.9))
    it = np.arange(1, h.size + 1)
    ax.plot(it, h, "-", color="0.6", lw=1, zorder=1)
    if feasible is None:
        ax.plot(it, h, "o", color="tab:blue", ms=4, label="iterate (feasibility not recorded)", zorder=2)
    else:
        ax.plot(it[feasible], h[feasible], "o", color="tab:blue", ms=4, label="feasible iterate", zorder=2)
        if np.any(~feasible):
            ax.plot(it[~feasible], h[~feasible], "o", mfc="none", mec="0.45", mew=1.2, ms=6,
                    label="infeasible iterate", zorder=2)
    if np.isfinite(best):
        ax.axhline(best, color="tab:red", ls=":", lw=1)
        ax.plot([max(h.size, 1)], [best], "*", color="tab:red", mec="k", ms=13, clip_on=False, zorder=3,
                label=f"reported optimum: {best:.4g} {label.rpartition('[')[2].rstrip(']')}".rstrip()
                + ("" if result.success else " (NOT successful)"))
    target = getattr(problem.objective, "target", None)
    if physical and type(problem.objective).__name__ == "TipTwistTarget" and target is not None:
        ax.axhline(float(target), color="k", ls="--", lw=1, label=f"target {float(target):.4g} rad")
    sense = "maximised" if getattr(problem.objective, "maximize", False) else "minimised"
    if physical and type(problem.objective).__name__ == "TipTwistTarget":
        sense = "placed at the target"
    ax.set_xlabel("iteration")
    ax.set_ylabel(label, fontsize=8 if len(label) > 40 else 10)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.margins(x=0.04, y=0.08)
    starts = f", best of {len(result.starts)} starts" if result.starts else ""
    ax.set_title(f"convergence ({result.driver}{starts}; {sense})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return save(fig, path)


def plot_objective_map(path, problem: Problem, axes, values, violation, result: OptimizeResult, grid_best, status=None,
                       *, ax=None):
    """The objective over the grid (1-D: a curve; 2-D: filled contours), infeasible points hatched, the closed
    loop's unstable region outlined in red and its invalid points (NaN objective) left blank and outlined grey;
    the gradient optimum (red star) and the best feasible grid point (black-edged white cross) drawn unclipped
    on top. Returns the Figure (saved to ``path`` if given)."""
    from jaxbeam.plotting import new_axes, save

    from .plots import objective_quantity

    label, _ = objective_quantity(problem)
    if type(problem.objective).__name__ == "TipTwistTarget":  # the grid holds the driver's residual, not φ
        label = "driver objective ((φ − φ*)/s)² [–]"
    sp = problem.space
    fig, ax = new_axes(ax, figsize=(6.4, 4.6))
    star = dict(marker="*", color="tab:red", mec="k", mew=0.8, ms=15, ls="none", clip_on=False, zorder=5)
    cross = dict(marker="X", color="w", mec="k", mew=1.2, ms=10, ls="none", clip_on=False, zorder=4)
    if sp.size == 1:
        Z1 = np.array([physical_objective(problem, v)[0] for v in values])
        ax.plot(axes[0], Z1, label="objective")
        V1 = np.asarray(violation)
        if np.any(V1 > problem.constraint_tol):
            bad = np.where(V1 > problem.constraint_tol, Z1, np.nan)
            ax.plot(axes[0], bad, "o", mfc="none", mec="0.45", ms=4, label="infeasible")
        ax.axvline(result.x[0], color="tab:red", ls="--", lw=1)
        ax.plot([result.x[0]], [physical_objective(problem, result.objective)[0]], label="optimum (gradient)", **star)
        gb = float(np.ravel(grid_best)[0])
        ax.plot([gb], [Z1[int(np.argmin(np.abs(np.asarray(axes[0]) - gb)))]], label="best grid point", **cross)
        ax.set_xlabel(f"{sp.names[0]} [{sp.variables[0].unit}]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.margins(x=0.03, y=0.08)
        if status is not None:
            from jaxbeam.plotting import shade_status

            shade_status(ax, axes[0], status)
    else:
        Z = np.array([physical_objective(problem, v)[0] for v in values]).reshape(len(axes[0]), len(axes[1]), -1)[..., 0]
        V = np.asarray(violation).reshape(Z.shape)
        cs = ax.contourf(axes[1], axes[0], Z, levels=30, cmap="viridis")
        fig.colorbar(cs, ax=ax, label=label)
        if np.any(V > problem.constraint_tol):
            bad = (V > problem.constraint_tol).astype(float)
            ax.contourf(axes[1], axes[0], bad, levels=[0.5, 1.5], colors="none", hatches=["///"])
            cs_b = ax.contour(axes[1], axes[0], bad, levels=[0.5], colors="k", linewidths=1.2)
            names = "; ".join(c.describe() for c in problem.constraints)
            ax.clabel(cs_b, fmt={0.5: f"constraint: {names}"}, fontsize=7)
        if status is not None:
            St = np.asarray(status).reshape(Z.shape)
            for code, color, text in ((1, "tab:red", "unstable"), (2, "0.4", "invalid")):
                if np.any(St == code):
                    region = (St == code).astype(float)
                    ax.contourf(axes[1], axes[0], region, levels=[0.5, 1.5], colors="none", hatches=["xx"])
                    cs_s = ax.contour(axes[1], axes[0], region, levels=[0.5], colors=color, linewidths=1.4)
                    ax.clabel(cs_s, fmt={0.5: text}, fontsize=7)
        ax.plot([result.x[1]], [result.x[0]], label="optimum (gradient)", **star)
        ax.plot([grid_best[1]], [grid_best[0]], label="best feasible grid point", **cross)
        ax.set_xlabel(f"{sp.names[1]} [{sp.variables[1].unit}]")
        ax.set_ylabel(f"{sp.names[0]} [{sp.variables[0].unit}]")
        ax.set_title("objective map (hatched: infeasible" + (", outlined: unstable/invalid)" if status is not None
                                                              and np.any(np.asarray(status) != 0) else ")"), fontsize=10)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.9)
    return save(fig, path)
