r"""Accuracy of the generalized symmetric eigen-reduction against the conditioning of the design:
``python -m benchmarks.conditioning [--quick] [--out FILE.md] [--designs N] [--decades LO HI] [--seed S]``.

**What is measured.** For K x = λ M x (λ = ω², the undamped problem of an assembled structure) the
difficulty is the *spread* λ_N/λ_1 of the spectrum: slender, thin-walled, long spans put transverse-shear and
extension modes 1e10 … 1e18 times above the first bending mode. Designs are drawn at random (seeded) over both
thesis sections (``diamond-wing``, ``box-beam``) and the three Galerkin models (``shearable``,
``unshearable``, ``full``; n_terms = 8), with span/depth 3 … 3e4, depth/wall 5 … 50 and any ply angle, and
then chosen so that their spreads cover ``--decades`` evenly (a pool of candidates is ranked by a cheap
float64 estimate of the spread, λ_N of eigh(K̃) times 1/λ_1 of the K-factor reduction: each of those
methods' accurate end). Each method's λ (ascending) is compared with a **reference**: the exact eigenvalues of
the *same float64 matrices* M, K, computed by mpmath at 50 digits (Cholesky of M, K̃ = L⁻¹KL⁻ᵀ, ``eigsy``).
The errors are therefore those of the reduction alone, not of the assembly, and do not depend on the machine.

Methods (all under ``jax.jit``, float64):

* **new** — :func:`jaxbeam.linalg.generalized_eigh`: mass-normal form K̃ = L_M⁻¹ K L_M⁻ᵀ, then the
  two-sided :func:`jaxbeam.linalg.mass_normal_eigh`: the low end of the spectrum from K̃⁻¹, the high end
  from ``eigh(K̃)``, joined at a gap near the geometric middle.
* **inverse only** — the low-end solve alone (``mass_normal_eigh(both_ends=False)``: one eigensolve).
* **old K-factor** — L_K = chol(K), A = L_K⁻¹ M L_K⁻ᵀ, μ = eigh(A), λ = 1/μ (the previous
  ``generalized_eigh``; written out below).
* **eigh(K̃)** — the plain mass-normal ``eigh`` of the same K̃ (what the reduced solver did before).
* **reduced ω²** — :func:`jaxbeam.control.reduced.modal_inputs`, the undamped spectrum of the reduced
  closed-loop path (for the shearable model its own structured K̃; it assembles its own matrices, so its
  error also contains the assembly's round-off relative to M, K).

**How to read the tables.** Rows are decades of the reference spread (``1e12`` = 1e12 ≤ λ_N/λ_1 < 1e13).
*low* is the worst (over the row's designs) max relative error |λ_i − λ_i^ref|/λ_i^ref of the lowest
four eigenvalues, *all* the same over all N; ``nan`` means a non-finite λ. The second table counts, per
method, designs with a non-positive or NaN λ (*bad*) and designs that :func:`jaxbeam.linalg.resolved` flags
(*flag*; λ_N/λ_1 above :data:`jaxbeam.linalg.SPREAD_LIMIT` or a non-positive/non-finite λ). The breakdown
lines give, per method and per failure (lowest four λ off by > 1e-6; some λ off by > 1e-3; a non-positive or
NaN λ), the largest spread up to which every design was fine (*ok up to*) and the smallest at which one failed
(*from*; for the all-mode failure with the worst mode of that design, 1 = lowest), and how many inaccurate
results ``resolved`` left unflagged and how many accurate ones it flagged. The last lines give the same for
the new method with both tolerances at once, over all designs and per Galerkin model. The closed-loop table
(skipped with ``--quick``) compares max Re λ of the 2N-state closed loop
[[0, I], [−M⁻¹(K + F diag(K_p C) Fᵀ), −M⁻¹ F diag(K_v C) Fᵀ]] from mpmath ``eig`` (50 digits, the same
float64 matrices) with :func:`jaxbeam.control.closed_loop.closed_loop` (full and reduced solvers) and the
status a :class:`optimize.model.WingModel` reports for each solver. The reduced solver's max Re λ is taken
over its own 2m + 4p eigenvalues: modes above its truncation frequency are not in it.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from functools import partial

import jax
import jax.numpy as jnp
import mpmath
import numpy as np
from jax.scipy.linalg import solve_triangular

import jaxbeam
from jaxbeam.control.closed_loop import closed_loop
from jaxbeam.control.reduced import modal_inputs
from jaxbeam.linalg import SPREAD_LIMIT, cholesky_inverse, generalized_eigh, mass_normal_eigh, resolved
from jaxbeam.status import NAMES
from optimize.model import WingModel

N_TERMS = 8
BASES = ("diamond-wing", "box-beam")
MODELS = ("shearable", "unshearable", "full")
DPS = 50  # mpmath digits of the reference
N_LOW = 4  # "low modes": the lowest four eigenvalues
LOW_TOL, ALL_TOL = 1e-6, 1e-3  # accuracy asked of the low modes and of all modes
POOL_FACTOR = 8  # candidates drawn per design kept

#: the issue-13 reproducer (diamond wing, spread ≈ 8e16), without its ply angle
EXTREME = dict(width=0.0020875795749306976, depth=0.00496665096757599, wall_thickness=9.887879202166707e-05,
               length=32.7268793873903, piezo_thickness=4.295716919667113e-06, kp_flap=-0.2346188862896154,
               kp_chord=-8.283551320720065, kv_flap=0.11083991961955676, kv_chord=1.8541980677262724e-06)
#: closed-loop cases (shearable diamond wing, 64 states): label → design values
CLOSED_LOOP_CASES = {
    "nominal diamond, 30°, K_v 0.05 s": dict(ply_angle=30.0, kv=0.05),
    "slender diamond (L/d 300), 20°, K_v 0.05 s": dict(width=0.04, depth=0.02, wall_thickness=4e-4, length=6.0,
                                                       piezo_thickness=2e-5, ply_angle=20.0, kv=0.05),
    "issue-13 extreme, 67°": dict(EXTREME, ply_angle=67.0),
    "issue-13 extreme, 68°": dict(EXTREME, ply_angle=68.0),
}


# --- the methods ------------------------------------------------------------------------------------


@jax.jit
def old_k_factor(K, M):
    """λ ascending by the K-factor reduction: L_K = chol(K), A = L_K⁻¹ M L_K⁻ᵀ, λ = 1/μ(A)."""
    L = jnp.linalg.cholesky(K)
    LiM = solve_triangular(L, M, lower=True)  # L⁻¹ M
    A = solve_triangular(L, LiM.T, lower=True)  # L⁻¹ (L⁻¹ M)ᵀ = L⁻¹ M L⁻ᵀ
    mu = jnp.linalg.eigh(0.5 * (A + A.T))[0]
    return 1.0 / mu[::-1]


def _mass_normal(K, M):
    Lm = cholesky_inverse(M)
    Kt = Lm @ K @ Lm.T
    return 0.5 * (Kt + Kt.T)


@jax.jit
def plain_mass_normal(K, M):
    """λ ascending by ``eigh`` of the mass-normal K̃ = L_M⁻¹ K L_M⁻ᵀ."""
    return jnp.linalg.eigh(_mass_normal(K, M))[0]


@jax.jit
def spread_estimate(K, M):
    """λ_N/λ_1 from each one-sided reduction's accurate end (used only to choose the designs)."""
    return plain_mass_normal(K, M)[-1] / old_k_factor(K, M)[0]


@jax.jit
def inverse_only(K, M):
    """λ ascending by the one-sided inverse solve of K̃ alone (``mass_normal_eigh(both_ends=False)``)."""
    return mass_normal_eigh(_mass_normal(K, M), both_ends=False)[0]


@partial(jax.jit, static_argnames="model")
def _reduced_lam(beam, layout, model):
    return modal_inputs(beam, layout, n_terms=N_TERMS, model=model)[0]


METHODS = {
    "new": lambda case: generalized_eigh(case["K"], case["M"])[0],
    "inverse only": lambda case: inverse_only(case["K"], case["M"]),
    "old K-factor": lambda case: old_k_factor(case["K"], case["M"]),
    "eigh(K̃)": lambda case: plain_mass_normal(case["K"], case["M"]),
    "reduced ω²": lambda case: _reduced_lam(case["beam"], case["layout"], case["model"]),
}


# --- designs ----------------------------------------------------------------------------------------


def _random_values(rng) -> dict:
    """One random slender-to-stubby thin-walled design (SI units, degrees)."""
    slender = 10 ** rng.uniform(0.5, 4.5)  # span / depth
    depth = 10 ** rng.uniform(np.log10(1.5e-3), np.log10(min(0.3, 50.0 / slender)))
    wall = depth / 10 ** rng.uniform(np.log10(5.0), np.log10(50.0))
    return dict(width=depth * rng.uniform(1.0, 3.0), depth=depth, wall_thickness=wall, length=depth * slender,
                piezo_thickness=wall * 10 ** rng.uniform(-2.0, -0.5), ply_angle=rng.uniform(0.0, 90.0))


def wing_models() -> dict:
    return {base: WingModel(base=base, n_terms=N_TERMS, piezo=True, solver="full") for base in BASES}


def assemble(wm: WingModel, model: str, values: dict) -> dict | None:
    """The case (base, model, values, beam, layout, gains, M, K, F, c), or None outside the domain."""
    beam, layout, gains = wm.parts(values)
    try:
        s = jaxbeam.assemble_structure(beam, layout, discretisation=jaxbeam.Discretisation(model, N_TERMS))
    except ValueError:
        return None
    return dict(base=wm.base, model=model, values=values, beam=beam, layout=layout, gains=gains, structure=s,
                M=s.M, K=s.K, F=s.F, c=s.c)


def candidate_pool(n: int, rng, wms: dict) -> list[dict]:
    """``n`` random cases cycling over bases and models, each with its estimated log10 spread."""
    pool = []
    for i in range(n):
        base, model = BASES[i % len(BASES)], MODELS[(i // len(BASES)) % len(MODELS)]
        case = assemble(wms[base], model, _random_values(rng))
        if case is not None:
            est = float(spread_estimate(case["K"], case["M"]))
            case["log_estimate"] = math.log10(est) if est > 0 else math.nan
            pool.append(case)
    return pool


def choose(pool: list[dict], n: int, lo: float, hi: float) -> list[dict]:
    """``n`` cases whose estimated log10 spreads are nearest to n evenly spaced targets in [lo, hi]."""
    left = [c for c in pool if math.isfinite(c["log_estimate"])]
    chosen = []
    for target in np.linspace(lo, hi, n):
        if not left:
            break
        best = min(left, key=lambda c: abs(c["log_estimate"] - target))
        left.remove(best)
        chosen.append(best)
    return chosen


# --- reference and errors ---------------------------------------------------------------------------


def reference_eigenvalues(K, M) -> np.ndarray:
    """Exact eigenvalues (ascending, to ~DPS digits, rounded to float64) of the float64 pair (K, M)."""
    with mpmath.workdps(DPS):
        Li = mpmath.inverse(mpmath.cholesky(mpmath.matrix(np.asarray(M).tolist())))
        Kt = Li * mpmath.matrix(np.asarray(K).tolist()) * Li.T
        E = mpmath.eigsy(Kt, eigvals_only=True)
        return np.sort(np.array([float(e) for e in E]))


def errors(lam, ref: np.ndarray) -> dict:
    """Max relative error of the lowest N_LOW and of all λ (inf where non-finite), bad count, resolved."""
    lam = np.asarray(lam)
    with np.errstate(invalid="ignore"):
        rel = np.where(np.isfinite(lam), np.abs(lam - ref) / ref, np.inf)
    return dict(low=float(rel[:N_LOW].max()), all=float(rel.max()), worst=int(np.argmax(rel)) + 1,
                bad=int(np.sum(~np.isfinite(lam) | ~(lam > 0))), flagged=not bool(resolved(jnp.asarray(lam))))


def accurate(e: dict) -> bool:
    return e["low"] <= LOW_TOL and e["all"] <= ALL_TOL and e["bad"] == 0


def measure(case: dict) -> dict:
    """The case's reference spread and every method's errors."""
    ref = reference_eigenvalues(case["K"], case["M"])
    return dict(base=case["base"], model=case["model"], n=ref.size, spread=ref[-1] / ref[0],
                errors={name: errors(f(case), ref) for name, f in METHODS.items()})


# --- reports ----------------------------------------------------------------------------------------


def _fmt(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.1e}"


def _by_decade(rows: list[dict]):
    """(decade d, rows with 10^d ≤ spread < 10^(d+1)) in ascending order."""
    decade = {id(r): math.floor(math.log10(r["spread"])) for r in rows}
    for d in sorted(set(decade.values())):
        yield d, [r for r in rows if decade[id(r)] == d]


def error_table(rows: list[dict]) -> str:
    names = list(METHODS)
    lines = ["| spread | designs | " + " | ".join(f"{n} low | {n} all" for n in names) + " |",
             "|" + "---|" * (2 + 2 * len(names))]
    for d, group in _by_decade(rows):
        cells = [_fmt(max(r["errors"][n][k] for r in group)) for n in names for k in ("low", "all")]
        lines.append(f"| 1e{d} | {len(group)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def failure_table(rows: list[dict]) -> str:
    names = list(METHODS)
    lines = ["| spread | designs | " + " | ".join(f"{n} bad / flag" for n in names) + " |",
             "|" + "---|" * (2 + len(names))]
    for d, group in _by_decade(rows):
        cells = [f"{sum(r['errors'][n]['bad'] > 0 for r in group)} / {sum(r['errors'][n]['flagged'] for r in group)}"
                 for n in names]
        lines.append(f"| 1e{d} | {len(group)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _first(rows: list[dict], method: str, fails, where: bool = False) -> str:
    """'ok up to S, from S (k of n designs at or above)' for the predicate ``fails(errors)`` of a method;
    ``where``: also the worst mode (index of N) of the first failing design."""
    bad = sorted((r for r in rows if fails(r["errors"][method])), key=lambda r: r["spread"])
    if not bad:
        return f"never (every design up to {max(r['spread'] for r in rows):.1e})"
    first = bad[0]["spread"]
    good = [r["spread"] for r in rows if r["spread"] < first]
    upto = f"ok up to {max(good):.1e}, " if good else ""
    e = bad[0]["errors"][method]
    mode = f", worst mode {e['worst']} of {bad[0]['n']} ({bad[0]['base']} {bad[0]['model']})" if where else ""
    return (f"{upto}from {first:.1e} ({len(bad)} of {sum(r['spread'] >= first for r in rows)} designs at or "
            f"above{mode})")


def breakdown(rows: list[dict]) -> list[str]:
    """One line per method: where low modes, high modes and positivity fail, and what ``resolved`` misses."""
    lines = []
    for n in METHODS:
        low = _first(rows, n, lambda e: e["low"] > LOW_TOL)
        high = _first(rows, n, lambda e: e["all"] > ALL_TOL, where=True)
        neg = _first(rows, n, lambda e: e["bad"] > 0)
        es = [r["errors"][n] for r in rows]
        missed = sum(not accurate(e) and not e["flagged"] for e in es)
        flagged_ok = sum(accurate(e) and e["flagged"] for e in es)
        lines.append(f"- **{n}**: lowest {N_LOW} λ wrong by > {LOW_TOL:g}: {low}; some λ wrong by > {ALL_TOL:g}: "
                     f"{high}; non-positive/NaN λ: {neg}; `resolved` left {missed} inaccurate result(s) "
                     f"unflagged and flagged {flagged_ok} accurate one(s).")
    return lines


def _accurate_up_to(rows: list[dict]) -> str:
    """'up to S; first miss at S' of the new method over these rows (both tolerances on every design)."""
    fails = [r["spread"] for r in rows if not accurate(r["errors"]["new"])]
    first = min(fails, default=math.inf)
    best = max((r["spread"] for r in rows if r["spread"] < first), default=math.nan)
    return f"up to {best:.1e}" + (f", first miss at {first:.1e}" if fails else f" (no miss, {len(rows)} designs)")


def limit_lines(rows: list[dict]) -> list[str]:
    """The largest spread up to which the new method met both tolerances on every design, also per model."""
    per_model = "; ".join(f"{m}: {_accurate_up_to([r for r in rows if r['model'] == m])}"
                          for m in MODELS if any(r["model"] == m for r in rows))
    return [f"new generalized_eigh, low ≤ {LOW_TOL:g} and all ≤ {ALL_TOL:g} on every design: {_accurate_up_to(rows)} "
            f"(SPREAD_LIMIT = {SPREAD_LIMIT:.0e}).", "", f"Per model: {per_model}."]


# --- closed loop ------------------------------------------------------------------------------------


def reference_max_real(case: dict) -> float:
    """max Re λ of the 2N-state closed loop of the float64 (M, K, F, c) and gains, by mpmath ``eig``."""
    g = case["gains"]
    kp = np.asarray(g.kp) * np.asarray(case["c"])
    kv = np.asarray(g.kv) * np.asarray(case["c"])
    F = np.asarray(case["F"])
    with mpmath.workdps(DPS):
        mp = lambda a: mpmath.matrix(np.asarray(a).tolist())  # noqa: E731
        Mi = mpmath.inverse(mp(case["M"]))
        n = F.shape[0]
        stiff, damp = -Mi * (mp(case["K"]) + mp(F * kp) * mp(F.T)), -Mi * mp(F * kv) * mp(F.T)
        A = mpmath.zeros(2 * n, 2 * n)
        for i in range(n):
            A[i, n + i] = 1
            for j in range(n):
                A[n + i, j], A[n + i, n + j] = stiff[i, j], damp[i, j]
        return float(max(mpmath.re(e) for e in mpmath.eig(A, left=False, right=False)))


def _versus(x: float, ref: float) -> str:
    return f"{x:.6g} ({abs(x - ref) / abs(ref):.1e} rel)"


def closed_loop_row(label: str, values: dict, wms: dict, reduced_wm: WingModel) -> str:
    """One closed-loop case: spread, mpmath max Re λ, both solvers (relative error) and both statuses."""
    case = assemble(wms["diamond-wing"], "shearable", values)
    ref = reference_max_real(case)
    full = float(closed_loop(case["structure"], case["gains"]).max_real_part)
    red = float(closed_loop(case["structure"], case["gains"], solver="reduced").max_real_part)
    status = " / ".join(NAMES[int(w.outputs(values)["status"])] for w in (wms["diamond-wing"], reduced_wm))
    lam = reference_eigenvalues(case["K"], case["M"])
    return f"| {label} | {lam[-1] / lam[0]:.1e} | {ref:.7g} | {_versus(full, ref)} | {_versus(red, ref)} | {status} |"


def closed_loop_rows(wms: dict) -> list[str]:
    reduced_wm = WingModel(base="diamond-wing", n_terms=N_TERMS, piezo=True, solver="reduced")
    return ["| design | spread | mpmath max Re λ | full closed_loop | reduced closed_loop | "
            "WingModel status full / reduced |", "|---|---|---|---|---|---|",
            *(closed_loop_row(label, values, wms, reduced_wm) for label, values in CLOSED_LOOP_CASES.items())]


# --- driver -----------------------------------------------------------------------------------------


def run(n_designs: int, lo: float, hi: float, seed: int, with_closed_loop: bool) -> str:
    t0 = time.perf_counter()
    wms = wing_models()
    rng = np.random.default_rng(seed)
    cases = choose(candidate_pool(POOL_FACTOR * n_designs, rng, wms), n_designs, lo, hi)
    rows = []
    for i, case in enumerate(cases):
        rows.append(measure(case))
        print(f"  design {i + 1}/{len(cases)}: {case['base']} {case['model']} spread {rows[-1]['spread']:.2e}",
              file=sys.stderr)
    out = [f"# Eigen-reduction accuracy vs spread λ_N/λ_1 (python -m benchmarks.conditioning, seed {seed})", "",
           f"{len(rows)} designs (n_terms {N_TERMS}; {', '.join(BASES)}; {', '.join(MODELS)}), reference mpmath "
           f"at {DPS} digits on the same float64 matrices. Max relative error of λ = ω², lowest {N_LOW} (low) and "
           "all (all), worst per decade of the reference spread:", "", error_table(rows), "",
           "Designs with a non-positive or NaN λ (bad) and designs flagged by `jaxbeam.linalg.resolved` (flag):",
           "", failure_table(rows), "", "Where each method breaks down:", "", *breakdown(rows), "", *limit_lines(rows)]
    if with_closed_loop:
        out += ["", "Closed-loop max Re λ (1/s), shearable diamond wing, mpmath eig at 50 digits of the same "
                "64×64 state matrix:", "", *closed_loop_rows(wms)]
    out += ["", f"Wall time {time.perf_counter() - t0:.0f} s."]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.conditioning", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="10 designs, no closed-loop comparison")
    p.add_argument("--out", help="also write the Markdown report to this file")
    p.add_argument("--designs", type=int, help="number of designs (default 40, 10 with --quick)")
    p.add_argument("--decades", type=float, nargs=2, default=(4.0, 18.3), metavar=("LO", "HI"),
                   help="log10 spread range the designs are spread over (default 4 18.3)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    report = run(a.designs or (10 if a.quick else 40), *a.decades, a.seed, with_closed_loop=not a.quick)
    print(report, end="")
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            f.write(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
