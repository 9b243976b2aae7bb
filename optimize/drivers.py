"""Optimisation drivers: scipy.optimize (L-BFGS-B, SLSQP, trust-constr) and optax (adam, lbfgs) with
multi-start by vmap, all fed by JAX gradients, returning a typed :class:`OptimizeResult`.

A :class:`Problem` = design space + model (values → outputs) + objective (minimised) + constraints
(g ≤ 0). Drivers work in normalised coordinates t = (x − ℓ)/(h − ℓ) ∈ [0, 1] (scipy, bounds enforced)
or in the unbounded u of :meth:`~optimize.space.DesignSpace.decode` (optax). Where a driver has no
constraint handling (L-BFGS-B, optax), constraints enter as a quadratic penalty
``penalty · Σ max(g, 0)²`` and the result reports the remaining violation; ``success`` is only claimed
when the optimiser converged, every constraint holds to ``constraint_tol`` and, for placement problems
(``target_tolerance`` set), every placement residual is within it.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam import status as design_status
from jaxbeam.status import INVALID, OK, UNSTABLE

from .callables import as_value
from .space import DesignSpace


@dataclasses.dataclass(frozen=True)
class Problem:
    """A design problem (hashable: its compiled functions are cached per problem).

    Attributes:
        space: the design variables.
        model: values (name → scalar) → outputs dict (e.g. a ``WingModel``; a bound method is turned into a
            value-hashable :class:`~optimize.callables.Method`).
        objective: ``objective(outputs, values)`` → scalar, minimised.
        constraints: each ``c(outputs, values)`` → scalar g, feasible when g ≤ 0.
        penalty: weight of the quadratic constraint penalty for drivers without constraints.
        target_tolerance: for a placement objective with ``residuals``: success needs max |residual| ≤ it.
        constraint_tol: feasibility tolerance on g.
    """

    space: DesignSpace
    model: Callable
    objective: Callable
    constraints: tuple = ()
    penalty: float = 1e3
    target_tolerance: float | None = None
    constraint_tol: float = 1e-6

    def __post_init__(self):
        object.__setattr__(self, "model", as_value(self.model))  # a value: compiled functions are found again

    def describe(self) -> str:
        lines = [self.objective.describe() if hasattr(self.objective, "describe") else repr(self.objective)]
        lines += ["subject to " + (c.describe() if hasattr(c, "describe") else repr(c)) for c in self.constraints]
        return "\n".join(lines)


@dataclasses.dataclass
class OptimizeResult:
    """Outcome of a driver.

    Attributes:
        design: variable name → optimum value (SI / degrees).
        x: optimum design vector; objective: its objective; initial_objective: at the start design.
        success, message: whether the driver converged to a feasible design, and why or why not.
        iterations, evaluations: driver iterations; objective+gradient evaluations.
        history: objective per iteration (best start for multi-start), as the driver sees it.
        history_x: the design vector (SI / degrees) of each ``history`` entry, for plots that evaluate the
            physical objective and feasibility per iterate (``None`` when not recorded).
        constraint_violation: max(g, 0) over constraints at the optimum.
        residuals: placement residuals at the optimum (placement problems).
        starts: for multi-start drivers, (x, objective) of every start's end point.
        outputs: model outputs at the optimum (numpy).
        driver: which driver/method ran; wall_time_s: seconds.
    """

    design: dict
    x: np.ndarray
    objective: float
    initial_objective: float
    success: bool
    message: str
    iterations: int
    evaluations: int
    history: list
    constraint_violation: float = 0.0
    residuals: list | None = None
    starts: list | None = None
    outputs: dict | None = None
    driver: str = ""
    wall_time_s: float = 0.0
    maximize: bool = False
    history_x: list | None = None

    def physical(self, value: float) -> float:
        """A driver objective value as the user reads it (a maximised quantity positive)."""
        return -float(value) if self.maximize else float(value)

    def summary(self) -> str:
        d = ", ".join(f"{k} = {v:.6g}" for k, v in self.design.items())
        sense = "maximised" if self.maximize else "minimised"
        return (
            f"{self.driver}: {'success' if self.success else 'FAILED'} — {self.message}\n"
            f"  design: {d}\n  objective ({sense}) {self.physical(self.objective):.8g} "
            f"(initial {self.physical(self.initial_objective):.8g}), "
            f"{self.iterations} iterations, {self.evaluations} evaluations, {self.wall_time_s:.1f} s"
        )


# --- compiled functions (cached per problem) ---------------------------------------------------------


@lru_cache(maxsize=64)
def compiled(problem: Problem):
    """The one compiled function of the scipy drivers and the reports: design vector x →
    :class:`Evaluation` arrays (objective, penalised objective, constraints g, their Jacobians, and the
    outputs), by ``jax.jacfwd`` (few variables) or ``jax.jacrev`` (few scalars) of the stacked scalars
    [f, f + penalty Σ max(g, 0)², g₁ … g_c] with the outputs as auxiliary data. One trace and one XLA
    compilation serve scipy's ``fun``/``jac``, the constraints and their Jacobian, the history and the report."""
    def scalars(x):
        f, pen, g, out = objective_terms(problem, problem.space.values(x))
        s = jnp.concatenate([f[None], pen[None], g])
        return s, (s, out)

    n_scalars = 2 + len(problem.constraints)
    jac = jax.jacfwd if problem.space.size <= n_scalars else jax.jacrev

    def value_and_jacobian(x):
        J, (s, out) = jac(scalars, has_aux=True)(x)
        return s, J, out

    return jax.jit(value_and_jacobian)


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """One evaluation of a problem at a design vector x (numpy): ``objective``, ``penalised`` (objective +
    quadratic constraint penalty), ``constraints`` g (feasible ≤ 0), their gradients ``d_objective``,
    ``d_penalised`` (n,) and Jacobian ``d_constraints`` (c, n) with respect to x, and the model ``outputs``."""

    objective: float
    penalised: float
    constraints: np.ndarray
    d_objective: np.ndarray
    d_penalised: np.ndarray
    d_constraints: np.ndarray
    outputs: dict

    @property
    def violation(self) -> float:
        return float(np.max(np.maximum(self.constraints, 0.0))) if self.constraints.size else 0.0


class Evaluator:
    """Evaluations of a problem, remembered for the last ``size`` design vectors: scipy asks for the
    objective, its gradient, the constraints and their Jacobian at the same x, and the history and the
    report ask again; each distinct x is evaluated once (``evaluations`` counts them)."""

    def __init__(self, problem: Problem, size: int = 32):
        self.problem, self.size, self.evaluations = problem, size, 0
        self._memo: dict[bytes, Evaluation] = {}

    def __call__(self, x) -> Evaluation:
        x = np.ascontiguousarray(x, np.float64)
        key = x.tobytes()
        hit = self._memo.pop(key, None)
        if hit is None:
            s, J, out = jax.device_get(compiled(self.problem)(x))
            s, J = np.asarray(s), np.asarray(J)
            hit = Evaluation(float(s[0]), float(s[1]), s[2:], J[0], J[1], J[2:],
                             {k: np.asarray(v) for k, v in out.items()})
            self.evaluations += 1
            if len(self._memo) >= self.size:
                self._memo.pop(next(iter(self._memo)))
        self._memo[key] = hit  # most recent last
        return hit


@lru_cache(maxsize=64)
def evaluator(problem: Problem) -> Evaluator:
    """The shared :class:`Evaluator` of a problem (the driver's and the report's evaluations are one memo)."""
    return Evaluator(problem)


def _finish(problem, x, f0, converged, message, iterations, evaluations, history, driver, t0, starts=None,
            history_x=None):
    x = np.asarray(x, np.float64)
    e = evaluator(problem)(x)
    g = e.constraints
    violation = e.violation
    outputs = e.outputs
    residuals = None
    ok = bool(converged)
    msgs = [message]
    status = int(np.max(outputs["status"])) if "status" in outputs else OK
    if status == INVALID:
        ok = False
        why = "; ".join(design_status.reasons(int(np.max(outputs.get("invalid_reason", 0)))))
        msgs.append(f"infeasible: the design is invalid ({why or 'no reason recorded'}); its outputs are NaN")
    elif status == UNSTABLE:
        msgs.append("the closed loop is unstable at this design (max Re λ > 0)")
    if violation > problem.constraint_tol:
        ok = False
        names = [c.describe() for c, gi in zip(problem.constraints, g) if gi > problem.constraint_tol]
        msgs.append(f"infeasible: constraint(s) violated by up to {violation:.3g} ({'; '.join(names)})")
    if problem.target_tolerance is not None and hasattr(problem.objective, "residuals"):
        r = np.asarray(problem.objective.residuals(outputs))
        residuals = r.tolist()
        worst = float(np.max(np.abs(r)))
        if worst > problem.target_tolerance:
            ok = False
            msgs.append(
                f"infeasible target: placement residual {worst:.3g} exceeds tolerance {problem.target_tolerance:.3g} "
                "(the best achievable design within the bounds is returned)"
            )
        else:
            msgs.append(f"targets met to {worst:.2g} relative")
    return OptimizeResult(
        design=problem.space.as_dict(x), x=x, objective=e.objective, initial_objective=float(f0),
        success=ok, message="; ".join(msgs), iterations=int(iterations), evaluations=int(evaluations),
        history=[float(h) for h in history], constraint_violation=violation, residuals=residuals,
        starts=starts, outputs=outputs, driver=driver, wall_time_s=time.perf_counter() - t0,
        maximize=bool(getattr(problem.objective, "maximize", False)),
        history_x=None if history_x is None else [np.asarray(v, np.float64).tolist() for v in history_x],
    )


def _progress(verbose, text):
    if verbose:
        print(text, file=sys.stderr, flush=True)


# --- scipy ---------------------------------------------------------------------------------------------


def minimize_scipy(
    problem: Problem,
    method: str = "SLSQP",
    x0=None,
    *,
    maxiter: int = 200,
    tol: float = 1e-10,
    verbose: bool = False,
) -> OptimizeResult:
    """scipy.optimize.minimize in normalised coordinates with exact JAX gradients.

    ``method``: ``"L-BFGS-B"`` (bounds; constraints as penalty), ``"SLSQP"`` or ``"trust-constr"``
    (bounds and inequality constraints handled by scipy).
    """
    from scipy.optimize import Bounds, NonlinearConstraint, minimize

    if method not in ("L-BFGS-B", "SLSQP", "trust-constr"):
        raise ValueError(f"method={method!r}: choose 'L-BFGS-B', 'SLSQP' or 'trust-constr'")
    t_start = time.perf_counter()
    sp = problem.space
    ev = evaluator(problem)
    n_before = ev.evaluations
    lo, span = sp.lower, sp.upper - sp.lower
    x0 = sp.initial if x0 is None else sp.check(np.asarray(x0, np.float64))
    t0 = (x0 - lo) / span
    f0 = ev(sp.initial).objective
    penalised = method == "L-BFGS-B"
    history: list[float] = []
    history_x: list[np.ndarray] = []

    def at(t):
        return ev(lo + span * np.asarray(t, np.float64))

    def fun(t):
        e = at(t)
        return (e.penalised, e.d_penalised * span) if penalised else (e.objective, e.d_objective * span)

    def callback(*args):
        t = args[0] if not hasattr(args[0], "x") else args[0].x
        history.append(at(t).objective)  # scipy evaluated its iterate: a memo hit, no extra evaluation
        history_x.append(lo + span * np.asarray(t, np.float64))
        if verbose and len(history) % 10 == 0:
            _progress(verbose, f"  {method} iteration {len(history)}: objective {history[-1]:.8g}")

    constraints = ()
    if problem.constraints and method != "L-BFGS-B":
        constraints = NonlinearConstraint(
            lambda t: at(t).constraints, -np.inf, 0.0, jac=lambda t: at(t).d_constraints * span[None, :],
        )
    opts = {"maxiter": maxiter}
    res = minimize(
        fun, t0, jac=True, method=method, bounds=Bounds(np.zeros(sp.size), np.ones(sp.size)),
        constraints=constraints, tol=tol, options=opts, callback=callback,
    )
    x = lo + span * np.clip(res.x, 0.0, 1.0)
    return _finish(
        problem, x, f0, res.success, f"scipy {method}: {res.message}", res.get("nit", len(history)),
        ev.evaluations - n_before, history, f"scipy.{method}", t_start, history_x=history_x,
    )


# --- optax with multi-start ----------------------------------------------------------------------------


def minimize_optax(
    problem: Problem,
    optimizer: str = "lbfgs",
    *,
    n_starts: int = 8,
    steps: int = 200,
    learning_rate: float = 0.05,
    seed: int = 0,
    include_initial: bool = True,
    ftol: float = 1e-12,
    verbose: bool = False,
    print_every: int = 25,
) -> OptimizeResult:
    """optax ``adam`` or ``lbfgs`` on the unbounded transform, ``n_starts`` Latin-hypercube starts run
    together under ``vmap`` (one compiled step for all starts and steps). Constraints as penalty."""

    if optimizer not in ("adam", "lbfgs"):
        raise ValueError(f"optimizer={optimizer!r}: choose 'adam' or 'lbfgs'")
    if n_starts < 1 or steps < 1:
        raise ValueError(f"n_starts={n_starts!r} and steps={steps!r} must be >= 1")
    t_start = time.perf_counter()
    sp = problem.space
    ev = evaluator(problem)
    # starts in the central 90 % of every range: near a bound the sigmoid saturates, gradients in u vanish
    # and L-BFGS's first (normalised) step can land where its first curvature pair is negative
    x_starts = sp.lower + (sp.upper - sp.lower) * (0.05 + 0.9 * (sp.latin_hypercube(n_starts, seed=seed) - sp.lower) / (sp.upper - sp.lower))
    if include_initial:
        x_starts[0] = sp.initial
    f0 = ev(sp.initial).objective
    step, opt = _optax_step(problem, optimizer, learning_rate)
    u = jnp.asarray(np.stack([np.asarray(sp.encode(x)) for x in x_starts]))
    # strip weak types from the initial state so the first step's output state has the same avals
    # (otherwise the second step recompiles)
    state = jax.tree.map(lambda a: jnp.asarray(a, dtype=a.dtype), jax.vmap(opt.init)(u))
    history, history_x, prev, it = [], [], None, 0
    converged = False
    for it in range(1, steps + 1):
        u_before = u
        u, state, value = step(u, state)
        v = np.asarray(value)
        history.append(float(v.min()))
        history_x.append(np.asarray(sp.decode(u_before[int(np.argmin(v))])))
        if verbose and (it % print_every == 0 or it == 1):
            _progress(verbose, f"  optax {optimizer} step {it}/{steps}: best penalised objective {v.min():.8g}")
        if prev is not None and np.all(np.abs(v - prev) <= ftol * (1 + np.abs(v))):
            converged = True
            break
        prev = v
    xs = np.asarray(jax.vmap(sp.decode)(u))
    ends = [ev(x) for x in xs]
    objs = np.array([e.penalised for e in ends])
    best = int(np.argmin(np.where(np.isfinite(objs), objs, np.inf)))  # an invalid start (NaN) is never the best
    starts = [{"x": xs[k].tolist(), "objective": ends[k].objective, "penalised": float(objs[k]),
               "iterations": it, "evaluations": it} for k in range(n_starts)]
    msg = f"optax {optimizer}: {'converged' if converged else 'reached the step limit'} after {it} steps, best of {n_starts} starts"
    return _finish(problem, xs[best], f0, converged, msg, it, it * n_starts, history, f"optax.{optimizer}", t_start, starts,
                   history_x=history_x)


@lru_cache(maxsize=64)
def _optax_step(problem: Problem, optimizer: str, learning_rate: float):
    import optax

    sp = problem.space
    penalised = penalised_objective(problem)

    def f_u(u):
        return penalised(sp.decode(u))

    opt = optax.adam(learning_rate) if optimizer == "adam" else optax.lbfgs()

    def one(u, state):
        value, grad = jax.value_and_grad(f_u)(u)
        if optimizer == "adam":
            updates, state = opt.update(grad, state, u)
        else:
            updates, state = opt.update(grad, state, u, value=value, grad=grad, value_fn=f_u)
        return optax.apply_updates(u, updates), state, value

    return jax.jit(jax.vmap(one)), opt


def objective_terms(problem: Problem, vals: dict):
    """(f, f + penalty · Σ max(g, 0)², g, outputs) at the design values ``vals`` (name → value, e.g.
    ``problem.space.values(x)``; traceable): the objective, the penalised objective of drivers without
    constraint handling, and the constraints g (feasible ≤ 0)."""
    out = problem.model(vals)
    f = jnp.asarray(problem.objective(out, vals), jnp.float64)
    g = (jnp.stack([jnp.asarray(c(out, vals), jnp.float64) for c in problem.constraints])
         if problem.constraints else jnp.zeros((0,)))
    return f, f + problem.penalty * jnp.sum(jax.nn.relu(g) ** 2), g, out


def penalised_objective(problem: Problem):
    """The penalised objective as a traceable function of x (not jitted; used inside other transforms)."""
    return lambda x: objective_terms(problem, problem.space.values(x))[1]
