"""Benchmark runner: ``python -m benchmarks [--quick] [--json] [--results PATH]``.

Measures, in one process (plus two Dask worker processes for the all-core figures), on the same random designs
(:func:`benchmarks.sample_designs`), float64:

* naive baseline — :mod:`benchmarks.baseline_numpy`, a Python loop per design (numpy/scipy, full 2N-state
  ``scipy.linalg.eig``), single process; cross-checked against jaxbeam's full solution;
* competent peer — :mod:`benchmarks.peer_numpy`: the same reduced model as jaxbeam's forward path, written
  the way a scipy user would (assembly vectorised over designs, then per design ``scipy.linalg.eigh(K, M,
  subset_by_index=…)``, ``cho_factor``/``cho_solve`` static corrections, the small state matrix's
  ``eigvals``), in one process and in two ``multiprocessing`` (spawn) processes; cross-checked against
  jaxbeam's reduced forward to 1e-8;
* value + gradient — the tailoring family (ten variables: per-wall ply angles and thicknesses, K_v, span;
  :data:`benchmarks.TAILOR_VARIABLES`): jaxbeam's ``jax.value_and_grad`` (vmap) against the peer's central
  differences (2n + 1 peer evaluations per design), both single process; values and gradients cross-checked;
* forward — design → a_ij, b_i → M, K, K_c → reduced closed loop (:mod:`jaxbeam.control.reduced`) → damping of
  the 3 lowest modes, jit + vmap (batches above 1024 in chunks of 1024, forward and bound alike), batches 1, 64, 1024, 8192;
* full — the same with jaxbeam's full 2N-state ``eigvals`` (:func:`jaxbeam.control.closed_loop.closed_loop_of_system`);
* bound — ``eigh`` of the same N×N undamped problem (its symmetric standard form) alone, same batch and
  cores: no design can be evaluated faster than its undamped eigenproblem with these kernels;
* gradient — reverse-mode gradient of the smooth minimum of the first two damping factors with respect to
  all six design variables, as a ratio to the forward pass;
* compile times, recompilation check, n_terms scan (6 … 14), a profile of where the forward time goes;
* two Dask workers (:func:`optimize.engine.engine`, ``PJRT_NPROC=1`` and one BLAS thread each; docs/theory.md
  §8; :mod:`benchmarks.engine`): the same functions on half the batch each, the engine's overhead at chunk 4096
  (plain loops in the workers against engine tasks streamed to a Zarr store), and a chunked 1e6-design sweep on
  fresh workers streamed to a store, with its wall time and peak memory against the old subprocess pool's.

Full mode rewrites ``benchmarks/RESULTS.md``; ``--quick`` (small sizes, for the tests) writes only where
``--results`` says. ``--json`` prints one JSON object on stdout (the text report goes to stderr).
Timings are medians of interleaved repeats (the machine is shared); ratios compare measurements taken in
the same run. The benchmark is not a test: nothing here asserts performance, only correctness.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

# before numpy/JAX load: one OpenBLAS thread in the runner (the Dask workers get theirs from optimize.engine's
# WORKER_ENV). With the default two threads on the shared 2-core host, the gradient's LAPACK calls ran 10–40×
# slower in some runs (OpenBLAS threads spinning against other jobs); docs/theory.md §8 found one thread faster
# for these sizes anyway.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402, I001

import benchmarks as bm  # noqa: E402  (imports jaxbeam first)
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from benchmarks import baseline_numpy, peer_numpy, user_path  # noqa: E402
from benchmarks import engine as bench_engine  # noqa: E402
from benchmarks.engine import on_workers, peak_rss_mib  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

FULL = dict(
    quick=False, batches=(1, 64, 1024, 8192), scan=(6, 8, 10, 12, 14), scan_batch=1024, conv_designs=128,
    baseline_designs=300, reps=5, full_batch=1024, grad_batches=(1024,), two_proc_batches=(1024, 8192),
    two_proc_grad_batches=(1024,), sweep_n=1_000_000, sweep_chunks=(1024, 4096), converged_tol=1e-7,
    peer_designs=1024, peer_reps=5, tailor_batch=1024, fd_designs=128,
    overhead_chunk=4096, overhead_k_min=8, overhead_target_s=24.0, trivial_tasks=400, worker_timeout=600,
)
#: --quick: one size of everything and no six-variable gradient (its compile alone exceeds the tests' time
#: budget on the shared host); exercises every other code path — Dask workers, the engine overhead (chunk 256,
#: K = 2), the sweep to a store, the peer on two processes, the tailoring family's value + gradient (batch 16)
#: against the peer's central differences — at small sizes
QUICK = dict(
    quick=True, batches=(64,), scan=(6,), scan_batch=64, conv_designs=8, baseline_designs=8, reps=2,
    full_batch=64, grad_batches=(), two_proc_batches=(64,), two_proc_grad_batches=(), sweep_n=2048,
    sweep_chunks=(256,), converged_tol=1e-5, peer_designs=64, peer_reps=2, tailor_batch=16, fd_designs=8,
    overhead_chunk=256, overhead_k_min=2, overhead_target_s=0.0, trivial_tasks=50, worker_timeout=180,
)
#: reduced-solver settings: retained modes m, static-correction orders p (2m + 4p states). For the 3
#: reported modes (4, 3) — 20 states — was as accurate as (8, 2) — 24 — to within 3e-8 on 6144 designs
#: (higher static orders buy more than more modes); checked at run time below
N_MODES, N_STATIC = 4, 3
WORKERS = 2
CROSSCHECK_TOL = 1e-8
#: central-difference step of the peer's gradient, relative to max(|x_i|, 10 % of the variable's range)
#: (:func:`benchmarks.peer_numpy.fd_steps`): on 64 random tailoring designs the FD error against jaxbeam's
#: reverse-mode gradient was 1.5e-6 max at 1e-4 and 1.6e-5 at 1e-5 (round-off), so 1e-4
FD_REL = 1e-4
#: FD and reverse-mode gradients agree when max_i |Δg_i s_i| / max_i |g_i s_i| (s_i = each variable's step
#: scale) is below this. The objective has kinks where an electrode-polarity boundary (σ = sign of the
#: coordinate from the pole) passes a corner — every symmetric diamond, e.g. the nominal one, where the
#: one-sided derivatives w.r.t. one wall's thickness differed by 12 % when this was written (the run
#: measures them again) — so the check uses random designs, asserts the median and reports the designs
#: beyond the tolerance rather than failing on a rare FD step across such a kink.
GRAD_TOL = 1e-5
#: the targets of issue 11 item 6, checked (not asserted) in the report: (key, comparison, threshold)
TARGETS = (
    ("forward_2p_over_peer_2p", ">=", 3.0),
    ("value_grad_over_peer_fd", ">=", 15.0),
    ("grad_over_forward", "<=", 2.0),
    ("tailor_grad_over_forward", "<=", 2.0),
    ("forward_over_bound", ">=", 0.75),
)


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def block(x):
    return jax.block_until_ready(x)


def interleaved(cases: dict, reps: int) -> dict:
    """Median wall time (s) of each ``name: (fn, args)``, repeats interleaved across cases (after one warm
    call each), so load changes on the shared machine hit every case alike."""
    for f, a in cases.values():
        block(f(*a))
    times = {k: [] for k in cases}
    for _ in range(reps):
        for k, (f, a) in cases.items():
            t = time.perf_counter()
            block(f(*a))
            times[k].append(time.perf_counter() - t)
    return {k: float(np.median(v)) for k, v in times.items()}


def first_call(f, *a) -> float:
    t = time.perf_counter()
    block(f(*a))
    return time.perf_counter() - t


def machine() -> dict:
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import scipy

    return dict(
        cpu=cpu, cores=os.cpu_count(), python=platform.python_version(), jax=jax.__version__,
        jaxlib=jax.lib.__version__ if hasattr(jax.lib, "__version__") else jax.__version__,
        numpy=np.__version__, scipy=scipy.__version__, platform=platform.platform(),
        pjrt_nproc=os.environ.get("PJRT_NPROC"), load_average=list(os.getloadavg()),
    )


# --- the benchmark ------------------------------------------------------------------------------------


def run(cfg: dict) -> dict:
    t_start = time.perf_counter()
    res: dict = dict(machine=machine(), config={k: v for k, v in cfg.items()}, n_modes=N_MODES, n_static=N_STATIC)
    res["reduced_states"] = 2 * N_MODES + 4 * N_STATIC
    reps = cfg["reps"]
    Bmax = max(cfg["batches"])
    X = bm.sample_designs(max(Bmax, cfg["scan_batch"], cfg["full_batch"]), seed=0)

    # validate one concrete design of the family (the jitted paths skip checks)
    from jaxbeam.control.closed_loop import check_design

    beam0, _ = bm.design(jnp.asarray(bm.NOMINAL))
    check_design(beam0, bm.LAYOUT, 8)

    # 1. convergence in n_terms (full reference) and scaling of forward/bound with n_terms
    log("== n_terms scan")
    Xc = jnp.asarray(X[: cfg["conv_designs"]])
    conv, scan, scan_compile = {}, [], {}
    for nt in cfg["scan"]:
        fns = bm.make_functions(nt, N_MODES, N_STATIC)
        conv[nt] = np.asarray(fns["full"](Xc))
        xs = jnp.asarray(X[: cfg["scan_batch"]])
        c_fwd = first_call(fns["forward"], xs)
        A = fns["standard_form"](xs)
        c_bnd = first_call(fns["bound"], A)
        t = interleaved({"forward": (fns["forward"], (xs,)), "bound": (fns["bound"], (A,))}, max(2, reps - 2))
        B = cfg["scan_batch"]
        scan_compile[(nt, cfg["scan_batch"])] = dict(forward=c_fwd - t["forward"], bound=c_bnd - t["bound"])
        scan.append(dict(n_terms=nt, n_dofs=4 * nt, forward_designs_per_s=B / t["forward"],
                         bound_designs_per_s=B / t["bound"], forward_over_bound=t["bound"] / t["forward"],
                         forward_compile_s=c_fwd - t["forward"]))
        log(f"  n_terms={nt}: forward {B / t['forward']:.0f}/s, bound {B / t['bound']:.0f}/s, compile {c_fwd:.1f} s")
    ref_nt = cfg["scan"][-1]
    conv_err = {nt: float(np.abs(conv[nt] - conv[ref_nt]).max()) for nt in cfg["scan"]}
    for row in scan:
        row["max_abs_change_vs_last"] = conv_err[row["n_terms"]]
    converged = next((nt for nt in cfg["scan"] if conv_err[nt] < cfg["converged_tol"]), ref_nt)
    res.update(scan=scan, n_terms=converged, converged_tol=cfg["converged_tol"])
    nt = converged
    log(f"== converged n_terms = {nt} (first three damping factors within {cfg['converged_tol']:g} of n_terms={ref_nt})")

    # 2. baseline (numpy loop) and the independent cross-check
    log("== baseline")
    nb = cfg["baseline_designs"]
    baseline_numpy.damping_loop(X[:2], n_terms=nt)  # warm the basis cache
    tb = []
    for _ in range(3):
        t = time.perf_counter()
        base = baseline_numpy.damping_loop(X[:nb], n_terms=nt)
        tb.append(time.perf_counter() - t)
    res["baseline_designs_per_s"] = nb / float(np.median(tb))
    fns = bm.make_functions(nt, N_MODES, N_STATIC)
    nfull = min(nb, cfg["full_batch"])
    full_small = np.asarray(fns["full"](jnp.asarray(X[:nfull])))
    xcheck = float(np.abs(base[:nfull] - full_small).max())
    res["baseline_vs_jaxbeam_max_abs"] = xcheck
    if not xcheck < CROSSCHECK_TOL:
        raise AssertionError(f"numpy baseline and jaxbeam disagree: max |Δξ| = {xcheck:.3e} > {CROSSCHECK_TOL:g}")
    log(f"  {res['baseline_designs_per_s']:.0f} designs/s; agrees with jaxbeam full to {xcheck:.2e}")

    # 3. single process: forward, bound, full, gradient per batch; compile times
    log("== single process")
    single, compile_s = {}, {}
    for B in cfg["batches"]:
        x = jnp.asarray(X[:B])
        A = fns["standard_form"](x)
        cases = {"forward": (fns["forward"], (x,)), "bound": (fns["bound"], (A,))}
        compile_s[f"forward@{B}"] = first_call(fns["forward"], x)
        compile_s[f"bound@{B}"] = first_call(fns["bound"], A)
        if B in cfg["grad_batches"]:
            compile_s[f"grad@{B}"] = first_call(fns["grad"], x)
            cases["grad"] = (fns["grad"], (x,))
        if B == cfg["full_batch"]:
            compile_s[f"full@{B}"] = first_call(fns["full"], x)
            cases["full"] = (fns["full"], (x,))
        r = B >= 1024 and reps or max(reps, 5)
        t = interleaved(cases, r if B < 8192 else max(3, reps - 2))
        row = {f"{k}_designs_per_s": B / v for k, v in t.items()}
        row.update({f"{k}_s": v for k, v in t.items()})
        row["forward_over_bound"] = t["bound"] / t["forward"]
        if "grad" in t:
            row["grad_over_forward"] = t["grad"] / t["forward"]
        single[B] = row
        log(f"  batch {B}: " + ", ".join(f"{k} {B / v:.0f}/s" for k, v in t.items()))
    # compile = first call − steady state (functions the n_terms scan compiled already: its measurement)
    for key in list(compile_s):
        name, B = key.split("@")
        earlier = scan_compile.get((nt, int(B)), {}).get(name)
        compile_s[key] = earlier if earlier is not None else max(0.0, compile_s[key] - single[int(B)][f"{name}_s"])
    res["single"] = single
    res["compile_s_all"] = compile_s

    # 3b. the competent numpy/scipy peer, and the value + gradient workload (tailoring family)
    Bh = 1024 if 1024 in single else max(single)
    peer_section(cfg, res, X, fns, nt)
    value_grad_section(cfg, res, fns, nt)

    # recompilation: a new batch of the same size must reuse the compiled function
    B = cfg["full_batch"]
    Xn = jnp.asarray(bm.sample_designs(B, seed=12345, include_nominal=False))
    before = fns["forward"]._cache_size(), (fns["grad"]._cache_size() if B in cfg["grad_batches"] else None)
    t_new = first_call(fns["forward"], Xn)
    if B in cfg["grad_batches"]:
        first_call(fns["grad"], Xn)
    after = fns["forward"]._cache_size(), (fns["grad"]._cache_size() if B in cfg["grad_batches"] else None)
    res["recompiled_for_new_batch"] = after != before
    res["new_batch_first_call_s"] = t_new

    # accuracy of the reduced solver against the full solution on the benchmark designs
    # (every design of the largest batch, evaluated in full_batch chunks: shapes compiled already)
    nacc = (len(X) // cfg["full_batch"]) * cfg["full_batch"]
    err = np.concatenate([
        np.abs(np.asarray(fns["forward"](xa)) - np.asarray(fns["full"](xa)))
        for xa in (jnp.asarray(X[i : i + cfg["full_batch"]]) for i in range(0, nacc, cfg["full_batch"]))
    ])
    res["reduced_vs_full_max_abs"] = float(err.max())
    res["reduced_vs_full_designs"] = int(err.shape[0])
    # the nominal diamond (exact double frequencies) at gains up to 5× its optimum
    kvs = np.array([0.01, 0.05, 0.1, 0.2, 0.5])
    Xd = np.repeat(bm.NOMINAL[None], len(kvs), 0)
    Xd[:, 1] = kvs
    ed = np.abs(np.asarray(fns["forward"](jnp.asarray(Xd))) - np.asarray(fns["full"](jnp.asarray(Xd))))
    res["diamond_kv"] = kvs.tolist()
    res["diamond_reduced_vs_full_max_abs"] = ed.max(axis=1).tolist()
    if cfg["grad_batches"]:
        g = np.asarray(fns["grad"](jnp.asarray(Xd))[1])
        res["diamond_gradient_finite"] = bool(np.isfinite(g).all())
    else:
        res["diamond_gradient_finite"] = None
    log(f"  reduced vs full: max |Δξ| = {err.max():.2e} over {err.shape[0]} designs; diamond {ed.max():.2e}")

    # 4. profile of the forward path at the largest batch (full mode only: it compiles two more functions)
    Bp = max(b for b in cfg["batches"])
    res["profile"] = None
    if cfg["quick"]:
        Bp = None
    if Bp is not None:
        x = jnp.asarray(X[:Bp])
        A = fns["standard_form"](x)
        S = fns["state_matrix"](x)
        t = interleaved({"forward": (fns["forward"], (x,)), "matrices": (fns["matrices"], (x,)),
                         "undamped": (fns["undamped"], (x,)), "state_matrix": (fns["state_matrix"], (x,)),
                         "small_eigvals": (fns["small_eigvals"], (S,)), "bound": (fns["bound"], (A,))},
                        reps + 2)  # parts are differences of medians: more repeats than elsewhere
        res["profile"] = dict(
            batch=Bp, forward_s=t["forward"], assembly_s=t["matrices"], eigh_s=t["bound"],
            projections_s=max(0.0, t["undamped"] - t["matrices"] - t["bound"]),
            static_correction_s=max(0.0, t["state_matrix"] - t["undamped"]),
            reduced_eigvals_s=t["small_eigvals"],
            selection_s=max(0.0, t["forward"] - t["state_matrix"] - t["small_eigvals"]),
        )

    # 5. two Dask workers: the 2p rows, then the engine's overhead on the same workers
    from optimize.engine import engine

    log("== two Dask workers")
    timeout = cfg["worker_timeout"]
    model = (nt, N_MODES, N_STATIC)
    two = {}
    with engine(WORKERS) as eng:  # shut down on the way out, also on an error or a timeout
        half = [b // WORKERS for b in cfg["two_proc_batches"]]
        setups, _ = on_workers(
            eng.client, bench_engine.setup_rows, timeout, n_terms=nt, n_modes=N_MODES, n_static=N_STATIC,
            n_designs=max(half), seed=100, batches=half, names=("forward", "bound"),
            grad_batches=[b // WORKERS for b in cfg["two_proc_grad_batches"]])
        res["worker_compile_s"] = setups[0]["compile_s"]
        for B in cfg["two_proc_batches"]:
            row = {}
            names = ("forward", "bound") + (("grad",) if B in cfg["two_proc_grad_batches"] else ())
            for name in names:
                r = max(3, reps - 2) if B >= 8192 else reps
                _, wall = on_workers(eng.client, bench_engine.timed_run, timeout, batch=B // WORKERS, name=name,
                                     reps=r)
                row[f"{name}_designs_per_s"] = B * r / wall
            row["forward_over_bound"] = row["forward_designs_per_s"] / row["bound_designs_per_s"]
            if "grad_designs_per_s" in row:
                row["grad_over_forward"] = row["forward_designs_per_s"] / row["grad_designs_per_s"]
            if B in single:
                row["forward_speedup_vs_single"] = row["forward_designs_per_s"] / single[B]["forward_designs_per_s"]
                if "grad_designs_per_s" in row and "grad_designs_per_s" in single[B]:
                    row["grad_speedup_vs_single"] = row["grad_designs_per_s"] / single[B]["grad_designs_per_s"]
            two[B] = row
            log(f"  batch {B}: " + ", ".join(f"{k} {v:.0f}" for k, v in row.items() if k.endswith("per_s")))
        res["two_process"] = two

        log(f"== engine overhead at chunk {cfg['overhead_chunk']}")
        res["engine_overhead"] = bench_engine.overhead_section(
            eng, model, chunk=cfg["overhead_chunk"], k_min=cfg["overhead_k_min"],
            target_s=cfg["overhead_target_s"], n_trivial=cfg["trivial_tasks"], timeout=timeout, log=log)

    # 6. the chunked sweep on two fresh workers (their peak RSS is the sweep's alone), streamed to a Zarr store by a
    #    fresh client process (its memory is the sweep's, not this runner's)
    res["sweeps"] = {}
    for chunk in cfg["sweep_chunks"]:
        log(f"== sweep of {cfg['sweep_n']:,} designs, chunk {chunk}, 2 fresh Dask workers")
        res["sweeps"][chunk] = bench_engine.sweep_in_fresh_process(model, n=cfg["sweep_n"], chunk=chunk,
                                                                   timeout=timeout, total_timeout=3 * timeout)
    res["sweep"] = res["sweeps"][cfg["sweep_chunks"][0]]
    res["old_pool_sweep"] = bench_engine.OLD_POOL_SWEEP
    if 1024 in res.get("two_process", {}):  # the old pool's recorded wall, scaled to this run's machine speed
        speed = (res["two_process"][1024]["forward_designs_per_s"]
                 / bench_engine.OLD_POOL_SWEEP["two_process_forward_1024_designs_per_s"])
        for sw in res["sweeps"].values():
            sw["machine_speed_vs_reference"] = speed
            sw["wall_over_old_pool_same_machine"] = sw["wall_over_old_pool"] * speed
            sw["met"]["wall"] = bool(sw["wall_over_old_pool_same_machine"] <= bench_engine.WALL_OVER_OLD_POOL_MAX)
    res["runner_peak_rss_mib"] = peak_rss_mib()
    log("== user path (the CLI as users run it)")
    res["user_path"] = user_path.run(quick=cfg["quick"], log=log)

    # headline numbers: batch 1024 (or the largest batch in quick mode)
    h = single[Bh]
    res.update(
        batch=Bh,
        forward_designs_per_s=h["forward_designs_per_s"],
        bound_designs_per_s=h["bound_designs_per_s"],
        full_designs_per_s=single[cfg["full_batch"]].get("full_designs_per_s"),
        grad_over_forward=h.get("grad_over_forward"),
        compile_s=max(v for k, v in compile_s.items() if k.endswith(f"@{Bh}")),
        compile_s_forward=compile_s.get(f"forward@{Bh}"), compile_s_grad=compile_s.get(f"grad@{Bh}"),
        forward_over_baseline=h["forward_designs_per_s"] / res["baseline_designs_per_s"],
        forward_over_bound=h["forward_over_bound"],
        forward_over_peer=h["forward_designs_per_s"] / res["peer_designs_per_s"],
        forward_2p_over_peer_2p=(two[Bh]["forward_designs_per_s"] / res["peer_2p_designs_per_s"]
                                 if Bh in two else None),
        forward_over_bound_large={B: row["forward_over_bound"] for B, row in single.items() if B >= 1024},
        elapsed_s=time.perf_counter() - t_start,
    )
    res["targets"] = targets(res)
    res["machine"]["load_average_end"] = list(os.getloadavg())
    return res


def peer_section(cfg: dict, res: dict, X, fns: dict, nt: int) -> None:
    """The competent numpy/scipy peer (:mod:`benchmarks.peer_numpy`) on the six-variable designs: agreement
    with jaxbeam's reduced forward (asserted), designs/s in one process and in two spawned processes."""
    log("== competent numpy/scipy peer (reduced model)")
    n = cfg["peer_designs"]
    Xp = X[:n]
    kw = dict(n_terms=nt, n_modes=N_MODES, n_static=N_STATIC)
    peer = peer_numpy.damping(Xp, **kw)  # also warms the basis-integral cache
    err = float(np.abs(peer - np.asarray(fns["forward"](jnp.asarray(Xp)))).max())
    res["peer_vs_jaxbeam_max_abs"], res["peer_designs"] = err, n
    if not err < CROSSCHECK_TOL:
        raise AssertionError(f"numpy peer and jaxbeam's reduced forward disagree: max |Δξ| = {err:.3e} > {CROSSCHECK_TOL:g}")
    tp = []
    for _ in range(cfg["peer_reps"]):
        t = time.perf_counter()
        peer_numpy.damping(Xp, **kw)
        tp.append(time.perf_counter() - t)
    res["peer_designs_per_s"] = n / float(np.median(tp))
    with peer_numpy.PeerPool(WORKERS) as pool:
        peer_numpy.damping_parallel(pool, Xp, **kw)  # warm every worker's caches
        walls, used = [], []
        for _ in range(cfg["peer_reps"]):
            out, wall, u = peer_numpy.damping_parallel(pool, Xp, **kw)
            walls.append(wall)
            used.append(u)
    if not np.abs(out - peer).max() < 1e-12:  # the same code on other chunks of the same designs
        raise AssertionError("the peer's two-process results differ from its single-process ones")
    res["peer_2p_designs_per_s"] = n / float(np.median(walls))
    res["peer_2p_processes_used"] = int(min(used))
    log(f"  1 process {res['peer_designs_per_s']:.0f} designs/s, {WORKERS} processes "
        f"{res['peer_2p_designs_per_s']:.0f} designs/s (used {min(used)}); agrees with jaxbeam forward to {err:.2e}")


def value_grad_section(cfg: dict, res: dict, fns: dict, nt: int) -> None:
    """Value + gradient of the smooth-min objective on the ten-variable tailoring family: jaxbeam's
    ``value_and_grad`` (vmap, and its forward alone) against the peer's central differences, one process
    each; values, forward damping and gradients cross-checked."""
    log("== value + gradient, tailoring family (10 variables)")
    B, nfd = cfg["tailor_batch"], cfg["fd_designs"]
    Xt = bm.sample_designs(B, seed=21, tailoring=True, include_nominal=False)
    x = jnp.asarray(Xt)
    cs = res["compile_s_all"]
    c_g, c_f = first_call(fns["tailor_grad"], x), first_call(fns["tailor_forward"], x)
    t = interleaved({"grad": (fns["tailor_grad"], (x,)), "forward": (fns["tailor_forward"], (x,))}, cfg["reps"])
    cs[f"tailor_grad@{B}"], cs[f"tailor_forward@{B}"] = max(0.0, c_g - t["grad"]), max(0.0, c_f - t["forward"])
    val, grad = (np.asarray(a) for a in fns["tailor_grad"](x))
    fwd = np.asarray(fns["tailor_forward"](x))
    full = np.asarray(fns["tailor_full"](x))
    kw = dict(family=peer_numpy.ten_variable, n_terms=nt, n_modes=N_MODES, n_static=N_STATIC)
    # the peer's forward on the same designs (its ten_variable diamond must be benchmarks' one)
    err_fwd = float(np.abs(peer_numpy.damping(Xt, **kw) - fwd).max())
    if not err_fwd < CROSSCHECK_TOL:
        raise AssertionError(f"numpy peer and jaxbeam disagree on the tailoring family: max |Δξ| = {err_fwd:.3e}")
    bounds = [bm.TAILOR_BOUNDS[k] for k in bm.TAILOR_VARIABLES]
    Xf = Xt[:nfd]
    steps = peer_numpy.fd_steps(Xf, bounds, FD_REL)
    tf = []
    for _ in range(cfg["peer_reps"]):
        tt = time.perf_counter()
        fv, fg = peer_numpy.fd_value_and_grad(Xf, steps, **kw)
        tf.append(time.perf_counter() - tt)
    err_val = float(np.abs(fv - val[:nfd]).max())
    if not err_val < CROSSCHECK_TOL:
        raise AssertionError(f"numpy peer and jaxbeam objectives disagree: max |Δf| = {err_val:.3e}")
    scale = steps / FD_REL
    gerr = np.abs((fg - grad[:nfd]) * scale).max(axis=1) / np.abs(grad[:nfd] * scale).max(axis=1)
    if not np.median(gerr) < GRAD_TOL:
        raise AssertionError(f"central differences and jaxbeam's gradient disagree: median relative error "
                             f"{np.median(gerr):.2e} > {GRAD_TOL:g}")
    # the kink at a symmetric diamond: one-sided derivatives w.r.t. the first wall's thickness (peer)
    k = bm.TAILOR_VARIABLES.index("thickness_1_m")
    x0 = bm.TAILOR_NOMINAL
    hk = 1e-7 * x0[k]
    f0, fp, fm = peer_numpy.objective(x0 + np.outer([0.0, 1.0, -1.0], np.eye(len(x0))[k] * hk), **kw)
    d = Xt.shape[1]
    vg = dict(
        nominal_one_sided_dthickness1=[float((fp - f0) / hk), float((f0 - fm) / hk)],
        n_variables=d, batch=B, fd_designs=nfd, fd_evaluations_per_design=2 * d + 1, fd_rel_step=FD_REL,
        jax_value_grad_designs_per_s=B / t["grad"], jax_forward_designs_per_s=B / t["forward"],
        peer_fd_designs_per_s=nfd / float(np.median(tf)),
        peer_vs_jaxbeam_forward_max_abs=err_fwd, value_max_abs=err_val,
        grad_rel_err_max=float(gerr.max()), grad_rel_err_median=float(np.median(gerr)),
        grad_designs_beyond_tol=int((gerr >= GRAD_TOL).sum()), grad_tol=GRAD_TOL,
        reduced_vs_full_max_abs=float(np.abs(fwd - full).max()),
        compile_s_grad=cs[f"tailor_grad@{B}"], compile_s_forward=cs[f"tailor_forward@{B}"],
    )
    vg["grad_over_forward"] = t["grad"] / t["forward"]
    vg["value_grad_over_peer_fd"] = vg["jax_value_grad_designs_per_s"] / vg["peer_fd_designs_per_s"]
    res["value_grad"] = vg
    res["tailor_grad_over_forward"] = vg["grad_over_forward"]
    res["value_grad_over_peer_fd"] = vg["value_grad_over_peer_fd"]
    log(f"  jaxbeam value+grad {vg['jax_value_grad_designs_per_s']:.0f}/s (forward {vg['jax_forward_designs_per_s']:.0f}/s), "
        f"peer central differences {vg['peer_fd_designs_per_s']:.1f}/s: {vg['value_grad_over_peer_fd']:.1f}x; "
        f"FD vs JAX gradient {vg['grad_rel_err_median']:.1e} median, {vg['grad_rel_err_max']:.1e} max")


def targets(r: dict) -> list[dict]:
    """Each target of :data:`TARGETS` with its measured value and whether it is met (None: not measured)."""
    out = []
    for key, op, thr in TARGETS:
        if key == "forward_over_bound":  # every batch ≥ 1024 (the largest batch in quick mode)
            vals = r.get("forward_over_bound_large") or {r["batch"]: r["forward_over_bound"]}
            v = min(vals.values())
            batches = sorted(vals)
        else:
            v, batches = r.get(key), None
        met = None if v is None else bool(v >= thr if op == ">=" else v <= thr)
        out.append(dict(key=key, op=op, target=thr, value=v, met=met, batches=batches))
    return out


# --- report ---------------------------------------------------------------------------------------------


def _f(v, fmt="{:,.0f}"):
    return "–" if v is None else fmt.format(v)


_TARGET_LABELS = {
    "forward_2p_over_peer_2p": "jaxbeam forward / competent numpy/scipy peer, both on {w} processes (batch {B})",
    "value_grad_over_peer_fd": "jaxbeam value + gradient (reverse mode, vmap) / the peer's central differences, "
                               "{d} variables ({e} peer evaluations per design), 1 process each",
    "grad_over_forward": "gradient / forward time, 6 variables (batch {B}, 1 process)",
    "tailor_grad_over_forward": "gradient / forward time, {d} variables (batch {Bt}, 1 process)",
    "forward_over_bound": "forward / bound, 1 process, lowest over batches {bs}",
}


def _targets_table(r: dict) -> str:
    vg = r.get("value_grad") or {}
    L = ["| comparison | measured | target | met |", "|---|---|---|---|"]
    for t in r["targets"]:
        key, v = t["key"], t["value"]
        label = _TARGET_LABELS[key].format(
            w=WORKERS, B=r["batch"], d=vg.get("n_variables", "–"), e=vg.get("fd_evaluations_per_design", "–"),
            Bt=vg.get("batch", "–"), bs=", ".join(str(b) for b in (t["batches"] or [])))
        if key == "forward_over_bound":
            val, tgt = _f(v and 100 * v, "{:.0f} %"), f"{t['op'].replace('>=', '≥').replace('<=', '≤')} {100 * t['target']:.0f} %"
        else:
            val, tgt = _f(v, "{:.2f}×"), f"{t['op'].replace('>=', '≥').replace('<=', '≤')} {t['target']:g}×"
        met = "–" if t["met"] is None else ("yes" if t["met"] else "**no**")
        L.append(f"| {label} | {val} | {tgt} | {met} |")
    if r["config"]["quick"]:
        L.append("\n(`--quick`: small batches, so the ratios are not the benchmark's; the batch-≥-1024 rows use "
                 "the largest quick batch.)")
    return "\n".join(L)


def _peer_section(r: dict) -> list[str]:
    Bh, two = r["batch"], r.get("two_process", {})
    t2 = two.get(Bh, {})
    L = ["## The competent numpy/scipy peer\n"]
    L.append("`benchmarks/peer_numpy.py` solves the same reduced model as jaxbeam's forward path "
             f"(m = {r['n_modes']} retained modes + p = {r['n_static']} static-correction orders, "
             f"{r['reduced_states']} states) on the naive baseline's independent numpy assembly, vectorised over "
             "designs (chunks of 256); per design: `scipy.linalg.eigh(K, M, subset_by_index=[0, m], "
             f"driver='{peer_numpy.EIGH_DRIVER}')` (the (m+1)-th mode only for the truncation frequency), "
             "`scipy.linalg.cho_factor(K)` and p `cho_solve` orders K⁻¹F, (K⁻¹M)K⁻¹F, … with the Φ_m components "
             "removed, a 2p×2p `scipy.linalg.eigh` Rayleigh–Ritz step, and `numpy.linalg.eigvals` of the "
             f"{r['reduced_states']}-state balanced state matrix (`check_finite=False` throughout). Two "
             "processes: a spawned `multiprocessing.Pool`, `OPENBLAS_NUM_THREADS=1`, half the designs each "
             f"(started and warmed before timing; {r.get('peer_2p_processes_used', '–')} distinct processes did the work).\n")
    L.append("| designs/s | 1 process | 2 processes |\n|---|---|---|")
    L.append(f"| competent peer ({r['peer_designs']} designs) | {_f(r['peer_designs_per_s'])} | {_f(r['peer_2p_designs_per_s'])} |")
    L.append(f"| jaxbeam forward (batch {Bh}) | {_f(r['forward_designs_per_s'])} | {_f(t2.get('forward_designs_per_s'))} |")
    L.append(f"| jaxbeam / peer | {r['forward_over_peer']:.2f}× | {_f(r['forward_2p_over_peer_2p'], '{:.2f}×')} |")
    L.append(f"| naive baseline ({r['config']['baseline_designs']} designs) | {_f(r['baseline_designs_per_s'])} | – |")
    L.append(f"\nPeer vs jaxbeam reduced forward: max |Δξ| = {r['peer_vs_jaxbeam_max_abs']:.1e} over "
             f"{r['peer_designs']} designs (asserted < {CROSSCHECK_TOL:g}).\n")
    return L


def _value_grad_section(r: dict) -> list[str]:
    vg = r.get("value_grad")
    if not vg:
        return []
    L = [f"## Value + gradient: the tailoring workload ({vg['n_variables']} variables)\n"]
    L.append("Design vector (`benchmarks.TAILOR_VARIABLES`): the four walls' ply angles θ_1…θ_4 and host thicknesses "
             "h_1…h_4 of the nominal 0.254 m diamond (one [θ_i]6 laminate per wall), K_v and span L; random "
             "designs. Objective: the smooth minimum of the first two damping factors. jaxbeam: "
             "`jax.value_and_grad` vmapped over the batch; peer: central differences, "
             f"{vg['fd_evaluations_per_design']} peer evaluations per design (assembled together), step "
             f"{vg['fd_rel_step']:g}·max(|x_i|, 10 % of the range). One process each.\n")
    L.append("| quantity | value |\n|---|---|")
    L.append(f"| jaxbeam value + gradient (batch {vg['batch']}) | {_f(vg['jax_value_grad_designs_per_s'])} designs/s |")
    L.append(f"| jaxbeam forward alone (batch {vg['batch']}) | {_f(vg['jax_forward_designs_per_s'])} designs/s |")
    L.append(f"| jaxbeam gradient / forward (time) | {vg['grad_over_forward']:.2f}× |")
    L.append(f"| peer central-difference value + gradient ({vg['fd_designs']} designs) | "
             f"{_f(vg['peer_fd_designs_per_s'], '{:,.1f}')} designs/s |")
    L.append(f"| jaxbeam / peer | {vg['value_grad_over_peer_fd']:.1f}× |")
    L.append(f"| compile: value + gradient / forward | {vg['compile_s_grad']:.1f} s / {vg['compile_s_forward']:.1f} s |")
    L.append(f"| peer vs jaxbeam forward damping, max abs (batch {vg['batch']}) | {vg['peer_vs_jaxbeam_forward_max_abs']:.1e} |")
    L.append(f"| peer vs jaxbeam objective value, max abs | {vg['value_max_abs']:.1e} |")
    L.append(f"| FD vs reverse-mode gradient, max_i \\|Δg_i s_i\\| / max_i \\|g_i s_i\\|: median / max | "
             f"{vg['grad_rel_err_median']:.1e} / {vg['grad_rel_err_max']:.1e} |")
    L.append(f"| designs with FD vs reverse-mode error ≥ {vg['grad_tol']:g} | {vg['grad_designs_beyond_tol']} of {vg['fd_designs']} |")
    L.append(f"| reduced vs full 2N-state, max abs ξ1…ξ3 (batch {vg['batch']}) | {vg['reduced_vs_full_max_abs']:.1e} |")
    fw, bw = vg["nominal_one_sided_dthickness1"]
    L.append("\ns_i: each variable's FD step scale. The objective is not differentiable where an electrode-polarity "
             "boundary (σ = sign of y or x from the pole) passes a wall corner, e.g. at every symmetric diamond: "
             f"at the nominal design the one-sided derivatives w.r.t. h_1 are {fw:.4g} and {bw:.4g} (peer, step "
             "1e-7 relative). Random designs are away from such points, unless an FD step straddles one.\n")
    return L


def report_markdown(r: dict) -> str:
    m = r["machine"]
    nt, Bh = r["n_terms"], r["batch"]
    s, two = r["single"], r.get("two_process", {})
    L = []
    L.append("# jaxbeam benchmarks\n")
    L.append("Regenerated by `python -m benchmarks` (do not edit by hand). Closed-loop damping of random "
             "diamond-wing designs (ply angle, K_v, width, depth, span, wall thickness; two 1 mm PZT-4 "
             "layers; see `benchmarks/__init__.py`), float64.\n")
    L.append("## Machine\n")
    L.append(f"- CPU: {m['cpu']}, {m['cores']} cores; {m['platform']}")
    L.append(f"- Python {m['python']}, jax {m['jax']}, numpy {m['numpy']}, scipy {m['scipy']}; PJRT_NPROC={m['pjrt_nproc']}")
    L.append(f"- load average at start {m['load_average'][0]:.1f}, at end {m['load_average_end'][0]:.1f} "
             "(a shared machine: other jobs ran concurrently; timings are medians of interleaved repeats, "
             "compare ratios within this run)")
    L.append(f"- total run time {r['elapsed_s']:.0f} s\n")
    L.append(f"## Headline: targets (batch {Bh}, n_terms = {nt}: N = {4 * nt} dofs, full closed loop {8 * nt} "
             f"states, reduced {r['reduced_states']} states)\n")
    L.append("Measured ratios of this run against the targets of issue 11 (item 6); a missed target is shown "
             "as missed.\n")
    L.append(_targets_table(r))
    L.append("")
    L.append("## Throughput and checks\n")
    L.append("| quantity | value |\n|---|---|")
    L.append(f"| competent numpy/scipy peer (same reduced model, `benchmarks/peer_numpy.py`), 1 process | "
             f"{_f(r['peer_designs_per_s'])} designs/s |")
    L.append(f"| competent peer, {WORKERS} `multiprocessing` processes | {_f(r['peer_2p_designs_per_s'])} designs/s |")
    L.append(f"| naive baseline (numpy/scipy loop, full 2N-state `scipy.linalg.eig`), 1 process | "
             f"{_f(r['baseline_designs_per_s'])} designs/s |")
    L.append(f"| jaxbeam full 2N-state `eigvals`, jit+vmap, 1 process | {_f(r['full_designs_per_s'])} designs/s |")
    L.append(f"| jaxbeam forward (reduced), 1 process | {_f(r['forward_designs_per_s'])} designs/s |")
    t2 = two.get(Bh, {})
    L.append(f"| jaxbeam forward (reduced), {WORKERS} Dask workers | {_f(t2.get('forward_designs_per_s'))} designs/s |")
    L.append(f"| bound (`eigh` of the N×N mass-normal form alone), 1 process | {_f(r['bound_designs_per_s'])} designs/s |")
    L.append(f"| forward / competent peer, 1 process each | {r['forward_over_peer']:.1f}× |")
    L.append(f"| forward / competent peer, {WORKERS} processes each | {_f(r['forward_2p_over_peer_2p'], '{:.1f}×')} |")
    L.append(f"| forward / naive baseline (1 process each) | {r['forward_over_baseline']:.1f}× |")
    L.append(f"| forward / bound | {100 * r['forward_over_bound']:.0f} % |")
    L.append(f"| gradient / forward (time) | {_f(r['grad_over_forward'], '{:.2f}')}× |")
    L.append(f"| max compile time of one function at this batch | {r['compile_s']:.1f} s |")
    L.append(f"| recompiled for a new batch of the same size | {'yes' if r['recompiled_for_new_batch'] else 'no'} |")
    L.append(f"| reduced vs full, max abs error of ξ1…ξ3 ({r['reduced_vs_full_designs']} designs) | {r['reduced_vs_full_max_abs']:.1e} |")
    L.append(f"| numpy baseline vs jaxbeam full, max abs ξ difference | {r['baseline_vs_jaxbeam_max_abs']:.1e} |")
    L.append(f"| numpy peer vs jaxbeam reduced forward, max abs ξ difference ({r['peer_designs']} designs) | "
             f"{r['peer_vs_jaxbeam_max_abs']:.1e} |")
    sw = r.get("sweep")
    if sw:
        L.append(f"| {sw['n']:,}-design chunked sweep ({WORKERS} fresh Dask workers, chunk {sw['chunk']}, streamed to "
                 f"a Zarr store) | {sw['wall_s']:.0f} s, {_f(sw['designs_per_s'])} designs/s |")
        L.append(f"| sweep peak RSS per worker / both workers / all processes of the run | "
                 f"{', '.join(f'{v:.0f}' for v in sw['worker_peak_rss_mib'])} / {sw['workers_total_peak_rss_mib']:.0f}"
                 f" / {sw['all_processes_peak_rss_mib']:.0f} MiB |")
    L.append("")
    L.append("## Batch size, single process and two Dask workers (designs/s)\n")
    L.append("| batch | forward 1p | bound 1p | fwd/bound 1p | grad 1p | grad/fwd 1p | full 1p | forward 2p | bound 2p | fwd/bound 2p | grad 2p | grad/fwd 2p | 2p/1p fwd |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for B, row in s.items():
        t = two.get(B, {})
        L.append(f"| {B} | {_f(row['forward_designs_per_s'])} | {_f(row['bound_designs_per_s'])} | "
                 f"{100 * row['forward_over_bound']:.0f} % | {_f(row.get('grad_designs_per_s'))} | "
                 f"{_f(row.get('grad_over_forward'), '{:.2f}')} | {_f(row.get('full_designs_per_s'))} | "
                 f"{_f(t.get('forward_designs_per_s'))} | {_f(t.get('bound_designs_per_s'))} | "
                 f"{_f(t.get('forward_over_bound') and 100 * t['forward_over_bound'], '{:.0f} %')} | "
                 f"{_f(t.get('grad_designs_per_s'))} | {_f(t.get('grad_over_forward'), '{:.2f}')} | "
                 f"{_f(t.get('forward_speedup_vs_single'), '{:.2f}×')} |")
    L.append("\n1p: one process (in-process, `PJRT_NPROC=1`: one core). 2p: two Dask worker processes "
             "(`optimize.engine.engine(2)`: a `LocalCluster`, one thread each, `PJRT_NPROC=1` and one BLAS thread "
             "from the nanny's pre-spawn environment), half the batch each, started together by one `Client.run` "
             "(throughput = designs / wall time of both, `benchmarks/engine.py`). The baseline is always the single-process numpy loop; "
             "the bound runs on the same cores as the forward path it is compared with. Batches above "
             f"{bm.CHUNK} run as chunks of {bm.CHUNK} inside one compiled function (`lax.map`), forward, "
             "gradient and bound alike.\n")
    L.extend(bench_engine.markdown(r))
    L.extend(_peer_section(r))
    L.extend(_value_grad_section(r))
    up = r.get("user_path")
    if up:  # the user-path rows (CLI sweep, `jaxbeam optimize`), when the run measured them
        L.extend(user_path.markdown(up))
    L.append(f"## Scaling with n_terms (batch {r['config']['scan_batch']}, single process)\n")
    L.append("| n_terms | dofs | forward/s | bound/s | fwd/bound | forward compile s | max \\|Δξ1..3\\| vs n_terms="
             f"{r['config']['scan'][-1]} |")
    L.append("|---|---|---|---|---|---|---|")
    for row in r["scan"]:
        L.append(f"| {row['n_terms']} | {row['n_dofs']} | {_f(row['forward_designs_per_s'])} | "
                 f"{_f(row['bound_designs_per_s'])} | {100 * row['forward_over_bound']:.0f} % | "
                 f"{row['forward_compile_s']:.1f} | {row['max_abs_change_vs_last']:.1e} |")
    L.append(f"\nConverged n_terms = {nt}: the smallest whose first three damping factors are within "
             f"{r['converged_tol']:g} of the last column of the scan (full solution).\n")
    L.append("## Compile times (s, first call minus a steady-state call)\n")
    L.append("| function@batch | s |\n|---|---|")
    for k, v in r["compile_s_all"].items():
        L.append(f"| {k} | {v:.1f} |")
    if "worker_compile_s" in r:
        L.append("\nIn each worker (first call, including one run): " + ", ".join(
            f"{k} {v:.1f}" for k, v in r["worker_compile_s"].items()))
    L.append("")
    keys = ("assembly_s", "projections_s", "eigh_s", "static_correction_s", "reduced_eigvals_s", "selection_s")
    p = r["profile"] or dict(batch=0, forward_s=float("nan"), **{k: float("nan") for k in keys})
    L.append(f"## Where the forward time goes (batch {p['batch']}, single process)\n")
    tot = p["forward_s"]
    L.append("| part | s | share |\n|---|---|---|")
    for k, label in zip(keys, (
            "design → laminate → section a_ij, μ, C11/C22 → mass-normal K̃ (one GEMM)",
            "ΦᵀF = Yᵀ(S⁻¹F) and the rest of the undamped step",
            "`eigh` of the N×N mass-normal form (= the bound)",
            "static correction (2p pseudo-modes) and the reduced state matrix",
            f"`eigvals` of the {r['reduced_states']}-state reduced matrix",
            "mode selection, damping factors (rest)")):
        L.append(f"| {label} | {p[k]:.3f} | {100 * p[k] / tot:.0f} % |")
    L.append(f"| forward total | {tot:.3f} | |\n")
    L.append("## Reduced solver accuracy\n")
    L.append(f"m = {r['n_modes']} retained modes + p = {r['n_static']} static-correction orders "
             f"({r['reduced_states']} states instead of {8 * nt}). Max abs error of the first three damping "
             f"factors against the full 2N-state solution: {r['reduced_vs_full_max_abs']:.1e} over "
             f"{r['reduced_vs_full_designs']} random designs (K_v up to 0.5 s). Nominal diamond (exact double "
             "frequencies), K_v = " + ", ".join(f"{k:g}" for k in r["diamond_kv"]) + " s: "
             + ", ".join(f"{e:.1e}" for e in r["diamond_reduced_vs_full_max_abs"])
             + f"; gradients finite there: {r['diamond_gradient_finite']}.\n")
    return "\n".join(L) + "\n"


def summary(r: dict) -> dict:
    keys = ("baseline_designs_per_s", "forward_designs_per_s", "bound_designs_per_s", "full_designs_per_s",
            "grad_over_forward", "compile_s", "n_terms", "batch", "forward_over_baseline", "forward_over_bound",
            "reduced_vs_full_max_abs", "baseline_vs_jaxbeam_max_abs", "recompiled_for_new_batch", "n_modes",
            "n_static", "elapsed_s", "peer_designs_per_s", "peer_2p_designs_per_s", "peer_2p_processes_used",
            "peer_vs_jaxbeam_max_abs", "forward_over_peer", "forward_2p_over_peer_2p", "tailor_grad_over_forward",
            "value_grad_over_peer_fd", "value_grad", "targets", "user_path")
    out = {k: r.get(k) for k in keys}
    out["single"] = {str(k): v for k, v in r["single"].items()}
    out["two_process"] = {str(k): v for k, v in r.get("two_process", {}).items()}
    out["sweep"] = r.get("sweep")
    out["sweeps"] = {str(k): v for k, v in (r.get("sweeps") or {}).items()}
    out["engine_overhead"] = r.get("engine_overhead")
    out["old_pool_sweep"] = r.get("old_pool_sweep")
    out["scan"] = r["scan"]
    out["profile"] = r["profile"]
    out["compile_s_all"] = r["compile_s_all"]
    out["machine"] = r["machine"]
    out["quick"] = r["config"]["quick"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run, ~1 min)")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--results", default=None,
                    help="where to write the Markdown report (default: benchmarks/RESULTS.md in full mode, "
                    "nowhere with --quick)")
    args = ap.parse_args(argv)
    cfg = QUICK if args.quick else FULL
    r = run(cfg)
    md = report_markdown(r)
    path = args.results or (None if args.quick else os.path.join(HERE, "RESULTS.md"))
    if path:
        with open(path, "w") as fh:
            fh.write(md)
        log(f"wrote {path}")
    if args.json:
        print(json.dumps(summary(r), default=float))
    else:
        log(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
