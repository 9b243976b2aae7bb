"""LQR (sec. 4.5): Riccati solution vs scipy, stability, uncontrollable axes, implicit gradients."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl
from jax.test_util import check_grads

import jaxbeam as jb
from jaxbeam.control import closed_loop as cl
from jaxbeam.control import lqr as lq
from jaxbeam.structure import piezo as pz

pytestmark = pytest.mark.timeout(300)
NT = 6  # = conftest.PIEZO_N_TERMS (the shared diamond_adaptive fixture)


@pytest.fixture(scope="module")
def design(diamond_adaptive):
    return diamond_adaptive


def test_riccati_matches_scipy_and_is_stable(design):
    b, lay, sys = design
    w = lq.lqr_weights(1.0, 1.0, 1.0)
    r = lq.lqr(b, lay, w, n_terms=NT)
    assert r.structure.fully_controllable
    A, W, Z, R = (np.asarray(v) for v in lq.physical_lqr_matrices(sys, w))
    P = sl.solve_continuous_are(A, W, Z, R)
    assert np.linalg.norm(np.asarray(r.P) - P) / np.linalg.norm(P) < 1e-8
    G = np.linalg.solve(R, W.T @ P)
    assert np.linalg.norm(np.asarray(r.gain) - G) / np.linalg.norm(G) < 1e-7
    assert bool(r.stable) and np.all(np.real(np.asarray(r.closed_loop_eigenvalues)) < 0)
    assert np.all(np.asarray(r.damping) > 0)


def test_solve_care_gradient_small_system():
    rng = np.random.default_rng(0)
    A = jnp.asarray(rng.normal(size=(4, 4)))
    B = jnp.asarray(rng.normal(size=(4, 2)))
    Q = jnp.eye(4)
    R = jnp.eye(2) * 0.7
    f = lambda A, B, Q, R: jnp.sum(jnp.sin(lq.solve_care(A, B, Q, R)))  # noqa: E731
    check_grads(f, (A, B, Q, R), order=1, modes=["rev"], atol=1e-6, rtol=1e-6)


@pytest.mark.slow  # > 6 s cold: moved to CI's slow phase to keep the default run under 5 minutes
def test_single_channel_uncontrollable_axis_is_reduced():
    """One flap channel: the chord modes get no input (box at θ = 0; the diamond at any angle)."""
    b = jb.box_beam_table_3_1(0.0)
    lay = pz.piezo_layout([pz.piezo_layer("flap", 1e-4, walls=(1, 3))])
    r = lq.lqr(b, lay, n_terms=NT)
    assert r.structure.uncontrollable_modes == NT * 2  # the chordwise (u0, θy) half
    assert bool(r.stable) and np.all(np.isfinite(np.asarray(r.P)))
    lam = np.asarray(r.closed_loop_eigenvalues)
    assert np.sum(np.abs(lam.real) < 1e-9 * np.abs(lam)) == 2 * 2 * NT  # undamped, untouched
    w_open = np.asarray(jb.modes(pz.adaptive_beam(b, lay), n_terms=NT).frequencies)
    und = np.sort(lam[(np.abs(lam.real) < 1e-9 * np.abs(lam)) & (lam.imag > 0)].imag)
    assert np.all(np.min(np.abs(und[:, None] - w_open[None, :]), axis=1) < 1e-8 * und)


@pytest.mark.slow
def test_lqr_gradient_matches_fd(design):
    b, lay, sys = design
    st = lq.controllable_structure(sys)

    def f(x):
        theta, tp, alpha = x[0], x[1], x[2]
        s = cl.adaptive_system(jb.diamond_wing(theta), lay.with_thickness(tp), n_terms=NT)
        r = lq.lqr_of_system(s, lq.LQRWeights(alpha, jnp.asarray(1.0), jnp.asarray(1.0)), st, n_modes=2)
        return jnp.stack([jnp.trace(r.P_modal), r.damping[0] + r.damping[1],
                          r.damped_frequencies[0] + r.damped_frequencies[1]])

    x0 = jnp.array([30.0, 5e-4, 1.0])
    J = np.asarray(jax.jit(jax.jacrev(f))(x0))
    ff = jax.jit(f)
    for i in range(3):
        h = 1e-4 * float(x0[i])
        e = jnp.zeros(3).at[i].set(h)
        fd = (np.asarray(ff(x0 + e)) - np.asarray(ff(x0 - e))) / (2 * h)
        # the primal Riccati solve is accurate to ~1e-10, which bounds the FD accuracy
        np.testing.assert_allclose(J[:, i], fd, rtol=5e-4, atol=1e-7 * np.max(np.abs(fd)))


def test_weight_validation():
    with pytest.raises(ValueError, match=r"eta=0\.0"):
        lq.lqr_weights(1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match=r"alpha=-1\.0"):
        lq.lqr_weights(-1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="alpha \\+ beta must be positive"):
        lq.lqr_weights(0.0, 0.0, 1.0)
