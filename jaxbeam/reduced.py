r"""Fast closed-loop eigenvalues: modal reduction with multi-order static correction for the tip actuators.

The full closed-loop problem of :mod:`jaxbeam.closed_loop` (eq 4.35)

.. math::

    M\ddot q + F\,\mathrm{diag}(K_v C)\,F^T \dot q + \big(K + F\,\mathrm{diag}(K_p C)\,F^T\big) q = 0

has 2N states, and its non-symmetric ``eigvals`` dominates the forward time (SPEC.md §8). Here it is
projected onto the lowest m undamped modes Φ_m **plus 2p static-correction vectors**: the static responses
to the two tip moments K⁻¹F and p − 1 further Krylov orders (K⁻¹M)ᵏK⁻¹F, with their Φ_m components
removed (mode acceleration / static correction, generalised to higher order). Plain truncation to Φ_m is
off by 10–25 % at realistic gains (a tip moment excites every mode); p = 1 restores the quasi-static part
of the truncated modes (error ∝ (ω/ω_{m+1})²), p = 2 also their first inertial correction.

**Derivation.** With K Φ = M Φ Ω², ΦᵀMΦ = I (all N modes), K⁻¹ = Φ Ω⁻² Φᵀ, so with the retained modes
removed the k-th order correction vectors are

.. math::

    R_k = \Phi_r\,\Omega_r^{-2k}\,G,\qquad G = \Phi_r^T F\quad(k = 1 \dots p),

(r = the truncated modes m+1 … N). Then Φ_mᵀ M R = Φ_mᵀ K R = 0 exactly; with R = Φ_r W (W the stacked,
column-normalised Ω_r^{-2k} G), R contributes M_RR = WᵀW, K_RR = WᵀΩ_r²W and RᵀF = WᵀG (2p×2p, 2p×2).
The small problem K_RR y = ν M_RR y (its Cholesky inverse, :func:`~jaxbeam.eigen.eigh_safe`) gives 2p
M-orthonormal pseudo-modes Y with frequencies √ν (above ω_m by the Rayleigh quotient). The reduced system
is modal: frequencies Ω̃ = (Ω_m, √ν), tip-rotation participations B̃ = (Φ_mᵀF; YᵀWᵀG), and its closed-loop
state matrix is the balanced one of :func:`~jaxbeam.closed_loop.modal_state_matrix` with 2m + 4p states.
Modes are selected exactly as :func:`~jaxbeam.closed_loop.closed_loop` does
(:func:`~jaxbeam.closed_loop.select_modes`), so results come in the same order.

**Cost.** The undamped problem is reduced with the Cholesky factor of K as in
:func:`~jaxbeam.eigen.generalized_eigh`, but L⁻¹ is formed by recursive blocks of batched matmuls
(:func:`cholesky_inverse`) — under ``vmap`` on CPU, LAPACK's per-matrix Cholesky plus XLA's triangular
solves cost 3–4× the eigensolve itself for N = 40 — and only ΦᵀF is formed, never Φ.

**Accuracy** (checked by ``tests/test_reduced.py`` and at run time by ``python -m benchmarks``): on the
benchmark's random diamond wings with two 1 mm PZT-4 layers, K_v up to 0.5 s (about 5× the first
mode's optimum), n_terms = 10, the max abs error of the first three damping factors against the full
2N-state solution was 1.7e-4 (m = 6, p = 1), 2.4e-5 (8, 1), 5.8e-6 (10, 1), 1.9e-6 (12, 1), 1.2e-7 (6, 2),
5e-9 (8, 2; the default, 24 states instead of 80) and 3e-11 (6, 3). It is an approximation: keep
``n_keep`` well below ``n_modes`` (the 4th mode at m = 6, p = 2 was mis-selected in one design of 512) and
check against :func:`~jaxbeam.closed_loop.closed_loop` (the reference) for a new design family or gain
range. The derivation assumes dissipative feedback (C11, C22 ≥ 0 with K_v ≥ 0); with the default sensor
(span strain only, eq 4.23) C changes sign for ply angles near 53°–69° on the diamond, the loop is then
unstable and the reduced pseudo-modes may be spurious.

**Derivatives.** Everything the result depends on is invariant under rotations of Φ inside a degenerate
cluster (the diamond's exact double frequencies) — Φ_mᵀF enters only through the state-matrix
eigenvalues, and Φ_r only through Φ_r f(Ω_r) Φ_rᵀ — provided the cut between retained and truncated modes
does not split a cluster (use an even ``n_modes`` for doubly symmetric sections). With the cluster-safe
rule of :func:`~jaxbeam.eigen.eigh_safe` the gradients are then finite and exact at repeated eigenvalues.
JAX cannot differentiate ``eig``; ``eigvals`` is used (SPEC.md §8).

References: Yildiz (2015) eqs 4.35–4.45; R. R. Craig & A. J. Kurdila, *Fundamentals of Structural
Dynamics*, 2nd ed., Wiley 2006, §14.6 (mode-acceleration / static correction); SPEC.md §5, §8.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp

from ._validation import require_int_at_least
from .beam import Beam
from .closed_loop import AdaptiveSystem, Gains, adaptive_system, check_design, check_gains, eigen_summary
from .eigen import eigh_safe
from .galerkin import _operators, get_model
from .piezo import PiezoLayout, adaptive_beam, channel_coefficients, tip_rotation_vectors
from .section import section_properties

#: default number of retained undamped modes m (even: keeps the diamond's double pairs together)
DEFAULT_N_MODES = 8
#: default number of static-correction orders p (2 vectors each: K⁻¹F, (K⁻¹M)K⁻¹F, …)
DEFAULT_N_STATIC = 2


def _check_sizes(n_dofs: int, n_modes: int, n_keep: int, n_static: int) -> None:
    require_int_at_least("n_modes", n_modes, 1)
    require_int_at_least("n_keep", n_keep, 1)
    require_int_at_least("n_static", n_static, 1)
    if n_modes + 2 * n_static > n_dofs:
        raise ValueError(
            f"n_modes={n_modes} retained modes leave fewer than 2*n_static={2 * n_static} truncated modes of "
            f"the {n_dofs}-dof model for the static correction; use n_modes <= {n_dofs - 2 * n_static} or the "
            "full closed_loop"
        )
    if n_keep > n_modes:
        raise ValueError(
            f"n_keep={n_keep} returned modes exceeds the n_modes={n_modes} retained modes: the reduced "
            "solution is accurate only well below the truncation"
        )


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


def undamped_modal_inputs(K: jax.Array, M: jax.Array, F: jax.Array) -> tuple[jax.Array, jax.Array]:
    """All natural ω² (ascending, (N,)) and the modal tip rotations ΦᵀF ((N, 2)) of K x = ω² M x.

    The same reduction as :func:`~jaxbeam.eigen.generalized_eigh` (Cholesky factor of K, A = L⁻¹ M L⁻ᵀ,
    :func:`~jaxbeam.eigen.eigh_safe`), with L⁻¹ formed by :func:`cholesky_inverse` and without forming the
    eigenvectors: with A y = μ y, Φ = L⁻ᵀ Y diag(μ)^{-1/2}, so ΦᵀF = diag(μ)^{-1/2} Yᵀ (L⁻¹F).
    """
    Li = cholesky_inverse(K)
    A = Li @ M @ Li.T
    mu, Y = eigh_safe(0.5 * (A + A.T))  # ascending μ = 1/ω²
    mu, Y = mu[::-1], Y[:, ::-1]
    lam = 1.0 / mu
    return lam, (Y.T @ (Li @ F)) * jnp.sqrt(lam)[:, None]


def _assemble(a: jax.Array, mu: jax.Array, length: jax.Array, model: str, n_terms: int):
    """M, K exactly as :func:`~jaxbeam.galerkin.assemble` (same precomputed basis integrals), contracted as
    one matrix product per matrix: under ``vmap`` that is a single (batch × 5·s²) @ (5·s² × N²) GEMM, where
    ``einsum`` first forms a (batch, s, s, N, N) intermediate (4× slower at N = 40)."""
    GK, GM, sidx, vidx = _operators(get_model(model), n_terms)
    L = jnp.asarray(length, jnp.float64)
    powers = jnp.stack([L ** (1 - c) for c in range(5)])
    si, vi = jnp.array(sidx), jnp.array(vidx)
    a_s, mu_s = a[si][:, si], mu[vi][:, vi]
    K = jnp.tensordot(powers[:, None, None] * a_s[None], jnp.asarray(GK), 3)
    M = jnp.tensordot(powers[:, None, None] * mu_s[None], jnp.asarray(GM), 3)
    return 0.5 * (M + M.T), 0.5 * (K + K.T)


def fast_adaptive_system(
    beam: Beam, layout: PiezoLayout, *, n_terms: int = 8, model: str = "shearable", n_gauss: int = 3
) -> AdaptiveSystem:
    """:func:`~jaxbeam.closed_loop.adaptive_system` with the GEMM-form assembly of :func:`_assemble`
    (identical M, K to rounding; ``tests/test_reduced.py`` checks it)."""
    ab = adaptive_beam(beam, layout)
    sec = section_properties(ab.points, ab.walls, n_gauss=n_gauss)
    M, K = _assemble(sec.a, sec.mu, beam.length, model, n_terms)
    F = tip_rotation_vectors(model, n_terms, beam.length)
    cc = channel_coefficients(beam, layout, n_gauss=n_gauss)
    return AdaptiveSystem(M=M, K=K, F=F, c=cc.c, coefficients=cc, length=beam.length)


def reduced_modal_system(
    sys: AdaptiveSystem, n_modes: int = DEFAULT_N_MODES, n_static: int = DEFAULT_N_STATIC
) -> tuple[jax.Array, jax.Array]:
    """The reduced modal system: frequencies Ω̃ (m + 2p,) rad/s and tip-rotation participations B̃ (m + 2p, 2).

    Ω̃ = (ω_1 … ω_m, √ν_1 … √ν_2p): the m lowest natural frequencies followed by the 2p static-correction
    pseudo-modes; B̃ (rad per unit modal coordinate) plays the role of ΦᵀF. See the module docstring.
    """
    N = sys.M.shape[-1]
    _check_sizes(N, n_modes, 1, n_static)
    lam, B = undamped_modal_inputs(sys.K, sys.M, sys.F)
    Bm, G = B[:n_modes], B[n_modes:]
    lam_r = lam[n_modes:]
    w = lam_r / lam_r[0]  # truncated ω² relative to the first truncated one (≥ 1)
    cols, v = [], G
    for _ in range(n_static):
        v = v / w[:, None]  # Ω_r^{-2k} G, the k-th order static correction in truncated modal coordinates
        cols.append(v / jnp.sqrt(jnp.sum(v * v, axis=0))[None, :])
    W = jnp.concatenate(cols, axis=1)  # (N − m, 2p): R = Φ_r W
    Mrr = W.T @ W
    Krr = (W * lam_r[:, None]).T @ W
    Li = cholesky_inverse(Mrr)
    S = Li @ Krr @ Li.T
    nu, Z = eigh_safe(0.5 * (S + S.T))
    Y = Li.T @ Z  # Yᵀ Mrr Y = I, Yᵀ Krr Y = diag(ν)
    Br = Y.T @ (W.T @ G)  # (R Y)ᵀ F
    Om = jnp.sqrt(jnp.concatenate([lam[:n_modes], nu]))
    return Om, jnp.concatenate([Bm, Br], axis=0)


def reduced_state_matrix(sys: AdaptiveSystem, g: Gains, n_modes: int = DEFAULT_N_MODES, n_static: int = DEFAULT_N_STATIC) -> jax.Array:
    """The balanced closed-loop state matrix of the reduced system, (2m + 4p)×(2m + 4p).

    Same form as :func:`~jaxbeam.closed_loop.modal_state_matrix`, z = (Ω̃ η, η̇):
    A = [[0, Ω̃], [−Ω̃ − P Ω̃⁻¹, −D]], P = B̃ diag(K_p C) B̃ᵀ, D = B̃ diag(K_v C) B̃ᵀ.
    """
    Om, B = reduced_modal_system(sys, n_modes, n_static)
    P = (B * (g.kp * sys.c)[None, :]) @ B.T
    D = (B * (g.kv * sys.c)[None, :]) @ B.T
    n = Om.shape[0]
    top = jnp.concatenate([jnp.zeros((n, n)), jnp.diag(Om)], axis=1)
    bot = jnp.concatenate([-jnp.diag(Om) - P / Om[None, :], -D], axis=1)
    return jnp.concatenate([top, bot], axis=0)


@partial(
    jax.tree_util.register_dataclass,
    data_fields=["eigenvalues", "oscillatory", "damping", "damped_frequencies", "all_eigenvalues",
                 "max_real_part", "c"],
    meta_fields=["n_modes"],
)
@dataclasses.dataclass(frozen=True)
class ReducedClosedLoop:
    """Result of :func:`reduced_closed_loop` (fields as :class:`~jaxbeam.closed_loop.ClosedLoop`).

    Attributes:
        eigenvalues: the first ``n_keep`` closed-loop eigenvalues λ = η + iω_d (complex, rad/s), selected
            and ordered as :func:`~jaxbeam.closed_loop.select_modes` does.
        oscillatory: mask, True where ω_d > 0.
        damping: damping factors ξ = −η/|λ| (eq 4.45).
        damped_frequencies: ω_d = Im λ, rad/s.
        all_eigenvalues: all 2m + 4p eigenvalues of the reduced system, LAPACK order.
        max_real_part: max Re λ over the reduced system, 1/s (> 0: unstable).
        c: (C11, C22), N m/rad.
        n_modes: retained undamped modes m (static).
    """

    eigenvalues: jax.Array
    oscillatory: jax.Array
    damping: jax.Array
    damped_frequencies: jax.Array
    all_eigenvalues: jax.Array
    max_real_part: jax.Array
    c: jax.Array
    n_modes: int


def reduced_closed_loop_of_system(
    sys: AdaptiveSystem, g: Gains, *, n_modes: int = DEFAULT_N_MODES, n_keep: int = 6, n_static: int = DEFAULT_N_STATIC
) -> ReducedClosedLoop:
    """Reduced closed-loop eigen-analysis of an assembled system (jit/vmap/grad-able)."""
    _check_sizes(sys.M.shape[-1], n_modes, n_keep, n_static)
    A = reduced_state_matrix(sys, g, n_modes, n_static)
    return ReducedClosedLoop(**eigen_summary(A, n_keep), c=sys.c, n_modes=n_modes)


@partial(jax.jit, static_argnames=("n_terms", "model", "n_modes", "n_keep", "n_static", "n_gauss"))
def _reduced_closed_loop(beam, layout, g, n_terms, model, n_modes, n_keep, n_static, n_gauss):
    sys = adaptive_system(beam, layout, n_terms=n_terms, model=model, n_gauss=n_gauss)
    return reduced_closed_loop_of_system(sys, g, n_modes=n_modes, n_keep=n_keep, n_static=n_static)


def reduced_closed_loop(
    beam: Beam,
    layout: PiezoLayout,
    g: Gains,
    *,
    n_terms: int = 8,
    n_modes: int = DEFAULT_N_MODES,
    n_keep: int = 6,
    n_static: int = DEFAULT_N_STATIC,
    model: str = "shearable",
    n_gauss: int = 3,
    check: bool = True,
) -> ReducedClosedLoop:
    """Closed-loop damping and damped frequencies from the reduced (2m + 4p)-state system.

    A fast option to :func:`~jaxbeam.closed_loop.closed_loop` (the full 2N-state reference), same
    arguments and selection order, except:

    Args:
        n_modes: **retained undamped modes m** (static), 1 ≤ m ≤ N − 2p, N = 4·n_terms for the shearable
            model; even for doubly symmetric sections (do not split a double frequency). Note that
            :func:`~jaxbeam.closed_loop.closed_loop`'s ``n_modes`` is the number of modes *returned*.
        n_keep: number of modes returned (static), ≤ n_modes.
        n_static: static-correction orders p (static, ≥ 1), 2 vectors each; m + 2p ≤ N.

    Returns:
        :class:`ReducedClosedLoop`.
    """
    require_int_at_least("n_terms", n_terms, 1)
    N = len(get_model(model).fields) * n_terms
    _check_sizes(N, n_modes, n_keep, n_static)
    if check:
        check_design(beam, layout, n_terms, model)
        check_gains(g)
    return _reduced_closed_loop(beam, layout, g, n_terms, model, n_modes, n_keep, n_static, n_gauss)


__all__ = [
    "DEFAULT_N_MODES", "DEFAULT_N_STATIC", "ReducedClosedLoop", "cholesky_inverse", "fast_adaptive_system",
    "undamped_modal_inputs", "reduced_closed_loop", "reduced_closed_loop_of_system",
    "reduced_modal_system", "reduced_state_matrix",
]
