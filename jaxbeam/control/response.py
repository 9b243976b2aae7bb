r"""Impulse response of the adaptive beam by the complex eigensystem (thesis sec. 4.6).

A unit impulse P δ(t) (1 N s) applied at the tip, flapwise (along y, on v0) or chordwise (along x, on u0),
puts the beam at rest into the state q(0) = 0, M q̇(0) = N_f(L) (the virtual work P δf(L)). The free
response of ẋ = A x (eq 4.37 with Q = 0 for t > 0) is then, with A = V Λ V⁻¹ (non-proportional damping
is exact this way, docs/theory.md §5),

.. math::

    x(t) = V\, e^{\Lambda t}\, V^{-1} x(0),

evaluated in the balanced modal state z = (Ω η, η̇), q = Φ η (see :mod:`jaxbeam.control.closed_loop`). The
closed-loop A is that of no control, proportional (K_p), velocity (K_v) feedback (eq 4.38) or the LQR
law u = −G x (eq 4.76). Outputs: tip deflection f(L, t) (m) and tip rotation θ(L, t) (rad) of the
excited plane, and the mechanical energy ½(q̇ᵀMq̇ + qᵀK̂q) (J), with K̂ = K + K_p K_C under proportional
feedback (the feedback spring stores energy) and K otherwise; it is conserved when K_v = 0 and decays
for K_v > 0.

The eigenvector matrix is ill-conditioned only at an exactly defective (critically damped) eigenvalue,
which generic designs and gains avoid; :func:`impulse_response_expm` integrates the same system by
exact matrix-exponential steps for checks.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass
from jaxbeam._validation import concrete, require_finite
from jaxbeam.control.closed_loop import (
    AdaptiveSystem,
    Gains,
    adaptive_system,
    balanced_state_matrix,
    check_design,
    check_gains,
    gains,
)
from jaxbeam.control.lqr import LQRWeights, controllable_structure, lqr_of_system, lqr_weights
from jaxbeam.linalg import generalized_eigh
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS
from jaxbeam.structure.galerkin import basis_values, get_model

LAWS = ("none", "proportional", "velocity", "lqr")
DIRECTIONS = ("flap", "chord")


@pytree_dataclass
class Response:
    """Impulse response histories.

    Attributes:
        t: times, s, (T,).
        tip_deflection: v0(L, t) (flap) or u0(L, t) (chord), m, (T,).
        tip_rotation: θx(L, t) (flap) or θy(L, t) (chord), rad, (T,).
        energy: mechanical energy, J, (T,).
        states: balanced modal state z(t), (T, 2N).
    """

    t: jax.Array
    tip_deflection: jax.Array
    tip_rotation: jax.Array
    energy: jax.Array
    states: jax.Array


def tip_force_vector(model: str, n_terms: int, direction: str) -> np.ndarray:
    """N_f(L) (N,): the generalized force of a unit tip force along y (flap, on v0) or x (chord, on u0)."""
    if direction not in DIRECTIONS:
        raise ValueError(f"unknown impulse direction {direction!r}; choose one of {list(DIRECTIONS)}")
    spec = get_model(model)
    field = {"flap": ("v0", "v_P"), "chord": ("u0", "u_P")}[direction]
    f = np.zeros(len(spec.fields) * n_terms)
    for k, (name, order) in enumerate(spec.fields):
        if name in field:
            f[k * n_terms : (k + 1) * n_terms] = basis_values(n_terms, order, 1.0)[:, 0]
            return f
    raise ValueError(f"model {spec.name!r} has no {direction} deflection field")


def _closed_loop_balanced(sys: AdaptiveSystem, law: str, g: Gains, lqr_gain):
    """Open-loop modes (Ω, Φ) and the closed-loop balanced state matrix for ``law``, plus K̂ (modal)."""
    lam, Phi = generalized_eigh(sys.K, sys.M)
    Om = jnp.sqrt(lam)
    N = Om.shape[0]
    B = Phi.T @ sys.F
    kp = g.kp if law == "proportional" else jnp.zeros(2)
    kv = g.kv if law == "velocity" else jnp.zeros(2)
    A = balanced_state_matrix(Om, B, sys.c, Gains(kp=kp, kv=kv))
    P = (B * (kp * sys.c)[None, :]) @ B.T
    if law == "lqr":
        Gq, Gv, _ = lqr_gain
        Bu = Phi.T @ sys.F[:, jnp.array(lqr_gain[2])]
        GTinv = jnp.concatenate([Gq @ Phi / Om[None, :], Gv @ Phi], axis=1)
        A = A - jnp.concatenate([jnp.zeros((N, GTinv.shape[1])), Bu @ GTinv], axis=0)
    Khat = jnp.diag(lam) + P
    return Om, Phi, A, Khat


@partial(jax.jit, static_argnames=("law", "direction", "model", "n_terms"))
def _response(sys, g, lqr_gain, t, law, direction, model, n_terms):
    Om, Phi, A, Khat = _closed_loop_balanced(sys, law, g, lqr_gain)
    N = Om.shape[0]
    f = jnp.asarray(tip_force_vector(model, n_terms, direction))
    rot = sys.F[:, 0 if direction == "flap" else 1]
    z0 = jnp.concatenate([jnp.zeros(N), Phi.T @ f])
    lam, V = jnp.linalg.eig(A)
    c = jnp.linalg.solve(V, z0.astype(V.dtype))
    Z = jnp.real((V[None, :, :] * jnp.exp(lam[None, :] * t[:, None])[:, None, :]) @ c)  # (T, 2N)
    return _outputs(Z, Om, Phi, f, rot, Khat, t)


def _outputs(Z, Om, Phi, f, rot, Khat, t):
    N = Om.shape[0]
    eta = Z[:, :N] / Om[None, :]
    q = eta @ Phi.T
    energy = 0.5 * (jnp.sum(Z[:, N:] ** 2, axis=1) + jnp.einsum("ti,ij,tj->t", eta, Khat, eta))
    return Response(t=t, tip_deflection=q @ f, tip_rotation=q @ rot, energy=energy, states=Z)


def _lqr_gain_tuple(sys, weights, structure, n_modes=2):
    r = lqr_of_system(sys, weights, structure, n_modes=n_modes)
    N = sys.M.shape[0]
    return (r.gain[:, :N], r.gain[:, N:], structure.inputs)


def _system_and_lqr_gain(beam, layout, law, weights, n_terms, model):
    """Validated adaptive system and, for ``law == "lqr"``, its optimal gain (else ``None``)."""
    check_design(beam, layout, n_terms, model)
    sys = adaptive_system(beam, layout, n_terms=n_terms, model=model)
    lg = None
    if law == "lqr":
        weights = lqr_weights() if weights is None else weights
        lg = _lqr_gain_tuple(sys, weights, controllable_structure(sys))
    return sys, lg


def impulse_response(
    beam,
    layout,
    t=None,
    *,
    law: str = "none",
    g: Gains | None = None,
    weights: LQRWeights | None = None,
    direction: str = "flap",
    n_terms: int = DEFAULT_N_TERMS,
    model: str = "shearable",
) -> Response:
    """Tip deflection and rotation after a unit tip impulse (1 N s), by the complex eigensystem.

    Args:
        beam, layout: host beam and piezo layout; or ``impulse_response(structure, t, …)`` on an assembled
            :class:`~jaxbeam.structure.assembled.Structure`.
        t: times, s, (T,), ≥ 0.
        law: ``"none"``, ``"proportional"`` (uses ``g.kp``), ``"velocity"`` (``g.kv``) or ``"lqr"``
            (``weights``, default α = β = η = 1).
        direction: ``"flap"`` (force along y) or ``"chord"`` (along x).
    """
    from jaxbeam.structure.assembled import Structure

    if law not in LAWS:
        raise ValueError(f"unknown control law {law!r}; choose one of {list(LAWS)}")
    sys = None
    if isinstance(beam, Structure):
        if t is not None:
            raise ValueError("impulse_response(structure, t, …): give the times second")
        sys, t = beam, layout
        n_terms, model = sys.discretisation.n_terms, sys.discretisation.model
    t_value = concrete(t)  # None inside a trace over t (then the checks are the caller's)
    if t_value is not None:
        t_value = np.atleast_1d(np.asarray(t_value, np.float64))
        require_finite("t", t_value)
        if np.any(t_value < 0):
            raise ValueError(f"times must be >= 0, got min(t)={float(np.min(t_value))!r} s")
    t = jnp.atleast_1d(jnp.asarray(t, jnp.float64))
    tip_force_vector(model, 1, direction)
    g = gains() if g is None else g
    check_gains(g)
    if sys is None:
        sys, lg = _system_and_lqr_gain(beam, layout, law, weights, n_terms, model)
    else:
        lg = None
        if law == "lqr":
            lg = _lqr_gain_tuple(sys, lqr_weights() if weights is None else weights, controllable_structure(sys))
    return _response(sys, g, lg, t, law, direction, model, n_terms)


def impulse_response_expm(
    beam, layout, t, *, law="none", g=None, weights=None, direction="flap", n_terms=DEFAULT_N_TERMS, model="shearable"
) -> Response:
    """The same response by direct time integration: exact steps z_{k+1} = expm(A Δt_k) z_k (scipy),
    independent of the eigendecomposition (for checks). ``t`` must be increasing from any t₀ ≥ 0."""
    from scipy.linalg import expm

    g = gains() if g is None else g
    sys, lg = _system_and_lqr_gain(beam, layout, law, weights, n_terms, model)
    Om, Phi, A, Khat = _closed_loop_balanced(sys, law, g, lg)
    A = np.asarray(A)
    N = Om.shape[0]
    f = tip_force_vector(model, n_terms, direction)
    t = np.asarray(t, np.float64)
    z = np.concatenate([np.zeros(N), np.asarray(Phi).T @ f])
    z = expm(A * t[0]) @ z
    Z = [z]
    cache: dict[float, np.ndarray] = {}
    for dt in np.diff(t):
        key = round(float(dt), 15)
        if key not in cache:
            cache[key] = expm(A * dt)
        z = cache[key] @ z
        Z.append(z)
    rot = sys.F[:, 0 if direction == "flap" else 1]
    return _outputs(jnp.asarray(np.stack(Z)), Om, Phi, jnp.asarray(f), rot, Khat, jnp.asarray(t))


__all__ = ["LAWS", "DIRECTIONS", "Response", "impulse_response", "impulse_response_expm", "tip_force_vector"]
