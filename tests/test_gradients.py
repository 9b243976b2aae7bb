"""Derivatives through the whole chain (materials → laminate → section → M, K → frequencies), the
degenerate diamond wing, and vmap over designs."""

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np
import pytest
from jax.test_util import check_grads

import jaxbeam
from jaxbeam.structure.materials import Orthotropic

# --- check_grads through the whole chain ------------------------------------------------------------------
#
# One jitted function F(x) of a flat vector of *scaled* design perturbations (x = 0 is the base design),
# returning ln ω1…ω4: inputs and outputs are O(1), so one eps and one tolerance suit every group. Each group
# is checked by closing F over the other entries; all groups share F's compiled JVP and VJP.

N_TERMS = 6
BASE_ANGLES = jnp.array([30.0, -15.0, 45.0, 60.0, 0.0, 20.0])  # deg, unsymmetric and unbalanced: B ≠ 0
BASE_T = jnp.array([0.2, 0.15, 0.1, 0.2, 0.2, 0.166]) * 1e-3  # m
WIDTH, DEPTH, LENGTH = 0.0254, 0.00508, 0.254
MAT = jaxbeam.GRAPHITE_EPOXY_TABLE_3_1
FIELDS = Orthotropic.field_names
GROUPS = {"angles": 6, "thicknesses": 6, "width_depth": 2, "points": 8, "length": 1, "material": len(FIELDS)}
SLICES, _o = {}, 0
for _k, _n in GROUPS.items():
    SLICES[_k] = slice(_o, _o + _n)
    _o += _n
NX = _o


def design(x):
    g = {k: x[s] for k, s in SLICES.items()}
    mat = Orthotropic(**{f: getattr(MAT, f) * (1 + g["material"][i]) * jnp.ones(6) for i, f in enumerate(FIELDS)})
    lam = jaxbeam.Laminate(
        angles=jnp.deg2rad(BASE_ANGLES + g["angles"]), thicknesses=BASE_T * (1 + g["thicknesses"]), material=mat
    )
    # the public constructor, traced (its checks are skipped for tracers); then the corners moved freely
    b = jaxbeam.box_beam(WIDTH * (1 + g["width_depth"][0]), DEPTH * (1 + g["width_depth"][1]), lam,
                         LENGTH * (1 + g["length"][0]))
    return b.replace(points=b.points + 1e-3 * g["points"].reshape(4, 2))  # m: a general quadrilateral


@jax.jit
def log_frequencies(x):
    return jnp.log(jaxbeam.frequencies(design(x), n_terms=N_TERMS)[:4])


X0 = jnp.zeros(NX)


def test_base_design_is_valid_and_non_degenerate():
    jaxbeam.check_beam(design(X0))  # validated once, concretely; the checks are skipped under tracing
    w = np.exp(np.asarray(log_frequencies(X0)))
    assert np.all(np.diff(w) / w[1:] > 0.1)  # well separated: single eigenvalues are differentiable


@pytest.mark.parametrize("group", [pytest.param(g, marks=pytest.mark.slow) if g in ("angles", "thicknesses", "width_depth") else g
                                   for g in GROUPS])  # 8 s cold each: CI's slow phase
def test_check_grads_through_whole_chain(group):
    s = SLICES[group]

    def f(xg):
        return log_frequencies(X0.at[s].set(xg))

    # eps = 1e-4 relative (1e-4° for angles, 0.1 µm for points): truncation ~1e-8, rounding ~1e-9
    check_grads(f, (jnp.zeros(GROUPS[group]),), order=1, modes=("fwd", "rev"), eps=1e-4, atol=1e-6, rtol=1e-6)
    # the check is not vacuous: the group really moves the frequencies (a random, hence non-rigid, direction)
    direction = jnp.asarray(np.random.default_rng(1).normal(size=GROUPS[group]))
    _, t = jax.jvp(f, (jnp.zeros(GROUPS[group]),), (direction,))
    assert np.abs(np.asarray(t)).max() > 1e-3


def test_material_gradient_is_zero_only_for_constants_plane_stress_ignores():
    # plane-stress Q depends on E1, E2, G12, nu12 only and G13, G23 enter the transverse shear; E3, nu13 and
    # nu23 do not enter the model at all (docs/theory.md §2), so their derivatives are exactly zero
    s = SLICES["material"]
    sens = {}
    for i, f in enumerate(FIELDS):
        t = jnp.zeros(NX).at[s.start + i].set(1.0)
        sens[f] = np.abs(np.asarray(jax.jvp(log_frequencies, (X0,), (t,))[1])).max()
    for f in ("E1", "E2", "G12", "nu12", "G13", "G23", "rho"):
        assert sens[f] > 1e-6, f
    for f in ("E3", "nu13", "nu23"):
        assert sens[f] == 0.0, f
    assert sens["rho"] == pytest.approx(0.5, rel=1e-9)  # ω ∝ ρ^(-1/2)


# --- vmap over designs ------------------------------------------------------------------------------------


@jax.jit
def _box_frequencies(angles_deg):
    lam = jaxbeam.Laminate(angles=jnp.deg2rad(angles_deg), thicknesses=BASE_T, material=MAT.stack(6))
    b = jaxbeam.Beam(points=jaxbeam.box_points(WIDTH, DEPTH), walls=lam, length=jnp.asarray(LENGTH))
    return jaxbeam.frequencies(b, n_terms=N_TERMS)[:4]


@pytest.mark.slow  # > 4 s cold; runs in CI's slow phase
def test_vmap_over_1000_designs_equals_loop_of_jit_calls():
    angles = np.random.default_rng(5).uniform(-90, 90, (1000, 6))
    batched = np.asarray(jax.jit(jax.vmap(_box_frequencies))(jnp.asarray(angles)))
    looped = np.stack([np.asarray(_box_frequencies(jnp.asarray(a))) for a in angles])
    assert batched.shape == (1000, 4) and np.all(np.isfinite(batched))
    rel = np.abs(batched / looped - 1).max()
    print(f"vmap vs loop: max rel diff {rel:.2e}, max abs diff {np.abs(batched - looped).max():.2e} rad/s")
    assert rel < 1e-12


# --- the diamond wing: exact double frequencies ----------------------------------------------------------

N_DIAMOND = 8


def _pair_quantities(theta, solver):
    """ω1 and two quantities of the first eigenvector pair that are invariant under rotations within it:
    the u0 (chordwise translation) kinetic energy of modes 1 + 2, and Σ_{k=1,2} (u0_k(L)² + v0_k(L)²)."""
    b = jaxbeam.diamond_wing(theta)
    M, K = jaxbeam.matrices(b, n_terms=N_DIAMOND)
    if solver == "safe":
        lam, X = jaxbeam.generalized_eigh(K, M)
    else:  # the same reduction with JAX's own eigh derivative rule
        Lk = jnp.linalg.cholesky(K)
        A = jsl.solve_triangular(Lk, jsl.solve_triangular(Lk, M, lower=True).T, lower=True)
        mu, Y = jnp.linalg.eigh(0.5 * (A + A.T))
        mu, Y = mu[::-1], Y[:, ::-1]
        lam, X = 1 / mu, jsl.solve_triangular(Lk.T, Y, lower=False) / jnp.sqrt(mu)
    n = N_DIAMOND
    X2 = X[:, :2]
    u0_energy = jnp.sum(X2[:n] * (M @ X2)[:n])
    tip = jnp.asarray(jaxbeam.structure.galerkin.basis_values(n, 1, [1.0]))[:, 0]
    tip_norm = jnp.sum((tip @ X2[:n]) ** 2 + (tip @ X2[n : 2 * n]) ** 2)  # fields (u0, v0, θx, θy)
    return jnp.stack([jnp.sqrt(lam[0]), u0_energy, tip_norm])


pair_values = jax.jit(_pair_quantities, static_argnums=1)
pair_jacrev = jax.jit(jax.jacrev(_pair_quantities), static_argnums=1)

ANGLES = (15.0, 30.0, 45.0, 60.0, 75.0)


def test_diamond_has_exact_double_frequencies():
    for theta in ANGLES + (0.0, 90.0):
        w = np.asarray(jaxbeam.frequencies(jaxbeam.diamond_wing(theta), n_terms=N_DIAMOND))
        np.testing.assert_allclose(w[1:6:2], w[0:6:2], rtol=1e-10, err_msg=f"theta={theta}")
        assert np.all(w[2:6:2] / w[1:5:2] > 1.5)  # distinct pairs


@pytest.mark.parametrize("theta", ANGLES)
def test_diamond_omega1_gradient_matches_central_difference(theta):
    # ω1 = ω2 at every angle (symmetry), so ω1(θ) is smooth and its derivative exists
    h = 1e-2  # deg
    fd = float((pair_values(theta + h, "safe")[0] - pair_values(theta - h, "safe")[0]) / (2 * h))
    g = float(pair_jacrev(theta, "safe")[0])
    assert np.isfinite(g)
    assert g == pytest.approx(fd, rel=1e-6)


def test_diamond_gradients_through_public_api():
    # ω1 and the pair's summed chordwise energy share from jaxbeam.dynamics.modes; by the 90° symmetry that share is
    # exactly 1 at every angle, so its (eigenvector-based) derivative must come out finite and zero
    def quantities(theta):
        m = jaxbeam.modes(jaxbeam.diamond_wing(theta), n_terms=N_DIAMOND)
        return jnp.stack([m.frequencies[0], jnp.sum(m.shares[:2, 1])])

    theta, h = 30.0, 1e-2
    fd = np.asarray((quantities(theta + h) - quantities(theta - h)) / (2 * h))
    g = np.asarray(jax.jit(jax.jacfwd(quantities))(theta))  # jit: eager JVP tracing is ~4x slower
    rel = abs(g[0] / fd[0] - 1)
    print(f"diamond dω1/dθ at 30°: {g[0]:.10f} rad/s/deg, FD rel error {rel:.2e}")
    assert np.all(np.isfinite(g)) and rel < 1e-6
    assert float(quantities(theta)[1]) == pytest.approx(1.0, abs=1e-10)
    assert abs(g[1]) < 1e-9 and abs(fd[1]) < 1e-9


def _richardson(theta, h=4e-2):
    d1 = (pair_values(theta + h, "safe") - pair_values(theta - h, "safe")) / (2 * h)
    d2 = (pair_values(theta + h / 2, "safe") - pair_values(theta - h / 2, "safe")) / h
    return np.asarray((4 * d2 - d1) / 3)  # O(h⁴)


@pytest.mark.parametrize("theta", (45.0, 60.0, 75.0))
def test_diamond_eigenvector_pair_gradient_finite_and_matches_fd(theta):
    fd = _richardson(theta)
    g = np.asarray(pair_jacrev(theta, "safe"))
    assert np.all(np.isfinite(g))
    np.testing.assert_allclose(g[1:], fd[1:], rtol=1e-6)
    assert np.abs(fd[1]) > 1e-6 and np.abs(fd[2]) > 1e-5  # not a trivially zero derivative


def test_plain_eigh_rule_fails_at_the_degenerate_pair():
    # JAX's own rule divides by the rounding-level (or zero) gap inside the pair: the pair's u0 energy gets
    # NaN or a wrong derivative, where the safe rule is within 1e-6. How wrong depends on rounding noise
    # (measured 3 % … 400 % with einsum assembly, 10 %, 31 %, 70 % with the GEMM-form assembly), so the
    # test asserts that it is wrong by more than 1 % at every angle.
    errors = []
    for theta in (45.0, 60.0, 75.0):
        fd = _richardson(theta)[1]
        g = float(pair_jacrev(theta, "plain")[1])
        errors.append(np.inf if not np.isfinite(g) else abs(g / fd - 1))
    assert min(errors) > 1e-2, errors
