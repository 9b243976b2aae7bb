"""The benchmark runner works in --quick mode (the benchmark itself is not a test: no timing asserted), and
its numpy peers compute what jaxbeam computes."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)  # the benchmarks package lives at the repository root, outside the installed package

import benchmarks as bm  # noqa: E402
from benchmarks import baseline_numpy, peer_numpy  # noqa: E402

KEYS = ("baseline_designs_per_s", "forward_designs_per_s", "bound_designs_per_s", "grad_over_forward",
        "compile_s", "n_terms", "batch", "peer_designs_per_s", "peer_2p_designs_per_s", "forward_2p_over_peer_2p",
        "value_grad_over_peer_fd", "tailor_grad_over_forward", "targets", "two_process", "engine_overhead", "sweep",
        "sweeps", "old_pool_sweep", "user_path")
N_TERMS = 6
PEER = dict(n_terms=N_TERMS, n_modes=4, n_static=3)


def test_batched_assembly_is_the_per_design_assembly():
    X = bm.sample_designs(5, seed=3, tailoring=True)
    pts, th, h, L, _ = peer_numpy.ten_variable(X)
    M, K, F, c = baseline_numpy.assemble(pts, th, h, L, n_terms=N_TERMS)
    for i in range(len(X)):
        Mi, Ki, Fi, ci = baseline_numpy.assemble(pts[i], th[i], h[i], L[i], n_terms=N_TERMS)
        np.testing.assert_allclose(M[i], Mi, rtol=1e-13, atol=0)
        np.testing.assert_allclose(K[i], Ki, rtol=1e-13, atol=1e-13 * np.abs(Ki).max())
        np.testing.assert_allclose(c[i], ci, rtol=1e-13)
        np.testing.assert_array_equal(F, Fi)


def test_uniform_walls_given_per_wall_are_the_cus_laminate():
    x = bm.NOMINAL
    M1, K1, _, c1 = baseline_numpy.assemble(baseline_numpy.diamond(x[2], x[3]), x[0], x[5], x[4], n_terms=N_TERMS)
    M4, K4, _, c4 = baseline_numpy.assemble(baseline_numpy.diamond(x[2], x[3]), np.full(4, x[0]), np.full(4, x[5]),
                                            x[4], n_terms=N_TERMS)
    np.testing.assert_allclose(K4, K1, rtol=1e-12, atol=1e-12 * np.abs(K1).max())
    np.testing.assert_allclose(M4, M1, rtol=1e-12, atol=1e-12 * np.abs(M1).max())
    np.testing.assert_allclose(c4, c1, rtol=1e-12)


def test_peer_matches_the_naive_full_solution_within_the_reduction_error():
    X = bm.sample_designs(6, seed=4)
    peer = peer_numpy.damping(X, **PEER)
    naive = baseline_numpy.damping_loop(X, n_terms=N_TERMS)
    assert np.abs(peer - naive).max() < 1e-6  # the reduced model's own error (4, 3): ~3e-8 on 8192 designs


def test_fd_gradient_is_central_differences_of_the_peer_objective():
    X = bm.sample_designs(2, seed=5, tailoring=True, include_nominal=False)
    bounds = [bm.TAILOR_BOUNDS[k] for k in bm.TAILOR_VARIABLES]
    steps = peer_numpy.fd_steps(X, bounds, 1e-4)
    kw = dict(family=peer_numpy.ten_variable, **PEER)
    f, g = peer_numpy.fd_value_and_grad(X, steps, **kw)
    np.testing.assert_allclose(f, peer_numpy.objective(X, **kw), rtol=0, atol=0)
    i = 8  # K_v, by hand
    xp, xm = X.copy(), X.copy()
    xp[:, i] += steps[:, i]
    xm[:, i] -= steps[:, i]
    by_hand = (peer_numpy.objective(xp, **kw) - peer_numpy.objective(xm, **kw)) / (2 * steps[:, i])
    np.testing.assert_allclose(g[:, i], by_hand, rtol=1e-12)


def test_peer_agrees_with_jaxbeam_reduced_forward_on_the_tailoring_family():
    """One laminate per wall: the pole moves off the corners, the electrode sign changes inside walls. (The
    six-variable family is checked by the quick run and, against the naive solution, above.)"""
    import jax.numpy as jnp

    fns = bm.make_functions(N_TERMS, PEER["n_modes"], PEER["n_static"])
    X = bm.sample_designs(4, seed=7, tailoring=True)
    err = np.abs(peer_numpy.damping(X, family=peer_numpy.ten_variable, **PEER)
                 - np.asarray(fns["tailor_forward"](jnp.asarray(X)))).max()
    assert err < 1e-8, err


@pytest.mark.slow  # compiles the ten-variable value_and_grad (~15 s)
def test_fd_gradient_of_the_peer_matches_jaxbeam_reverse_mode():
    import jax.numpy as jnp

    fns = bm.make_functions(N_TERMS, PEER["n_modes"], PEER["n_static"])
    X = bm.sample_designs(4, seed=8, tailoring=True, include_nominal=False)
    val, grad = (np.asarray(a) for a in fns["tailor_grad"](jnp.asarray(X)))
    bounds = [bm.TAILOR_BOUNDS[k] for k in bm.TAILOR_VARIABLES]
    steps = peer_numpy.fd_steps(X, bounds, 1e-4)
    f, g = peer_numpy.fd_value_and_grad(X, steps, family=peer_numpy.ten_variable, **PEER)
    assert np.abs(f - val).max() < 1e-8
    scale = steps / 1e-4
    err = np.abs((g - grad) * scale).max(axis=1) / np.abs(grad * scale).max(axis=1)
    assert err.max() < 1e-5, err


@pytest.mark.slow  # starts interpreters
def test_quick_run_prints_json_and_writes_a_report(tmp_path):
    report = tmp_path / "RESULTS.md"
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--quick", "--json", "--results", str(report)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=400,  # guards a hang; ~60-90 s normally
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    for k in KEYS:
        assert k in out, k
    assert out["quick"] is True
    for k in ("baseline_designs_per_s", "forward_designs_per_s", "bound_designs_per_s", "peer_designs_per_s",
              "peer_2p_designs_per_s"):
        assert out[k] > 0
    # correctness checks the runner makes on its own designs
    assert out["baseline_vs_jaxbeam_max_abs"] < 1e-8
    assert out["peer_vs_jaxbeam_max_abs"] < 1e-8
    assert out["peer_2p_processes_used"] == 2
    vg = out["value_grad"]
    assert vg["peer_vs_jaxbeam_forward_max_abs"] < 1e-8 and vg["value_max_abs"] < 1e-8
    assert vg["grad_rel_err_median"] < 1e-5 and vg["n_variables"] == 10
    assert out["reduced_vs_full_max_abs"] < 1e-6
    assert out["recompiled_for_new_batch"] is False
    # the 2p rows on the two Dask workers
    assert out["two_process"]["64"]["forward_designs_per_s"] > 0 and out["two_process"]["64"]["bound_designs_per_s"] > 0
    # engine overhead (quick: chunk 256, K = 2): the same chunks as plain loops and as engine tasks to a store
    ov = out["engine_overhead"]
    assert (ov["chunk"], ov["k"]) == (256, 2) and ov["designs"] == 2 * ov["k"] * ov["chunk"]
    assert ov["max_abs_diff"] < 1e-9 and ov["finite"] == ov["designs"] and ov["retried"] == 0
    assert ov["designs_per_s_a"] > 0 and ov["designs_per_s_b"] > 0 and ov["per_task_s"] > 0
    assert ov["overhead"] == pytest.approx(1 - ov["designs_per_s_b"] / ov["designs_per_s_a"])
    assert ov["designs_per_s_a"] == pytest.approx(ov["designs"] / np.mean(ov["wall_a_s"]))
    assert ov["store_bytes"] > 0
    # the sweep: 2 fresh workers, chunks streamed into a Zarr store by a fresh client process
    sw = out["sweep"]
    assert out["sweeps"]["256"] == sw and (sw["n"], sw["chunk"], sw["chunks"]) == (2048, 256, 8)
    assert sw["finite"] == sw["n"]
    assert sw["compiled_versions"] == [1, 1] and sw["retried"] == 0
    assert sw["designs_per_s"] == pytest.approx(sw["n"] / sw["wall_s"])
    assert sw["wall_over_old_pool"] == pytest.approx(out["old_pool_sweep"]["designs_per_s"] / sw["designs_per_s"])
    assert out["old_pool_sweep"]["source"].endswith("af0c314")
    assert len(sw["worker_peak_rss_mib"]) == 2 and min(sw["worker_peak_rss_mib"]) > 50
    mon = sw["rss_monitor"]
    assert mon["processes_at_peak"] >= 3  # the client and both workers were counted
    assert sw["all_processes_peak_rss_mib"] > mon["runner_at_start_mib"] + max(sw["worker_peak_rss_mib"]) / 2
    # the CLI's sweep (2 workers through the engine): every chunk computed, compilations per worker
    usw = out["user_path"]["sweep"]
    assert usw["chunks"] == {"total": 4, "computed": 4, "retried": 0}
    assert set(usw["compilations_per_chunk"]) <= {"worker 0", "worker 1"}
    assert sum(len(v) for v in usw["compilations_per_chunk"].values()) == 4
    assert {t["key"] for t in out["targets"]} >= {"forward_2p_over_peer_2p", "value_grad_over_peer_fd",
                                                    "grad_over_forward", "forward_over_bound"}
    text = report.read_text()
    assert "# jaxbeam benchmarks" in text
    for row in ("## Headline: targets", "competent numpy/scipy peer, both on 2 processes", "central differences",
                "naive baseline", "## The competent numpy/scipy peer", "## Value + gradient", "| met |",
                "2 Dask workers", "## Engine overhead at chunk 256", "| overhead 1 − b/a |",
                "## 2,048-design sweep on the engine", "| peak RSS of all processes of the run |",
                "| wall / the old pool's recorded wall |", "| chunks of the 4,096-design sweep: computed / total (retried) | 4 / 4"):
        assert row in text, row
