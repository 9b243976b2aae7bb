r"""Symmetric and generalized symmetric eigenproblems with derivative rules safe at repeated eigenvalues.

JAX has no generalized ``eigh(K, M)``. We reduce with the Cholesky factor of K (positive definite for a
clamped beam; docs/theory.md §8 measured it more accurate than reducing with M's factor):

.. math::

    K = L L^T,\quad A = L^{-1} M L^{-T},\quad A y = \mu y,\quad \lambda = 1/\mu = \omega^2,\quad
    x = L^{-T} y / \sqrt{\mu}\ (x^T M x = 1).

Derivative rule (first-order perturbation theory). For A = VΛVᵀ,

.. math::

    \dot\Lambda = \operatorname{diag}(V^T \dot A V),\qquad
    \dot V = V\,(F \circ V^T \dot A V),\quad F_{ij} = \frac{1}{\lambda_j - \lambda_i}\ (i \ne j).

JAX's own rule divides by λ_j − λ_i even when they coincide, so anything that uses the eigenvectors gets
NaN gradients at a repeated eigenvalue (the diamond wing has one at every ply angle). Here F_ij = 0 inside
a degenerate cluster (relative gap below ``DEGENERACY_RTOL``). Quantities that are invariant under
rotations within the cluster (the cluster's eigenvalue sum, its projector, summed energy shares) then get
their exact derivatives; a single eigenvalue of a split pair is not differentiable at the split point
and objectives should use symmetric functions of a cluster there (docs/theory.md §8).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl

#: eigenvalues with |λ_i − λ_j| ≤ rtol (|λ_i| + |λ_j|) are treated as one degenerate cluster
DEGENERACY_RTOL = 1e-9


@jax.custom_jvp
def eigh_safe(A: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``jnp.linalg.eigh`` (ascending) with a derivative rule that is finite at repeated eigenvalues.

    A must be symmetric: only its lower triangle is read (no symmetrising pass; callers build symmetric
    matrices), and tangents are symmetrised."""
    w, V = jnp.linalg.eigh(A, symmetrize_input=False)
    return w, V


@eigh_safe.defjvp
def _eigh_safe_jvp(primals, tangents):
    (A,), (dA,) = primals, tangents
    w, V = eigh_safe(A)
    dA = 0.5 * (dA + jnp.swapaxes(dA, -1, -2))
    P = jnp.swapaxes(V, -1, -2) @ dA @ V
    dw = jnp.diagonal(P, axis1=-2, axis2=-1)
    gap = w[..., None, :] - w[..., :, None]  # λ_j − λ_i
    scale = jnp.abs(w[..., None, :]) + jnp.abs(w[..., :, None])
    separated = jnp.abs(gap) > DEGENERACY_RTOL * scale + jnp.finfo(w.dtype).tiny
    F = jnp.where(separated, 1.0 / jnp.where(separated, gap, 1.0), 0.0)
    dV = V @ (F * P)
    return (w, V), (dw, dV)


def generalized_eigh(K: jax.Array, M: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Solve K x = λ M x for symmetric positive-definite K and M.

    Returns:
        ``(lam, X)``: eigenvalues λ = ω² ascending, shape (N,), and M-orthonormal eigenvectors as
        columns, shape (N, N). Gradients are finite at repeated eigenvalues (see module docstring).
    """
    Lk = jnp.linalg.cholesky(K)
    tmp = jsl.solve_triangular(Lk, M, lower=True)  # L⁻¹ M
    A = jsl.solve_triangular(Lk, jnp.swapaxes(tmp, -1, -2), lower=True)  # L⁻¹ M L⁻ᵀ
    A = 0.5 * (A + jnp.swapaxes(A, -1, -2))
    mu, Y = eigh_safe(A)  # ascending μ = 1/λ → descending λ
    mu, Y = mu[..., ::-1], Y[..., ::-1]
    X = jsl.solve_triangular(jnp.swapaxes(Lk, -1, -2), Y, lower=False) / jnp.sqrt(mu)[..., None, :]
    return 1.0 / mu, X


#: blocks of at most this size are factorised by a loop (one compiled body) instead of further splitting
_BASE_BLOCK = 16


def _cholesky_inverse_small(K: jax.Array) -> jax.Array:
    """L⁻¹ of K = L Lᵀ for one block (n ≤ ``_BASE_BLOCK``): left-looking Cholesky by columns, then forward
    substitution by rows, each a ``fori_loop`` of masked matrix–vector products (small compile, batched
    under ``vmap``)."""
    n = K.shape[-1]
    idx = jnp.arange(n)

    def column(j, L):
        v = K[:, j] - L @ L[j, :]  # columns ≥ j of L are still zero
        d = jnp.sqrt(v[j])
        return L.at[:, j].set(jnp.where(idx > j, v / d, jnp.where(idx == j, d, 0.0)))

    L = jax.lax.fori_loop(0, n, column, jnp.zeros_like(K))
    eye = jnp.eye(n, dtype=K.dtype)

    def row(i, X):
        li = jnp.where(idx < i, L[i, :], 0.0)  # rows ≥ i of X are still zero
        return X.at[i, :].set((eye[i] - li @ X) / L[i, i])

    return jax.lax.fori_loop(0, n, row, jnp.zeros_like(K))


def _cholesky_inverse(K: jax.Array) -> jax.Array:
    """L⁻¹ of K = L Lᵀ by recursive 2×2 blocks (right-looking block Cholesky; batched matmuls only):

    K = [[A, Bᵀ], [B, C]]: L₁₁⁻¹ from A, L₂₁ = B L₁₁⁻ᵀ, L₂₂⁻¹ from the Schur complement C − L₂₁L₂₁ᵀ,
    L⁻¹ = [[L₁₁⁻¹, 0], [−L₂₂⁻¹ L₂₁ L₁₁⁻¹, L₂₂⁻¹]].
    """
    if K.ndim != 2:
        raise ValueError(f"cholesky_inverse takes one matrix (vmap it for a batch), got shape {K.shape}")
    n = K.shape[-1]
    if n <= _BASE_BLOCK:
        return _cholesky_inverse_small(K)
    k = n // 2
    A, Bm, C = K[..., :k, :k], K[..., k:, :k], K[..., k:, k:]
    Li11 = _cholesky_inverse(A)
    L21 = Bm @ jnp.swapaxes(Li11, -1, -2)
    Li22 = _cholesky_inverse(C - L21 @ jnp.swapaxes(L21, -1, -2))
    low = -(Li22 @ L21 @ Li11)
    top = jnp.concatenate([Li11, jnp.zeros(K.shape[:-2] + (k, n - k), K.dtype)], axis=-1)
    return jnp.concatenate([top, jnp.concatenate([low, Li22], axis=-1)], axis=-2)


@jax.custom_jvp
def cholesky_inverse(K: jax.Array) -> jax.Array:
    """L⁻¹ for K = L Lᵀ (K symmetric positive definite, (n, n); ``vmap`` for batches), lower triangular.

    Computed by recursive blocks with batched matmuls (:func:`_cholesky_inverse`): under ``vmap`` on CPU,
    LAPACK's per-matrix Cholesky and XLA's triangular solve cost about as much as the eigensolve itself for
    these small matrices (``python -m benchmarks`` profiles it). NaN if K is not positive definite.

    Derivative rule (all matmuls): dL⁻¹ = −Φ(L⁻¹ dK L⁻ᵀ) L⁻¹, Φ = lower triangle with halved diagonal
    (from L⁻¹ dK L⁻ᵀ = L⁻¹dL + (L⁻¹dL)ᵀ with L⁻¹dL lower triangular).
    """
    return _cholesky_inverse(0.5 * (K + jnp.swapaxes(K, -1, -2)))


@cholesky_inverse.defjvp
def _cholesky_inverse_jvp(primals, tangents):
    (K,), (dK,) = primals, tangents
    Li = cholesky_inverse(K)
    dK = 0.5 * (dK + jnp.swapaxes(dK, -1, -2))
    S = Li @ dK @ jnp.swapaxes(Li, -1, -2)
    n = K.shape[-1]
    phi = jnp.tril(jnp.ones((n, n), K.dtype)) - 0.5 * jnp.eye(n, dtype=K.dtype)
    return Li, -(S * phi) @ Li


def cluster_ids(values, rtol: float = 1e-8):
    """Integer cluster label per sorted value: consecutive values within ``rtol`` share a label (numpy)."""
    import numpy as np

    v = np.asarray(values)
    ids = np.zeros(v.shape[-1], dtype=int)
    for k in range(1, v.shape[-1]):
        same = abs(v[k] - v[k - 1]) <= rtol * (abs(v[k]) + abs(v[k - 1]))
        ids[k] = ids[k - 1] if same else ids[k - 1] + 1
    return ids
