"""PROBLEM.toml and SWEEP.toml: design problems and sweeps as files, validated strictly.

PROBLEM.toml (all SI; angles in degrees; mode numbers 1-based)::

    [model]
    base = "diamond-wing"        # "diamond-wing" | "box-beam"
    n_terms = 8                  # Galerkin terms per field
    # theory = "shear-flow"      # section theory: "librescu-song" (default, the thesis's) | "shear-flow" (docs §10)
    # tip_load = [0, 10, 0, 0, 0, 0]  # static tip load F_x, F_y, F_z (N), M_x, M_y, M_z (N m right-handed): the
    #                                 # output tip_twist (rad) for tip-twist objectives/bounds; needs model = "full"
    n_frequencies = 4            # modes kept in the outputs
    piezo = true                 # default PZT layout, closed loop (needed for damping objectives)
    # solver = "reduced"         # closed loop: "reduced" (default; 2m + 4p states) | "full" (2N states)
    # retained_modes = 8         # reduced: m retained undamped modes; static_orders = 2: p correction orders
    # piezo_thickness = 1e-3     # m, when not a variable

    [variables]                  # name = { lower, upper, initial (optional) }
    ply_angle = { lower = 0.0, upper = 90.0, initial = 0.0 }   # deg
    kv = { lower = 0.0, upper = 0.3, initial = 0.01 }         # s

    [fixed]                      # optional: name = value
    kp = 0.0

    [objective]
    type = "max-min-damping"     # | "frequency-placement" | "max-separation" | "min-mass" | "tip-twist"
    modes = [1, 2]               # max-min-damping: smooth minimum over these modes
    tau = 1e-3                   # smooth-min temperature (damping units)
    # targets = [600.0]          # frequency-placement: rad/s, one per mode
    # tolerance = 1e-4           # frequency-placement: relative residual required for success
    # target = 0.0174533         # tip-twist: phi(L) in rad under [model] tip_load

    [[constraints]]              # optional, any number
    type = "frequency-floor"     # | "frequency-ceiling" | "mass-budget" | "tip-twist-min" | "tip-twist-max" (rad)
    mode = 1
    value = 80.0                 # rad/s (kg for mass-budget)

    [driver]
    method = "scipy:SLSQP"       # | "scipy:L-BFGS-B" | "scipy:trust-constr" | "optax:lbfgs" | "optax:adam"
    n_starts = 8                 # optax: multi-start count
    steps = 200                  # optax steps / scipy maxiter
    seed = 0
    learning_rate = 0.05         # optax:adam

    [grid]                       # optional brute-force check and the objective map plot
    levels = [31, 31]            # per variable

SWEEP.toml::

    [model]                      # as above
    [variables]                  # name = { lower, upper, levels (grid) }
    [fixed]                      # optional
    [sampling]
    method = "grid"              # | "lhs"
    n = 1000                     # lhs sample count
    seed = 0
    [run]
    chunk = 1024                 # designs per compiled batch (fixed: no recompilation; the store's chunk)
    workers = 1                  # worker processes (1: in this process; 2 uses both cores here, on Dask)
    # scheduler = "tcp://10.0.0.5:8786"   # an existing Dask cluster instead of local workers
    # chunk_timeout = 600.0      # s: a chunk running longer on a worker is hung: cancelled and retried
    # retries = 3                # times a lost or hung chunk is submitted again before it is reported
    [output]
    keys = ["frequencies"]       # model outputs to keep
    track = false                # 1-D grid only: order modes by eigenvector continuity (veering/crossing)

Checks, all made while the file is parsed, before the model is built (so before anything is compiled), each a
``ValueError`` naming the file, the table, the key and the value:

- ``[variables]`` bounds (lower and upper) and ``[fixed]`` values lie in each variable's physical domain
  (:func:`jaxbeam.design.parameters.domain_of`: lengths, widths, depths and thicknesses > 0, ``kv*`` >= 0,
  angles, coordinates and ``kp*`` finite); a link's bounds or value are mapped through each coefficient onto
  every member and checked in the member's domain;
- ``tau``, ``tolerance``, ``learning_rate``, frequency targets and constraint values > 0; counts are integers
  >= 1 (``seed`` >= 0); ``[model] n_terms`` <= :data:`jaxbeam.structure.discretisation.MAX_N_TERMS`;
- a grid's points (the product of its levels) and a Latin hypercube's ``n`` <= :data:`optimize.space.MAX_SAMPLES`;
- ``[run] workers`` <= the machine's CPU cores (each worker is a ~500 MB JAX process) unless ``force``
  (``--force`` on the command line).
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np

from jaxbeam.control.solver import SOLVERS
from jaxbeam.design.file import errors_named, load_design
from jaxbeam.design.parameters import Domain, check_in_domain, parse_name
from jaxbeam.design.parameters import unit_of as _unit_of
from jaxbeam.io.toml import check_keys, integer, number, read_toml
from jaxbeam.structure.discretisation import THEORIES, parse_n_terms
from jaxbeam.structure.galerkin import MODELS

from . import objectives as obj
from .drivers import Problem
from .model import WingModel
from .sampling import GridSampler, LatinHypercubeSampler
from .space import DesignSpace, Variable, check_sample_count

#: domains of the driver's and objective's numbers
_POSITIVE = Domain(0.0, lower_open=True)
_NON_NEGATIVE = Domain(0.0)
_TAU = Domain(0.0, lower_open=True, why="the smooth-min temperature, in damping-factor units")
_LEARNING_RATE = Domain(0.0, lower_open=True, why="the optax step size; <= 0 does not descend")


def unit_of(name: str, model: WingModel | None = None) -> str:
    """The unit of a variable name (a link's is its members')."""
    return model.link_unit(name) if model is not None else _unit_of(name)


def _in(where: str, key: str, value, domain: Domain, unit: str = "") -> float:
    """``[where] key`` as a float in ``domain``, else ``ValueError`` naming the table, key, value and rule."""
    return domain.check(f"[{where}] {key}", number(where, key, value), unit)


# --- workers -------------------------------------------------------------------------------------------------


def check_workers(what: str, workers: int, force: bool = False) -> int:
    """``workers`` unless it exceeds this machine's CPU cores and ``force`` is off (``ValueError`` naming
    ``what``, e.g. ``"[run] workers"`` or ``"--workers"``): each worker is a separate JAX process of ~500 MB."""
    cores = os.cpu_count() or 1
    if workers > cores and not force:
        setting = f"{what}={workers}" if what.startswith("--") else f"{what} = {workers}"  # an option, or a file's key
        raise ValueError(f"{setting} exceeds the {cores} CPU cores of this machine (each worker is a ~500 MB "
                         "JAX process); pass --force to run anyway")
    return workers


# --- [model] and [links] -------------------------------------------------------------------------------------


_MODEL_KEYS = ("base", "design", "n_terms", "n_frequencies", "piezo", "piezo_thickness", "n_plies", "model", "theory",
               "solver", "retained_modes", "static_orders", "tip_load")


def parse_model(t: dict, base_dir: Path | None = None, links: dict | None = None) -> WingModel:
    """``[model]``: ``base`` (a thesis wing) or ``design`` (a DESIGN.toml path, relative to the problem
    file), the discretisation (``n_terms``, ``model``) overriding the design's ``[analysis]``, ``piezo``,
    ``n_frequencies``; ``links`` is the parsed ``[links]`` table. Every value is checked before the model
    (the first thing a problem file builds) is made."""
    t = check_keys("model", t, (), _MODEL_KEYS)
    kw = {}
    if "base" in t and "design" in t:
        raise ValueError(f"[model] gives both base = {t['base']!r} and design = {t['design']!r}; give one")
    if "base" in t:
        kw["base"] = t["base"]
    if "n_terms" in t:
        kw["n_terms"] = parse_n_terms("model", t["n_terms"])
    for k in ("n_frequencies", "n_plies", "retained_modes", "static_orders"):
        if k in t:
            kw[k] = integer("model", k, t[k])
    if "piezo" in t:
        if not isinstance(t["piezo"], bool):
            raise ValueError(f"[model] piezo = {t['piezo']!r} must be true or false")
        kw["piezo"] = t["piezo"]
    if "piezo_thickness" in t:
        v = number("model", "piezo_thickness", t["piezo_thickness"])
        kw["piezo_thickness"] = check_in_domain("piezo_thickness", v, "[model] piezo_thickness")
    if "model" in t:
        if t["model"] not in MODELS:
            raise ValueError(f"[model] model = {t['model']!r} must be one of {sorted(MODELS)}")
        kw["model"] = t["model"]
    if "tip_load" in t:
        v = t["tip_load"]
        if not isinstance(v, list) or len(v) != 6:
            raise ValueError(f"[model] tip_load = {v!r} must be a list of six numbers: F_x, F_y, F_z (N), "
                             "M_x, M_y, M_z (N m, right-handed)")
        kw["tip_load"] = tuple(number("model", "tip_load", x) for x in v)
    if "theory" in t:
        if t["theory"] not in THEORIES:
            raise ValueError(f"[model] theory = {t['theory']!r} must be one of {list(THEORIES)}")
        kw["theory"] = t["theory"]
    if "solver" in t:
        if t["solver"] not in SOLVERS:
            raise ValueError(f"[model] solver = {t['solver']!r} must be one of {list(SOLVERS)}")
        kw["solver"] = t["solver"]
    if links:
        kw["links"] = tuple(links.items())
    if "design" in t:
        if not isinstance(t["design"], str):
            raise ValueError(f"[model] design = {t['design']!r} must be a DESIGN.toml path")
        for k in ("n_plies", "piezo_thickness"):
            if k in kw:
                raise ValueError(f"[model] {k} applies to base designs; set it in {t['design']}")
        path = Path(t["design"])
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        return WingModel.from_design(load_design(path), **kw)
    return WingModel(**kw)


def parse_links(t) -> dict:
    """``[links]``: ``name = { member = coefficient, … }`` (a new variable setting each member to
    coefficient × value; coefficients finite)."""
    if not isinstance(t, dict):
        raise ValueError("[links] must be a table of name = { variable = coefficient, ... }")
    out = {}
    for name, members in t.items():
        where = f"links.{name}"
        if not isinstance(members, dict) or not members:
            raise ValueError(f"[{where}] must be a non-empty table of variable = coefficient")
        out[name] = tuple((m, _in(where, m, c, Domain())) for m, c in members.items())
    return out


# --- [variables] and [fixed]: bounds and values in each variable's domain --------------------------------


def _check_domain(name: str, value: float, what: str, links: dict) -> None:
    """``value`` of variable ``name`` (``what``: e.g. ``"[fixed] width"``) in its physical domain; a link's value
    is mapped through each coefficient onto its members (a negative coefficient flips an interval, so checking
    both bounds this way checks the whole interval). Whether the design offers the name is checked once the model
    is built (:meth:`WingModel.check_names`); a name of no known form is refused here."""
    if name in links:
        if len({_unit_of(m) for m, _ in links[name]}) > 1:
            return  # no one unit for its bounds: WingModel refuses a link that mixes units, naming them
        for member, c in links[name]:
            _check_domain(member, c * value, f"{what} = {value!r} sets {member} = {c:g} x {value!r}", {})
        return
    try:
        parse_name(name)
    except ValueError:
        raise ValueError(f"{what}: unknown design variable(s) {[name]} (no name of that form; `jaxbeam variables "
                         "DESIGN.toml` lists a design's)") from None
    check_in_domain(name, value, what)


def _link_unit(name: str, links: dict) -> str:
    return _unit_of(links[name][0][0]) if name in links else _unit_of(name)


def parse_variables(t: dict, links: dict | None = None, extra=()) -> list[tuple[Variable, dict]]:
    """``[variables]``: ``name = { lower, upper, initial (optional), extra… }`` → ``(Variable, spec)`` pairs,
    each bound in the variable's physical domain (``links``: the parsed ``[links]``)."""
    links = links or {}
    if not isinstance(t, dict) or not t:
        raise ValueError("[variables] must define at least one variable: name = { lower = …, upper = … }")
    out = []
    for name, spec in t.items():
        where = f"variables.{name}"
        spec = check_keys(where, spec, ("lower", "upper"), ("initial",) + tuple(extra))
        init = number(where, "initial", spec["initial"]) if "initial" in spec else None
        try:
            var = Variable(name, number(where, "lower", spec["lower"]), number(where, "upper", spec["upper"]), init,
                           _link_unit(name, links))
        except ValueError as err:
            raise ValueError(f"[{where}] {err}") from None
        for key in ("lower", "upper"):
            _check_domain(name, getattr(var, key), f"[{where}] {key}", links)
        out.append((var, spec))
    return out


def parse_fixed(t: dict, links: dict | None = None) -> dict[str, float]:
    """``[fixed]``: ``name = value``, each value in the variable's physical domain."""
    if not isinstance(t, dict):
        raise ValueError("[fixed] must be a table of name = value")
    out = {}
    for k, v in t.items():
        out[k] = number("fixed", k, v)
        _check_domain(k, out[k], f"[fixed] {k}", links or {})
    return out


# --- [objective] and [[constraints]] -------------------------------------------------------------------------


def _modes(where, v) -> tuple[int, ...]:
    if not isinstance(v, list) or not v:
        raise ValueError(f"[{where}] modes = {v!r} must be a non-empty list of 1-based mode numbers")
    return tuple(integer(where, "modes", m) - 1 for m in v)


def parse_objective(t: dict):
    """``[objective]`` → ``(objective, target tolerance or None)``; what it needs of the model is checked by
    :func:`check_objective` once the model is built."""
    t = check_keys("objective", t, ("type",), ("modes", "tau", "targets", "tolerance", "weights", "lower_mode", "upper_mode",
                                               "target"))
    kind = t["type"]
    allowed = {
        "max-min-damping": ("modes", "tau"), "frequency-placement": ("modes", "targets", "tolerance", "weights"),
        "max-separation": ("lower_mode", "upper_mode"), "min-mass": (), "tip-twist": ("target",),
    }
    if kind not in allowed:
        raise ValueError(f"[objective] type = {kind!r} must be one of {sorted(allowed)}")
    check_keys("objective", t, ("type",), allowed[kind])
    tol = None
    if kind == "max-min-damping":
        o = obj.MaximizeMinDamping(_modes("objective", t.get("modes", [1])),
                                   _in("objective", "tau", t.get("tau", 1e-3), _TAU))
    elif kind == "frequency-placement":
        if "targets" not in t or "modes" not in t:
            raise ValueError("[objective] frequency-placement needs modes and targets")
        targets = t["targets"]
        if not isinstance(targets, list):
            raise ValueError(f"[objective] targets = {targets!r} must be a list (rad/s)")
        w = t.get("weights")
        if w is not None and not isinstance(w, list):
            raise ValueError(f"[objective] weights = {w!r} must be a list, one per mode")
        o = obj.FrequencyPlacement(
            _modes("objective", t["modes"]), tuple(_in("objective", "targets", x, _POSITIVE, "rad/s") for x in targets),
            None if w is None else tuple(_in("objective", "weights", x, _NON_NEGATIVE) for x in w),
        )
        tol = _in("objective", "tolerance", t.get("tolerance", 1e-4), _POSITIVE)
    elif kind == "max-separation":
        o = obj.MaximizeSeparation(integer("objective", "lower_mode", t.get("lower_mode", 1)) - 1,
                                   integer("objective", "upper_mode", t.get("upper_mode", 2)) - 1)
    elif kind == "tip-twist":
        if "target" not in t:
            raise ValueError("[objective] tip-twist needs target (rad)")
        o = obj.TipTwistTarget(_in("objective", "target", t["target"], Domain(), "rad"))
    else:
        o = obj.MinimizeMass()
    return o, tol


def check_objective(o, model: WingModel) -> None:
    """What the objective needs of the model: piezo layers for damping, modes within ``n_frequencies``."""
    if isinstance(o, obj.MaximizeMinDamping) and not model.piezo:
        raise ValueError("[objective] max-min-damping needs [model] piezo = true")
    if isinstance(o, obj.TipTwistTarget) and model.tip_load is None:
        raise ValueError("[objective] tip-twist needs [model] tip_load = [F_x, F_y, F_z, M_x, M_y, M_z]")
    for m in getattr(o, "modes", ()):
        if m >= model.n_frequencies:
            raise ValueError(f"[objective] mode {m + 1} exceeds [model] n_frequencies = {model.n_frequencies}")


def parse_constraints(items) -> tuple:
    """``[[constraints]]``: frequency floors/ceilings (rad/s, > 0) and a mass budget (kg, > 0)."""
    if not isinstance(items, list):
        raise ValueError("constraints must be an array of tables [[constraints]]")
    out = []
    for k, c in enumerate(items):
        where = f"constraints[{k}]"
        c = check_keys(where, c, ("type", "value"), ("mode",))
        kind = c["type"]
        if kind in ("frequency-floor", "frequency-ceiling"):
            mode = integer(where, "mode", c.get("mode", 1)) - 1
            cls = obj.FrequencyFloor if kind == "frequency-floor" else obj.FrequencyCeiling
            out.append(cls(mode, _in(where, "value", c["value"], _POSITIVE, "rad/s")))
        elif kind == "mass-budget":
            out.append(obj.MassBudget(_in(where, "value", c["value"], _POSITIVE, "kg")))
        elif kind in ("tip-twist-min", "tip-twist-max"):
            out.append(obj.TipTwistBound(_in(where, "value", c["value"], Domain(), "rad"), kind == "tip-twist-min"))
        else:
            raise ValueError(f"[{where}] type = {kind!r} must be frequency-floor, frequency-ceiling, mass-budget, "
                             "tip-twist-min or tip-twist-max")
    return tuple(out)


def check_constraints(constraints, model: WingModel) -> None:
    """Every constrained mode within the model's ``n_frequencies``; tip-twist bounds need a ``tip_load``."""
    for k, c in enumerate(constraints):
        if isinstance(c, obj.TipTwistBound) and model.tip_load is None:
            raise ValueError(f"[constraints[{k}]] {c.describe()} needs [model] tip_load")
        mode = getattr(c, "mode", None)
        if mode is not None and mode >= model.n_frequencies:
            raise ValueError(f"[constraints[{k}]] mode {mode + 1} exceeds [model] n_frequencies = "
                             f"{model.n_frequencies}")


# --- [driver] and [grid] -------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class DriverConfig:
    method: str = "scipy:SLSQP"
    n_starts: int = 8
    steps: int = 200
    seed: int = 0
    learning_rate: float = 0.05


_METHODS = ("scipy:SLSQP", "scipy:L-BFGS-B", "scipy:trust-constr", "optax:lbfgs", "optax:adam")


def parse_driver(t: dict) -> DriverConfig:
    """``[driver]``: ``method``, ``n_starts`` and ``steps`` (>= 1), ``seed`` (>= 0), ``learning_rate`` (> 0)."""
    t = check_keys("driver", t, (), ("method", "n_starts", "steps", "seed", "learning_rate"))
    kw = {}
    if "method" in t:
        if t["method"] not in _METHODS:
            raise ValueError(f"[driver] method = {t['method']!r} must be one of {list(_METHODS)}")
        kw["method"] = t["method"]
    for k in ("n_starts", "steps"):
        if k in t:
            kw[k] = integer("driver", k, t[k])
    if "seed" in t:
        kw["seed"] = integer("driver", "seed", t["seed"], 0)
    if "learning_rate" in t:
        kw["learning_rate"] = _in("driver", "learning_rate", t["learning_rate"], _LEARNING_RATE)
    return DriverConfig(**kw)


def _grid_size(where: str, levels) -> None:
    """The grid of ``levels`` (one count per variable) within :data:`optimize.space.MAX_SAMPLES` points."""
    check_sample_count(math.prod(levels), f"{where} levels = {' x '.join(map(str, levels))}")


def parse_grid(t, n_variables: int) -> tuple[int, ...]:
    """``[grid] levels``: one count (>= 1) for every variable, or a list of counts (one per variable:
    :func:`check_grid`), within :data:`optimize.space.MAX_SAMPLES` points."""
    g = check_keys("grid", t, ("levels",))
    lv = g["levels"]
    levels = tuple(integer("grid", "levels", v, 1) for v in (lv if isinstance(lv, list) else [lv] * n_variables))
    _grid_size("[grid]", levels)
    return levels


def check_grid(levels: tuple[int, ...] | None, n_variables: int) -> None:
    """One grid level per variable."""
    if levels is not None and len(levels) != n_variables:
        raise ValueError(f"[grid] levels = {list(levels)} needs one entry per variable ({n_variables})")


# --- PROBLEM.toml --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ProblemConfig:
    problem: Problem
    model: WingModel
    driver: DriverConfig
    grid_levels: tuple[int, ...] | None
    source: str


def parse_problem(data: dict, source: str = "<dict>", base_dir: Path | None = None) -> ProblemConfig:
    """Validate a parsed PROBLEM.toml: every table is parsed and checked before the model is built (the
    module docstring lists the checks); every ``ValueError`` names ``source``."""
    with errors_named(source):
        check_keys("problem file", data, ("model", "variables", "objective"),
                   ("fixed", "constraints", "driver", "grid", "links"))
        links = parse_links(data.get("links", {}))
        variables = [v for v, _ in parse_variables(data["variables"], links)]
        fixed = parse_fixed(data.get("fixed", {}), links)
        objective, tol = parse_objective(data["objective"])
        constraints = parse_constraints(data.get("constraints", []))
        driver = parse_driver(data.get("driver", {}))
        levels = parse_grid(data["grid"], len(variables)) if "grid" in data else None
        model = parse_model(data["model"], base_dir, links)
        model.check_names([v.name for v in variables])
        model.check_names(list(fixed))
        check_objective(objective, model)
        check_constraints(constraints, model)
        check_grid(levels, len(variables))
        space = DesignSpace.create(variables, fixed)
        problem = Problem(space, model, objective, constraints, target_tolerance=tol)
    return ProblemConfig(problem, model, driver, levels, source)


def load_problem(path) -> ProblemConfig:
    return parse_problem(read_toml(path), str(path), Path(path).parent)


# --- SWEEP.toml ----------------------------------------------------------------------------------------------


#: most designs one sweep may hold (its samples are drawn per chunk and its results streamed to disk, so the
#: practical limit is the disk: checked against the store's size estimate before the sweep starts)
MAX_SWEEP_DESIGNS = 10**12


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """``[run]`` of a SWEEP.toml: how a sweep runs, not what it computes (so not part of its spec hash).

    ``chunk``: designs per compiled batch (part of the spec: the store is written per chunk); ``workers``: local
    worker processes (1: in this process); ``scheduler``: address of an existing Dask cluster (``"tcp://…"``);
    ``chunk_timeout`` (s): a chunk running longer on a worker is called hung, cancelled and retried;
    ``retries``: times a lost or hung chunk is submitted again before the sweep reports it."""

    chunk: int = 1024
    workers: int = 1
    scheduler: str | None = None
    chunk_timeout: float = 600.0
    retries: int = 3


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """A validated SWEEP.toml: the model, the space, the sampler (:mod:`optimize.sampling`: samples are drawn per
    chunk), the grid axes (grid sweeps), how it runs and what it keeps; ``spec`` is the file's content that decides
    the results (everything but the run settings), for the spec hash."""

    model: WingModel
    space: DesignSpace
    sampler: object
    axes: list | None
    run: RunConfig
    output_keys: tuple[str, ...]
    source: str
    track: bool = False
    spec: dict = dataclasses.field(default_factory=dict, compare=False)

    @property
    def chunk(self) -> int:
        return self.run.chunk

    @property
    def workers(self) -> int:
        return self.run.workers

    @property
    def n_designs(self) -> int:
        return self.sampler.n

    @property
    def samples(self) -> np.ndarray:
        """Every sample at once (small sweeps and tests only; a sweep itself draws them per chunk)."""
        return self.sampler.samples()


def parse_sweep(data: dict, source: str = "<dict>", base_dir: Path | None = None, force: bool = False) -> SweepConfig:
    """Validate a parsed SWEEP.toml and draw its samples: every table is parsed and checked (the sample count
    among them) before the model is built or a sample drawn; ``force`` allows ``[run] workers`` above the CPU
    core count. Every ``ValueError`` names ``source``."""
    with errors_named(source):
        check_keys("sweep file", data, ("model", "variables"), ("fixed", "sampling", "run", "output", "links"))
        links = parse_links(data.get("links", {}))
        parsed = parse_variables(data["variables"], links, extra=("levels",))
        fixed = parse_fixed(data.get("fixed", {}), links)
        s = check_keys("sampling", data.get("sampling", {}), (), ("method", "n", "seed"))
        method = s.get("method", "grid")
        if method == "grid":
            levels = [integer(f"variables.{v.name}", "levels", spec.get("levels", 11)) for v, spec in parsed]
            _sweep_size("[variables] levels = " + " x ".join(map(str, levels)), math.prod(levels))
        elif method == "lhs":
            n = integer("sampling", "n", s.get("n", 1000))
            _sweep_size(f"[sampling] n = {n}", n)
            seed = integer("sampling", "seed", s.get("seed", 0), 0)
        else:
            raise ValueError(f"[sampling] method = {method!r} must be 'grid' or 'lhs'")
        run = parse_run(data.get("run", {}), force)
        o = check_keys("output", data.get("output", {}), (), ("keys", "track"))
        keys = o.get("keys", ["frequencies"])
        track = o.get("track", False)
        if not isinstance(track, bool):
            raise ValueError(f"[output] track = {track!r} must be true or false")
        model = parse_model(data["model"], base_dir, links)
        model.check_names([v.name for v, _ in parsed])
        model.check_names(list(fixed))
        if track and (len(parsed) != 1 or method != "grid" or model.piezo):
            raise ValueError("[output] track = true needs a 1-D grid sweep of the free-vibration model (piezo = false)")
        closed_loop = {"damping", "damped_frequencies", "max_real_part"}
        allowed = ({"frequencies", "mass"} | (closed_loop if model.piezo else set())
                   | ({"tip_twist"} if model.tip_load is not None else set()))
        if not isinstance(keys, list) or not keys or any(k not in allowed for k in keys):
            raise ValueError(f"[output] keys = {keys!r} must be a non-empty list from {sorted(allowed)}")
        space = DesignSpace.create([v for v, _ in parsed], fixed)
        axes = None
        if method == "grid":
            sampler = GridSampler.from_space(space, levels)
            axes = [np.asarray(a) for a in sampler.axes]
        else:
            sampler = LatinHypercubeSampler(tuple(map(float, space.lower)), tuple(map(float, space.upper)), n, seed)
    spec = {k: v for k, v in data.items() if k != "run"}
    spec["chunk"] = run.chunk
    return SweepConfig(model, space, sampler, axes, run, tuple(keys), source, track, spec)


def _sweep_size(what: str, n: int) -> int:
    """A sweep's design count: >= 1 and <= :data:`MAX_SWEEP_DESIGNS` (its size on disk is checked when it starts)."""
    if n < 1:
        raise ValueError(f"{what}: {n} designs; need at least 1")
    if n > MAX_SWEEP_DESIGNS:
        raise ValueError(f"{what}: {n:,} designs exceed MAX_SWEEP_DESIGNS = {MAX_SWEEP_DESIGNS:,}")
    return n


def parse_run(t: dict, force: bool = False) -> RunConfig:
    """``[run]``: ``chunk`` >= 1, ``workers`` >= 1 (<= the CPU cores unless ``force``), ``scheduler`` a
    ``tcp://``/``tls://``/``inproc://``/``ucx://`` address, ``chunk_timeout`` > 0 s, ``retries`` >= 0."""
    r = check_keys("run", t, (), ("chunk", "workers", "scheduler", "chunk_timeout", "retries"))
    chunk = integer("run", "chunk", r.get("chunk", 1024))
    workers = check_workers("[run] workers", integer("run", "workers", r.get("workers", 1)), force)
    scheduler = r.get("scheduler")
    if scheduler is not None:
        scheduler = check_scheduler("[run] scheduler", scheduler)
    timeout = _in("run", "chunk_timeout", r.get("chunk_timeout", 600.0), _POSITIVE, "s")
    retries = integer("run", "retries", r.get("retries", 3), 0)
    return RunConfig(chunk, workers, scheduler, timeout, retries)


def check_scheduler(what: str, address) -> str:
    """A Dask scheduler address (``tcp://host:port``, ``tls://…``, ``ucx://…``, ``inproc://…``), else ``ValueError``."""
    if not isinstance(address, str) or "://" not in address or address.split("://", 1)[0] not in (
            "tcp", "tls", "ucx", "inproc") or not address.split("://", 1)[1]:
        raise ValueError(f"{what} = {address!r} must be a Dask scheduler address such as 'tcp://10.0.0.5:8786'")
    return address


def load_sweep(path, force: bool = False) -> SweepConfig:
    """Read and validate a SWEEP.toml (``force``: allow ``[run] workers`` above the CPU core count)."""
    return parse_sweep(read_toml(path), str(path), Path(path).parent, force)
