r"""Optimal (LQR) boundary-moment control, thesis sec. 4.5, with implicit differentiation of the Riccati
equation.

State x = (q, q̇), control u = the tip moments (M̃x, M̃y) in N m (eqs 4.65–4.67, with F = N_θ(L) for
full-span layers, docs/theory.md §5; the sign of W is immaterial, we take u positive along θ):

.. math::

    \dot x = A x + W u,\quad A = \begin{bmatrix}0 & I\\ -M^{-1}K & 0\end{bmatrix},\quad
    W = \begin{bmatrix}0\\ M^{-1}F\end{bmatrix},

    J = \tfrac12\int (x^T Z x + u^T R u)\,dt,\quad Z = \mathrm{diag}(\alpha K, \beta M),\quad
    R = \eta\, F^T K^{-1} F\qquad\text{(eqs 4.70–4.72)},

    Z + P A + A^T P - P W R^{-1} W^T P = 0\ \ \text{(eq 4.74, open-loop A)},\qquad
    G = R^{-1} W^T P,\quad u = -G x\ \ \text{(eqs 4.75–4.76)}.

xᵀZx is twice the (α, β-weighted) mechanical energy and uᵀRu is η times twice the work of u on the tip
compliance, so J is dimensionally consistent (J) with u in N m.

**Numerics.** The Riccati equation is solved in the balanced modal state z = (Ω η, η̇), q = Φ η (open-loop
modes, ΦᵀMΦ = I, ΦᵀKΦ = Ω²), where A_z = [[0, Ω], [−Ω, 0]], Z_z = diag(αI, βI), W_z = (0, ΦᵀF) and
R = η (ΦᵀF)ᵀ Ω⁻² (ΦᵀF) — every quantity O(ω) or O(1), where the physical form spans ω² … 1. The
physical P = Tᵀ P_z T and G = G_z T with z = T x, T = blockdiag(ΩΦᵀM, ΦᵀM). The primal is
``scipy.linalg.solve_continuous_are`` (via ``jax.pure_callback``); its derivative is implicit: with
A_c = A − S P, S = W R⁻¹ Wᵀ, the cotangent P̄ gives Y from the Lyapunov equation A_c Y + Y A_cᵀ = sym(P̄)
and Ā = −2PY, Q̄ = −Y, S̄ = PYP (then B̄ = 2 S̄ B R⁻¹, R̄ = −R⁻¹BᵀS̄BR⁻¹).

**Uncontrollable modes.** With one channel (θ = 0 or 90° on a box, or any angle on the diamond, whose
chord modes carry no tip θx) some modes have no input: ±iω_r uncontrollable on the imaginary axis, and no
stabilizing Riccati solution exists. :func:`controllable_structure` finds them on the concrete design
(per degenerate cluster, the rank of its modal input ΦᵀF) and the Riccati equation is solved on the
controllable modal subspace only (inside a cluster: the range of its input, a rotation-invariant subspace).
The dropped modes keep their open-loop eigenvalues ±iω and get zero gain.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg as sl

from jaxbeam._pytree import pytree_dataclass, static_field
from jaxbeam._validation import concrete, require_nonnegative, require_positive
from jaxbeam.control.closed_loop import AdaptiveSystem, adaptive_system, check_design, damping_factor, select_modes
from jaxbeam.linalg import cluster_ids, generalized_eigh
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS

#: singular values of a cluster's modal input below this fraction of the largest count as zero
CONTROLLABILITY_RTOL = 1e-7
#: relative frequency gap below which modes form one degenerate cluster
CLUSTER_RTOL = 1e-8


# --- the Riccati solve ---------------------------------------------------------------------------------


def _care_np(A, B, Q, R):
    A, B, Q, R = (np.asarray(v, np.float64) for v in (A, B, Q, R))
    P = sl.solve_continuous_are(A, B, 0.5 * (Q + Q.T), 0.5 * (R + R.T))
    return (0.5 * (P + P.T)).astype(np.float64)


def _lyap_np(Ac, C):
    Y = sl.solve_continuous_lyapunov(np.asarray(Ac, np.float64), np.asarray(C, np.float64))
    return (0.5 * (Y + Y.T)).astype(np.float64)


@jax.custom_vjp
def solve_care(A: jax.Array, B: jax.Array, Q: jax.Array, R: jax.Array) -> jax.Array:
    """Stabilizing solution P of AᵀP + PA − PBR⁻¹BᵀP + Q = 0 (scipy primal, implicit-function VJP).

    Shapes: A (n, n), B (n, m), Q (n, n) ≥ 0, R (m, m) > 0 (only their symmetric parts are used).
    jit/vmap/grad-able (vmap runs the callback sequentially).
    """
    shape = jax.ShapeDtypeStruct(A.shape, jnp.float64)
    return jax.pure_callback(_care_np, shape, A, B, Q, R, vmap_method="sequential")


def _care_fwd(A, B, Q, R):
    P = solve_care(A, B, Q, R)
    return P, (A, B, R, P)


def _care_bwd(res, Pbar):
    A, B, R, P = res
    R = 0.5 * (R + R.T)
    Rinv_Bt = jnp.linalg.solve(R, B.T)
    S = B @ Rinv_Bt
    Ac = A - S @ P
    C = 0.5 * (Pbar + Pbar.T)
    Y = jax.pure_callback(_lyap_np, jax.ShapeDtypeStruct(A.shape, jnp.float64), Ac, C, vmap_method="sequential")
    Abar = -2.0 * P @ Y
    Qbar = -Y
    Sbar = P @ Y @ P
    Bbar = 2.0 * Sbar @ Rinv_Bt.T
    Rbar = -Rinv_Bt @ Sbar @ Rinv_Bt.T
    return Abar, Bbar, Qbar, 0.5 * (Rbar + Rbar.T)


solve_care.defvjp(_care_fwd, _care_bwd)


# --- weights and structure -----------------------------------------------------------------------------


@pytree_dataclass
class LQRWeights:
    """LQR weights (eqs 4.71–4.72): α on strain energy, β on kinetic energy (αβ ≥ 0, α + β > 0, here both
    ≥ 0), η > 0 on the control effort. Dimensionless."""

    alpha: jax.Array
    beta: jax.Array
    eta: jax.Array


def lqr_weights(alpha=1.0, beta=1.0, eta=1.0) -> LQRWeights:
    """Build and validate :class:`LQRWeights`."""
    require_nonnegative("alpha", alpha)
    require_nonnegative("beta", beta)
    require_positive("eta", eta)
    a, b = concrete(alpha), concrete(beta)
    if a is not None and b is not None and not a + b > 0:
        raise ValueError(f"alpha={float(a)!r} and beta={float(b)!r}: alpha + beta must be positive")
    f = lambda v: jnp.asarray(v, jnp.float64)  # noqa: E731
    return LQRWeights(f(alpha), f(beta), f(eta))


@dataclasses.dataclass(frozen=True)
class ControllableStructure:
    """Static description of the controllable modal subspace (hashable).

    Attributes:
        clusters: per degenerate cluster of open-loop modes, (mode indices, rank of its modal input).
        n_modes: number of open-loop modes N.
        inputs: indices (into :data:`~jaxbeam.structure.piezo.CHANNELS`) of the channels used as inputs.
    """

    clusters: tuple[tuple[tuple[int, ...], int], ...]
    n_modes: int
    inputs: tuple[int, ...] = (0, 1)

    @property
    def n_controllable(self) -> int:
        return sum(r for _, r in self.clusters)

    @property
    def fully_controllable(self) -> bool:
        return all(len(m) == r for m, r in self.clusters)

    @property
    def uncontrollable_modes(self) -> int:
        return self.n_modes - self.n_controllable


def controllable_structure(sys: AdaptiveSystem) -> ControllableStructure:
    """Find the controllable modes of a concrete system (PBH test per degenerate cluster; numpy).

    Only channels with a layer (C > 0) count as inputs.
    """
    lam, Phi = generalized_eigh(sys.K, sys.M)
    lam, Phi = np.asarray(lam), np.asarray(Phi)
    present = np.asarray(sys.coefficients.present) > 0
    if not np.any(present):
        raise ValueError("the layout has no channel: nothing to control")
    B = Phi.T @ np.asarray(sys.F)[:, present]
    ids = cluster_ids(np.sqrt(lam), CLUSTER_RTOL)
    smax = np.max(np.linalg.norm(B, axis=1))
    out = []
    for c in np.unique(ids):
        m = tuple(int(i) for i in np.flatnonzero(ids == c))
        s = np.linalg.svd(B[list(m)], compute_uv=False)
        out.append((m, int(np.sum(s > CONTROLLABILITY_RTOL * smax))))
    inputs = tuple(int(i) for i in np.flatnonzero(present))
    st = ControllableStructure(clusters=tuple(out), n_modes=len(lam), inputs=inputs)
    if st.n_controllable == 0:
        raise ValueError("no mode is controllable by the layout's channels")
    return st


def _controllable_basis(Phi, B, structure: ControllableStructure):
    """Columns spanning the controllable modal subspace: Φ_c Q_c per cluster (Q_c = range of B_c)."""
    cols = []
    for members, rank in structure.clusters:
        if rank == 0:
            continue
        idx = jnp.array(members)
        if rank == len(members):
            cols.append(Phi[:, idx])
            continue
        Qc, _ = jnp.linalg.qr(B[idx])  # (c, m) → orthonormal basis of its range
        cols.append(Phi[:, idx] @ Qc[:, :rank])
    return jnp.concatenate(cols, axis=1)


# --- LQR -----------------------------------------------------------------------------------------------


@pytree_dataclass
class LQRResult:
    """Result of :func:`lqr`.

    Attributes:
        P: Riccati solution in physical state x = (q, q̇), (2N, 2N) (on the controllable subspace;
            exactly eq 4.74's P when fully controllable).
        gain: optimal gain G (m×2N), u = −G x, N m per state unit, m = number of channels present.
        P_modal: the solution in the balanced modal state of the controllable subspace, (2r, 2r).
        closed_loop_eigenvalues: all 2N eigenvalues of A − W G (controlled ones and the uncontrolled ±iω).
        eigenvalues, damping, damped_frequencies: the first modes (see
            :func:`~jaxbeam.control.closed_loop.select_modes`), rad/s and dimensionless.
        T: the map z = T x to the balanced modal state (2r, 2N).
        structure: the :class:`ControllableStructure` used.
    """

    P: jax.Array
    gain: jax.Array
    P_modal: jax.Array
    closed_loop_eigenvalues: jax.Array
    eigenvalues: jax.Array
    damping: jax.Array
    damped_frequencies: jax.Array
    T: jax.Array
    structure: ControllableStructure = static_field()

    @property
    def stable(self) -> jax.Array:
        """True when no closed-loop eigenvalue has a positive real part (beyond round-off); undamped
        uncontrollable modes count as (marginally) stable."""
        lam = self.closed_loop_eigenvalues
        return jnp.max(jnp.real(lam)) <= 1e-9 * jnp.max(jnp.abs(lam))


def lqr_of_system(
    sys: AdaptiveSystem, weights: LQRWeights, structure: ControllableStructure, n_modes: int = 6
) -> LQRResult:
    """LQR design of an assembled system (jit/grad-able; ``structure`` static, from
    :func:`controllable_structure` on the concrete design)."""
    return _lqr_core(sys, weights, structure, n_modes)


def _lqr_core(sys, weights, structure, n_modes):
    present = structure.inputs
    lam, Phi = generalized_eigh(sys.K, sys.M)
    F = sys.F[:, jnp.array(present)]
    Bm_full = Phi.T @ F
    Psi = _controllable_basis(Phi, Bm_full, structure)  # (N, r), K- and M-orthogonal modal columns
    # Ψ's columns are modes (or rotations within a cluster) → ΨᵀKΨ = diag(ω²) of the kept modes
    om = jnp.sqrt(jnp.diagonal(Psi.T @ sys.K @ Psi))
    Bm = Psi.T @ F  # (r, m)
    r = om.shape[0]
    Z0 = jnp.zeros((r, r))
    Az = jnp.block([[Z0, jnp.diag(om)], [-jnp.diag(om), Z0]])
    Wz = jnp.concatenate([jnp.zeros_like(Bm), Bm], axis=0)
    I = jnp.eye(r)
    Qz = jnp.block([[weights.alpha * I, Z0], [Z0, weights.beta * I]])
    Kinv_F = jnp.linalg.solve(sys.K, F)
    R = weights.eta * (F.T @ Kinv_F)
    R = 0.5 * (R + R.T)
    Pz = solve_care(Az, Wz, Qz, R)
    Gz = jnp.linalg.solve(R, Wz.T @ Pz)
    N = sys.M.shape[0]
    PtM = Psi.T @ sys.M
    Zrn = jnp.zeros((r, N))
    T = jnp.block([[om[:, None] * PtM, Zrn], [Zrn, PtM]])
    P = T.T @ Pz @ T
    G = Gz @ T
    # eigenvalues from the balanced forms: controlled part A_z − W_z G_z, uncontrolled ±iω
    lam_c = jnp.linalg.eigvals(Az - Wz @ Gz)
    unc = []
    for m, rk in structure.clusters:
        if rk < len(m):
            unc += [m[0]] * (len(m) - rk)
    if unc:
        w_unc = jnp.sqrt(lam[jnp.array(unc)])
        lam_u = jnp.concatenate([1j * w_unc, -1j * w_unc])
        lam_all = jnp.concatenate([lam_c, lam_u])
    else:
        lam_all = lam_c
    sel, _ = select_modes(lam_all, n_modes)
    return LQRResult(
        P=P, gain=G, P_modal=Pz, closed_loop_eigenvalues=lam_all, eigenvalues=sel, damping=damping_factor(sel),
        damped_frequencies=jnp.imag(sel), T=T, structure=structure,
    )


def physical_lqr_matrices(sys: AdaptiveSystem, weights: LQRWeights, channels=None):
    """(A, W, Z, R) of eqs 4.66–4.72 in physical coordinates (for checks against scipy)."""
    present = np.flatnonzero(np.asarray(sys.coefficients.present) > 0) if channels is None else np.asarray(channels)
    N = sys.M.shape[0]
    F = sys.F[:, jnp.array(present)]
    Minv = jnp.linalg.inv(sys.M)
    A = jnp.block([[jnp.zeros((N, N)), jnp.eye(N)], [-Minv @ sys.K, jnp.zeros((N, N))]])
    W = jnp.concatenate([jnp.zeros_like(F), Minv @ F], axis=0)
    Z = jnp.block([[weights.alpha * sys.K, jnp.zeros((N, N))], [jnp.zeros((N, N)), weights.beta * sys.M]])
    R = weights.eta * F.T @ jnp.linalg.solve(sys.K, F)
    return A, W, Z, 0.5 * (R + R.T)


@partial(jax.jit, static_argnames=("structure", "n_modes"))
def _lqr_jit(sys, weights, structure, n_modes):
    return _lqr_core(sys, weights, structure, n_modes)


def lqr(
    beam,
    layout=None,
    weights: LQRWeights | None = None,
    *,
    n_terms: int = DEFAULT_N_TERMS,
    n_modes: int = 6,
    model: str = "shearable",
    structure: ControllableStructure | None = None,
) -> LQRResult:
    """Optimal LQR boundary-moment control of an adaptive beam (sec. 4.5).

    Two call forms: ``lqr(structure, weights, …)`` on an assembled :class:`~jaxbeam.structure.assembled.Structure`,
    or ``lqr(beam, layout, weights, …)`` on a host beam and its piezo layout.

    Validates the concrete design, finds its controllable modes (:func:`controllable_structure`) unless
    ``structure`` is given, and solves the Riccati equation on the controllable subspace. For gradients
    with respect to the design, call :func:`lqr_of_system` inside your function with a ``structure``
    computed once on the concrete design.
    """
    from jaxbeam.structure.assembled import Structure

    if isinstance(beam, Structure):
        if isinstance(layout, LQRWeights) and weights is None:
            layout, weights = None, layout
        if layout is not None:
            raise ValueError("lqr(structure, weights): the structure already holds its piezo layers")
        sys = beam
    else:
        check_design(beam, layout, n_terms, model)
        sys = adaptive_system(beam, layout, n_terms=n_terms, model=model)
    weights = lqr_weights() if weights is None else weights
    if structure is None:
        structure = controllable_structure(sys)
    return _lqr_jit(sys, weights, structure, n_modes)


__all__ = [
    "solve_care", "LQRWeights", "lqr_weights", "ControllableStructure", "controllable_structure",
    "LQRResult", "lqr", "lqr_of_system", "physical_lqr_matrices",
]
