r"""Symmetric and generalized symmetric eigenproblems with derivative rules safe at repeated eigenvalues.

JAX has no generalized ``eigh(K, M)``. We reduce in two steps (docs/theory.md §8, measured against a
50-digit mpmath reference of the same float64 matrices by ``benchmarks/conditioning.py``):

.. math::

    M = L_M L_M^T,\quad \tilde K = L_M^{-1} K L_M^{-T}\ \text{(mass-normal form)},\qquad
    \tilde K = L L^T,\quad A = \tilde K^{-1} = L^{-T} L^{-1},\quad A y = \mu y,\quad
    \lambda = 1/\mu = \omega^2\ \text{(low end)},\quad \tilde K y = \lambda y\ \text{(high end)},\quad
    x = L_M^{-T} y\ (x^T M x = 1).

Why: a slender or thin-walled beam's spectrum spans λ_N/λ_1 = 1e4 … 1e18 (transverse-shear and extension
modes far above bending), and a one-sided solve loses one end of it. ``eigh(K̃)`` has absolute error ε·λ_N,
so the fundamental frequencies are wrong when λ_N/λ_1 ≳ 1e9; the K-factor reduction
``eigh(L_K⁻¹ M L_K⁻ᵀ)`` and the inverse K̃⁻¹ have absolute error ε·μ_1, so the highest modes are wrong from
λ_N/λ_1 ≈ 1e14 (and, for the K-factor reduction, come out with μ ≤ 0 — λ < 0, NaN — beyond ≈ 1e16). The
two-sided :func:`mass_normal_eigh` takes the low end from K̃⁻¹ and the high end from ``eigh(K̃)``, joined at
a gap near the geometric middle of the spectrum: measured against a 50-digit mpmath reference of the same
float64 matrices (``python -m benchmarks.conditioning``, docs/theory.md §8) every λ to ≤ 5e-7 relative up to
λ_N/λ_1 = 2e18. Spectra that are not positive and finite, or wider than :data:`SPREAD_LIMIT`, are beyond the
resolution that was measured and flagged by :func:`resolved` (the analyses then report status ``invalid``).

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


#: largest λ_N/λ_1 (ω_N²/ω_1²) of a generalized eigenproblem treated as resolved in float64: the largest
#: spread measured accurate (≤ 5e-7, 2.2e18) by ``benchmarks/conditioning.py``, rounded down (docs/theory.md §8)
SPREAD_LIMIT = 1e18


def _inverse_eigh(Kt):
    """λ ascending and Y of K̃ through K̃⁻¹ = L⁻ᵀL⁻¹ (accurate at the low end)."""
    Li = cholesky_inverse(Kt)
    A = jnp.swapaxes(Li, -1, -2) @ Li
    mu, Y = eigh_safe(0.5 * (A + jnp.swapaxes(A, -1, -2)))  # ascending μ = 1/λ → descending λ
    return 1.0 / mu[..., ::-1], Y[..., ::-1]


#: below this spread λ_N/λ_1 the inverse solve alone is accurate to ~ε·λ_N/λ_1 ≤ 2e-8 in every mode and no
#: second eigensolve is used; above it the high end comes from eigh(K̃)
_JOIN_SPREAD = 1e8


def _join_index(lam_low, lam_high):
    """Where the two-sided solve switches from the inverse (low end) to the direct (high end) eigenpairs:
    the non-degenerate gap nearest to √(λ_1 λ_N) (where the two solves' errors ε·λ_i/λ_1 and ε·λ_N/λ_i
    are equal), never inside a cluster, whose vectors must come from one solve; N (no switch) for spectra
    narrower than :data:`_JOIN_SPREAD`."""
    lo, hi = jax.lax.stop_gradient(lam_low), jax.lax.stop_gradient(lam_high)
    tiny = jnp.finfo(lo.dtype).tiny
    log_lo = jnp.log(jnp.abs(lo) + tiny)
    log_mid = 0.5 * (log_lo[0] + jnp.log(jnp.abs(hi[-1]) + tiny))
    est = jnp.where(log_lo < log_mid, log_lo, jnp.log(jnp.abs(hi) + tiny))  # each solve's accurate end
    gap = est[1:] - est[:-1]  # log(λ_i / λ_{i-1}), i = 1 … N−1
    distance = jnp.abs(0.5 * (est[1:] + est[:-1]) - log_mid)
    i = jnp.argmin(jnp.where(gap > 1e-6, distance, jnp.inf)) + 1
    narrow = 2.0 * (log_mid - log_lo[0]) < jnp.log(_JOIN_SPREAD)
    return jnp.where(narrow | ~jnp.any(gap > 1e-6), lo.shape[-1], i)


def mass_normal_eigh(Kt: jax.Array, *, both_ends: bool = True) -> tuple[jax.Array, jax.Array]:
    """Eigenpairs of a symmetric positive-definite mass-normal stiffness K̃ (K̃ y = λ y; one matrix, ``vmap``
    for batches), accurate across a wide spectrum (module docstring).

    The low end comes from K̃⁻¹ = L⁻ᵀL⁻¹ (absolute error ε·μ_1 in μ = 1/λ); with ``both_ends`` (static) the
    high end comes from ``eigh(K̃)`` itself (absolute error ε·λ_N), the two joined at a gap near the
    geometric middle of the spectrum (for spectra wider than 1e8; narrower ones need no second solve).
    ``both_ends=False`` (one eigensolve instead of two) leaves the highest
    modes with relative error up to ~ε·λ_N/λ_1 (1e-1 at 1e14 for the ``full`` Galerkin model): enough where
    only the low modes and the span of the rest matter (the reduced closed loop).

    Returns:
        ``(lam, Y)``: λ ascending, shape (N,), orthonormal eigenvectors as columns (N, N); NaN when K̃ is
        not numerically positive definite (see :func:`resolved`).
    """
    lam, Y = _inverse_eigh(Kt)
    if not both_ends:
        return lam, Y
    lam_hi, Y_hi = eigh_safe(Kt)
    high = jnp.arange(lam.shape[-1]) >= _join_index(lam, lam_hi)
    return jnp.where(high, lam_hi, lam), jnp.where(high[None, :], Y_hi, Y)


@jax.jit
def generalized_eigh(K: jax.Array, M: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Solve K x = λ M x for symmetric positive-definite K and M (one pair, (N, N); ``vmap`` for batches).

    Mass-normal form K̃ = L_M⁻¹ K L_M⁻ᵀ, then :func:`mass_normal_eigh` (both ends; module docstring).

    Returns:
        ``(lam, X)``: eigenvalues λ = ω² ascending, shape (N,), and M-orthonormal eigenvectors as
        columns, shape (N, N). Gradients are finite at repeated eigenvalues (see module docstring).
        Check :func:`resolved` (``lam``) before trusting the result of an extreme design.
    """
    Lm = cholesky_inverse(M)
    Kt = Lm @ K @ jnp.swapaxes(Lm, -1, -2)
    lam, Y = mass_normal_eigh(0.5 * (Kt + jnp.swapaxes(Kt, -1, -2)))
    return lam, jnp.swapaxes(Lm, -1, -2) @ Y


def resolved(lam: jax.Array) -> jax.Array:
    """True when an ascending spectrum λ (ω², any batch shape (…, N)) is resolved in float64: every λ finite
    and positive and λ_N/λ_1 ≤ :data:`SPREAD_LIMIT`. Traceable; no gradient flows through it."""
    lam = jax.lax.stop_gradient(lam)
    ok = jnp.all(jnp.isfinite(lam) & (lam > 0), axis=-1)
    lo, hi = lam[..., 0], lam[..., -1]
    return ok & (hi <= SPREAD_LIMIT * jnp.where(ok, lo, 1.0))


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
