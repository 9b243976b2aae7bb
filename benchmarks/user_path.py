"""The user's path, timed as users run it: ``jaxbeam sweep`` (2 workers: a local Dask cluster, the CLI in a fresh
process, results streamed to ``sweep.zarr`` and exported to ``sweep.csv``) against the one-process eigh-only bound
on the same matrices, and the main job ``jaxbeam optimize`` cold and warm (the
persistent compilation cache), with its compile count.

Called by :func:`benchmarks.__main__.run` (``python -m benchmarks``); every number comes from the run.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SWEEP_TEMPLATE = """# written by benchmarks/user_path.py
[model]
base = "diamond-wing"
n_terms = {n_terms}
n_frequencies = 3
piezo = true
[variables]
ply_angle = {{ lower = 0.0, upper = 45.0 }}
kv = {{ lower = 0.0, upper = 0.2 }}
[sampling]
method = "lhs"
n = {n}
seed = 0
[run]
chunk = {chunk}
workers = {workers}
[output]
keys = ["damping", "damped_frequencies", "max_real_part"]
"""


def _cli(args: list[str], env: dict | None = None, timeout: float = 1800) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "jaxbeam.cli", *args], capture_output=True, text=True,
                         timeout=timeout, env=env)
    wall = time.perf_counter() - t0
    if res.returncode not in (0, 1, 2):  # 2: a usage error (timed on purpose)
        raise RuntimeError(f"jaxbeam {' '.join(args)} failed ({res.returncode}): {res.stderr[-2000:]}")
    return wall, res


def sweep_marginal(n_small: int, n_large: int, *, n_terms: int = 10, chunk: int = 1024, workers: int = 2,
                   log=print) -> dict:
    """Marginal throughput of ``jaxbeam sweep`` between an ``n_small``- and an ``n_large``-design Latin
    hypercube (cluster start-up and compilation cancel; the store and the ``sweep.csv`` export grow with n and
    count), and what its ``sweep.json`` reports: the chunks (total, computed, retried) and, per worker (``"worker
    0"``, …), the functions compiled while evaluating each of its chunks. Each sweep gets a fresh ``--out``
    folder (the CLI refuses an existing one that holds a different sweep); ``RuntimeError`` if a sweep's store
    or CSV is missing or it did not compute every chunk."""
    import json

    out = {"n_terms": n_terms, "chunk": chunk, "workers": workers, "designs": [n_small, n_large]}
    walls = []
    with tempfile.TemporaryDirectory(prefix="jaxbeam-bench-") as tmp:
        for n in (n_small, n_large):
            f = Path(tmp) / f"sweep{n}.toml"
            f.write_text(SWEEP_TEMPLATE.format(n_terms=n_terms, n=n, chunk=chunk, workers=workers))
            dest = Path(tmp) / f"out{n}"
            wall, res = _cli(["sweep", str(f), "--out", str(dest), "--quiet", "--no-plots"])
            walls.append(wall)
            log(f"  jaxbeam sweep, {n} designs, {workers} workers: {wall:.1f} s")
            meta_path = dest / "sweep.json"
            if res.returncode != 0 or not meta_path.is_file():
                raise RuntimeError(f"jaxbeam sweep of {n} designs exited {res.returncode} without {meta_path}: "
                                   f"{res.stderr[-2000:]}")
            meta = json.loads(meta_path.read_text())
            chunks = meta.get("chunks", {})
            missing = [k for k in ("store", "csv") if not Path(meta.get("files", {}).get(k, dest / "none")).exists()]
            if missing or chunks.get("computed_this_run") != chunks.get("total") or chunks.get("total") != -(-n // chunk):
                raise RuntimeError(f"jaxbeam sweep of {n} designs: files {missing} missing or chunks {chunks} "
                                   f"incomplete (expected {-(-n // chunk)})")
    out["wall_s"] = walls
    out["marginal_designs_per_s"] = (n_large - n_small) / max(walls[1] - walls[0], 1e-9)
    counts = meta.get("compilations_per_chunk", {})
    out["compilations_per_chunk"] = counts
    out["recompiled_after_first_chunk"] = any(c != 0 for v in counts.values() for c in v[1:])
    out["chunks"] = {"total": chunks["total"], "computed": chunks["computed_this_run"],
                     "retried": len(chunks.get("retried", []))}
    out["solver"] = meta.get("solver")
    return out


def sweep_bound(n_terms: int = 10, batch: int = 1024, reps: int = 5) -> dict:
    """The one-process eigh-only bound on the sweep's own matrices: ``eigh`` of the mass-normal K̃ (N×N) of
    ``batch`` designs of the sweep's family, and the in-process forward rate of the sweep's compiled function."""
    import jax
    import jax.numpy as jnp

    from jaxbeam.control.reduced import mass_normal_system
    from optimize.model import WingModel
    from optimize.sweep import SweepSpec, _batched

    m = WingModel(base="diamond-wing", n_terms=n_terms, n_frequencies=3, piezo=True)
    rng = np.random.default_rng(1)
    x = np.stack([rng.uniform(0, 45, batch), rng.uniform(0, 0.2, batch)], axis=1)

    def kt(r):
        b, lay, _ = m.parts({"ply_angle": r[0], "kv": r[1]})
        return mass_normal_system(b, lay, n_terms=n_terms)[0]

    K = jax.block_until_ready(jax.jit(jax.vmap(kt))(jnp.asarray(x)))
    eigh = jax.jit(jax.vmap(lambda a: jnp.linalg.eigh(a, symmetrize_input=False)))
    fwd, _ = _batched(SweepSpec(m, ("ply_angle", "kv"), ("damping", "damped_frequencies", "max_real_part"),
                                chunk=batch))
    xj = jnp.asarray(x)
    jax.block_until_ready(eigh(K))
    jax.block_until_ready(fwd(xj))
    tb, tf = [], []
    for _ in range(reps):  # interleaved
        t0 = time.perf_counter()
        jax.block_until_ready(eigh(K))
        tb.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        jax.block_until_ready(fwd(xj))
        tf.append(time.perf_counter() - t0)
    return {"n_dofs": int(K.shape[-1]), "batch": batch, "bound_designs_per_s": batch / float(np.median(tb)),
            "forward_designs_per_s": batch / float(np.median(tf))}


def main_job(log=print) -> dict:
    """``jaxbeam optimize`` (built-in default problem) cold (an empty compilation cache) and warm (the same
    cache again), with the XLA compilations each run logs (``JAX_LOG_COMPILES=1``)."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, JAXBEAM_CACHE_DIR=str(Path(tmp) / "cache"), JAX_LOG_COMPILES="1")
        env.pop("JAXBEAM_NO_CACHE", None)
        env.pop("JAX_COMPILATION_CACHE_DIR", None)
        for label in ("cold", "warm"):
            wall, res = _cli(["optimize", "--out", str(Path(tmp) / label), "--quiet"], env=env)
            compiled = res.stderr.count("Finished XLA compilation")
            hits = res.stderr.count("Persistent compilation cache hit")
            out[label] = {"wall_s": wall, "xla_compilations": compiled, "cache_hits": hits,
                          "exit_code": res.returncode}
            log(f"  jaxbeam optimize ({label} cache): {wall:.1f} s, {compiled} XLA compilations, {hits} cache hits")
        nocache = dict(env, JAXBEAM_NO_CACHE="1")
        wall, res = _cli(["optimize", "--out", str(Path(tmp) / "nocache"), "--quiet"], env=nocache)
        out["no_cache"] = {"wall_s": wall, "xla_compilations": res.stderr.count("Finished XLA compilation"),
                           "exit_code": res.returncode}
        log(f"  jaxbeam optimize (JAXBEAM_NO_CACHE=1): {wall:.1f} s")
    return out


def cli_latency(log=print) -> dict:
    """Wall time of ``jaxbeam --help``, a usage error and one single-design analysis (warm cache)."""
    out = {}
    for label, args in (("--help", ["--help"]), ("usage error", ["modes", "--n-terms", "x"]),
                        ("modes --example diamond-wing", ["modes", "--example", "diamond-wing"])):
        _cli(args)  # warm the cache / page cache
        walls = [_cli(args)[0] for _ in range(3)]
        out[label] = float(np.median(walls))
        log(f"  jaxbeam {' '.join(args)}: {out[label]:.2f} s")
    return out


def run(quick: bool = False, log=print) -> dict:
    """Every user-path measurement (``quick``: small sweeps, no main-job runs)."""
    n_small, n_large = (1024, 4096) if quick else (4096, 65536)
    res = {"bound": sweep_bound(reps=3 if quick else 7)}
    log(f"  sweep bound (eigh only, 1 process): {res['bound']['bound_designs_per_s']:,.0f} designs/s; "
        f"forward in-process {res['bound']['forward_designs_per_s']:,.0f}/s")
    res["sweep"] = sweep_marginal(n_small, n_large, log=log)
    res["sweep"]["per_bound"] = res["sweep"]["marginal_designs_per_s"] / res["bound"]["bound_designs_per_s"]
    if not quick:
        res["main_job"] = main_job(log=log)
        res["cli"] = cli_latency(log=log)
    return res


def _counts(per_chunk: list[int]) -> str:
    """``[7, 0, 0, 0]`` as "7 in its first chunk, 0 in each of the other 3"."""
    first, rest = per_chunk[0], per_chunk[1:]
    if not rest:
        return f"{first} in its only chunk"
    if not any(rest):
        return f"{first} in its first chunk, 0 in each of the other {len(rest)}"
    return f"{first} in its first chunk, then {rest}"


def markdown(up: dict) -> list[str]:
    """The "User path" section of RESULTS.md: measured values beside the issue's targets."""
    b, sw = up["bound"], up["sweep"]
    yes = lambda ok: "yes" if ok else "**no**"  # noqa: E731
    L = ["## User path (as users run it: the CLI in fresh processes)\n",
         f"`jaxbeam sweep` of a piezo diamond Latin hypercube (θ, K_v; n_terms = {sw['n_terms']}, N = {b['n_dofs']} dofs, "
         f"chunk {sw['chunk']}, {sw['workers']} workers: a local Dask cluster, solver "
         f"{((sw.get('solver') or {}).get('solver', '?'))}; chunks streamed to `sweep.zarr`, then `sweep.csv` "
         f"exported), marginal throughput between {sw['designs'][0]:,} and {sw['designs'][1]:,} designs (cluster "
         "start-up and compilation cancel; the store and the CSV export count), against the one-process "
         "`eigh`-only bound on the sweep's own N×N mass-normal matrices.\n",
         "| quantity | measured | target | met |", "|---|---|---|---|",
         f"| sweep marginal throughput, {sw['workers']} workers | {sw['marginal_designs_per_s']:,.0f} designs/s | | |",
         f"| chunks of the {sw['designs'][1]:,}-design sweep: computed / total (retried) | "
         f"{sw['chunks']['computed']} / {sw['chunks']['total']} ({sw['chunks']['retried']}) | | |",
         f"| bound (`eigh` only, 1 process, batch {b['batch']}) | {b['bound_designs_per_s']:,.0f} designs/s | | |",
         f"| sweep / bound | {sw['per_bound']:.2f}× | ≥ 1.2× | {yes(sw['per_bound'] >= 1.2)} |",
         f"| sweep's compiled function in-process / bound | {b['forward_designs_per_s'] / b['bound_designs_per_s']:.0%} | | |",
         f"| recompiled after the first chunk in any worker | {'yes' if sw['recompiled_after_first_chunk'] else 'no'} "
         f"({'; '.join(f'{k}: {_counts(v)}' for k, v in sw['compilations_per_chunk'].items())}) | no | "
         f"{yes(not sw['recompiled_after_first_chunk'])} |"]
    mj = up.get("main_job")
    if mj:
        c, w = mj["cold"], mj["warm"]
        L += [f"| `jaxbeam optimize` (default problem), empty compile cache | {c['wall_s']:.1f} s, "
              f"{c['xla_compilations']} XLA compilations | ≤ 30 s, ≤ 25 | {yes(c['wall_s'] <= 30 and c['xla_compilations'] <= 25)} |",
              f"| `jaxbeam optimize`, warm cache | {w['wall_s']:.1f} s ({w['xla_compilations']} programs, "
              f"{w['cache_hits']} of them loaded from the cache) | ≤ 10 s | {yes(w['wall_s'] <= 10)} |",
              f"| `jaxbeam optimize`, JAXBEAM_NO_CACHE=1 | {mj['no_cache']['wall_s']:.1f} s | | |"]
    cl = up.get("cli")
    if cl:
        for k, v in cl.items():
            target = 3.0 if k.startswith("modes") else 1.0
            L.append(f"| `jaxbeam {k}` (warm cache, median of 3) | {v:.2f} s | < {target:g} s | {yes(v < target)} |")
    L.append("")
    return L
