"""The reduced closed-loop solver (jaxbeam.control.reduced) against the full 2N-state solution.

Pipelines with eigh → state matrix → eigvals can hit the 2-core LAPACK deadlock without PJRT_NPROC=1
(docs/theory.md §8); conftest imports jaxbeam first, which sets it.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import jaxbeam  # noqa: F401  (first)
from jaxbeam.cases.examples import uniform_laminate
from jaxbeam.control.closed_loop import adaptive_system, closed_loop, gains
from jaxbeam.control.reduced import (
    modal_inputs,
    reduced_closed_loop,
    reduced_closed_loop_of_design,
    reduced_closed_loop_of_system,
    undamped_modal_inputs,
)
from jaxbeam.linalg import cholesky_inverse
from jaxbeam.structure.beam import Beam
from jaxbeam.structure.galerkin import has_kronecker_mass, mass_normal_form
from jaxbeam.structure.materials import GRAPHITE_EPOXY_TABLE_3_1
from jaxbeam.structure.piezo import piezo_layer, piezo_layout

N_TERMS = 8
LAYOUT = piezo_layout([piezo_layer("flap", 1e-3, "PZT-4"), piezo_layer("chord", 1e-3, "PZT-4")])


@pytest.fixture(scope="module")
def designs():
    """(name, beam, gains): the diamond (exact double frequencies), the box, rotated ply angles, and gains
    from weak to 5× the first mode's optimum (K_v ≈ 0.1 s), with proportional gain too."""
    d30 = jaxbeam.diamond_wing(30.0)
    return [
        ("diamond 30 kv=0.05", d30, gains(0.0, 0.05)),
        ("diamond 30 kv=0.5", d30, gains(0.0, 0.5)),
        ("diamond 0 kp=0.5 kv=0.1", jaxbeam.diamond_wing(0.0), gains(0.5, 0.1)),
        ("diamond 45 kp=-0.3 kv=0.02", jaxbeam.diamond_wing(45.0), gains(-0.3, 0.02)),
        ("diamond 15 per-channel", jaxbeam.diamond_wing(15.0), gains([0.2, 0.0], [0.3, 0.08])),
        ("box 20 kv=0.01", jaxbeam.box_beam_table_3_1(20.0), gains(0.0, 0.01)),
    ]


def _layout(beam):
    """1 mm layers on the diamond; 0.2 mm on the thin (1.016 mm) box."""
    t = 1e-3 if float(beam.length) > 1.0 else 0.2e-3
    return piezo_layout([piezo_layer("flap", t, "PZT-4"), piezo_layer("chord", t, "PZT-4")])


@pytest.mark.slow  # > 6 s cold: moved to CI's slow phase to keep the default run under 5 minutes
def test_matches_full_solution(designs):
    for name, beam, g in designs:
        lay = _layout(beam)
        full = closed_loop(beam, lay, g, n_terms=N_TERMS, n_modes=3)
        red = reduced_closed_loop(beam, lay, g, n_terms=N_TERMS, n_modes=8, n_keep=3, n_static=2)
        np.testing.assert_allclose(red.damping, full.damping, rtol=0, atol=1e-6, err_msg=name)
        np.testing.assert_allclose(red.damped_frequencies, full.damped_frequencies, rtol=1e-6, err_msg=name)


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_more_static_orders_are_more_accurate():
    beam, g = jaxbeam.diamond_wing(30.0), gains(0.0, 0.2)
    full = np.asarray(closed_loop(beam, LAYOUT, g, n_terms=N_TERMS, n_modes=3).damping)
    err = [
        np.abs(np.asarray(reduced_closed_loop(beam, LAYOUT, g, n_terms=N_TERMS, n_modes=6, n_keep=3, n_static=p).damping) - full).max()
        for p in (1, 2)
    ]
    assert err[1] < err[0] / 10


@pytest.mark.slow  # long (> 7 s cold): CI runs it with the slow set
def test_mass_normal_form_matches_the_k_factor_reduction():
    """modal_inputs (mass-normal form, no N×N Cholesky) vs undamped_modal_inputs (K-factor reduction)."""
    assert has_kronecker_mass("shearable") and not has_kronecker_mass("full")
    assert not has_kronecker_mass("unshearable") and not has_kronecker_mass("extension-twist")
    for beam in (jaxbeam.diamond_wing(40.0), jaxbeam.box_beam_table_3_1(20.0)):
        lay = _layout(beam)
        sys = jax.jit(lambda b, lay=lay: adaptive_system(b, lay, n_terms=N_TERMS))(beam)
        lam_k, B_k = undamped_modal_inputs(sys.K, sys.M, sys.F)
        lam, B, c = jax.jit(lambda b, lay=lay: modal_inputs(b, lay, n_terms=N_TERMS))(beam)
        np.testing.assert_allclose(lam, lam_k, rtol=1e-9)
        np.testing.assert_allclose(c, sys.c, rtol=1e-12)
        # Φᵀ F is defined up to rotations inside degenerate clusters: compare the cluster-invariant B Bᵀ
        # per cluster of the first 8 modes (the diamond's pairs) via the sum over each pair
        for k in range(0, 8, 2):
            np.testing.assert_allclose(B[k : k + 2].T @ B[k : k + 2], B_k[k : k + 2].T @ B_k[k : k + 2],
                                       rtol=1e-7, atol=1e-9 * float(np.abs(B_k[:8]).max()) ** 2)
    with pytest.raises(ValueError, match="no Kronecker mass"):
        mass_normal_form(jnp.eye(7), jnp.eye(7), 1.0, "full", 4, jnp.zeros((24, 2)))


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_heavily_damped_high_mode_is_not_selected_among_the_lowest():
    """A short, stiff diamond whose tip damper drives a high mode near critical damping (λ ≈ −7e4 + 1.2e3 i
    in the full model, a pseudo-mode −1.6e4 + 670 i in the reduced one): modes are ranked by |λ|, and the
    reduced model ranks |λ| ≥ ω_{m+1} last, so both report the physical third mode (regression: both
    once returned ξ₃ ≈ 1)."""
    for x in ([48.150957, 0.03272586, 0.28237862, 0.28405664, 1.73345903, 0.00766578],
              [21.8111416, 0.0146643486, 0.219394096, 0.248757049, 2.23992272, 0.0135766040]):
        theta, kv, width, depth, length, h = x
        pts = jnp.array([[width / 2, 0.0], [0.0, depth / 2], [-width / 2, 0.0], [0.0, -depth / 2]])
        beam = Beam(points=pts, walls=uniform_laminate(theta, h, GRAPHITE_EPOXY_TABLE_3_1), length=length)
        g = gains(0.0, kv)
        full = closed_loop(beam, LAYOUT, g, n_terms=10, n_modes=3)
        red = reduced_closed_loop(beam, LAYOUT, g, n_terms=10, n_modes=8, n_keep=3, n_static=2)
        assert float(full.damping[2]) < 0.2
        np.testing.assert_allclose(red.damping, full.damping, rtol=0, atol=1e-6)


@pytest.mark.slow  # long (> 7 s cold): CI runs it with the slow set
def test_cholesky_inverse_and_its_derivative():
    rng = np.random.default_rng(0)
    for n in (3, 16, 17, 40):
        A = rng.standard_normal((n, n))
        K = A @ A.T + 0.1 * np.eye(n)
        Li = np.asarray(cholesky_inverse(jnp.asarray(K)))
        np.testing.assert_allclose(Li, np.linalg.inv(np.linalg.cholesky(K)), rtol=0, atol=1e-10 * np.abs(Li).max())
    K = jnp.asarray(rng.standard_normal((20, 20)))
    K = K @ K.T + 20 * jnp.eye(20)
    check_grads(cholesky_inverse, (K,), order=1, modes=("fwd", "rev"))


def _objective(path: str, n_terms=6):
    """Sum of the first two damping factors (symmetric in a degenerate pair) of the diamond vs ply angle,
    K_v and the piezo thickness, through the K-factor path (given M, K) or the design path (mass-normal
    form, :func:`~jaxbeam.control.reduced.reduced_closed_loop_of_design`)."""

    def f(p):
        beam = jaxbeam.diamond_wing(p[0])
        lay = LAYOUT.with_thickness(p[2])
        g = gains(0.0, 0.0).replace(kv=jnp.stack([p[1], p[1]]))
        if path == "system":
            sys = adaptive_system(beam, lay, n_terms=n_terms)
            red = reduced_closed_loop_of_system(sys, g, n_modes=8, n_keep=2, n_static=2)
        else:
            red = reduced_closed_loop_of_design(beam, lay, g, n_terms=n_terms, n_modes=4, n_keep=2, n_static=3)
        return jnp.sum(red.damping)

    return jax.jit(f), jax.jit(jax.grad(f))


@pytest.mark.slow  # > 7 s cold each: CI's slow phase
@pytest.mark.parametrize("path", ["system", "design"])
def test_gradient_matches_finite_differences_and_is_finite_at_the_diamond(path):
    f, df = _objective(path)
    p = jnp.array([30.0, 0.05, 1e-3])  # the diamond: exact double frequencies at every angle
    g = np.asarray(df(p))
    assert np.all(np.isfinite(g))
    for i, h in ((0, 1e-3), (1, 1e-6), (2, 1e-7)):
        e = np.zeros(3)
        e[i] = h
        fd = (float(f(p + e)) - float(f(p - e))) / (2 * h)
        assert abs(g[i] - fd) <= 1e-5 * abs(fd), (i, g[i], fd)


def test_bad_sizes_raise():
    beam, g = jaxbeam.diamond_wing(30.0), gains(0.0, 0.05)
    with pytest.raises(ValueError, match="n_keep=9 returned modes exceeds"):
        reduced_closed_loop(beam, LAYOUT, g, n_terms=N_TERMS, n_modes=8, n_keep=9)
    with pytest.raises(ValueError, match="truncated modes"):
        reduced_closed_loop(beam, LAYOUT, g, n_terms=4, n_modes=14, n_keep=3, n_static=2)
    with pytest.raises(ValueError, match="n_static"):
        reduced_closed_loop(beam, LAYOUT, g, n_terms=N_TERMS, n_static=0)


@pytest.mark.parametrize("model", ["shearable", pytest.param("full", marks=pytest.mark.slow)])
def test_reduced_static_tip_flexibility_is_exact(designs, model):
    """The static-correction basis spans K⁻¹F, so the reduced model's tip flexibility Σ B̃ B̃ᵀ/Ω̃² equals the full
    one FᵀK⁻¹F = Σ_all B Bᵀ/ω²: a divergence (K + K_p K_C losing definiteness) is decided exactly by the
    reduced solver (docs/theory.md §8, the stability statement of the user path)."""
    from jaxbeam.control.reduced import reduced_modes

    def flexibilities(beam, layout):
        lam, B, _ = modal_inputs(beam, layout, n_terms=N_TERMS, model=model)
        Om, Bt, _ = reduced_modes(lam, B, n_modes=8, n_static=2)
        return (B / lam[:, None]).T @ B, (Bt / (Om**2)[:, None]).T @ Bt

    for name, beam, _ in designs[:1] + designs[-1:]:
        full, red = map(np.asarray, jax.jit(flexibilities)(beam, _layout(beam)))
        np.testing.assert_allclose(red, full, rtol=1e-9, atol=1e-12 * np.abs(full).max(), err_msg=name)
