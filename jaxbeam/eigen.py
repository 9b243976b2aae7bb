r"""Symmetric and generalized symmetric eigenproblems with derivative rules safe at repeated eigenvalues.

JAX has no generalized ``eigh(K, M)``. We reduce with the Cholesky factor of K (positive definite for a
clamped beam; SPEC.md §8 measured it more accurate than reducing with M's factor):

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
and objectives should use symmetric functions of a cluster there (SPEC.md §8).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl

#: eigenvalues with |λ_i − λ_j| ≤ rtol (|λ_i| + |λ_j|) are treated as one degenerate cluster
DEGENERACY_RTOL = 1e-9


@jax.custom_jvp
def eigh_safe(A: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``jnp.linalg.eigh`` (ascending) with a derivative rule that is finite at repeated eigenvalues."""
    w, V = jnp.linalg.eigh(A)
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


def cluster_ids(values, rtol: float = 1e-8):
    """Integer cluster label per sorted value: consecutive values within ``rtol`` share a label (numpy)."""
    import numpy as np

    v = np.asarray(values)
    ids = np.zeros(v.shape[-1], dtype=int)
    for k in range(1, v.shape[-1]):
        same = abs(v[k] - v[k - 1]) <= rtol * (abs(v[k]) + abs(v[k - 1]))
        ids[k] = ids[k - 1] if same else ids[k - 1] + 1
    return ids
