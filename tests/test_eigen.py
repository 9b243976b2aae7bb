"""Generalized eigensolver and the derivative rule safe at repeated eigenvalues (jaxbeam/eigen.py)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

import jaxbeam
from jaxbeam.linalg import cluster_ids, eigh_safe


def _spd(rng, n, cond):
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return Q @ np.diag(np.geomspace(1.0, cond, n)) @ Q.T


def test_generalized_eigh_matches_scipy():
    rng = np.random.default_rng(0)
    K, M = _spd(rng, 12, 1e3), _spd(rng, 12, 10.0)
    lam, X = (np.asarray(v) for v in jax.jit(jaxbeam.generalized_eigh)(K, M))
    np.testing.assert_allclose(lam, sl.eigh(K, M, eigvals_only=True), rtol=1e-11)
    assert np.all(np.diff(lam) > 0)
    np.testing.assert_allclose(X.T @ M @ X, np.eye(12), atol=1e-10)
    np.testing.assert_allclose(K @ X, M @ X * lam, atol=1e-9 * np.abs(K).max())


def test_eigh_safe_equals_eigh_away_from_degeneracy():
    rng = np.random.default_rng(1)
    A0, B = _spd(rng, 6, 50.0), rng.normal(size=(6, 6))
    B = B + B.T
    c = rng.normal(size=6)

    def f(t, solver):
        w, V = solver(A0 + t * B)
        return jnp.sum(w**2) + (c @ V[:, 1]) ** 2 + (c @ V[:, 4]) ** 2

    grad = jax.jit(jax.grad(f), static_argnums=1)
    fwd = jax.jit(jax.jacfwd(f), static_argnums=1)
    for t in (0.0, 0.3):
        g_ref = float(grad(t, jnp.linalg.eigh))
        assert float(grad(t, eigh_safe)) == pytest.approx(g_ref, rel=1e-10)
        assert float(fwd(t, eigh_safe)) == pytest.approx(g_ref, rel=1e-10)


def test_cluster_invariant_gradient_finite_at_exact_degeneracy():
    # A = diag(1, 1, 2, 3): an exact double eigenvalue. The cluster projector V_c V_cᵀ is smooth in A, so
    # cᵀ V_c V_cᵀ c has a derivative; JAX's eigh rule divides by λ_2 - λ_1 = 0 and returns NaN.
    rng = np.random.default_rng(2)
    A0 = jnp.diag(jnp.array([1.0, 1.0, 2.0, 3.0]))
    B = rng.normal(size=(4, 4))
    B = jnp.asarray(B + B.T)
    c = jnp.asarray(rng.normal(size=4))

    def f(t, solver):
        w, V = solver(A0 + t * B)
        Vc = V[:, :2]
        return c @ Vc @ Vc.T @ c + w[0] + w[1]

    fj = jax.jit(f, static_argnums=1)
    h = 1e-6
    fd = (fj(h, eigh_safe) - fj(-h, eigh_safe)) / (2 * h)
    grad = jax.jit(jax.grad(f), static_argnums=1)
    for g in (grad(0.0, eigh_safe), jax.jit(jax.jacfwd(f), static_argnums=1)(0.0, eigh_safe)):
        assert np.isfinite(float(g))
        assert float(g) == pytest.approx(float(fd), rel=1e-7)
    assert np.isnan(float(grad(0.0, jnp.linalg.eigh)))  # why the safe rule exists


def test_cluster_ids():
    np.testing.assert_array_equal(cluster_ids([1.0, 1.0 + 1e-12, 2.0, 3.0, 3.0]), [0, 0, 1, 2, 2])
    np.testing.assert_array_equal(cluster_ids([1.0, 1.001, 2.0]), [0, 1, 2])
