r"""Fast closed-loop eigenvalues: modal reduction with multi-order static correction for the tip actuators.

The full closed-loop problem of :mod:`jaxbeam.control.closed_loop` (eq 4.35)

.. math::

    M\ddot q + F\,\mathrm{diag}(K_v C)\,F^T \dot q + \big(K + F\,\mathrm{diag}(K_p C)\,F^T\big) q = 0

has 2N states, and its non-symmetric ``eigvals`` dominates the forward time (docs/theory.md §8). Here it is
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
The small problem K_RR y = ν M_RR y (its Cholesky inverse, :func:`~jaxbeam.linalg.eigh_safe`) gives 2p
M-orthonormal pseudo-modes Y with frequencies √ν (above ω_m by the Rayleigh quotient). The reduced system
is modal: frequencies Ω̃ = (Ω_m, √ν), tip-rotation participations B̃ = (Φ_mᵀF; YᵀWᵀG), and its closed-loop
state matrix is the balanced one (:func:`~jaxbeam.control.closed_loop.balanced_state_matrix`) with 2m + 4p states.
Modes are selected as :func:`~jaxbeam.control.closed_loop.closed_loop` does
(:func:`~jaxbeam.control.closed_loop.select_modes`, by natural frequency |λ|), except that eigenvalues with
|λ| ≥ ω_{m+1} (the first truncated frequency) rank last: the reduced model does not resolve them, and a
heavily damped pseudo-mode (Re λ ≪ −ω_{m+1}) must not displace a physical mode.

**Cost and conditioning.** For models whose mass matrix is a Kronecker product (the shearable model:
M = L μ_f ⊗ G₀), the undamped problem is brought to its mass-normal form K̃ = S⁻¹KS⁻ᵀ
(:func:`~jaxbeam.structure.galerkin.mass_normal_form`): the constant factor of G₀ is folded into the
precomputed basis integrals and the design-dependent one is an nf×nf (4×4) Cholesky, so K̃ comes out of one
GEMM; only ΦᵀF = Yᵀ(S⁻¹F) is formed, never Φ. K̃ is then solved through its inverse
(:func:`~jaxbeam.linalg.mass_normal_eigh`), which keeps the fundamental frequencies to ~1e-8 relative even
when ω_N/ω_1 reaches 1e8 (slender, thin-walled spans); ``eigh(K̃)`` itself would lose them at
ω_N²/ω_1² ≳ 1e8 (docs/theory.md §8). Other models, and :func:`reduced_closed_loop_of_system` (given M, K),
use :func:`~jaxbeam.linalg.generalized_eigh` with L⁻¹ by recursive blocks
(:func:`~jaxbeam.linalg.cholesky_inverse`).

**Accuracy** (checked by ``tests/test_reduced.py`` and at run time by ``python -m benchmarks``): on the
benchmark's random diamond wings with two 1 mm PZT-4 layers, K_v up to 0.5 s (about 5× the first
mode's optimum), n_terms = 10, the max abs error of the first three damping factors against the full
2N-state solution (3 × 2048 designs) was 2.2e-5 (m = 4, p = 2), 2.5e-7 (6, 2), 3.6e-8 (4, 3; 20 states),
1.2e-8 (8, 2; the default, 24 states instead of 80) and 1.0e-10 (6, 3): higher static orders buy more
than more retained modes. It is an approximation: keep ``n_keep`` below ``n_modes`` and check against
:func:`~jaxbeam.control.closed_loop.closed_loop` (the reference) for a new design family or gain range. The
derivation assumes dissipative feedback (C11, C22 ≥ 0 with K_v ≥ 0); with the default sensor
(span strain only, eq 4.23) C changes sign for ply angles near 53°–69° on the diamond, the loop is then
unstable and the reduced pseudo-modes may be spurious.

**Derivatives.** Everything the result depends on is invariant under rotations of Φ inside a degenerate
cluster (the diamond's exact double frequencies) — Φ_mᵀF enters only through the state-matrix
eigenvalues, and Φ_r only through Φ_r f(Ω_r) Φ_rᵀ — provided the cut between retained and truncated modes
does not split a cluster (use an even ``n_modes`` for doubly symmetric sections). With the cluster-safe
rule of :func:`~jaxbeam.linalg.eigh_safe` the gradients are then finite and exact at repeated eigenvalues.
JAX cannot differentiate ``eig``; ``eigvals`` is used (docs/theory.md §8).

References: Yildiz (2015) eqs 4.35–4.45; R. R. Craig & A. J. Kurdila, *Fundamentals of Structural
Dynamics*, 2nd ed., Wiley 2006, §14.6 (mode-acceleration / static correction); docs/theory.md §5, §8.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from jaxbeam._validation import require_int_at_least
from jaxbeam.control.closed_loop import (
    AdaptiveSystem,
    ClosedLoop,
    Gains,
    adaptive_system,
    balanced_state_matrix,
    check_design,
    check_gains,
    eigen_summary,
    within_domain,
)
from jaxbeam.linalg import cholesky_inverse, eigh_safe, generalized_eigh, mass_normal_eigh, resolved
from jaxbeam.structure.beam import Beam
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS
from jaxbeam.structure.domain import violations
from jaxbeam.structure.galerkin import get_model, has_kronecker_mass, mass_normal_form
from jaxbeam.structure.piezo import PiezoLayout, adaptive_beam, channel_coefficients, tip_rotation_vectors
from jaxbeam.structure.section import DEFAULT_THEORY, check_theory, section_properties
from jaxbeam.structure.shear_flow import model_stiffness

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


def undamped_modal_inputs(K: jax.Array, M: jax.Array, F: jax.Array) -> tuple[jax.Array, jax.Array]:
    """All natural ω² (ascending, (N,)) and the modal tip rotations ΦᵀF ((N, 2)) of K x = ω² M x
    (:func:`~jaxbeam.linalg.generalized_eigh`: mass-normal form, then the inverse of K̃)."""
    lam, Phi = generalized_eigh(K, M)
    return lam, Phi.T @ F


def mass_normal_system(
    beam: Beam, layout: PiezoLayout, *, n_terms: int = DEFAULT_N_TERMS, model: str = "shearable", n_gauss: int = 2,
    theory: str = DEFAULT_THEORY,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Design → (K̃ (N, N), S⁻¹F (N, 2), (C11, C22)): the adaptive beam's undamped problem in mass-normal
    form (:func:`~jaxbeam.structure.galerkin.mass_normal_form`; models with a Kronecker mass only), everything the
    reduced loop computes before its eigensolve. One section evaluation serves K̃ and the channels."""
    ab = adaptive_beam(beam, layout)
    sec = section_properties(ab.points, ab.walls, n_gauss=n_gauss, theory=theory)
    F = tip_rotation_vectors(model, n_terms, beam.length)
    Kt, Ft = mass_normal_form(model_stiffness(sec.a, model, theory), sec.mu, ab.length, model, n_terms, F)
    return Kt, Ft, channel_coefficients(beam, layout, n_gauss=n_gauss, section=sec).c


def modal_inputs(
    beam: Beam, layout: PiezoLayout, *, n_terms: int = DEFAULT_N_TERMS, model: str = "shearable", n_gauss: int = 2,
    theory: str = DEFAULT_THEORY,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Design → (ω² ascending (N,), ΦᵀF (N, 2), (C11, C22)) of the adaptive beam, the inputs of the reduction.

    For models with a Kronecker mass matrix (``"shearable"``) the undamped problem is solved in its
    mass-normal form (:func:`mass_normal_system`: no run-time Cholesky of M) and solved through K̃⁻¹
    (:func:`~jaxbeam.linalg.mass_normal_eigh`), otherwise by :func:`undamped_modal_inputs` on
    :func:`~jaxbeam.control.closed_loop.adaptive_system`.
    """
    if has_kronecker_mass(model):
        Kt, Ft, c = mass_normal_system(beam, layout, n_terms=n_terms, model=model, n_gauss=n_gauss, theory=theory)
        lam, Y = mass_normal_eigh(Kt, both_ends=False)  # the low modes and the span of the rest suffice
        return lam, Y.T @ Ft, c
    sys = adaptive_system(beam, layout, n_terms=n_terms, model=model, n_gauss=n_gauss, theory=theory)
    lam, B = undamped_modal_inputs(sys.K, sys.M, sys.F)
    return lam, B, sys.c


def reduced_modes(
    lam: jax.Array, B: jax.Array, n_modes: int = DEFAULT_N_MODES, n_static: int = DEFAULT_N_STATIC
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The reduced modal system from all natural ω² (ascending) and ΦᵀF: frequencies Ω̃ (m + 2p,) rad/s,
    tip-rotation participations B̃ (m + 2p, 2), and the truncation frequency ω_{m+1} (rad/s).

    Ω̃ = (ω_1 … ω_m, √ν_1 … √ν_2p): the m lowest natural frequencies followed by the 2p static-correction
    pseudo-modes; B̃ (rad per unit modal coordinate) plays the role of ΦᵀF. See the module docstring.
    """
    _check_sizes(lam.shape[-1], n_modes, 1, n_static)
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
    return Om, jnp.concatenate([Bm, Br], axis=0), jnp.sqrt(lam_r[0])


def reduced_state_matrix_of_modes(
    lam: jax.Array, B: jax.Array, c: jax.Array, g: Gains, n_modes: int = DEFAULT_N_MODES,
    n_static: int = DEFAULT_N_STATIC,
) -> tuple[jax.Array, jax.Array]:
    """The balanced closed-loop state matrix of the reduced system, (2m + 4p)×(2m + 4p), from the undamped
    modal inputs (ω², ΦᵀF, C), and the truncation frequency ω_{m+1} (rad/s).

    Same form as :func:`~jaxbeam.control.closed_loop.modal_state_matrix` (:func:`~jaxbeam.control.closed_loop.balanced_state_matrix`)
    with the reduced modal system (Ω̃, B̃) of :func:`reduced_modes`.
    """
    Om, Bt, cut = reduced_modes(lam, B, n_modes, n_static)
    return balanced_state_matrix(Om, Bt, c, g), cut


def reduced_state_matrix(sys: AdaptiveSystem, g: Gains, n_modes: int = DEFAULT_N_MODES, n_static: int = DEFAULT_N_STATIC) -> jax.Array:
    """:func:`reduced_state_matrix_of_modes` of an assembled system (:func:`undamped_modal_inputs`)."""
    lam, B = undamped_modal_inputs(sys.K, sys.M, sys.F)
    return reduced_state_matrix_of_modes(lam, B, sys.c, g, n_modes, n_static)[0]


def reduced_closed_loop_of_modes(
    lam: jax.Array, B: jax.Array, c: jax.Array, g: Gains, *, n_modes: int = DEFAULT_N_MODES, n_keep: int = 6,
    n_static: int = DEFAULT_N_STATIC,
) -> ClosedLoop:
    """Reduced closed-loop eigen-analysis from the undamped modal inputs (ω², ΦᵀF, C) (jit/vmap/grad-able).

    Returns a :class:`~jaxbeam.control.closed_loop.ClosedLoop` like the full solution (status ``invalid``, NaN
    outputs, when the undamped spectrum is not resolved: :func:`~jaxbeam.linalg.resolved`), except that
    ``all_eigenvalues`` holds the 2m + 4p eigenvalues of the reduced system (``max_real_part`` and
    ``stable`` refer to them); ``open_loop_frequencies`` are all N natural frequencies √ω².

    Closed-loop eigenvalues with |λ| at or above the truncation frequency ω_{m+1} rank after all others
    (``cutoff`` of :func:`~jaxbeam.control.closed_loop.select_modes`): the reduced model does not resolve them, and
    a heavily damped static-correction pseudo-mode (Re λ ≪ −ω_{m+1}, small Im λ) would otherwise be
    selected ahead of the physical modes.
    """
    _check_sizes(lam.shape[-1], n_modes, n_keep, n_static)
    ok = resolved(lam)
    lam = jnp.where(ok, lam, jnp.arange(1.0, lam.shape[-1] + 1))  # double-where: NaN outputs, finite gradients
    A, cut = reduced_state_matrix_of_modes(lam, B, c, g, n_modes, n_static)
    return ClosedLoop(**eigen_summary(A, n_keep, cutoff=cut, resolved=ok), c=c,
                      open_loop_frequencies=jnp.where(ok, jnp.sqrt(lam), jnp.nan))


def reduced_closed_loop_of_system(
    sys: AdaptiveSystem, g: Gains, *, n_modes: int = DEFAULT_N_MODES, n_keep: int = 6, n_static: int = DEFAULT_N_STATIC
) -> ClosedLoop:
    """Reduced closed-loop eigen-analysis of an assembled system (:func:`undamped_modal_inputs`; jit/vmap/grad-able)."""
    lam, B = undamped_modal_inputs(sys.K, sys.M, sys.F)
    return reduced_closed_loop_of_modes(lam, B, sys.c, g, n_modes=n_modes, n_keep=n_keep, n_static=n_static)


def reduced_closed_loop_of_design(
    beam: Beam, layout: PiezoLayout, g: Gains, *, n_terms: int = DEFAULT_N_TERMS, n_modes: int = DEFAULT_N_MODES,
    n_keep: int = 6, n_static: int = DEFAULT_N_STATIC, model: str = "shearable", n_gauss: int = 2,
    theory: str = DEFAULT_THEORY,
) -> ClosedLoop:
    """Design → reduced closed loop (:func:`modal_inputs`, then :func:`reduced_closed_loop_of_modes`):
    the traceable body of :func:`reduced_closed_loop`, for users' own ``jit``/``vmap``/``grad``; a traced
    design outside the physical domain comes back ``invalid`` (:func:`~jaxbeam.control.closed_loop.within_domain`)."""
    lam, B, c = modal_inputs(beam, layout, n_terms=n_terms, model=model, n_gauss=n_gauss, theory=theory)
    cl = reduced_closed_loop_of_modes(lam, B, c, g, n_modes=n_modes, n_keep=n_keep, n_static=n_static)
    return within_domain(cl, violations(beam, layout, g))


@partial(jax.jit, static_argnums=(2, 3, 4))
def _reduced_of_structure(s, g, n_modes, n_keep, n_static):
    """Reduced closed loop of an assembled :class:`~jaxbeam.structure.assembled.Structure` (generalized eigenproblem of
    its M, K; the design path :func:`reduced_closed_loop` uses the structured mass-normal form where it applies)."""
    return reduced_closed_loop_of_system(s, g, n_modes=n_modes, n_keep=n_keep, n_static=n_static)


@partial(jax.jit, static_argnames=("n_terms", "model", "n_modes", "n_keep", "n_static", "n_gauss", "theory"))
def _reduced_closed_loop(beam, layout, g, n_terms, model, n_modes, n_keep, n_static, n_gauss, theory):
    return reduced_closed_loop_of_design(
        beam, layout, g, n_terms=n_terms, n_modes=n_modes, n_keep=n_keep, n_static=n_static, model=model,
        n_gauss=n_gauss, theory=theory,
    )


def reduced_closed_loop(
    beam: Beam,
    layout: PiezoLayout,
    g: Gains,
    *,
    n_terms: int = DEFAULT_N_TERMS,
    n_modes: int = DEFAULT_N_MODES,
    n_keep: int = 6,
    n_static: int = DEFAULT_N_STATIC,
    model: str = "shearable",
    n_gauss: int = 2,
    theory: str = DEFAULT_THEORY,
    check: bool = True,
) -> ClosedLoop:
    """Closed-loop damping and damped frequencies from the reduced (2m + 4p)-state system.

    A fast option to :func:`~jaxbeam.control.closed_loop.closed_loop` (the full 2N-state reference), same
    arguments and selection order (modes at or above the truncation frequency ω_{m+1} rank last). The
    undamped step uses the mass-normal form for the shearable model (:func:`modal_inputs`). For batches,
    ``jax.vmap`` :func:`reduced_closed_loop_of_design` inside your own ``jax.jit`` after
    :func:`~jaxbeam.control.closed_loop.check_design` on one concrete design. Differences in the arguments:

    Args:
        n_modes: **retained undamped modes m** (static), 1 ≤ m ≤ N − 2p, N = 4·n_terms for the shearable
            model; even for doubly symmetric sections (do not split a double frequency). Note that
            :func:`~jaxbeam.control.closed_loop.closed_loop`'s ``n_modes`` is the number of modes *returned*.
        n_keep: number of modes returned (static), ≤ n_modes.
        n_static: static-correction orders p (static, ≥ 1), 2 vectors each; m + 2p ≤ N.

    Returns:
        :class:`~jaxbeam.control.closed_loop.ClosedLoop` (see :func:`reduced_closed_loop_of_modes`).
    """
    require_int_at_least("n_terms", n_terms, 1)
    N = len(get_model(model).fields) * n_terms
    _check_sizes(N, n_modes, n_keep, n_static)
    if check:
        check_design(beam, layout, n_terms, model)
        check_gains(g)
    check_theory(theory)
    return _reduced_closed_loop(beam, layout, g, n_terms, model, n_modes, n_keep, n_static, n_gauss, theory)


__all__ = [
    "DEFAULT_N_MODES", "DEFAULT_N_STATIC", "cholesky_inverse", "mass_normal_system", "modal_inputs",
    "undamped_modal_inputs", "reduced_closed_loop", "reduced_closed_loop_of_design",
    "reduced_closed_loop_of_modes", "reduced_closed_loop_of_system", "reduced_modes", "reduced_state_matrix",
    "reduced_state_matrix_of_modes",
]
