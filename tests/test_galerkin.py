"""Galerkin basis and assembly of M, K; closed-form beam limits (jaxbeam/galerkin.py)."""

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.optimize as so
from _designs import assemble_jit, freqs_jit, geigh_jit, random_sections, section_jit

import jaxbeam
from jaxbeam.structure.galerkin import basis_values

# Euler–Bernoulli clamped-free roots of cos βL cosh βL = -1
EB_ROOTS = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613])


# --- basis --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2])
def test_basis_clamped_and_spans_monomials(order):
    n = 9
    xi = np.linspace(0.0, 1.0, 41)
    for p in range(order):  # N(0) = 0, and N'(0) = 0 for r = 2
        np.testing.assert_allclose(basis_values(n, order, [0.0], p), 0.0, atol=1e-14)
    # span{N_k} = span{ξ^r … ξ^(n+r-1)}: least squares reproduces every monomial
    N = basis_values(n, order, xi).T
    for k in range(order, n + order):
        coef, *_ = np.linalg.lstsq(N, xi**k, rcond=None)
        np.testing.assert_allclose(N @ coef, xi**k, atol=1e-12)
    # derivatives agree with finite differences
    h = 1e-6
    fd = (basis_values(n, order, xi[1:-1] + h) - basis_values(n, order, xi[1:-1] - h)) / (2 * h)
    np.testing.assert_allclose(basis_values(n, order, xi[1:-1], 1), fd, atol=1e-6)


# --- fixtures -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def box30():
    """Table 3.1 box at 30°: a CUS section with every coupling (a25 = -a34, a17)."""
    b = jaxbeam.box_beam_table_3_1(30.0)
    s = section_jit(b.points, b.walls)
    return np.asarray(s.a), np.asarray(s.mu), float(b.length)


def _iso_box_section(aluminium, width, depth, thickness):
    lam = jaxbeam.laminate([0.0, 37.0], thickness / 2, aluminium)  # same structure as test_section's box
    s = section_jit(jaxbeam.box_points(width, depth), lam)
    return np.asarray(s.a), np.asarray(s.mu)


def _flapwise(a, mu, length, model, n, count):
    """The lowest ``count`` frequencies whose kinetic energy is mostly flapwise (v0, θx / v_P)."""
    M, K = (np.asarray(m) for m in assemble_jit(a, mu, length, model, n))
    lam, X = geigh_jit(K, M)
    X = np.asarray(X)
    fields = jaxbeam.MODELS[model].field_names
    rows = np.concatenate([np.arange(k * n, (k + 1) * n) for k, f in enumerate(fields) if f in ("v0", "theta_x", "v_P")])
    share = np.einsum("ij,ij->j", X[rows], (M @ X)[rows])
    w = np.sqrt(np.asarray(lam))[share > 0.5]
    return w[:count]


# --- assembly -----------------------------------------------------------------------------------------


def test_assembly_is_linear_in_section_constants(box30):
    a, mu, L = box30
    rng = np.random.default_rng(3)
    a2, mu2 = rng.normal(size=(7, 7)) * a.max(), rng.normal(size=(7, 7)) * mu.max()
    a2, mu2 = a2 + a2.T, mu2 + mu2.T
    for model in jaxbeam.MODELS:
        M1, K1 = (np.asarray(m) for m in assemble_jit(a, mu, L, model, 6))
        M2, K2 = (np.asarray(m) for m in assemble_jit(a2, mu2, L, model, 6))
        M3, K3 = (np.asarray(m) for m in assemble_jit(a + 2 * a2, mu - 3 * mu2, L, model, 6))
        np.testing.assert_allclose(K3, K1 + 2 * K2, rtol=0, atol=1e-12 * np.abs(K3).max())
        np.testing.assert_allclose(M3, M1 - 3 * M2, rtol=0, atol=1e-12 * np.abs(M3).max())


@pytest.mark.slow  # > 7 s cold
@pytest.mark.parametrize("seed", [0])
def test_mass_and_stiffness_spd_over_random_designs(seed):
    checked = 0
    for pts, walls, _ in random_sections(seed, 8):
        rng = np.random.default_rng(checked)
        s = section_jit(pts, walls)
        L = rng.uniform(0.5, 5.0)
        for model in jaxbeam.MODELS:
            M, K = (np.asarray(m) for m in assemble_jit(s.a, s.mu, L, model, 6))
            for name, m in (("M", M), ("K", K)):
                np.testing.assert_allclose(m, m.T, rtol=0, atol=0, err_msg=f"{model} {name}")
                d = np.sqrt(np.diag(m))
                assert np.all(d > 0), (model, name)
                scaled = m / np.outer(d, d)  # Jacobi scaling: definiteness is scale-free
                assert np.linalg.eigvalsh(scaled).min() > 1e-13, (model, name)
            checked += 1
    assert checked == 8 * len(jaxbeam.MODELS)


# --- closed-form beam theory ------------------------------------------------------------------------------


def _timoshenko_roots(EI, kGA, rhoA, rhoI, L, count):
    """Clamped-free Timoshenko frequencies, two independent scipy solutions.

    (1) The classical frequency equation (Huang 1961; Han, Benaroya & Wei 1999, eq. 58) with
    b² = ρAω²L⁴/EI, r² = ρI/(ρA L²), s² = EI/(kGA L²), below the cut-off ω² = kGA/ρI:
    2 + [b²(r²−s²)² + 2] cosh bα cos bβ − b(r²+s²)/√(1−b²r²s²) sinh bα sin bβ = 0.
    (2) The transfer matrix exp(A L) of kGA(v''+θ') = −ρAω²v, EIθ'' − kGA(v'+θ) = −ρIω²θ with
    v = θ = 0 at the root and EIθ' = kGA(v'+θ) = 0 at the tip."""

    def huang(w):
        b2 = rhoA * w**2 * L**4 / EI
        b, r2, s2 = np.sqrt(b2), rhoI / (rhoA * L**2), EI / (kGA * L**2)
        q = np.sqrt((r2 - s2) ** 2 + 4 / b2)
        al, be = np.sqrt((q - (r2 + s2)) / 2), np.sqrt((q + (r2 + s2)) / 2)
        return (
            2 + (b2 * (r2 - s2) ** 2 + 2) * np.cosh(b * al) * np.cos(b * be)
            - b * (r2 + s2) / np.sqrt(1 - b2 * r2 * s2) * np.sinh(b * al) * np.sin(b * be)
        )

    def transfer(w):
        A = np.array([[0, 1, 0, 0], [-rhoA * w**2 / kGA, 0, 0, -1], [0, 0, 0, 1], [0, kGA / EI, (kGA - rhoI * w**2) / EI, 0]])
        P = sl.expm(A * L)  # columns 1, 3: unit v'(0), θ'(0)
        return P[3, 1] * (P[1, 3] + P[2, 3]) - P[3, 3] * (P[1, 1] + P[2, 1])

    w_eb = EB_ROOTS[-1] ** 2 * np.sqrt(EI / (rhoA * L**4))
    grid = np.linspace(1e-3 * w_eb, 1.2 * w_eb, 600)  # roots are >= 0.05 w_eb apart
    assert grid[-1] ** 2 < kGA / rhoI  # the roots sought lie below the cut-off frequency
    out = []
    for f in (huang, transfer):
        v = np.array([f(w) for w in grid])
        idx = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))[:count]
        out.append(np.array([so.brentq(f, grid[i], grid[i + 1], xtol=1e-13, rtol=1e-15) for i in idx]))
    return out


def test_shearable_matches_timoshenko_closed_form(aluminium):
    # stubby isotropic box (L/depth = 10): transverse shear lowers mode 3 by ~20 % against Euler–Bernoulli
    L = 1.0
    a, mu = _iso_box_section(aluminium, 0.3, 0.1, 2e-3)
    EI, kGA, rhoA, rhoI = a[2, 2], a[4, 4], mu[1, 1], mu[4, 4]  # a33, a55, b1, b4 + b14
    huang, transfer = _timoshenko_roots(EI, kGA, rhoA, rhoI, L, 3)
    assert len(huang) == 3
    np.testing.assert_allclose(transfer, huang, rtol=1e-10)
    w = _flapwise(a, mu, L, "shearable", 14, 3)
    err = np.abs(w / huang - 1)
    print(f"Timoshenko: max rel error {err.max():.2e}")
    assert err.max() < 1e-7, err
    w_eb = EB_ROOTS**2 * np.sqrt(EI / (rhoA * L**4))
    assert np.all(huang < 0.99 * w_eb)  # the comparison really tests the shear terms


def test_unshearable_without_rotary_inertia_is_euler_bernoulli(aluminium):
    L = 1.0
    a, mu = _iso_box_section(aluminium, 0.3, 0.1, 2e-3)
    mu = mu.copy()
    mu[4, 4] = mu[5, 5] = 0.0  # no rotary inertia: the unshearable model is exactly Euler–Bernoulli
    w = _flapwise(a, mu, L, "unshearable", 12, 3)
    beta_L = (w**2 * mu[1, 1] * L**4 / a[2, 2]) ** 0.25
    np.testing.assert_allclose(beta_L, EB_ROOTS, rtol=1e-9)
    # and the frequencies scale as L^-2
    w2 = _flapwise(a, mu, 2 * L, "unshearable", 12, 3)
    np.testing.assert_allclose(w2, w / 4, rtol=1e-10)


@pytest.mark.parametrize("model", ["shearable", "unshearable"])
def test_slender_box_matches_euler_bernoulli_roots(aluminium, model):
    # L/depth = 10000: shear and rotary inertia shift βL by < 2e-6 (3.4e-5 at L/depth = 2000, mode 3)
    L = 50.0
    a, mu = _iso_box_section(aluminium, 0.015, 0.005, 0.25e-3)
    w = _flapwise(a, mu, L, model, 12, 3)
    beta_L = (w**2 * mu[1, 1] * L**4 / a[2, 2]) ** 0.25
    print(f"{model}: βL = {beta_L}, max abs error vs 1.87510, 4.69409, 7.85476: "
          f"{np.abs(beta_L - [1.87510, 4.69409, 7.85476]).max():.2e}")
    np.testing.assert_allclose(beta_L, [1.87510, 4.69409, 7.85476], rtol=0, atol=1e-5)


# --- convergence and limits -------------------------------------------------------------------------------


@pytest.mark.parametrize("model", [m if m == "shearable" else pytest.param(m, marks=pytest.mark.slow)  # 4-9 s cold each
                                   for m in jaxbeam.MODELS])
def test_frequencies_converge_from_above(box30, model):
    # nested bases (span ξ^r … ξ^(n+r-1)): Rayleigh–Ritz eigenvalues are non-increasing in n. Once a
    # frequency has converged it only moves by rounding (cond(K) ~ 1e8 gives ~1e-13 relative), hence the
    # 1e-11 allowance; before convergence every step lowers it by far more.
    a, mu, L = box30
    prev = None
    for n in (2, 3, 4, 6, 8, 10):
        w = np.asarray(freqs_jit(a, mu, L, model, n))[:4]
        if prev is not None:
            assert np.all(w <= prev * (1 + 1e-11)), (n, w / prev - 1)
        prev = w
    w16 = np.asarray(freqs_jit(a, mu, L, model, 16))[:4]
    assert np.all(w16 <= prev * (1 + 1e-11))
    if model != "extension-twist":
        # bending: n = 10 is converged to 1e-5 (docs/theory.md §3; the 4 lowest of "full" are bending modes)
        assert np.all(np.abs(prev / w16 - 1) < 1e-5), prev / w16 - 1
    else:
        # restrained-warping torsion has a root boundary layer of length sqrt(a66/a77) ≈ 0.013 L, which the
        # global polynomial basis resolves only algebraically: still converging at n = 16
        assert np.sqrt(a[5, 5] / a[6, 6]) / L < 0.02
        w24 = np.asarray(freqs_jit(a, mu, L, model, 24))[:4]
        assert np.all(w24 <= w16 * (1 + 1e-11))
        assert np.all(np.abs(w16 / w24 - 1) < np.abs(prev / w24 - 1))


def test_shearable_tends_to_unshearable_as_shear_stiffness_grows(box30):
    # With a44, a55 → ∞ the shear strains vanish: θy = -u0', θx = -v0', u0, v0 ∈ span ξ² … ξⁿ, i.e. the
    # unshearable model with n - 1 terms. The gap closes like 1/factor, and the shearable model (a
    # superset of admissible motions) always lies below.
    a, mu, L = box30
    n = 10
    w_un = np.asarray(freqs_jit(a, mu, L, "unshearable", n - 1))[:4]
    gaps = []
    for factor in (1.0, 1e1, 1e2, 1e3, 1e4):
        a_f = a.copy()
        a_f[3, 3] *= factor
        a_f[4, 4] *= factor
        w = np.asarray(freqs_jit(a_f, mu, L, "shearable", n))[:4]
        assert np.all(w <= w_un * (1 + 1e-12))
        gaps.append(1 - w / w_un)
    gaps = np.array(gaps)
    ratios = gaps[1:-1] / gaps[2:]  # successive gaps, factor 10 apart
    np.testing.assert_allclose(ratios, 10.0, rtol=0.03)


def test_full_spectrum_is_union_for_cus_box(box30):
    # CUS box: bending/shear and extension/twist decouple (a12 = a13 = a16 = a27 = … = 0)
    a, mu, L = box30
    n = 8
    union = np.sort(np.concatenate([np.asarray(freqs_jit(a, mu, L, m, n)) for m in ("shearable", "extension-twist")]))
    full = np.asarray(freqs_jit(a, mu, L, "full", n))
    assert full.shape == union.shape
    np.testing.assert_allclose(full[:24], union[:24], rtol=1e-11)
    np.testing.assert_allclose(full, union, rtol=1e-9)


def test_full_spectrum_is_not_union_for_asymmetric_walls():
    # control: with a different lay-up on every wall the couplings are on, and the spectra differ
    pts, walls, cus = next(p for p in random_sections(0, 8) if not p[2])
    s = section_jit(pts, walls)
    n = 8
    union = np.sort(np.concatenate([np.asarray(freqs_jit(s.a, s.mu, 1.0, m, n)) for m in ("shearable", "extension-twist")]))
    full = np.asarray(freqs_jit(s.a, s.mu, 1.0, "full", n))
    assert np.abs(full[:6] / union[:6] - 1).max() > 1e-6


# --- bad input --------------------------------------------------------------------------------------------


def test_bad_assembly_arguments(box30):
    a, mu, L = box30
    with pytest.raises(ValueError, match=r"n_terms=0 must be >= 1"):
        jaxbeam.assemble(a, mu, L, "shearable", 0)
    with pytest.raises(ValueError, match=r"n_terms=2\.5 must be an integer"):
        jaxbeam.assemble(a, mu, L, "shearable", 2.5)
    with pytest.raises(ValueError, match=r"unknown model 'timoshenko'; choose one of \['extension-twist', 'full'"):
        jaxbeam.assemble(a, mu, L, "timoshenko", 4)
