"""The user's path (issue 11): value-hashable models (no recompilation in-process or in workers), the reduced
closed-loop solver on sweeps and the optimizer against the full reference at the n_terms those paths use,
and the solver recorded in what the optimizer writes."""

import pickle
from pathlib import Path

import jax
import numpy as np
import pytest

import jaxbeam  # noqa: F401
from jaxbeam.design.file import load_design, parse_design
from jaxbeam.design.parameters import design_table
from optimize.callables import Method, as_value, round_trips
from optimize.cli import _with_overrides, default_problem_path
from optimize.config import load_problem, load_sweep
from optimize.model import WingModel
from optimize.sweep import SweepSpec, _batched, evaluate

ROOT = Path(__file__).resolve().parents[1]


def test_bound_methods_become_values_that_survive_pickling():
    m = WingModel(base="box-beam", n_terms=4, n_frequencies=2)
    assert pickle.loads(pickle.dumps(m.outputs)) != m.outputs  # why: bound methods compare by identity
    spec = SweepSpec(m.outputs, ("ply_angle",), chunk=8)
    assert isinstance(spec.model, Method) and spec.model == as_value(WingModel(base="box-beam", n_terms=4, n_frequencies=2).outputs)
    assert round_trips(spec) and round_trips(m)
    # the unpickled spec (what a worker receives for each chunk) finds the compiled function again
    assert _batched(pickle.loads(pickle.dumps(spec))) is _batched(spec)


def test_in_process_sweep_compiles_once():
    m = WingModel(base="box-beam", n_terms=4, n_frequencies=2)
    stats = {}
    evaluate(SweepSpec(m, ("ply_angle",), chunk=8), np.linspace(0, 90, 30)[:, None], stats=stats)
    first, *rest = stats["compilations"]["main"]
    assert stats["chunks"] == 4 and rest == [0, 0, 0], stats


@pytest.mark.slow  # starts a local Dask cluster of two workers
@pytest.mark.timeout(300)
def test_workers_do_not_recompile_after_their_first_chunk():
    m = WingModel(base="diamond-wing", n_terms=4, n_frequencies=2, piezo=True)
    spec = SweepSpec(m.outputs, ("ply_angle", "kv"), ("damping", "max_real_part"), chunk=16)
    x = np.stack([np.linspace(0, 45, 160), np.linspace(0.0, 0.2, 160)], axis=1)
    stats = {}
    out = evaluate(spec, x, workers=2, stats=stats)
    per_worker = stats["compilations"]
    assert sum(len(v) for v in per_worker.values()) == 10
    for who, counts in per_worker.items():
        assert counts[0] >= 1 and all(c == 0 for c in counts[1:]), (who, counts)
    ref = evaluate(spec, x)
    np.testing.assert_array_equal(out["damping"], ref["damping"])


# --- reduced vs full at the user paths' n_terms -------------------------------------------------------

_full = {}


def _both(model: WingModel, names, x):
    """Outputs of the model's reduced solver and of the full reference, vmapped over rows of x."""
    full = WingModel(**{**{f: getattr(model, f) for f in ("n_terms", "n_frequencies", "model", "links", "source")},
                        "design": model.design, "solver": "full"})
    f = lambda mm: jax.jit(jax.vmap(lambda r: mm({n: r[i] for i, n in enumerate(names)})))  # noqa: E731
    return jax.tree.map(np.asarray, f(model)(x)), jax.tree.map(np.asarray, f(full)(x))


def _check_agreement(r, q):
    np.testing.assert_allclose(r["frequencies"], q["frequencies"], rtol=1e-9)
    np.testing.assert_allclose(r["damping"], q["damping"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(r["damped_frequencies"], q["damped_frequencies"], rtol=1e-9)
    assert np.array_equal(r["mass"], q["mass"])
    # the stability decision: the same on every design (divergence and dissipative feedback, module docstring)
    np.testing.assert_array_equal(r["max_real_part"] > 1e-7, q["max_real_part"] > 1e-7)


@pytest.mark.slow  # > 6 s cold: moved to CI's slow phase to keep the default run under 5 minutes
def test_reduced_solver_matches_full_on_the_main_job():
    """The default problem (diamond, n_terms 8, 2 modes) over its box θ ∈ [0, 45]°, K_v ∈ [0, 0.2] s, and
    beyond it to θ = 90° where the sensor constant C changes sign and the loop goes unstable."""
    cfg = load_problem(default_problem_path())
    assert cfg.model.solver == "reduced" and cfg.model.n_terms == 8
    th, kv = np.meshgrid(np.linspace(0, 90, 10), np.linspace(0, 0.3, 5), indexing="ij")
    r, q = _both(cfg.model, ("ply_angle", "kv"), np.stack([th.ravel(), kv.ravel()], axis=1))
    _check_agreement(r, q)
    assert np.any(q["max_real_part"] > 1e-7) and np.any(q["max_real_part"] <= 1e-7)  # both kinds are tested


@pytest.mark.slow  # > 7 s: compiles the full model's two solvers
def test_reduced_solver_matches_full_on_the_user_wing_sweep():
    """examples/wing_sweep.toml: a trapezoid with CAS skins, the full Galerkin model (K-factor reduction)."""
    cfg = load_sweep(ROOT / "examples" / "wing_sweep.toml")
    assert cfg.model.solver == "reduced" and cfg.model.model == "full"
    r, q = _both(cfg.model, ("cas_theta",), cfg.samples[::4])
    _check_agreement(r, q)


def test_solver_choice_is_recorded_and_read_back(tmp_path):
    cfg = load_problem(default_problem_path())
    m = cfg.model
    table = design_table(m._design(), dict(cfg.problem.space.fixed) | {"ply_angle": 30.0, "kv": 0.1},
                         analysis=m.discretisation, solver=m.solver_choice)
    assert table["analysis"]["solver"] == "reduced" and table["analysis"]["retained_modes"] == m.retained_modes
    d = parse_design(table, source="optimum")
    again = WingModel.from_design(d, n_frequencies=m.n_frequencies)
    assert (again.solver, again.retained_modes, again.static_orders) == (m.solver, m.retained_modes, m.static_orders)
    full = _with_overrides(cfg, "full")
    assert full.model.solver == "full" and full.problem.model == full.model and full.model.retained_modes is None


def test_bad_solver_settings_are_refused():
    with pytest.raises(ValueError, match="solver"):
        WingModel(base="diamond-wing", piezo=True, solver="fast")
    with pytest.raises(ValueError, match="exceeds the 16 degrees of freedom"):
        WingModel(base="diamond-wing", piezo=True, n_terms=4, retained_modes=14)
    with pytest.raises(ValueError, match="apply to solver = 'reduced' only"):
        WingModel(base="diamond-wing", piezo=True, solver="full", retained_modes=8)
    with pytest.raises(ValueError, match="n_frequencies=10 exceeds retained_modes=8"):
        WingModel(base="diamond-wing", piezo=True, n_frequencies=10, retained_modes=8)
    d = load_design(ROOT / "examples" / "wing.toml")
    with pytest.raises(ValueError, match="need solver"):
        parse_design({**d.raw, "analysis": {"retained_modes": 6}}, source="x")


@pytest.mark.slow  # > 5 s cold: CI's slow phase keeps the default run under 5 minutes
def test_closed_loop_command_honours_the_recorded_solver(tmp_path, capsys):
    """`jaxbeam closed-loop optimum.toml` evaluates the way the optimizer did ([analysis] solver), and
    `--solver full` gives the reference within the reduced model's accuracy."""
    import json

    import tomli_w

    from jaxbeam.cli import main

    cfg = load_problem(default_problem_path())
    m = cfg.model
    table = design_table(m._design(), {"ply_angle": 30.0, "kv": 0.1}, analysis=m.discretisation,
                         solver=m.solver_choice)
    path = tmp_path / "optimum.toml"
    path.write_text(tomli_w.dumps(table))
    outs = {}
    for extra in ([], ["--solver", "full"]):
        assert main(["closed-loop", str(path), "--json", *extra]) == 0
        outs[extra[-1] if extra else "recorded"] = json.loads(capsys.readouterr().out)
    assert outs["recorded"]["solver"]["solver"] == "reduced" and outs["full"]["solver"] == {"solver": "full"}
    red, full = np.array(outs["recorded"]["damping"]), np.array(outs["full"]["damping"])
    assert red.size == full.size == 6
    # the error grows towards the truncation (m = 10 for 6 listed modes): measured 2e-14, 2e-11 for modes 1-4, 2e-8 for 5-6
    np.testing.assert_allclose(red[:4], full[:4], rtol=0, atol=1e-9)
    np.testing.assert_allclose(red, full, rtol=0, atol=1e-7)
    assert outs["recorded"]["stable"] and outs["full"]["stable"]
