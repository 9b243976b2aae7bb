r"""Closed-loop boundary-moment control: state matrix, complex eigenvalues, damping, mode tracking.

The adaptive beam (host + piezo plies, :mod:`jaxbeam.structure.piezo`) under proportional and velocity feedback obeys
(eq 4.35, per channel gains; docs/theory.md §5)

.. math::

    M\ddot q + F\,\mathrm{diag}(K_v C)\,F^T \dot q + \big(K + F\,\mathrm{diag}(K_p C)\,F^T\big) q = 0,

C = (C11, C22) in N m/rad, K_p dimensionless (V/V), K_v in s, F = [N_θx(L), N_θy(L)]. With the state
x = (q, q̇) this is ẋ = A x with A of eq 4.38; its eigenvalues λ = η ± iω_d (eq 4.44) give the damped
frequencies ω_d (rad/s) and damping factors ξ = −η/|λ| (eq 4.45).

**Numerics.** The eigenvalues are computed from an equivalent, well-scaled state matrix: with the open-loop
modes K Φ = M Φ Ω², ΦᵀMΦ = I (:func:`~jaxbeam.linalg.generalized_eigh`, Cholesky of K) and the state
z = (Ω η, η̇), q = Φ η,

.. math::

    A_z = \begin{bmatrix} 0 & \Omega \\ -\Omega - P\,\Omega^{-1} & -D \end{bmatrix},\quad
    P = \Phi^T F\,\mathrm{diag}(K_p C)\,F^T\Phi,\quad D = \Phi^T F\,\mathrm{diag}(K_v C)\,F^T\Phi,

similar to A (every entry scales with ω, where A's span ω² … 1). The open-loop K is positive definite for
any gain, so negative K_p past divergence yields a real positive eigenvalue (reported as unstable), never
NaN. Eigenvalues of A_z are invariant under rotations of Φ inside a degenerate cluster (the diamond's
double frequencies), so the cluster-safe derivative rule of :func:`~jaxbeam.linalg.eigh_safe` gives their
exact derivatives.

JAX cannot differentiate ``jnp.linalg.eig``; ``jnp.linalg.eigvals`` is differentiable (docs/theory.md §8) and
returns LAPACK order, so modes are selected by a key: oscillatory eigenvalues (ω_d > 0 beyond round-off,
:data:`REAL_TOLERANCE`) sorted by their natural frequency |λ|, then any real (overdamped, creeping or divergent)
eigenvalues by |λ|; reports list the real poles that lie below the selected modes (:func:`real_poles_below`). (Not by the damped
frequency Im λ: a high mode driven close to critical damping by the tip damper, e.g. λ ≈ −7e4 + 1.2e3 i on
a short stiff diamond, has a small Im λ and would be ranked among the fundamental modes.) A single eigenvalue of a
degenerate pair is not differentiable: use symmetric functions of the pair (sum) in objectives there.

Mode tracking along a gain sweep (:func:`gain_sweep`) matches eigenvectors of consecutive gains by their
overlap (Hungarian assignment), since sorting by |λ| or ω_d mislabels crossing branches.
"""

from __future__ import annotations

import dataclasses
import warnings
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass
from jaxbeam._validation import array_module, concrete, require_finite, require_int_at_least, require_nonnegative
from jaxbeam.dynamics.modes import _field_group_masks, share_out_labels
from jaxbeam.linalg import cluster_ids, generalized_eigh, resolved
from jaxbeam.status import INVALID, NON_FINITE, OK, UNRESOLVED, UNSTABLE, classify, runs
from jaxbeam.structure.assembled import Structure, structure_of
from jaxbeam.structure.beam import Beam, check_beam
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS, Discretisation
from jaxbeam.structure.domain import violations
from jaxbeam.structure.galerkin import get_model
from jaxbeam.structure.piezo import (
    CHANNELS,
    PiezoLayout,
    adaptive_beam,
    check_layout,
    tip_rotation_vectors,
)
from jaxbeam.structure.section import DEFAULT_THEORY, check_theory

# --- gains ---------------------------------------------------------------------------------------------


@pytree_dataclass
class Gains:
    """Feedback gains per channel (flap, chord), shape (2,).

    Attributes:
        kp: proportional gains K_p, dimensionless (V/V) (eqs 4.27–4.29).
        kv: velocity gains K_v, s (eqs 4.30–4.32); must be ≥ 0.
    """

    kp: jax.Array
    kv: jax.Array

    def __check_init__(self):
        check_gains(self)


def _per_channel(name: str, value) -> jax.Array:
    xp = array_module(value)  # numpy when concrete: no eager compiles
    v = xp.asarray(value, np.float64)
    if v.ndim == 0:
        v = xp.broadcast_to(v, (len(CHANNELS),))
    if v.shape != (len(CHANNELS),):
        raise ValueError(f"{name} must be one value or one per channel {list(CHANNELS)}, got shape {v.shape}")
    return jnp.asarray(v)


def gains(kp=0.0, kv=0.0) -> Gains:
    """Build and validate :class:`Gains`; scalars apply to both channels. K_v < 0 is rejected (it is
    negative damping); any finite K_p is accepted (negative K_p softens and can diverge)."""
    require_finite("kp", kp)
    require_nonnegative("kv", kv, "s")
    kp, kv = _per_channel("kp", kp), _per_channel("kv", kv)
    return Gains(kp, kv)


def check_gains(g: Gains) -> None:
    require_finite("kp", g.kp)
    require_nonnegative("kv", g.kv, "s")


# --- the adaptive system -------------------------------------------------------------------------------


#: the assembled adaptive beam is the hub :class:`~jaxbeam.structure.assembled.Structure` (kept under its old name)
AdaptiveSystem = Structure


class SensorSignWarning(UserWarning):
    """A channel's sensor–actuator coefficient C (eq 4.33) is negative: its feedback has the opposite effect
    to the one the gain's sign asks for (velocity feedback adds *negative* damping, K_p > 0 softens)."""


def negative_coupling(c, present=None) -> list[str]:
    """Messages, one per channel whose C = (C11, C22) (N m/rad) is negative (numpy; [] when traced or none).

    With the sensor of eq 4.23 as printed (span strain only) C changes sign where the host laminate's
    hoop-coupling factor 1 − A12/A11 does: for the diamond wing's default layout at θ ≈ 50–78°
    (docs/theory.md §5.2). The reciprocal sensor (``[piezo] sensor_hoop = true``) keeps C ≥ 0 there.
    """
    c = concrete(c)
    if c is None:
        return []
    c = np.asarray(c, np.float64)
    live = np.ones(c.shape, bool) if present is None else np.asarray(concrete(present)) > 0
    return [
        f"C{i + 1}{i + 1} = {c[i]:.4g} N m/rad < 0 ({CHANNELS[i]} channel): its feedback acts against its gain's "
        "sign (velocity feedback removes damping) - eq 4.23's span-strain sensor; [piezo] sensor_hoop = true "
        "keeps C >= 0"
        for i in range(c.shape[-1]) if live[i] and c[i] < 0
    ]


def warn_negative_coupling(c, present=None, where: str = "") -> None:
    """A :class:`SensorSignWarning` per channel with C < 0 (:func:`negative_coupling`)."""
    for msg in negative_coupling(c, present):
        warnings.warn(f"{where}: {msg}" if where else msg, SensorSignWarning, stacklevel=3)


def adaptive_system(
    beam: Beam, layout: PiezoLayout, *, n_terms: int = DEFAULT_N_TERMS, model: str = "shearable", n_gauss: int = 2,
    theory: str = DEFAULT_THEORY,
) -> Structure:
    """M, K of the beam with its piezo plies, F and C11, C22 (jit-able; validate first with
    :func:`check_design`). Prefer :func:`jaxbeam.assemble_structure`, which validates and compiles."""
    return structure_of(beam, layout, Discretisation(model, n_terms, n_gauss, theory))


def check_design(beam: Beam, layout: PiezoLayout, n_terms: int = DEFAULT_N_TERMS, model: str = "shearable") -> None:
    """All checks on a concrete design before tracing: the beam, the layout against it, the model."""
    require_int_at_least("n_terms", n_terms, 1)
    get_model(model)
    check_beam(beam)
    check_layout(layout, beam)
    check_beam(adaptive_beam(beam, layout))
    tip_rotation_vectors(model, 1, 1.0)


# --- eigenvalues ---------------------------------------------------------------------------------------


def balanced_state_matrix(Om: jax.Array, B: jax.Array, c: jax.Array, g: Gains) -> jax.Array:
    """The balanced closed-loop state matrix of a modal system, z = (Ω η, η̇), 2n×2n:

    A = [[0, Ω], [−Ω − P Ω⁻¹, −D]],  P = B diag(K_p C) Bᵀ,  D = B diag(K_v C) Bᵀ,

    with Ω (n,) the modal frequencies (rad/s), B (n, 2) the modal tip rotations and C = (C11, C22).
    """
    P = (B * (g.kp * c)[None, :]) @ B.T
    D = (B * (g.kv * c)[None, :]) @ B.T
    n = Om.shape[0]
    top = jnp.concatenate([jnp.zeros((n, n)), jnp.diag(Om)], axis=1)
    bot = jnp.concatenate([-jnp.diag(Om) - P / Om[None, :], -D], axis=1)
    return jnp.concatenate([top, bot], axis=0)


def _modal(sys: AdaptiveSystem) -> tuple[jax.Array, jax.Array]:
    """Natural frequencies Ω (rad/s, ascending) and modal tip rotations ΦᵀF of the adaptive beam."""
    lam, Phi = generalized_eigh(sys.K, sys.M)
    return jnp.sqrt(lam), Phi.T @ sys.F


def modal_state_matrix(sys: AdaptiveSystem, g: Gains) -> jax.Array:
    """The balanced closed-loop state matrix A_z (2N×2N), similar to eq 4.38's A
    (:func:`balanced_state_matrix` of all N modes)."""
    return balanced_state_matrix(*_modal(sys), sys.c, g)


def physical_state_matrix(sys: AdaptiveSystem, g: Gains) -> jax.Array:
    """Eq 4.38 as printed, x = (q, q̇): A = [[0, I], [−M⁻¹K̂, −M⁻¹K_v K_C]] (for checks and integration)."""
    N = sys.M.shape[0]
    Kh = sys.K + (sys.F * (g.kp * sys.c)[None, :]) @ sys.F.T
    Dm = (sys.F * (g.kv * sys.c)[None, :]) @ sys.F.T
    Minv = jnp.linalg.inv(sys.M)
    return jnp.block([[jnp.zeros((N, N)), jnp.eye(N)], [-Minv @ Kh, -Minv @ Dm]])


#: an eigenvalue with |Im λ| ≤ REAL_TOLERANCE·|λ| is real (an overdamped or divergent pole): LAPACK leaves an
#: imaginary part of order √ε·|λ| on poles at or near critical damping (a defective double root) and ~ε·|λ| on
#: the repeated real poles of the diamond's overdamped pair. A mode with ω_d/|λ| = √(1 − ξ²) below 1e-7 has
#: ξ > 1 − 5e-15: critically damped to round-off.
REAL_TOLERANCE = 1e-7


def real_mask(lam: jax.Array) -> jax.Array:
    """True where λ is real to :data:`REAL_TOLERANCE` (relative to |λ|); a NaN λ is not real."""
    return jnp.abs(jnp.imag(lam)) <= REAL_TOLERANCE * _safe_abs(lam)


def as_real_where_real(lam: jax.Array) -> jax.Array:
    """``lam`` with the round-off imaginary part of its real poles (:func:`real_mask`) set to exactly 0."""
    return jnp.where(real_mask(lam), jnp.real(lam) + 0j, lam)


def select_indices(lam: jax.Array, n_modes: int, cutoff=None) -> jax.Array:
    """Positions of the first ``n_modes`` modes of an eigenvalue set (any order): oscillatory eigenvalues
    (ω_d > 0, :func:`real_mask` false) by ascending natural frequency |λ|, then real ones (overdamped,
    creeping or divergent poles) by ascending |λ|, conjugates last. Mode k is thus the k-th *oscillatory* mode;
    real poles below it are not silently dropped: :func:`real_poles_below` lists them and every report
    prints them (docs/theory.md §5.1: why a real pole cannot be assigned to one structural mode).

    ``cutoff`` (rad/s, optional): eigenvalues with |λ| ≥ cutoff rank after all others (a reduced model
    resolves only the closed-loop modes below its truncation frequency; see :mod:`jaxbeam.control.reduced`).
    """
    real = real_mask(lam)
    osc = (jnp.imag(lam) > 0) & ~real
    group = jnp.where(osc, 0, jnp.where(real, 1, 2))  # conjugates (ω_d < 0) last
    if cutoff is not None:
        group = jnp.where(jnp.abs(lam) < cutoff, group, 3)
    secondary = jnp.where(group < 2, jnp.abs(lam), 0.0)
    return jnp.lexsort((secondary, group))[:n_modes]


def real_poles_below(all_eigenvalues, eigenvalues) -> np.ndarray:
    """The real poles (1/s, ascending |λ|; :func:`real_mask`) of ``all_eigenvalues`` whose |λ| lies below the
    highest selected oscillatory mode of ``eigenvalues`` (a :class:`ClosedLoop`'s or :class:`LQRResult`'s):
    overdamped, creeping (λ → 0 as K_v → ∞) or divergent branches that the oscillatory mode numbering skips.
    Numpy, for reports; an empty array when there are none or no selected mode oscillates."""
    lam_all, sel = np.asarray(all_eigenvalues), np.asarray(eigenvalues)
    osc = sel[~np.asarray(real_mask(jnp.asarray(sel)))]
    if osc.size == 0 or not np.all(np.isfinite(osc)):
        return np.zeros(0)
    real = lam_all[np.isfinite(lam_all) & np.asarray(real_mask(jnp.asarray(lam_all)))].real
    real = real[np.abs(real) < np.max(np.abs(osc))]
    return real[np.argsort(np.abs(real))]


def select_modes(lam: jax.Array, n_modes: int, cutoff=None) -> tuple[jax.Array, jax.Array]:
    """The first ``n_modes`` modes of an eigenvalue set in :func:`select_indices` order. Returns
    (λ (n_modes,), oscillatory mask); real poles come back with Im λ = 0 exactly.

    Selection is by a key, never by LAPACK position; gradients flow through the gathered values.
    """
    idx = select_indices(lam, n_modes, cutoff)
    sel = as_real_where_real(lam[idx])
    return sel, jnp.imag(sel) > 0


def _safe_abs(lam):
    """|λ| with a zero-safe derivative; NaN stays NaN."""
    r2 = jnp.real(lam) ** 2 + jnp.imag(lam) ** 2
    ok = r2 > 0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, r2, 1.0)), jnp.where(jnp.isnan(r2), jnp.nan, 0.0))


def damping_factor(lam: jax.Array) -> jax.Array:
    """ξ = −η/|λ| (eq 4.45); 0 at λ = 0, +1 for a negative real λ, −1 for a positive real (divergent) λ,
    NaN for a NaN λ (never laundered into ξ = 0)."""
    a = _safe_abs(lam)
    ok = a > 0
    return jnp.where(ok, -jnp.real(lam) / jnp.where(ok, a, 1.0), jnp.where(jnp.isnan(a), jnp.nan, 0.0))


@pytree_dataclass
class ClosedLoop:
    """Result of :func:`closed_loop`.

    Attributes:
        eigenvalues: the first ``n_modes`` modal eigenvalues λ = η + iω_d (complex, rad/s), oscillatory
            ones (ω_d > 0) by ascending natural frequency |λ| first (see :func:`select_modes`).
        oscillatory: mask, True where ω_d > 0.
        damping: damping factors ξ = −η/|λ| (eq 4.45), dimensionless.
        damped_frequencies: ω_d = Im λ, rad/s.
        all_eigenvalues: all 2N eigenvalues, LAPACK order.
        max_real_part: max Re λ over all eigenvalues, 1/s; > 0 means unstable (e.g. divergence).
        c: (C11, C22), N m/rad.
        open_loop_frequencies: natural frequencies of the adaptive beam at zero gain, rad/s, ascending.
        status: ``ok`` (0), ``unstable`` (1) or ``invalid`` (2) (:mod:`jaxbeam.status`); when invalid, the
            selected eigenvalues, damping, damped frequencies and ``max_real_part`` are NaN.
        invalid_reason: bits of :data:`jaxbeam.status.REASONS` (0 when valid).
    """

    eigenvalues: jax.Array
    oscillatory: jax.Array
    damping: jax.Array
    damped_frequencies: jax.Array
    all_eigenvalues: jax.Array
    max_real_part: jax.Array
    c: jax.Array
    open_loop_frequencies: jax.Array
    status: jax.Array
    invalid_reason: jax.Array

    @property
    def stable(self) -> jax.Array:
        """True only for status ``ok`` (:mod:`jaxbeam.status`): finite, resolved and no eigenvalue with a
        positive real part beyond round-off."""
        return self.status == OK


def eigen_summary(A: jax.Array, n_modes: int, cutoff=None, resolved=True) -> dict[str, jax.Array]:
    """Eigenvalues of a closed-loop state matrix and the first ``n_modes`` selected by key
    (:func:`select_modes`, with its optional ``cutoff``), their damping factors (eq 4.45), damped
    frequencies, the max real part and the status (:mod:`jaxbeam.status`).

    ``resolved``: whether the open-loop eigenproblem behind A was resolved (:func:`jaxbeam.linalg.resolved`).
    A non-finite eigenvalue or an unresolved problem makes the result ``invalid``: the selected eigenvalues,
    damping factors, damped frequencies and ``max_real_part`` are then NaN (an explicit mask: XLA's batched
    max may otherwise turn NaN into −inf).
    """
    lam_all = jnp.linalg.eigvals(A)
    finite = jnp.isfinite(lam_all)
    reason = jnp.where(resolved, 0, UNRESOLVED) | jnp.where(jnp.all(finite), 0, NON_FINITE)
    valid = reason == 0
    lam_all = jnp.where(finite, lam_all, jnp.nan)
    re = jnp.real(lam_all)
    max_re = jnp.max(jnp.where(finite, re, -jnp.inf))
    scale = jnp.max(jnp.where(finite, _safe_abs(jnp.where(finite, lam_all, 0.0)), 0.0))
    lam, osc = select_modes(jnp.where(finite, lam_all, 0.0), n_modes, cutoff)
    lam = jnp.where(valid, lam, jnp.nan)
    nan = jnp.asarray(jnp.nan)
    return dict(
        eigenvalues=lam, oscillatory=osc & valid, damping=damping_factor(lam), damped_frequencies=jnp.imag(lam),
        all_eigenvalues=lam_all, max_real_part=jnp.where(valid, max_re, nan),
        status=classify(max_re, scale, reason), invalid_reason=reason.astype(jnp.int32),
    )


def closed_loop_of_system(sys: AdaptiveSystem, g: Gains, n_modes: int = 6) -> ClosedLoop:
    """Closed-loop eigen-analysis of an assembled :class:`AdaptiveSystem` (jit/vmap/grad-able)."""
    lam, Phi = generalized_eigh(sys.K, sys.M)  # one eigensolve for the state matrix and the open-loop frequencies
    ok = resolved(lam)
    Om = jnp.sqrt(jnp.where(ok, lam, 1.0))  # double-where: an unresolved design gives NaN outputs, finite gradients
    A = balanced_state_matrix(Om, Phi.T @ sys.F, sys.c, g)
    return ClosedLoop(**eigen_summary(A, n_modes, resolved=ok), c=sys.c,
                      open_loop_frequencies=jnp.where(ok, Om, jnp.nan))


_closed_loop_of_structure = jax.jit(closed_loop_of_system, static_argnames=("n_modes",))


@partial(jax.jit, static_argnames=("n_terms", "model", "n_modes", "n_gauss", "theory"))
def _closed_loop(beam, layout, g, n_terms, model, n_modes, n_gauss, theory=DEFAULT_THEORY):
    sys = adaptive_system(beam, layout, n_terms=n_terms, model=model, n_gauss=n_gauss, theory=theory)
    return within_domain(closed_loop_of_system(sys, g, n_modes), violations(beam, layout, g))


def within_domain(cl: ClosedLoop, bits) -> ClosedLoop:
    """``cl`` marked ``invalid`` (NaN eigenvalues, damping, damped frequencies and max Re λ; ``invalid_reason``
    with the domain's bits) where the design's domain check failed (``bits`` from
    :func:`jaxbeam.structure.domain.violations`; 0 leaves ``cl`` as it is). For traced designs, whose
    constructors' checks could not run."""
    inside = bits == 0
    nan = jnp.asarray(jnp.nan)
    return cl.replace(
        eigenvalues=jnp.where(inside, cl.eigenvalues, nan), damping=jnp.where(inside, cl.damping, nan),
        damped_frequencies=jnp.where(inside, cl.damped_frequencies, nan),
        max_real_part=jnp.where(inside, cl.max_real_part, nan), oscillatory=cl.oscillatory & inside,
        status=jnp.where(inside, cl.status, INVALID).astype(jnp.int32),
        invalid_reason=(cl.invalid_reason | bits).astype(jnp.int32),
    )


def closed_loop(
    beam,
    layout=None,
    g: Gains | None = None,
    *,
    n_terms: int = DEFAULT_N_TERMS,
    n_modes: int = 6,
    model: str = "shearable",
    n_gauss: int = 2,
    theory: str = DEFAULT_THEORY,
    check: bool = True,
    solver: str = "full",
    retained_modes: int | None = None,
    static_orders: int | None = None,
) -> ClosedLoop:
    """Closed-loop eigenvalues, damped frequencies and damping factors of an adaptive beam.

    Two call forms: ``closed_loop(structure, g, …)`` on an assembled :class:`~jaxbeam.structure.assembled.Structure`
    (its discretisation is used), or ``closed_loop(beam, layout, g, …)`` on a host beam and its layout.

    Args:
        beam: the assembled structure, or the host beam (:class:`~jaxbeam.structure.beam.Beam`), without piezo plies.
        layout: the piezo layers (:class:`~jaxbeam.structure.piezo.PiezoLayout`) of a host beam.
        g: :class:`Gains` (K_p dimensionless, K_v in s, per channel); default zero.
        n_terms, model, n_gauss: Galerkin options (static; host-beam form only).
        theory: section theory (static; host-beam form only): ``"librescu-song"`` or ``"shear-flow"``.
        n_modes: number of modes returned (static), ≤ 2N.
        check: validate concrete inputs first (skip inside your own jit/grad).
        solver: ``"full"`` (the 2N-state reference) or ``"reduced"`` (the lowest ``retained_modes`` undamped
            modes plus ``static_orders`` orders of static correction, :mod:`jaxbeam.control.reduced`; ~1e-8 of the
            full damping at several times the speed).

    Returns:
        :class:`ClosedLoop`. At zero gain its damped frequencies equal the free-vibration frequencies of
        :func:`~jaxbeam.dynamics.modes.modes` on the adaptive beam.
    """
    if solver not in ("full", "reduced"):
        raise ValueError(f"solver={solver!r} must be 'full' or 'reduced'")
    require_int_at_least("n_modes", n_modes, 1)
    if isinstance(beam, Structure):
        if isinstance(layout, Gains) and g is None:
            layout, g = None, layout
        if layout is not None:
            raise ValueError("closed_loop(structure, g): the structure already holds its piezo layers")
        g = gains() if g is None else g
        if check:
            check_gains(g)
            present = concrete(beam.coefficients.present)  # None when traced
            if present is not None and not np.any(present):
                raise ValueError("the structure has no piezo layers: assemble it from a design with [piezo]")
        if check:
            warn_negative_coupling(beam.c, beam.coefficients.present)
        if solver == "full":
            return _closed_loop_of_structure(beam, g, n_modes)
        from jaxbeam.control.reduced import DEFAULT_N_MODES, DEFAULT_N_STATIC, _check_sizes, _reduced_of_structure

        m = DEFAULT_N_MODES if retained_modes is None else retained_modes
        p = DEFAULT_N_STATIC if static_orders is None else static_orders
        _check_sizes(beam.M.shape[0], m, n_modes, p)
        return _reduced_of_structure(beam, g, m, n_modes, p)
    if g is None:
        g = gains()
    if solver == "reduced":
        from jaxbeam.control.reduced import DEFAULT_N_MODES, DEFAULT_N_STATIC, reduced_closed_loop

        return reduced_closed_loop(
            beam, layout, g, n_terms=n_terms, n_modes=DEFAULT_N_MODES if retained_modes is None else retained_modes,
            n_keep=n_modes, n_static=DEFAULT_N_STATIC if static_orders is None else static_orders, model=model,
            n_gauss=n_gauss, theory=theory, check=check,
        )
    if check:
        check_design(beam, layout, n_terms, model)
        check_gains(g)
    check_theory(theory)
    result = _closed_loop(beam, layout, g, n_terms, model, n_modes, n_gauss, theory)
    if check:
        warn_negative_coupling(result.c, np.isin(np.asarray(CHANNELS), layout.channels))
    return result


@jax.jit
def _modal_closed_loop(sys: AdaptiveSystem, g: Gains):
    """(open-loop λ, Φ, the balanced closed-loop state matrix A_z) in one compiled program (for the numpy reports)."""
    lam, Phi = generalized_eigh(sys.K, sys.M)
    return lam, Phi, balanced_state_matrix(jnp.sqrt(lam), Phi.T @ sys.F, sys.c, g)


def modal_report(sys: AdaptiveSystem, g: Gains, n_modes: int, model: str = "shearable"):
    """(labels, all closed-loop eigenvalues (2N,), the first ``n_modes`` in :func:`select_modes` order) of a
    concrete design, numpy, from one compiled eigen-analysis and one ``numpy.linalg.eig``: what a report prints
    (:func:`mode_labels`; with :func:`real_poles_below`, the real poles the numbering skips)."""
    spec = get_model(model)
    N = sys.M.shape[0]
    n_terms = N // len(spec.fields)
    lam, Phi, A = (np.asarray(v) for v in _modal_closed_loop(sys, g))
    masks = _field_group_masks(model, n_terms)
    open_shares = np.einsum("gi,ir,ir->rg", masks, Phi, np.asarray(sys.M) @ Phi)
    w, V = np.linalg.eig(A)
    order = np.asarray(select_indices(jnp.asarray(w), n_modes))
    weights = np.abs(V[:N, order]) ** 2 + np.abs(V[N:, order]) ** 2
    shares = (weights / weights.sum(axis=0)).T @ open_shares  # (n_modes, groups)
    labels = share_out_labels(cluster_ids(np.abs(w[order]), 1e-8), shares, spec.groups)
    return labels, w, w[order]


def mode_labels(sys: AdaptiveSystem, g: Gains, n_modes: int, model: str = "shearable") -> list[str]:
    """A label per selected closed-loop mode (:func:`select_modes` order): the field group (flapwise,
    chordwise, …) holding most of its energy, from the closed-loop eigenvector's open-loop modal content
    and the open-loop modes' kinetic-energy shares. Degenerate pairs are shared out as in
    :meth:`~jaxbeam.dynamics.modes.Modes.labels` (one flapwise, one chordwise for the diamond). Numpy
    (:func:`modal_report`)."""
    return modal_report(sys, g, n_modes, model)[0]


# --- reference problems: K_p → ∞ and divergence --------------------------------------------------------


def _channel_columns(sys: AdaptiveSystem, channels) -> np.ndarray:
    if channels is None:
        present = np.asarray(sys.coefficients.present) > 0
        return np.flatnonzero(present)
    bad = [c for c in channels if c not in CHANNELS]
    if bad:
        raise ValueError(f"unknown channel(s) {bad}; choose from {list(CHANNELS)}")
    return np.array([CHANNELS.index(c) for c in channels])


def clamped_tip_rotation_frequencies(sys: AdaptiveSystem, channels=None) -> np.ndarray:
    """Frequencies z_r (rad/s, ascending) of the beam with the tip rotations of ``channels`` held at zero.

    Solved directly as its own constrained eigenproblem: q = Z y with Z an orthonormal basis of the null
    space of the constraint rows F_cᵀ, then Zᵀ K Z y = z² Zᵀ M Z y (numpy, float64). This is the K_p → ∞
    limit of proportional feedback and the K_v → ∞ limit of velocity feedback (docs/theory.md §5).
    """
    cols = _channel_columns(sys, channels)
    F = np.asarray(sys.F)[:, cols]
    U, s, _ = np.linalg.svd(F, full_matrices=True)
    Z = U[:, len(cols) :]
    import scipy.linalg as sl

    w = sl.eigh(Z.T @ np.asarray(sys.K) @ Z, Z.T @ np.asarray(sys.M) @ Z, eigvals_only=True)
    return np.sqrt(w)


def tip_flexibility(sys: AdaptiveSystem) -> jax.Array:
    """Fᵀ K⁻¹ F (2×2), rad/(N m): the tip rotations under unit tip moments."""
    return sys.F.T @ jnp.linalg.solve(sys.K, sys.F)


def divergence_gain(sys: AdaptiveSystem, channels=None) -> float:
    """The negative proportional gain (applied to ``channels``) at which K + K_p K_C becomes singular.

    For one channel, K_p C11 = −1/(F_xᵀ K⁻¹ F_x) (Sherman–Morrison); for two, the K_p where
    det(I + K_p C Fᵀ K⁻¹ F) first vanishes: −1/λ_max(C^{1/2} Fᵀ K⁻¹ F C^{1/2}).
    """
    cols = _channel_columns(sys, channels)
    G = np.asarray(tip_flexibility(sys))[np.ix_(cols, cols)]
    c = np.asarray(sys.c)[cols]
    if np.any(c <= 0):
        raise ValueError(f"channels {[CHANNELS[i] for i in cols]} need positive C (got {c.tolist()} N m/rad)")
    r = np.sqrt(c)
    return float(-1.0 / np.max(np.linalg.eigvalsh(r[:, None] * G * r[None, :])))


# --- gain sweeps with mode tracking --------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """Tracked modes along a gain sweep (numpy).

    Attributes:
        gain_name: ``"kp"`` or ``"kv"``.
        gains: the swept values (K_p dimensionless, K_v s), shape (G,).
        eigenvalues: tracked eigenvalues, complex (G, n_track): column r follows the mode that is the r-th
            oscillatory mode at the first gain, by eigenvector continuity.
        damping: ξ (G, n_track); damped_frequencies: Im λ, rad/s (G, n_track).
        sorted_frequencies: for comparison, the r-th lowest ω_d at each gain (no tracking), (G, n_track).
        max_real_part: max Re λ over all 2N eigenvalues at each gain, 1/s (G,); NaN where one is not finite.
        status: :mod:`jaxbeam.status` code at each gain (G,): ``ok``, ``unstable`` (a growing mode, e.g.
            divergence past the critical K_p) or ``invalid``.
    """

    gain_name: str
    gains: np.ndarray
    eigenvalues: np.ndarray
    damping: np.ndarray
    damped_frequencies: np.ndarray
    sorted_frequencies: np.ndarray
    max_real_part: np.ndarray
    status: np.ndarray

    def unstable_ranges(self) -> list[tuple[float, float]]:
        """(first, last) gain of each run of consecutive unstable gains."""
        return [(float(self.gains[i]), float(self.gains[j])) for i, j in runs(self.status == UNSTABLE)]


@partial(jax.jit, static_argnames=("which",))
def _sweep_matrices(sys: AdaptiveSystem, base: Gains, values: jax.Array, which: str):
    def one(v):
        g = base.replace(**{which: jnp.where(sys.coefficients.present > 0, v, 0.0)})
        return modal_state_matrix(sys, g)

    return jax.vmap(one)(values)


def track_modes(As: np.ndarray, n_track: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues of a sequence of state matrices, tracked by eigenvector continuity.

    At each step the eigenvectors are matched to the previous step's by :func:`jaxbeam.dynamics.tracking.match_modes`
    (Hungarian assignment on 1 − |cos| plus a small eigenvalue-distance term). Returns (G, n_track)
    complex: the modes that are the n_track lowest oscillatory ones at step 0; untracked, the n_track
    lowest damped frequencies at each step (NaN where fewer modes oscillate); and every step's eigenvalues
    (G, 2N), for its stability.
    """
    from jaxbeam.dynamics.tracking import match_modes

    G = As.shape[0]
    lam0, V0 = np.linalg.eig(As[0])
    osc = np.flatnonzero(lam0.imag > 0)
    start = osc[np.argsort(np.abs(lam0[osc]))][:n_track]  # by natural frequency, as select_modes
    lam_prev, V_prev = lam0, V0 / np.linalg.norm(V0, axis=0)
    follow = start.copy()  # index into the previous step's eigen-list of each tracked mode
    out = np.empty((G, len(start)), complex)
    out[0] = lam0[start]
    sorted_w = np.full((G, len(start)), np.nan)
    every = np.empty((G, lam0.shape[0]), complex)
    every[0] = lam0

    def lowest(lam):
        w = np.sort(lam.imag[lam.imag > 0])[: len(start)]
        return np.pad(w, (0, len(start) - len(w)), constant_values=np.nan)

    sorted_w[0] = lowest(lam0)
    for k in range(1, G):
        lam, V = np.linalg.eig(As[k])
        V = V / np.linalg.norm(V, axis=0)
        follow = match_modes(V_prev, V, lam_prev, lam, value_weight=1e-3)[follow]
        out[k] = lam[follow]
        sorted_w[k] = lowest(lam)
        every[k] = lam
        lam_prev, V_prev = lam, V
    return out, sorted_w, every


def gain_sweep(
    sys: AdaptiveSystem,
    which: str,
    values,
    *,
    base: Gains | None = None,
    n_track: int = 4,
) -> SweepResult:
    """Sweep K_p or K_v (same value on every present channel) and track the lowest ``n_track`` modes.

    Args:
        sys: the assembled :class:`AdaptiveSystem`.
        which: ``"kp"`` or ``"kv"``.
        values: strictly monotonic gains, shape (G,), tracked in this order; K_v ≥ 0.
        base: gains held fixed (default zero); the swept one is replaced.
        n_track: number of modes followed.
    """
    if which not in ("kp", "kv"):
        raise ValueError(f"unknown gain {which!r}; choose 'kp' or 'kv'")
    vals = np.atleast_1d(np.asarray(values, np.float64))
    if vals.ndim != 1 or vals.size < 2:
        raise ValueError(f"a gain sweep needs at least 2 values, got shape {vals.shape}")
    require_finite(which, vals)
    if which == "kv":
        require_nonnegative("kv", vals, "s")
    d = np.diff(vals)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise ValueError(f"sweep values must be strictly monotonic, got {vals.tolist()}")
    base = gains() if base is None else base
    check_gains(base)
    warn_negative_coupling(sys.c, sys.coefficients.present, where=f"{which} sweep")
    As = np.asarray(_sweep_matrices(sys, base, jnp.asarray(vals), which))
    lam, sorted_w, w_all = track_modes(As, n_track)  # w_all: every gain's eigenvalues, for its stability
    finite = np.all(np.isfinite(w_all), axis=1)
    max_re = np.where(finite, np.max(np.where(np.isfinite(w_all), w_all.real, -np.inf), axis=1), np.nan)
    scale = np.max(np.where(np.isfinite(w_all), np.abs(w_all), 0.0), axis=1)
    status = np.asarray(classify(max_re, scale, np.where(finite, 0, NON_FINITE)))
    return SweepResult(
        gain_name=which, gains=vals, eigenvalues=lam,
        damping=np.asarray(damping_factor(jnp.asarray(lam))), damped_frequencies=lam.imag,
        sorted_frequencies=sorted_w, max_real_part=max_re, status=status,
    )


__all__ = [
    "Gains", "gains", "check_gains", "AdaptiveSystem", "adaptive_system", "check_design",
    "balanced_state_matrix", "modal_state_matrix", "physical_state_matrix", "select_indices", "select_modes", "damping_factor", "ClosedLoop",
    "REAL_TOLERANCE", "real_mask", "real_poles_below", "modal_report", "SensorSignWarning", "negative_coupling", "warn_negative_coupling",
    "closed_loop", "closed_loop_of_system", "mode_labels", "clamped_tip_rotation_frequencies", "tip_flexibility",
    "divergence_gain", "SweepResult", "gain_sweep", "track_modes", "within_domain",
]
