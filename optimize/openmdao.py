"""OpenMDAO front end: a jaxbeam design problem as an OpenMDAO component with exact JAX partials.

:func:`wing_component` builds a :class:`WingComponent` (an ``om.ExplicitComponent``) from a PROBLEM.toml, a loaded
:class:`~optimize.config.ProblemConfig` or a :class:`~optimize.drivers.Problem`, the same way ``jaxbeam optimize``
builds its model (:func:`optimize.config.load_problem`, ``--solver``/``--theory`` overrides as
:func:`optimize.cli._with_overrides`; no file: the built-in main job ``optimize/problems/default.toml``).

Inputs (OpenMDAO units in brackets; a unit OpenMDAO does not know, or a dimensionless one, is declared without):

- the problem's ``[variables]`` in the problem's order, each at its start value: ply angles [deg], velocity gains
  ``kv*`` [s], proportional gains ``kp*`` [-], lengths, widths, depths, thicknesses and vertex coordinates [m],
  material constants [Pa], [kg/m**3] (any name of ``jaxbeam variables DESIGN.toml``; a link is one input in its
  members' unit); ``inputs=`` exposes more of them (at the design's nominal value or the problem's ``[fixed]``
  value) or fewer. The problem's ``[fixed]`` values not exposed stay fixed.

Outputs:

- ``frequencies`` [rad/s], shape (n_frequencies,): the lowest natural frequencies (of the adaptive beam at zero
  gain when the model has piezo layers);
- ``mass`` [kg]: b1·L, host plus piezo layers;
- with piezo layers: ``damping`` [-], shape (n_frequencies,), the damping factors ξ (eq 4.45) of the selected modes
  (the ``[model] n_frequencies`` lowest closed-loop modes), ``damped_frequencies`` [rad/s] of those modes and
  ``max_real_part`` [1/s] (> 0: the closed loop is unstable);
- with a ``[model] tip_load``: ``tip_twist`` [rad], the static tip twist φ(L) under it (wash-in > 0);
- with ``problem_outputs`` (default): ``objective`` [-], the problem's objective exactly as jaxbeam's drivers
  minimise it (:mod:`optimize.objectives`; a maximised quantity enters negated, e.g. −smin_τ(ξ)), and, when the
  problem has constraints, ``constraints`` [-], shape (n_constraints,), its g (feasible where g ≤ 0, already
  normalised: e.g. 1 − ω₁/ω_floor).

A design outside the physical domain or with an unresolved eigenproblem raises ``om.AnalysisError`` naming why
(jaxbeam's outputs would be NaN there).

**Why an ExplicitComponent with its own JAX Jacobian, not ``om.JaxExplicitComponent``.** The value and the Jacobian
of every output come from ONE jitted function (``jax.jacfwd``/``jax.jacrev`` with the outputs as auxiliary data,
the pattern of :func:`optimize.drivers.compiled`), compiled once per problem and shared by ``compute`` and
``compute_partials`` (which OpenMDAO calls at the same point: the second call is a memo hit). The JAX component
would jit ``compute_primal`` and its Jacobian as two separate programs (one compilation of this eigen-analysis chain
takes 6 s for the main job to 20 s for the full-model twist problem on 2 cores, measured here) and evaluate the
primal again at every linearisation, and it binds ``self`` into the traced function (the component must hash its
static state). jaxbeam's own jitted functions and compile-time constants (the parsed design) trace unchanged inside
the one program, and the compiled function is cached per problem (``lru_cache`` on a value-hashable key), so a
second component of the same problem, or :func:`recommended_scaling`, does not compile again.

Scaling: :func:`recommended_scaling` gives ``ref0``/``ref`` for every input and output: the design variables map
onto [0, 1] (jaxbeam's drivers' normalised coordinates), outputs are referred to their value at the start design
or to the constraint bound/target they are compared with; :func:`declare_problem` applies them. On the main job
(θ in 0..45 deg next to K_v in 0..0.2 s, ω₁ ~ 175 rad/s next to ξ ~ 0.2) ScipyOptimizeDriver's trust-constr reaches
jaxbeam's optimum from 5 of the 8 multi-start points scaled (best objective 1e-6 above jaxbeam's), from 3 of 8
unscaled (best 9e-6 below it); SLSQP from 4 of 8 either way. Scaling does not help a start AT θ = 0 (the main job's
initial design): there dω₁/dθ = 0 by symmetry, so an SQP step cannot see the frequency floor (SLSQP stalls
infeasible there, in OpenMDAO as in jaxbeam's own driver); jaxbeam's trust-constr leaves it because its bounds are
not kept feasible, OpenMDAO's trust-constr keeps them feasible (``keep_feasible`` bounds) and does not move. Start
elsewhere or multi-start, as ``jaxbeam optimize`` and ``examples/openmdao_main_job.py`` do.

OpenMDAO is imported lazily: without it, :func:`wing_component` (and ``WingComponent``) raise an ``ImportError``
naming ``pip install 'jaxbeam[openmdao]'``; the rest of :mod:`optimize` never needs it.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np

INSTALL_HINT = "pip install 'jaxbeam[openmdao]'"

#: ``WingComponent`` is made on first access (module ``__getattr__``): its base class is OpenMDAO's
__all__ = ["INSTALL_HINT", "WingComponent", "declare_problem", "load", "om_units", "output_specs",  # noqa: F822
           "recommended_scaling", "wing_component"]


def _om():
    """``openmdao.api``, or an ``ImportError`` naming the extra that installs it."""
    try:
        import openmdao.api as om
    except ImportError as err:
        raise ImportError(f"optimize.openmdao needs OpenMDAO (>= 3.35), which is not installed: {INSTALL_HINT}") from err
    return om


def om_units(unit: str) -> str | None:
    """jaxbeam's unit string (:func:`jaxbeam.design.parameters.unit_of`: ``"deg"``, ``"s"``, ``"m"``, ``"Pa"``,
    ``"kg/m^3"``, ``"-"``, ``""``) as an OpenMDAO units string, or ``None`` when dimensionless or unknown to
    OpenMDAO (checked with ``openmdao.utils.units.valid_units``)."""
    if not unit or unit == "-":
        return None
    u = unit.replace("^", "**")
    from openmdao.utils.units import valid_units

    return u if valid_units(u) else None


# --- the problem -------------------------------------------------------------------------------------------


def load(path=None, *, solver: str | None = None, theory: str | None = None):
    """The :class:`~optimize.config.ProblemConfig` of PROBLEM.toml ``path`` (``None``: the built-in main job,
    ``optimize/problems/default.toml``), with the closed-loop ``solver`` and section ``theory`` overridden when
    given: exactly what ``jaxbeam optimize [PATH] [--solver S] [--theory T]`` optimises."""
    from .cli import _with_overrides, default_problem_path
    from .config import load_problem

    return _with_overrides(load_problem(Path(path) if path is not None else default_problem_path()), solver, theory)


def _as_problem(source):
    """A :class:`~optimize.drivers.Problem` from a Problem, a ProblemConfig, a PROBLEM.toml path or ``None``."""
    from .drivers import Problem

    if isinstance(source, Problem):
        return source
    if hasattr(source, "problem") and isinstance(source.problem, Problem):
        return source.problem
    return load(source).problem


def _wing_model(problem):
    from .callables import unwrap

    return unwrap(problem.model)


@dataclasses.dataclass(frozen=True)
class _Spec:
    """What the compiled function is keyed on (hashable): the problem, the exposed input names and whether the
    problem's objective and constraints are outputs."""

    problem: object
    inputs: tuple[str, ...]
    problem_outputs: bool = True

    @property
    def model(self):
        return _wing_model(self.problem)

    def input_units(self) -> dict[str, str]:
        """Input name → jaxbeam unit string."""
        units = {v.name: v.unit for v in self.problem.space.variables}
        model = self.model
        link = getattr(model, "link_unit", None)
        return {n: units.get(n) or (link(n) if link is not None else "") for n in self.inputs}

    def start(self) -> dict[str, float]:
        """Input name → start value: a variable's start (``initial``, else mid-range), a ``[fixed]`` value, else
        the design's nominal value (``jaxbeam variables``)."""
        sp = self.problem.space
        out = dict(zip(sp.names, sp.initial.tolist()))
        out.update({k: v for k, v in sp.fixed if k in self.inputs})
        missing = [n for n in self.inputs if n not in out]
        if missing:
            nominal = _nominal_values(self.model)
            for n in missing:
                if nominal.get(n) is None:
                    raise ValueError(f"input {n!r} has no single nominal value in the design (its members differ); "
                                     "make it a [variables] entry with an initial value")
                out[n] = nominal[n]
        return {n: float(out[n]) for n in self.inputs}

    def fixed(self) -> dict[str, float]:
        """The problem's ``[fixed]`` values that are not inputs."""
        return {k: v for k, v in self.problem.space.fixed if k not in self.inputs}


def _nominal_values(model) -> dict:
    """Name → value of every parameter the model's design offers (``None`` where its members differ)."""
    from jaxbeam.design.parameters import parameters

    out = {p.name: p.value for p in parameters(model._design())}
    for name, members in model.links:  # a link's nominal value: consistent over its members, else None
        vals = {out.get(m) / c if out.get(m) is not None and c else None for m, c in members}
        out[name] = vals.pop() if len(vals) == 1 else None
    return out


def output_specs(problem, problem_outputs: bool = True) -> dict[str, dict]:
    """Output name → ``{"shape", "units" (OpenMDAO), "unit" (as written), "desc"}`` of the component of ``problem``
    (see the module docstring)."""
    problem = _as_problem(problem)
    model = _wing_model(problem)
    k = model.n_frequencies
    out = {"frequencies": {"shape": (k,), "unit": "rad/s", "desc": f"the {k} lowest natural frequencies (rad/s)"}}
    if model.piezo:
        out["damped_frequencies"] = {"shape": (k,), "unit": "rad/s",
                                     "desc": f"damped frequencies (rad/s) of the {k} lowest closed-loop modes"}
        out["damping"] = {"shape": (k,), "unit": "",
                          "desc": f"damping factors xi (eq 4.45) of the {k} lowest closed-loop modes (-)"}
        out["max_real_part"] = {"shape": (), "unit": "1/s",
                                "desc": "largest real part of the closed-loop eigenvalues (1/s; > 0: unstable)"}
    out["mass"] = {"shape": (), "unit": "kg", "desc": "mass b1 L, host and piezo layers (kg)"}
    if model.tip_load is not None:
        out["tip_twist"] = {"shape": (), "unit": "rad",
                            "desc": f"static tip twist phi(L) (rad) under the tip load {list(model.tip_load)}"}
    if problem_outputs:
        desc = problem.objective.describe() if hasattr(problem.objective, "describe") else repr(problem.objective)
        sense = " (entered negated: the driver minimises)" if getattr(problem.objective, "maximize", False) else ""
        out["objective"] = {"shape": (), "unit": "", "desc": f"objective, minimised: {desc}{sense}"}
        if problem.constraints:
            names = "; ".join(c.describe() if hasattr(c, "describe") else repr(c) for c in problem.constraints)
            out["constraints"] = {"shape": (len(problem.constraints),), "unit": "",
                                  "desc": f"constraints g <= 0 (normalised): {names}"}
    for v in out.values():
        v["units"] = om_units(v["unit"]) if v["unit"] else None
    return out


# --- the compiled function -------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=32)
def _compiled(spec: _Spec):
    """x (the inputs, in ``spec.inputs`` order) → (flat outputs, their Jacobian d flat / d x, (status,
    invalid_reason)), jitted: one trace and one XLA compilation for values and partials."""
    import jax
    import jax.numpy as jnp

    from .drivers import objective_terms

    problem, names = spec.problem, spec.inputs
    keys = tuple(output_specs(problem, spec.problem_outputs))
    fixed = spec.fixed()

    def flat(x):
        vals = {k: jnp.asarray(v, jnp.float64) for k, v in fixed.items()}
        vals.update({n: x[i] for i, n in enumerate(names)})
        f, _, g, out = objective_terms(problem, vals)
        res = {**out, "objective": f, "constraints": g}
        y = jnp.concatenate([jnp.ravel(jnp.asarray(res[k], jnp.float64)) for k in keys])
        return y, (y, out["status"], out["invalid_reason"])

    n_out = sum(int(np.prod(s["shape"], dtype=int)) for s in output_specs(problem, spec.problem_outputs).values())
    jac = jax.jacfwd if len(names) <= n_out else jax.jacrev

    def value_and_jacobian(x):
        J, (y, status, reason) = jac(flat, has_aux=True)(x)
        return y, J, status, reason

    return jax.jit(value_and_jacobian)


@dataclasses.dataclass(frozen=True)
class _Evaluation:
    outputs: dict  # name -> np.ndarray (its shape)
    partials: dict  # name -> (size, n_inputs) np.ndarray
    status: int
    invalid_reason: int


def _evaluate(spec: _Spec, x) -> _Evaluation:
    import jax

    y, J, status, reason = jax.device_get(_compiled(spec)(np.asarray(x, np.float64)))
    y, J = np.asarray(y), np.asarray(J)
    outs, parts, i = {}, {}, 0
    for name, s in output_specs(spec.problem, spec.problem_outputs).items():
        n = int(np.prod(s["shape"], dtype=int))
        outs[name] = y[i:i + n].reshape(s["shape"])
        parts[name] = J[i:i + n]
        i += n
    return _Evaluation(outs, parts, int(status), int(reason))


def _check_valid(e: _Evaluation, x, names) -> None:
    from jaxbeam import status as design_status

    if e.status == design_status.INVALID:
        om = _om()
        why = "; ".join(design_status.reasons(e.invalid_reason)) or "no reason recorded"
        at = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, np.asarray(x).tolist()))
        raise om.AnalysisError(f"jaxbeam: invalid design at {at} ({why}); its outputs are NaN")


# --- the component ---------------------------------------------------------------------------------------------


@functools.cache
def _component_class():
    om = _om()

    class WingComponent(om.ExplicitComponent):
        """A jaxbeam design problem as an OpenMDAO explicit component (module docstring: inputs, outputs, units).

        Options:
            problem: the :class:`~optimize.drivers.Problem` (e.g. ``load(path).problem``).
            inputs: names exposed as inputs (default: the problem's variables, in order).
            problem_outputs: whether the problem's objective and constraints are outputs (default ``True``).

        Partials are exact (one jitted ``jax.jacfwd``/``jax.jacrev`` of all outputs, dense), declared for every
        output with respect to every input.
        """

        def initialize(self):
            self.options.declare("problem", recordable=False, desc="an optimize.drivers.Problem")
            self.options.declare("inputs", default=None, allow_none=True,
                                 desc="input names (default: the problem's variables)")
            self.options.declare("problem_outputs", default=True, types=bool,
                                 desc="add the problem's objective and constraints as outputs")

        @property
        def spec(self) -> _Spec:
            p = _as_problem(self.options["problem"])
            names = self.options["inputs"]
            names = tuple(p.space.names if names is None else names)
            return _Spec(p, names, self.options["problem_outputs"])

        def setup(self):
            spec = self.spec
            spec.model.check_names(spec.inputs)
            self._spec, self._memo = spec, {}
            units, start = spec.input_units(), spec.start()
            for n in spec.inputs:
                u = units[n]
                self.add_input(n, val=start[n], units=om_units(u), desc=f"design variable {n} ({u or '-'})")
            for n, s in output_specs(spec.problem, spec.problem_outputs).items():
                self.add_output(n, val=np.zeros(s["shape"] or (1,)), units=s["units"], desc=s["desc"])

        def setup_partials(self):
            self.declare_partials("*", "*", method="exact")

        def _x(self, inputs) -> np.ndarray:
            return np.array([float(np.asarray(inputs[n]).ravel()[0]) for n in self._spec.inputs])

        def evaluate(self, x) -> _Evaluation:
            """The outputs and partials at input vector ``x`` (remembered for the last few points)."""
            x = np.ascontiguousarray(x, np.float64)
            key = x.tobytes()
            e = self._memo.pop(key, None)
            if e is None:
                e = _evaluate(self._spec, x)
                if len(self._memo) >= 8:
                    self._memo.pop(next(iter(self._memo)))
            self._memo[key] = e
            return e

        def compute(self, inputs, outputs):
            x = self._x(inputs)
            e = self.evaluate(x)
            _check_valid(e, x, self._spec.inputs)
            for n, v in e.outputs.items():
                outputs[n] = v

        def compute_partials(self, inputs, partials):
            x = self._x(inputs)
            e = self.evaluate(x)
            _check_valid(e, x, self._spec.inputs)
            for n, J in e.partials.items():
                for j, name in enumerate(self._spec.inputs):
                    partials[n, name] = J[:, j:j + 1]

    WingComponent.__module__ = __name__
    WingComponent.__qualname__ = "WingComponent"
    return WingComponent


def __getattr__(name):
    if name == "WingComponent":
        return _component_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def wing_component(source=None, *, inputs=None, problem_outputs: bool = True, solver: str | None = None,
                   theory: str | None = None):
    """A :class:`WingComponent` of ``source``: a PROBLEM.toml path (``None``: the built-in main job), a
    :class:`~optimize.config.ProblemConfig` or a :class:`~optimize.drivers.Problem`; ``solver``/``theory`` override
    a file's (as ``jaxbeam optimize --solver/--theory``); ``inputs`` and ``problem_outputs`` as its options."""
    cls = _component_class()
    if source is None or isinstance(source, (str, Path)):
        source = load(source, solver=solver, theory=theory)
    elif solver is not None or theory is not None:
        from .cli import _with_overrides

        source = _with_overrides(source, solver, theory)
    return cls(problem=_as_problem(source), inputs=None if inputs is None else tuple(inputs),
               problem_outputs=problem_outputs)


# --- scaling ---------------------------------------------------------------------------------------------------


def recommended_scaling(source=None, *, inputs=None, problem_outputs: bool = True) -> dict[str, dict]:
    """Recommended OpenMDAO ``ref0``/``ref`` (and the equivalent ``scaler``/``adder``) for every input and output
    of the component of ``source`` (as :func:`wing_component`; a :class:`WingComponent` is accepted too).

    - A design variable with bounds: ``ref0 = lower``, ``ref = upper`` (scaled value in [0, 1], jaxbeam's drivers'
      normalised coordinates); an input without bounds: ``ref0 = 0``, ``ref = |start|`` (1 where 0).
    - ``frequencies``, ``damped_frequencies`` [rad/s]: their values at the start design, with a constrained mode's
      entry replaced by its floor/ceiling (so ``ω₁ ≥ 175`` scaled reads ``ω₁/175 ≥ 1``: jaxbeam's own g).
    - ``damping``, ``max_real_part``, ``mass``, ``objective``: |value at the start design| (a mass budget's value
      for ``mass``); ``tip_twist``: max(|target or bound|, |start|, 1e-3 rad); ``constraints``: 1 (already
      normalised).

    Every entry: ``{"ref0", "ref", "scaler", "adder", "units"}`` (``scaler = 1/(ref − ref0)``, ``adder = −ref0``;
    arrays for vector outputs; ``units`` the OpenMDAO units they are in). The start-design values take one
    evaluation (the compiled function is the component's, so it is not compiled twice).
    """
    from . import objectives as obj

    if hasattr(source, "options") and "problem" in getattr(source, "options", {}):
        spec = source.spec
    else:
        problem = _as_problem(source)
        spec = _Spec(problem, tuple(problem.space.names if inputs is None else inputs), problem_outputs)
    problem = spec.problem
    units, start = spec.input_units(), spec.start()
    bounds = {v.name: (v.lower, v.upper) for v in problem.space.variables}
    out: dict[str, dict] = {}

    def entry(ref0, ref, unit):
        ref0, ref = np.asarray(ref0, np.float64), np.asarray(ref, np.float64)
        pick = (lambda a: float(a)) if ref.ndim == 0 else (lambda a: a)
        return {"ref0": pick(ref0), "ref": pick(ref), "scaler": pick(1.0 / (ref - ref0)), "adder": pick(-ref0),
                "units": unit}

    for n in spec.inputs:
        if n in bounds:
            lo, hi = bounds[n]
        else:
            lo, hi = 0.0, abs(start[n]) or 1.0
        out[n] = entry(lo, hi, om_units(units[n]))

    e = _evaluate(spec, np.array([start[n] for n in spec.inputs]))
    specs = output_specs(problem, spec.problem_outputs)

    def magnitude(v):
        v = np.abs(np.asarray(v, np.float64))
        return np.where(np.isfinite(v) & (v > 1e-12), v, 1.0)

    for name, s in specs.items():
        v = e.outputs[name]
        if name in ("frequencies", "damped_frequencies"):
            ref = magnitude(v)
            if name == "frequencies":
                for c in problem.constraints:
                    if isinstance(c, (obj.FrequencyFloor, obj.FrequencyCeiling)) and c.mode < ref.size:
                        ref[c.mode] = c.value
        elif name == "mass":
            budgets = [c.value for c in problem.constraints if isinstance(c, obj.MassBudget)]
            ref = np.asarray(min(budgets)) if budgets else magnitude(v)
        elif name == "tip_twist":
            bounds_ = [abs(c.value) for c in problem.constraints if isinstance(c, obj.TipTwistBound)]
            target = [abs(problem.objective.target)] if isinstance(problem.objective, obj.TipTwistTarget) else []
            ref = np.asarray(max([obj.TWIST_SCALE_FLOOR, float(np.abs(v))] + bounds_ + target))
        elif name == "constraints":
            ref = np.ones(s["shape"])
        else:  # damping, max_real_part, objective: their size at the start
            ref = magnitude(v)
        out[name] = entry(np.zeros_like(ref), ref, s["units"])
    return out


def declare_problem(group, component, name: str = "wing", *, scaling: bool = True) -> dict[str, dict]:
    """Declare the jaxbeam problem of ``component`` (a :class:`WingComponent` added to ``group`` as subsystem
    ``name``) on ``group``: its variables as design variables (bounds from ``[variables]``), its objective (the
    ``objective`` output, minimised: jaxbeam's own value) and its constraints, with :func:`recommended_scaling`
    unless ``scaling`` is off. Returns the scaling used (``{}`` without).

    Constraints on the physical outputs, each with the problem's bound: a frequency floor/ceiling on
    ``frequencies[mode]`` [rad/s] (``lower``/``upper``, ``ref`` = the bound), a mass budget on ``mass`` [kg], a
    tip-twist bound on ``tip_twist`` [rad]; any other constraint as ``constraints[k] <= 0``.
    """
    from . import objectives as obj

    spec = component.spec
    if not spec.problem_outputs:
        raise ValueError("declare_problem needs the component's objective and constraints outputs "
                         "(problem_outputs=True)")
    problem = spec.problem
    sc = recommended_scaling(component) if scaling else {}

    def ref(key, index=None):
        if key not in sc:
            return {}
        r0, r = sc[key]["ref0"], sc[key]["ref"]
        if index is not None:
            r0, r = np.asarray(r0).ravel()[index], np.asarray(r).ravel()[index]
        return {"ref0": float(r0), "ref": float(r)}

    for v in problem.space.variables:
        if v.name in spec.inputs:
            group.add_design_var(f"{name}.{v.name}", lower=v.lower, upper=v.upper, **ref(v.name))
    group.add_objective(f"{name}.objective", **ref("objective"))
    for k, c in enumerate(problem.constraints):
        if isinstance(c, (obj.FrequencyFloor, obj.FrequencyCeiling)):
            bound = {"lower": c.value} if isinstance(c, obj.FrequencyFloor) else {"upper": c.value}
            r = {"ref": c.value} if scaling else {}
            group.add_constraint(f"{name}.frequencies", indices=[c.mode], alias=f"{name}.constraint_{k}", **bound, **r)
        elif isinstance(c, obj.MassBudget):
            group.add_constraint(f"{name}.mass", upper=c.value, alias=f"{name}.constraint_{k}",
                                 **({"ref": c.value} if scaling else {}))
        elif isinstance(c, obj.TipTwistBound):
            bound = {"lower": c.value} if c.lower else {"upper": c.value}
            group.add_constraint(f"{name}.tip_twist", alias=f"{name}.constraint_{k}", **bound, **ref("tip_twist"))
        else:
            group.add_constraint(f"{name}.constraints", indices=[k], upper=0.0, alias=f"{name}.constraint_{k}")
    return sc
