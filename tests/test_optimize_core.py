"""optimize: design spaces, drivers (placement feasible/infeasible, multi-start, no recompilation),
chunked and multi-process sweeps, sensitivities."""

import dataclasses
import subprocess
import sys

import jax
import numpy as np
import pytest

import jaxbeam  # noqa: F401
import optimize as o
from optimize.drivers import _optax_step, compiled
from optimize.sensitivity import finite_difference_check, sensitivity
from optimize.sweep import SweepSpec, evaluate, track_modes

MODEL = o.WingModel(base="box-beam", n_terms=6, n_frequencies=3)
SPACE1 = o.DesignSpace.create([o.Variable("ply_angle", 0.0, 90.0, 45.0, "deg")])


def placement(target, tol=1e-4):
    return o.Problem(SPACE1, MODEL.outputs, o.FrequencyPlacement((0,), (target,)), target_tolerance=tol)


# --- space ---


def test_space_transforms_and_sampling():
    sp = o.DesignSpace.create([o.Variable("ply_angle", 0, 90), o.Variable("length", 0.2, 0.4)], {"width": 0.03})
    x = np.array([[10.0, 0.25], [89.0, 0.39]])
    np.testing.assert_allclose(np.asarray(jax.vmap(sp.decode)(jax.vmap(sp.encode)(x))), x, rtol=1e-12)
    lhs = sp.latin_hypercube(16, seed=3)
    np.testing.assert_array_equal(lhs, sp.latin_hypercube(16, seed=3))
    assert np.all(lhs >= sp.lower) and np.all(lhs <= sp.upper)
    # Latin hypercube: one sample per stratum in every dimension
    for j in range(2):
        strata = np.floor((lhs[:, j] - sp.lower[j]) / (sp.upper[j] - sp.lower[j]) * 16).astype(int)
        assert sorted(strata) == list(range(16))
    pts, axes = sp.grid([3, 2])
    assert pts.shape == (6, 2) and axes[0].tolist() == [0, 45, 90]
    assert float(sp.values(x[0])["width"]) == 0.03


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: o.Variable("kv", 1.0, 0.0), r"lower=1.0 must be < upper=0.0"),
        (lambda: o.Variable("kv", 0.0, 1.0, 2.0), r"initial=2.0 outside"),
        (lambda: o.DesignSpace.create([o.Variable("a", 0, 1), o.Variable("a", 0, 2)]), r"duplicate"),
        (lambda: o.DesignSpace.create([o.Variable("a", 0, 1)], {"a": 0.5}), r"both varied and fixed"),
        (lambda: SPACE1.check(np.array([120.0])), r"'ply_angle' = \[120.0\] outside its bounds"),
        (lambda: MODEL.check_names(["ply_angel"]), r"unknown design variable\(s\) \['ply_angel'\]"),
        (lambda: o.FrequencyPlacement((0,), (-5.0,)), r"must be positive"),
    ],
)
def test_bad_input_named(make, match):
    with pytest.raises(ValueError, match=match):
        make()


# --- drivers ---


@pytest.mark.parametrize("method", ["SLSQP", "L-BFGS-B"])
def test_feasible_placement_reached(method):
    r = o.minimize_scipy(placement(600.0), method)
    assert r.success, r.message
    assert abs(r.outputs["frequencies"][0] / 600.0 - 1) <= 1e-4
    assert r.iterations >= 1 and r.evaluations >= r.iterations and len(r.history) >= 1


def test_infeasible_placement_reported():
    # omega_1 of the box spans ~241 (0 deg) ... ~1499 rad/s (90 deg): 3000 rad/s is out of reach
    r = o.minimize_scipy(placement(3000.0), "SLSQP")
    assert not r.success
    assert "infeasible target" in r.message
    assert r.design["ply_angle"] == pytest.approx(90.0, abs=1e-6)


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_two_targets_two_variables_feasible():
    sp = o.DesignSpace.create([o.Variable("ply_angle", 0, 90, 30), o.Variable("length", 0.2, 0.4, 0.3, "m")])
    # targets produced by a known design (theta = 50 deg, L = 0.3 m), so they are feasible
    f = np.asarray(MODEL.outputs({"ply_angle": 50.0, "length": 0.3})["frequencies"])
    prob = o.Problem(sp, MODEL.outputs, o.FrequencyPlacement((0, 1), (float(f[0]), float(f[1]))), target_tolerance=1e-4)
    r = o.minimize_scipy(prob, "SLSQP")
    assert r.success, r.message
    assert np.max(np.abs(np.asarray(r.residuals))) <= 1e-4


@pytest.mark.slow  # long (> 7 s cold): CI runs it with the slow set
def test_optax_multistart_agree_and_do_not_recompile():
    prob = placement(600.0)
    r = o.minimize_optax(prob, "lbfgs", n_starts=8, steps=60, seed=1)
    assert r.success, r.message
    xs = np.array([s["x"][0] for s in r.starts])
    assert np.ptp(xs) < 1e-3, xs  # all 8 starts reach the same optimum
    step, _ = _optax_step(prob, "lbfgs", 0.05)
    assert step._cache_size() == 1  # one compilation for every step of every start
    o.minimize_optax(prob, "lbfgs", n_starts=8, steps=5, seed=2)
    assert step._cache_size() == 1  # a second run with new starts reuses it


def test_scipy_steps_do_not_recompile():
    """One compiled function serves fun, jac, constraints and history; a second start reuses it, and an
    equal problem built anew (its model a new, equal WingModel) finds it too."""
    prob = placement(700.0)
    r = o.minimize_scipy(prob, "SLSQP")
    fn = compiled(prob)
    assert fn._cache_size() == 1
    o.minimize_scipy(prob, "SLSQP", x0=np.array([20.0]))
    assert fn._cache_size() == 1
    again = o.Problem(SPACE1, dataclasses.replace(MODEL).outputs, o.FrequencyPlacement((0,), (700.0,)), target_tolerance=1e-4)
    assert again == prob and compiled(again) is fn
    assert r.evaluations >= 1 and len(r.history) == r.iterations


@pytest.mark.slow  # long (> 7 s cold): CI runs it with the slow set
def test_constraint_violation_is_not_success():
    sp = o.DesignSpace.create([o.Variable("ply_angle", 0, 30, 10)])
    prob = o.Problem(sp, MODEL.outputs, o.MaximizeSeparation(0, 1), (o.FrequencyFloor(0, 2000.0),))
    r = o.minimize_scipy(prob, "SLSQP")
    assert not r.success and "infeasible" in r.message


# --- sweeps ---

SPEC = SweepSpec(MODEL.outputs, ("ply_angle",), ("frequencies", "mass"), chunk=64)


@pytest.mark.slow  # > 6 s cold: moved to CI's slow phase to keep the default run under 5 minutes
def test_chunked_sweep_equals_direct_and_pads_without_recompiling():
    x = np.linspace(0.0, 90.0, 150)[:, None]  # 3 chunks, the last one padded
    res = evaluate(SPEC, x)
    direct = jax.jit(jax.vmap(lambda t: MODEL.outputs({"ply_angle": t})["frequencies"]))(x[:, 0])
    np.testing.assert_allclose(res["frequencies"], np.asarray(direct), rtol=1e-12)
    from optimize.sweep import _batched

    assert _batched(SPEC)[0]._cache_size() == 1


@pytest.mark.slow  # starts a local Dask cluster
@pytest.mark.timeout(300)
def test_two_worker_sweep_equals_single_process():
    from optimize.engine import engine

    x = o.DesignSpace.create([o.Variable("ply_angle", 0, 90)]).latin_hypercube(200, seed=0)
    single = evaluate(SPEC, x)
    stats: dict = {}
    with engine(2) as eng:  # a notebook's cluster: two calls, the second on warm workers
        multi = evaluate(SPEC, x, engine=eng, chunk_timeout=240, stats=stats)
        again: dict = {}
        evaluate(SPEC, x, engine=eng, stats=again)
    for k in single:
        np.testing.assert_allclose(multi[k], single[k], rtol=1e-12, atol=0)
    assert stats["chunks"] == 4 and stats["retried"] == []
    assert all(c == 0 for counts in again["compilations"].values() for c in counts)  # warm: nothing compiled again


def test_sweep_rejects_bad_samples():
    with pytest.raises(ValueError, match=r"expected \(N, 1\)"):
        evaluate(SPEC, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="NaN"):
        evaluate(SPEC, np.array([[np.nan]]))


def test_track_modes_follows_crossing_branches():
    # two branches whose values cross; the solver returns them sorted (so labels swap at the crossing)
    s = np.linspace(0, 1, 21)
    a, b = 1.0 + s, 2.0 - s
    vec_a, vec_b = np.array([1.0, 0.1]), np.array([-0.1, 1.0])
    vals, vecs = [], []
    for k in range(s.size):
        order = np.argsort([a[k], b[k]])
        vals.append(np.array([a[k], b[k]])[order])
        vecs.append(np.stack([vec_a, vec_b], axis=1)[:, order])
    perm = track_modes(np.array(vals), np.array(vecs))
    tracked = np.take_along_axis(np.array(vals), perm, axis=1)
    np.testing.assert_allclose(tracked[:, 0], a)
    np.testing.assert_allclose(tracked[:, 1], b)


# --- sensitivities ---


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_sensitivity_matches_finite_differences_and_scaling_laws():
    vals = {"ply_angle": 30.0, "width": 0.0254, "depth": 0.00508, "length": 0.254, "wall_thickness": 0.001016}
    tab = sensitivity(MODEL.outputs, vals, list(vals), ("frequencies",))
    fd = finite_difference_check(MODEL.outputs, vals, list(vals), ("frequencies",))
    np.testing.assert_allclose(tab.jacobian, fd, rtol=1e-5)
    # omega ~ 1/L^2 for a slender beam: d ln omega / d ln L close to -2
    j = tab.variables.index("length")
    assert np.all(np.abs(tab.normalised[:, j] + 2) < 0.05)


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_design_sensitivity_homogeneity():
    from jaxbeam.design.file import example_design
    from optimize.sensitivity import design_sensitivity

    tab = design_sensitivity(example_design("box-beam", 30.0), n_terms=6, n_modes=2)
    S = dict(zip(tab.variables, tab.normalised.T))
    # frequencies scale as sqrt(stiffness / density): moduli elasticities sum to 1/2, density gives -1/2
    moduli = sum(S[k] for k in ("E1", "E2", "E3", "G12", "G13", "G23"))
    np.testing.assert_allclose(moduli, 0.5, atol=1e-8)
    np.testing.assert_allclose(S["rho"], -0.5, atol=1e-10)


def test_optimize_never_imported_by_jaxbeam():
    # data flows one way: the model package must not need (or load) the optimisation layer
    code = "import sys, jaxbeam; print(any(m == 'optimize' or m.startswith('optimize.') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr[-1000:]


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_chunked_sweep_memory_does_not_grow_with_the_number_of_designs():
    # peak RSS of a sweep over 16x more designs stays within a few MB of the small one (one chunk in memory)
    code = (
        "import sys, resource, numpy as np, optimize as o\n"
        "from optimize.sweep import SweepSpec, evaluate\n"
        "m = o.WingModel(base='box-beam', n_terms=4, n_frequencies=2)\n"
        "spec = SweepSpec(m.outputs, ('ply_angle',), ('frequencies',), chunk=256)\n"
        "evaluate(spec, np.linspace(0, 90, 512)[:, None])\n"
        "r0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "out = evaluate(spec, np.linspace(0, 90, 8192)[:, None])\n"
        "r1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "print(out['frequencies'].shape[0], (r1 - r0) / 1024)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    n, growth_mib = res.stdout.split()
    assert int(n) == 8192
    assert float(growth_mib) < 20.0, growth_mib
