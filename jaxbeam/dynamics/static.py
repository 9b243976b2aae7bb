r"""Static response of the clamped-free beam to tip loads, and its tip flexibility.

A tip load P = (F_x, F_y, F_z, M_z, M_x, M_y) does the virtual work

.. math::

    \delta W = F_x\,\delta u_0(L) + F_y\,\delta v_0(L) + F_z\,\delta w_0(L) + M_z\,\delta\phi(L)
             + M_x\,\delta\theta_x(L) + M_y\,\delta\theta_y(L) = P^T E\,\delta q,

where E (6×N) evaluates the model's generalized tip displacements d = (u0, v0, w0, φ, θx, θy)(L) = E q from
its Galerkin coordinates (the velocity operator T of :mod:`jaxbeam.structure.galerkin` at ξ = 1: for the unshearable
model θx = −v_P', θy = −u_P'). Then K q = Eᵀ P (eq 3.37's K, Hamilton's principle without inertia) and

.. math::

    d = E K^{-1} E^T P = C_{tip} P,

with the symmetric positive semi-definite tip flexibility C_tip (m/N, rad/(N m), …). Units: forces in N,
moments in N m, displacements in m, rotations in rad. M_x and M_y are the moments conjugate to the section
rotations θx and θy of docs/theory.md §1 (their sign follows the rotations' definition, not a right-hand rule
about x and y). Components a model does not have (w0, φ in the bending models; u0, v0, θ in
extension–twist) give zero rows of E: a load on them is rejected.

Checks (tests): an uncoupled shearable cantilever gives v(L) = F_y L³/(3 a33) + F_y L/a55 exactly for
n_terms ≥ 3 (the basis spans the cubic), and C_tip is symmetric (Maxwell–Betti).
"""

from __future__ import annotations

from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass
from jaxbeam._validation import concrete, require_finite
from jaxbeam.structure.galerkin import PHI, TX, TY, U0, V0, W0, basis_values, get_model

#: generalized tip displacements, in the order of :class:`TipLoad`'s conjugate loads
TIP_COMPONENTS = ("u0", "v0", "w0", "phi", "theta_x", "theta_y")
_INDEX = (U0, V0, W0, PHI, TX, TY)


@pytree_dataclass
class TipLoad:
    """Static tip loads: forces ``fx``, ``fy``, ``fz`` (N) along x (chord), y (flap), z (span); torque ``mz``
    (N m, conjugate to φ) and moments ``mx``, ``my`` (N m, conjugate to θx, θy)."""

    fx: jax.Array = 0.0
    fy: jax.Array = 0.0
    fz: jax.Array = 0.0
    mz: jax.Array = 0.0
    mx: jax.Array = 0.0
    my: jax.Array = 0.0

    def __check_init__(self):
        for name in ("fx", "fy", "fz", "mz", "mx", "my"):
            require_finite(f"tip load {name}", getattr(self, name))

    def vector(self) -> jax.Array:
        """P = (F_x, F_y, F_z, M_z, M_x, M_y), conjugate to :data:`TIP_COMPONENTS`."""
        return jnp.stack([jnp.asarray(v, jnp.float64) for v in (self.fx, self.fy, self.fz, self.mz, self.mx, self.my)])


@cache
def _tip_rows(model: str, n_terms: int) -> tuple[np.ndarray, tuple[int, ...]]:
    """(E at L = 1 split by derivative order p: array (6, N) per p; the p of each row)."""
    spec = get_model(model)
    order = dict(spec.fields)
    offset = {name: k * n_terms for k, (name, _) in enumerate(spec.fields)}
    N = len(spec.fields) * n_terms
    rows = np.zeros((6, N))
    powers = [0] * 6
    for r, target in enumerate(_INDEX):
        for idx, field, p, coef in spec.velocities:
            if idx == target:
                rows[r, offset[field] : offset[field] + n_terms] += coef * basis_values(n_terms, order[field], 1.0, p)[:, 0]
                powers[r] = p
    return rows, tuple(powers)


def tip_operator(model: str, n_terms: int, length) -> jax.Array:
    """E (6×N): d = (u0, v0, w0, φ, θx, θy)(L) = E q; zero rows for components the model lacks."""
    rows, powers = _tip_rows(get_model(model).name, n_terms)
    L = jnp.asarray(length, jnp.float64)
    scale = jnp.stack([L ** (-p) for p in powers])
    return jnp.asarray(rows) * scale[:, None]


def present_components(model: str) -> tuple[str, ...]:
    """The generalized tip displacements a model has."""
    rows, _ = _tip_rows(get_model(model).name, 1)
    return tuple(c for c, r in zip(TIP_COMPONENTS, rows) if np.any(r))


@pytree_dataclass
class StaticResponse:
    """Result of :func:`static_response`.

    Attributes:
        q: Galerkin coordinates of the deflected beam (N,).
        tip: generalized tip displacements (u0, v0, w0, φ, θx, θy)(L), m and rad, (6,).
        flexibility: tip flexibility C_tip = E K⁻¹ Eᵀ (6×6), SI (m/N, rad/(N m), m/(N m) …).
    """

    q: jax.Array
    tip: jax.Array
    flexibility: jax.Array

    def tip_dict(self) -> dict[str, float]:
        return dict(zip(TIP_COMPONENTS, np.asarray(self.tip).tolist()))


def static_response(structure, load: TipLoad) -> StaticResponse:
    """Static deflection of an assembled :class:`~jaxbeam.structure.assembled.Structure` under tip loads (traceable;
    differentiable in every leaf of the structure and the load)."""
    d = structure.discretisation
    P = load.vector()
    p = concrete(P)
    if p is not None:
        require_finite("tip load", p)
        have = present_components(d.model)
        bad = [f"{name}" for name, c, v in zip(("fx", "fy", "fz", "mz", "mx", "my"), TIP_COMPONENTS, p)
               if v != 0 and c not in have]
        if bad:
            raise ValueError(f"tip load component(s) {bad} act on displacements the {d.model!r} model lacks "
                             f"(it has {list(have)}); use model = 'full'")
    return _static(structure, P)


@jax.jit
def _static(structure, P):
    d = structure.discretisation
    E = tip_operator(d.model, d.n_terms, structure.length)
    Lk = jnp.linalg.cholesky(structure.K)
    solve = lambda B: jax.scipy.linalg.cho_solve((Lk, True), B)  # noqa: E731
    KinvEt = solve(E.T)
    C = E @ KinvEt
    C = 0.5 * (C + C.T)
    q = KinvEt @ P
    return StaticResponse(q=q, tip=E @ q, flexibility=C)


__all__ = ["TipLoad", "StaticResponse", "static_response", "tip_operator", "TIP_COMPONENTS", "present_components"]
