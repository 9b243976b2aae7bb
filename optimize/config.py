"""PROBLEM.toml and SWEEP.toml: design problems and sweeps as files, validated strictly.

PROBLEM.toml (all SI; angles in degrees; mode numbers 1-based)::

    [model]
    base = "diamond-wing"        # "diamond-wing" | "box-beam"
    n_terms = 8                  # Galerkin terms per field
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
    type = "max-min-damping"     # | "frequency-placement" | "max-separation" | "min-mass"
    modes = [1, 2]               # max-min-damping: smooth minimum over these modes
    tau = 1e-3                   # smooth-min temperature (damping units)
    # targets = [600.0]          # frequency-placement: rad/s, one per mode
    # tolerance = 1e-4           # frequency-placement: relative residual required for success

    [[constraints]]              # optional, any number
    type = "frequency-floor"     # | "frequency-ceiling" | "mass-budget"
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
    chunk = 1024                 # designs per compiled batch (fixed: no recompilation)
    workers = 1                  # worker processes (2 uses both cores here)
    [output]
    keys = ["frequencies"]       # model outputs to keep
    track = false                # 1-D grid only: order modes by eigenvector continuity (veering/crossing)
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from jaxbeam.control.solver import SOLVERS
from jaxbeam.design.file import load_design
from jaxbeam.design.parameters import unit_of as _unit_of
from jaxbeam.io.toml import check_keys, integer, number, read_toml
from jaxbeam.structure.galerkin import MODELS

from . import objectives as obj
from .drivers import Problem
from .model import WingModel
from .space import DesignSpace, Variable


def unit_of(name: str, model: WingModel | None = None) -> str:
    """The unit of a variable name (a link's is its members')."""
    return model.link_unit(name) if model is not None else _unit_of(name)


_MODEL_KEYS = ("base", "design", "n_terms", "n_frequencies", "piezo", "piezo_thickness", "n_plies", "model", "solver",
               "retained_modes", "static_orders")


def parse_model(t: dict, base_dir: Path | None = None, links: dict | None = None) -> WingModel:
    """``[model]``: ``base`` (a thesis wing) or ``design`` (a DESIGN.toml path, relative to the problem
    file), the discretisation (``n_terms``, ``model``) overriding the design's ``[analysis]``, ``piezo``,
    ``n_frequencies``; ``links`` is the parsed ``[links]`` table."""
    t = check_keys("model", t, (), _MODEL_KEYS)
    kw = {}
    if "base" in t and "design" in t:
        raise ValueError(f"[model] gives both base = {t['base']!r} and design = {t['design']!r}; give one")
    if "base" in t:
        kw["base"] = t["base"]
    for k in ("n_terms", "n_frequencies", "n_plies", "retained_modes", "static_orders"):
        if k in t:
            kw[k] = integer("model", k, t[k])
    if "piezo" in t:
        if not isinstance(t["piezo"], bool):
            raise ValueError(f"[model] piezo = {t['piezo']!r} must be true or false")
        kw["piezo"] = t["piezo"]
    if "piezo_thickness" in t:
        kw["piezo_thickness"] = number("model", "piezo_thickness", t["piezo_thickness"])
    if "model" in t:
        if t["model"] not in MODELS:
            raise ValueError(f"[model] model = {t['model']!r} must be one of {sorted(MODELS)}")
        kw["model"] = t["model"]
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
    coefficient × value)."""
    if not isinstance(t, dict):
        raise ValueError("[links] must be a table of name = { variable = coefficient, ... }")
    out = {}
    for name, members in t.items():
        where = f"links.{name}"
        if not isinstance(members, dict) or not members:
            raise ValueError(f"[{where}] must be a non-empty table of variable = coefficient")
        out[name] = tuple((m, number(where, m, c)) for m, c in members.items())
    return out


def parse_variables(t: dict, model: WingModel, extra=()) -> list[tuple[Variable, dict]]:
    if not isinstance(t, dict) or not t:
        raise ValueError("[variables] must define at least one variable: name = { lower = …, upper = … }")
    model.check_names(list(t))
    out = []
    for name, spec in t.items():
        where = f"variables.{name}"
        spec = check_keys(where, spec, ("lower", "upper"), ("initial",) + tuple(extra))
        init = number(where, "initial", spec["initial"]) if "initial" in spec else None
        var = Variable(name, number(where, "lower", spec["lower"]), number(where, "upper", spec["upper"]), init,
                       unit_of(name, model))
        out.append((var, spec))
    return out


def parse_fixed(t: dict, model: WingModel) -> dict[str, float]:
    if not isinstance(t, dict):
        raise ValueError("[fixed] must be a table of name = value")
    model.check_names(list(t))
    return {k: number("fixed", k, v) for k, v in t.items()}


def _modes(where, v) -> tuple[int, ...]:
    if not isinstance(v, list) or not v:
        raise ValueError(f"[{where}] modes = {v!r} must be a non-empty list of 1-based mode numbers")
    return tuple(integer(where, "modes", m) - 1 for m in v)


def parse_objective(t: dict, model: WingModel):
    t = check_keys("objective", t, ("type",), ("modes", "tau", "targets", "tolerance", "weights", "lower_mode", "upper_mode"))
    kind = t["type"]
    allowed = {
        "max-min-damping": ("modes", "tau"), "frequency-placement": ("modes", "targets", "tolerance", "weights"),
        "max-separation": ("lower_mode", "upper_mode"), "min-mass": (),
    }
    if kind not in allowed:
        raise ValueError(f"[objective] type = {kind!r} must be one of {sorted(allowed)}")
    check_keys("objective", t, ("type",), allowed[kind])
    tol = None
    if kind == "max-min-damping":
        if not model.piezo:
            raise ValueError("[objective] max-min-damping needs [model] piezo = true")
        o = obj.MaximizeMinDamping(_modes("objective", t.get("modes", [1])), number("objective", "tau", t.get("tau", 1e-3)))
    elif kind == "frequency-placement":
        if "targets" not in t or "modes" not in t:
            raise ValueError("[objective] frequency-placement needs modes and targets")
        targets = t["targets"]
        if not isinstance(targets, list):
            raise ValueError(f"[objective] targets = {targets!r} must be a list (rad/s)")
        w = t.get("weights")
        o = obj.FrequencyPlacement(
            _modes("objective", t["modes"]), tuple(number("objective", "targets", x) for x in targets),
            None if w is None else tuple(number("objective", "weights", x) for x in w),
        )
        tol = number("objective", "tolerance", t.get("tolerance", 1e-4))
    elif kind == "max-separation":
        o = obj.MaximizeSeparation(integer("objective", "lower_mode", t.get("lower_mode", 1)) - 1,
                                   integer("objective", "upper_mode", t.get("upper_mode", 2)) - 1)
    else:
        o = obj.MinimizeMass()
    for m in getattr(o, "modes", ()):
        if m >= model.n_frequencies:
            raise ValueError(f"[objective] mode {m + 1} exceeds [model] n_frequencies = {model.n_frequencies}")
    return o, tol


def parse_constraints(items, model: WingModel) -> tuple:
    if not isinstance(items, list):
        raise ValueError("constraints must be an array of tables [[constraints]]")
    out = []
    for k, c in enumerate(items):
        where = f"constraints[{k}]"
        c = check_keys(where, c, ("type", "value"), ("mode",))
        kind = c["type"]
        if kind in ("frequency-floor", "frequency-ceiling"):
            mode = integer(where, "mode", c.get("mode", 1)) - 1
            if mode >= model.n_frequencies:
                raise ValueError(f"[{where}] mode {mode + 1} exceeds [model] n_frequencies = {model.n_frequencies}")
            cls = obj.FrequencyFloor if kind == "frequency-floor" else obj.FrequencyCeiling
            out.append(cls(mode, number(where, "value", c["value"])))
        elif kind == "mass-budget":
            out.append(obj.MassBudget(number(where, "value", c["value"])))
        else:
            raise ValueError(f"[{where}] type = {kind!r} must be frequency-floor, frequency-ceiling or mass-budget")
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class DriverConfig:
    method: str = "scipy:SLSQP"
    n_starts: int = 8
    steps: int = 200
    seed: int = 0
    learning_rate: float = 0.05


_METHODS = ("scipy:SLSQP", "scipy:L-BFGS-B", "scipy:trust-constr", "optax:lbfgs", "optax:adam")


def parse_driver(t: dict) -> DriverConfig:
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
        kw["learning_rate"] = number("driver", "learning_rate", t["learning_rate"])
    return DriverConfig(**kw)


@dataclasses.dataclass(frozen=True)
class ProblemConfig:
    problem: Problem
    model: WingModel
    driver: DriverConfig
    grid_levels: tuple[int, ...] | None
    source: str


def parse_problem(data: dict, source: str = "<dict>", base_dir: Path | None = None) -> ProblemConfig:
    check_keys("problem file", data, ("model", "variables", "objective"), ("fixed", "constraints", "driver", "grid", "links"))
    model = parse_model(data["model"], base_dir, parse_links(data.get("links", {})))
    variables = [v for v, _ in parse_variables(data["variables"], model)]
    fixed = parse_fixed(data.get("fixed", {}), model)
    objective, tol = parse_objective(data["objective"], model)
    constraints = parse_constraints(data.get("constraints", []), model)
    driver = parse_driver(data.get("driver", {}))
    levels = None
    if "grid" in data:
        g = check_keys("grid", data["grid"], ("levels",))
        lv = g["levels"]
        levels = tuple(integer("grid", "levels", v, 1) for v in (lv if isinstance(lv, list) else [lv] * len(variables)))
        if len(levels) != len(variables):
            raise ValueError(f"[grid] levels = {lv!r} needs one entry per variable ({len(variables)})")
    space = DesignSpace.create(variables, fixed)
    problem = Problem(space, model, objective, constraints, target_tolerance=tol)
    return ProblemConfig(problem, model, driver, levels, source)


def load_problem(path) -> ProblemConfig:
    return parse_problem(read_toml(path), str(path), Path(path).parent)


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    model: WingModel
    space: DesignSpace
    samples: np.ndarray
    axes: list | None
    chunk: int
    workers: int
    output_keys: tuple[str, ...]
    source: str
    track: bool = False


def parse_sweep(data: dict, source: str = "<dict>", base_dir: Path | None = None) -> SweepConfig:
    check_keys("sweep file", data, ("model", "variables"), ("fixed", "sampling", "run", "output", "links"))
    model = parse_model(data["model"], base_dir, parse_links(data.get("links", {})))
    parsed = parse_variables(data["variables"], model, extra=("levels",))
    fixed = parse_fixed(data.get("fixed", {}), model)
    space = DesignSpace.create([v for v, _ in parsed], fixed)
    s = check_keys("sampling", data.get("sampling", {}), (), ("method", "n", "seed"))
    method = s.get("method", "grid")
    axes = None
    if method == "grid":
        levels = [integer(f"variables.{v.name}", "levels", spec.get("levels", 11)) for v, spec in parsed]
        samples, axes = space.grid(levels)
    elif method == "lhs":
        samples = space.latin_hypercube(integer("sampling", "n", s.get("n", 1000)), integer("sampling", "seed", s.get("seed", 0), 0))
    else:
        raise ValueError(f"[sampling] method = {method!r} must be 'grid' or 'lhs'")
    r = check_keys("run", data.get("run", {}), (), ("chunk", "workers"))
    o = check_keys("output", data.get("output", {}), (), ("keys", "track"))
    keys = o.get("keys", ["frequencies"])
    track = o.get("track", False)
    if not isinstance(track, bool):
        raise ValueError(f"[output] track = {track!r} must be true or false")
    if track and (len(parsed) != 1 or method != "grid" or model.piezo):
        raise ValueError("[output] track = true needs a 1-D grid sweep of the free-vibration model (piezo = false)")
    allowed = {"frequencies", "mass"} | ({"damping", "damped_frequencies", "max_real_part"} if model.piezo else set())
    if not isinstance(keys, list) or not keys or any(k not in allowed for k in keys):
        raise ValueError(f"[output] keys = {keys!r} must be a non-empty list from {sorted(allowed)}")
    return SweepConfig(model, space, samples, axes, integer("run", "chunk", r.get("chunk", 1024)),
                       integer("run", "workers", r.get("workers", 1)), tuple(keys), source, track)


def load_sweep(path) -> SweepConfig:
    return parse_sweep(read_toml(path), str(path), Path(path).parent)
