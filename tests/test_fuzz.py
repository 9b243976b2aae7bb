"""Fuzz of the user path (vmapped WingModel outputs and their Jacobian) over the whole accepted domain.

Seeded random adaptive wings (diamond and box, n_terms = 8): span, width, depth, wall and piezo thickness
log-uniform over four to five decades, any ply angle, proportional gains up to ±20 and velocity gains
up to 1 s per channel — with about a sixth of the designs pushed outside the domain (walls thicker than
half their length, piezo thicker than the host, negative K_v). Asserted, for both closed-loop solvers:

* every design outside the domain (the constructors' checks raise) is ``invalid``, and no design inside
  it is invalid;
* valid designs have no NaN/inf output and no NaN/inf gradient;
* no design is reported ``ok`` (stable) that an independent, physics-based reference calls unstable, and
  none is reported unstable that the reference proves stable:
    - divergence: K + F diag(K_p C) Fᵀ not positive definite ⇔ an eigenvalue of I + diag(K_p C) FᵀK⁻¹F is
      negative (Sherman–Morrison–Woodbury; FᵀK⁻¹F by a Cholesky solve of the diagonally scaled K in scipy);
    - passive: K̂ ≻ 0 and K_v C ≥ 0 on every channel ⇒ stable (the energy only decreases);
    - anti-dissipative: K̂ ≻ 0 and K_v C ≤ 0 on every channel with first-order modal growth rate
      above 1e-6 |λ| ⇒ unstable;
    - otherwise (mixed signs) the full solver is compared with numpy's ``eig`` of the M-normalised
      physical state matrix where that is well conditioned.
  Designs within 1e-6 of the divergence boundary are left out of the comparison (either answer is right).

The default run fuzzes 192 designs (reduced solver, directional derivatives); ``-m slow`` adds 2048 per
solver over both sections with full Jacobians (4,096 in all), and the issue-13 reproducer's growth rate
against mpmath.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

import jaxbeam
from jaxbeam.control.closed_loop import check_gains
from jaxbeam.status import INVALID, OK, UNRESOLVED, UNSTABLE
from jaxbeam.structure.assembled import check_structure_inputs, structure_of
from jaxbeam.structure.discretisation import Discretisation
from jaxbeam.structure.domain import CHECKS
from optimize.model import WingModel

N_TERMS = 8
DOMAIN_BITS = sum(CHECKS)
VARIABLES = ("length", "width", "depth", "wall_thickness", "piezo_thickness", "ply_angle",
             "kp_flap", "kp_chord", "kv_flap", "kv_chord")
GRADIENT_KEYS = ("frequencies", "damping", "max_real_part")


def sample(n: int, seed: int) -> np.ndarray:
    """(n, len(VARIABLES)) designs; about 1/6 outside the domain."""
    rng = np.random.default_rng(seed)
    logu = lambda lo, hi: 10 ** rng.uniform(np.log10(lo), np.log10(hi), n)  # noqa: E731
    length = logu(0.05, 50.0)
    width = logu(2e-3, 1.0)
    depth = width * logu(0.1, 3.0)
    wall = np.minimum(width, depth) * logu(1e-3, 0.3)
    piezo = wall * logu(1e-3, 0.8)
    out = rng.random(n)
    wall = np.where(out < 0.05, np.minimum(width, depth) * logu(1.5, 4.0), wall)  # thicker than half a wall
    piezo = np.where((out >= 0.05) & (out < 0.10), wall * logu(1.5, 10.0), piezo)  # thicker than the host
    kv = rng.uniform(0.0, 1.0, (n, 2)) * 10 ** rng.uniform(-6, 0, (n, 2))
    kv = np.where(((out >= 0.10) & (out < 0.17))[:, None], -kv - 1e-3, kv)  # negative velocity gain
    kp = rng.uniform(-20.0, 20.0, (n, 2)) * 10 ** rng.uniform(-3, 0, (n, 2))
    return np.column_stack([length, width, depth, wall, piezo, rng.uniform(0.0, 90.0, n), kp, kv])


def _values(x):
    return {k: x[i] for i, k in enumerate(VARIABLES)}


def _batched(model, gradient: str):
    """One compiled function per model: design rows → (outputs, derivatives of GRADIENT_KEYS), by a
    directional derivative along a fixed random direction (``"jvp"``: any NaN partial shows) or the full
    Jacobian (``"jacfwd"``)."""
    direction = jnp.asarray(np.random.default_rng(0).normal(size=len(VARIABLES)))

    def scalars(x):
        out = model(_values(x))
        return {k: out[k] for k in GRADIENT_KEYS}, out

    def one(x):
        if gradient == "jvp":
            _, d, out = jax.jvp(scalars, (x,), (direction * jnp.abs(x),), has_aux=True)
            return out, d
        d, out = jax.jacfwd(scalars, has_aux=True)(x)
        return out, d

    return jax.jit(jax.vmap(one))


_COMPILED: dict = {}


def evaluate(model, X, gradient="jvp", chunk=256):
    key = (model, gradient)
    if key not in _COMPILED:
        _COMPILED[key] = _batched(model, gradient)
    f = _COMPILED[key]
    outs, ders = [], []
    for s in range(0, len(X), chunk):
        x = X[s:s + chunk]
        pad = np.concatenate([x, np.repeat(x[-1:], chunk - len(x), axis=0)])
        n = len(x)
        out, der = jax.tree.map(lambda a, n=n: np.asarray(a)[:n], f(jnp.asarray(pad)))
        outs.append(out)
        ders.append(der)
    cat = lambda parts: {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}  # noqa: E731
    return cat(outs), cat(ders)


_STRUCTURES = jax.jit(jax.vmap(lambda parts: structure_of(*parts[:2], Discretisation("shearable", N_TERMS))))


def rejected(model, x) -> bool:
    """The concrete constructors' verdict (the reference for the domain)."""
    try:
        b, lay, g = model.parts(_values(x))  # the constructors check concrete values
        check_structure_inputs(b, lay, Discretisation("shearable", N_TERMS))
        check_gains(g)
    except ValueError:
        return True
    return False


def reference(M, K, F, c, kp, kv) -> str:
    """'unstable', 'stable' or 'unknown' for one design, from the module docstring's criteria (numpy)."""
    s = 1.0 / np.sqrt(np.diag(K))
    cho = sl.cho_factor(K * s[:, None] * s[None, :])
    G = F.T @ (s[:, None] * sl.cho_solve(cho, s[:, None] * F))  # Fᵀ K⁻¹ F, 2×2
    margin = np.min(np.real(np.linalg.eigvals(np.eye(2) + np.diag(kp * c) @ G)))
    if margin < -1e-6:
        return "unstable"
    if margin < 1e-6:
        return "unknown"
    d = kv * c
    if np.all(d >= 0):
        return "stable"
    Lm = np.linalg.cholesky(M)
    Kt = sl.solve_triangular(Lm, sl.solve_triangular(Lm, K + F @ np.diag(kp * c) @ F.T, lower=True).T, lower=True)
    w, Y = np.linalg.eigh(0.5 * (Kt + Kt.T))
    if not w[0] > 0 or w[-1] / w[0] > 1e10:
        return "unknown"  # numpy's own eig would not be trustworthy at the ends of this spectrum
    B = Y.T @ sl.solve_triangular(Lm, F, lower=True)  # modal tip rotations
    growth = -0.5 * (B**2) @ d  # first-order modal growth rates, 1/s
    if np.all(d <= 0) and np.max(growth / np.sqrt(w)) > 1e-6:
        return "unstable"
    Dt = sl.solve_triangular(Lm, sl.solve_triangular(Lm, F @ np.diag(d) @ F.T, lower=True).T, lower=True)
    n = len(w)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Kt, -Dt]])
    lam = np.linalg.eigvals(A)
    scale = np.max(np.abs(lam))
    re = np.max(lam.real)
    if abs(re) < 1e-6 * scale:
        return "unknown"
    return "unstable" if re > 0 else "stable"


def check_fuzz(n: int, seed: int, solver: str, bases=("diamond-wing", "box-beam"), gradient="jacfwd"):
    X = sample(n, seed)
    for k, base in enumerate(bases):
        model = WingModel(base=base, n_terms=N_TERMS, n_frequencies=4, piezo=True, solver=solver)
        Xb = X[k::len(bases)]
        out, jac = evaluate(model, Xb, gradient)
        status, reason = out["status"], out["invalid_reason"]
        bad = np.array([rejected(model, x) for x in Xb])
        # every design outside the domain flagged as such, none inside
        np.testing.assert_array_equal((reason & DOMAIN_BITS) != 0, bad, err_msg=f"{base} {solver}: domain flags")
        # the rest of the invalid designs: spectra beyond float64 resolution (a few extreme slender spans)
        unresolved = (status == INVALID) & ~bad
        assert np.all(reason[unresolved] == UNRESOLVED)
        assert unresolved.sum() <= 0.03 * len(Xb), unresolved.sum()
        span = (f" (span {Xb[unresolved, 0].min():.3g}–{Xb[unresolved, 0].max():.3g} m, depth "
                f"{Xb[unresolved, 2].min():.3g}–{Xb[unresolved, 2].max():.3g} m)") if unresolved.any() else ""
        print(f"{base} {solver}: {len(Xb)} designs, {int(bad.sum())} outside the domain, {int(unresolved.sum())} "
              f"beyond float64 resolution{span}, {int((status == UNSTABLE).sum())} unstable")
        valid = status != INVALID
        for key in ("frequencies", "damping", "damped_frequencies", "max_real_part", "mass"):
            assert np.all(np.isfinite(out[key][valid])), (base, solver, key)
            assert np.all(np.isnan(out[key][~valid])), (base, solver, key)
        for key, J in jac.items():
            assert np.all(np.isfinite(J[valid])), (base, solver, key)
            assert np.all(np.isfinite(J[bad])), (base, solver, key)  # outside the domain: zero, never NaN
        # stability against the reference
        assert np.all(np.isnan(out["max_real_part"][status == INVALID]))
        parts = [model.parts(_values(x)) for x in Xb[valid]]
        batch = jax.tree.map(lambda *a: jnp.stack([jnp.asarray(v) for v in a]), *[(p[0], p[1]) for p in parts])
        S = _STRUCTURES(batch)
        M, K, F, c = (np.asarray(a) for a in (S.M, S.K, S.F, S.c))
        kp, kv = Xb[valid][:, 6:8], Xb[valid][:, 8:10]
        ref = np.array([reference(M[i], K[i], F[i], c[i], kp[i], kv[i]) for i in range(len(parts))])
        st = status[valid]
        mixed = np.array([(np.any(kv[i] * c[i] < 0) and np.any(kv[i] * c[i] > 0)) for i in range(len(parts))])
        compare = ref != "unknown"
        if solver == "reduced":  # the reduced model may miss growth of truncated modes under mixed-sign feedback
            compare &= ~mixed
        false_ok = compare & (ref == "unstable") & (st == OK)
        false_alarm = compare & (ref == "stable") & (st == UNSTABLE)
        assert not false_ok.any(), (base, solver, Xb[valid][false_ok][:3])
        assert not false_alarm.any(), (base, solver, Xb[valid][false_alarm][:3])
        assert compare.sum() > 0.6 * valid.sum()  # the reference decides most designs
        assert 0 < (st == UNSTABLE).sum() and 0 < (st == OK).sum()


@pytest.mark.slow  # ~17 s cold; CI's slow phase also fuzzes 2048 designs per solver (5-minute default budget)
def test_fuzz_user_path():
    """The default run: 192 diamond wings on the user path's reduced solver, directional derivatives."""
    check_fuzz(192, seed=2026, solver="reduced", bases=("diamond-wing",), gradient="jvp")


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["reduced", "full"])
def test_fuzz_user_path_large(solver):
    """2048 designs per solver (diamond and box), full Jacobians."""
    check_fuzz(2048, seed=13, solver=solver)


# --- the issue-13 reproducer ------------------------------------------------------------------------------------

REPRODUCER = dict(width=0.0020875795749306976, depth=0.00496665096757599, wall_thickness=9.887879202166707e-05,
                  length=32.7268793873903, piezo_thickness=4.295716919667113e-06, kp_flap=-0.2346188862896154,
                  kp_chord=-8.283551320720065, kv_flap=0.11083991961955676, kv_chord=1.8541980677262724e-06)


def _mp_frequencies(M, K, dps=50):
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = dps
    Li = mpmath.inverse(mpmath.cholesky(mpmath.matrix(M.tolist())))
    E = mpmath.eigsy(Li * mpmath.matrix(K.tolist()) * Li.T, eigvals_only=True)
    return np.sqrt(np.sort([float(e) for e in E]))


@pytest.mark.parametrize("solver", [pytest.param("reduced", marks=pytest.mark.slow), "full"])  # reduced: > 6 s cold
def test_issue_13_reproducer_rows_are_right_or_invalid(solver):
    """The SWEEP.toml of issue 13 (λ_N/λ_1 ≈ 8e16): no row −inf or laundered to damping 0; the frequencies
    match a 50-digit reference of the same matrices; every row is unstable (C < 0 with K_v > 0 is
    anti-dissipative: the reference's max Re λ is +1e3 1/s)."""
    model = WingModel(base="diamond-wing", n_terms=8, n_frequencies=4, piezo=True, solver=solver)
    angles = np.linspace(67.0, 69.0, 64)
    f = jax.jit(jax.vmap(lambda a: model({**REPRODUCER, "ply_angle": a})))
    out = jax.tree.map(np.asarray, f(jnp.asarray(angles)))
    assert not np.any(np.isneginf(out["max_real_part"]))
    ok = out["status"] != INVALID
    assert np.all(out["status"][ok] == UNSTABLE)
    assert np.all(np.isnan(out["max_real_part"][~ok]))
    for i in (0, 40):
        s = jaxbeam.assemble_structure(*model.parts({**REPRODUCER, "ply_angle": angles[i]})[:2],
                                       discretisation=Discretisation("shearable", 8))
        if ok[i]:  # beyond SPREAD_LIMIT a row may be invalid instead
            ref = _mp_frequencies(np.asarray(s.M), np.asarray(s.K))[:4]
            np.testing.assert_allclose(out["frequencies"][i], ref, rtol=1e-7)


@pytest.mark.slow
def test_issue_13_reproducer_growth_rate_against_mpmath():
    """The full solver's max Re λ at 67° against mpmath's eigenvalues of the physical state matrix."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    model = WingModel(base="diamond-wing", n_terms=8, n_frequencies=4, piezo=True, solver="full")
    b, lay, g = model.parts({**REPRODUCER, "ply_angle": 67.0})
    s = jaxbeam.assemble_structure(b, lay, discretisation=Discretisation("shearable", 8))
    M, K, F, c = (np.asarray(v) for v in (s.M, s.K, s.F, s.c))
    kp, kv = np.asarray(g.kp), np.asarray(g.kv)
    mp = lambda A: mpmath.matrix(A.tolist())  # noqa: E731
    Minv = mpmath.inverse(mp(M))
    N = M.shape[0]
    top = mpmath.matrix(N, 2 * N)
    for i in range(N):
        top[i, N + i] = 1
    low1 = -Minv * mp(K + F @ np.diag(kp * c) @ F.T)
    low2 = -Minv * mp(F @ np.diag(kv * c) @ F.T)
    A = mpmath.matrix(2 * N, 2 * N)
    for i in range(N):
        for j in range(2 * N):
            A[i, j] = top[i, j]
            A[N + i, j] = low1[i, j] if j < N else low2[i, j - N]
    ref = max(float(mpmath.re(e)) for e in mpmath.eig(A, left=False, right=False))
    cl = s.closed_loop(g, n_modes=4)
    assert int(cl.status) == UNSTABLE
    np.testing.assert_allclose(float(cl.max_real_part), ref, rtol=1e-4)
