r"""Extended-Galerkin discretisation: admissible basis, precomputed integrals, M and K.

Each unknown field f(z, t) of a model is expanded as f = N_f(ξ)ᵀ q_f, ξ = z/L (eqs 3.29–3.32). The
basis must satisfy only the clamped-root (geometric) conditions; tip conditions are natural
(SPEC.md §3). We use

.. math::

    N_k(\xi) = \xi^{r}\, P_{k-1}(2\xi - 1),\qquad k = 1 \dots n,

with Legendre P and r = 1 for fields clamped in value (u0, v0, w0, θx, θy) and r = 2 for fields clamped in
value and slope (φ with restrained warping, eq 3.9; u_P, v_P of the unshearable model, eq 3.24). They
span ξ^r … ξ^{n+r-1} like the thesis's polynomials but stay well conditioned (cond M ≤ 1e8 at n = 20).

A model is a static table: its fields with their root order r, the operator S that maps field derivatives
to the seven generalized strains e = (w0', θy', θx', u0'+θy, v0'+θx, −φ'', φ') of
:mod:`jaxbeam.section`, and the operator T that maps them to the seven generalized velocities
(u0, v0, w0, φ, θx, θy, φ'). Then (Hamilton's principle, eqs 3.33–3.37)

.. math::

    K = \int_0^L B^T a\, B\, dz,\qquad M = \int_0^L C^T \mu\, C\, dz,

with B = S·N^{(p)}, C = T·N^{(p)}. Since ∫_0^L N^{(p)} N^{(r)T} dz = L^{1-p-r} ∫_0^1 … dξ, the basis
integrals are precomputed once per (model, n) and M, K are assembled by one contraction with (a, μ) and
powers of L: M and K are linear in a_ij, b_i. For the shearable model this reproduces eqs 3.36–3.37
term by term (and adds the a23, a24, a35, a45 and θx–θy inertia couplings, which vanish for the
doubly-symmetric CUS sections of the thesis but not for a general polygon).

Models:

* ``"shearable"`` — bending with transverse shear, unknowns (u0, v0, θx, θy), eqs 3.13–3.21 (the thesis's
  model; reproduces Table 3.2).
* ``"unshearable"`` — θy = −u_P', θx = −v_P', unknowns (u_P, v_P), eqs 3.22–3.28 (classical comparison,
  includes rotary inertia).
* ``"extension-twist"`` — unknowns (w0, φ), eqs 3.7–3.12 (restrained warping).
* ``"full"`` — all six unknowns (u0, v0, w0, φ, θx, θy) with every a_ij and μ coupling.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import jax
import jax.numpy as jnp
import numpy as np
from numpy.polynomial import legendre as npleg

from ._validation import require_int_at_least

# generalized strain indices (a_ij index − 1)
E, CB, FB, CTS, FTS, W, T = range(7)
# generalized velocity indices
U0, V0, W0, PHI, TX, TY, DPHI = range(7)

#: mode-label groups of every field name
FIELD_GROUP = {
    "u0": "chordwise", "theta_y": "chordwise", "u_P": "chordwise",
    "v0": "flapwise", "theta_x": "flapwise", "v_P": "flapwise",
    "w0": "extension", "phi": "twist",
}
GROUPS = ("flapwise", "chordwise", "extension", "twist")


@dataclasses.dataclass(frozen=True)
class ModelSpec:
    """Static description of a Galerkin model (hashable: used as a ``jit`` static argument).

    ``strains`` entries are (strain index, field name, derivative order, coefficient);
    ``velocities`` entries are (velocity index, field name, derivative order, coefficient).
    """

    name: str
    fields: tuple[tuple[str, int], ...]  # (field name, root order r)
    strains: tuple[tuple[int, str, int, float], ...]
    velocities: tuple[tuple[int, str, int, float], ...]

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(f for f, _ in self.fields)

    @property
    def groups(self) -> tuple[str, ...]:
        present = {FIELD_GROUP[f] for f in self.field_names}
        return tuple(g for g in GROUPS if g in present)


_BENDING_STRAINS = (
    (CB, "theta_y", 1, 1.0), (FB, "theta_x", 1, 1.0),
    (CTS, "u0", 1, 1.0), (CTS, "theta_y", 0, 1.0),
    (FTS, "v0", 1, 1.0), (FTS, "theta_x", 0, 1.0),
)
_BENDING_VELOCITIES = ((U0, "u0", 0, 1.0), (V0, "v0", 0, 1.0), (TX, "theta_x", 0, 1.0), (TY, "theta_y", 0, 1.0))
_EXT_TWIST_STRAINS = ((E, "w0", 1, 1.0), (W, "phi", 2, -1.0), (T, "phi", 1, 1.0))
_EXT_TWIST_VELOCITIES = ((W0, "w0", 0, 1.0), (PHI, "phi", 0, 1.0), (DPHI, "phi", 1, 1.0))

MODELS: dict[str, ModelSpec] = {
    "shearable": ModelSpec(
        "shearable", (("u0", 1), ("v0", 1), ("theta_x", 1), ("theta_y", 1)), _BENDING_STRAINS, _BENDING_VELOCITIES
    ),
    "unshearable": ModelSpec(
        "unshearable",
        (("u_P", 2), ("v_P", 2)),
        ((CB, "u_P", 2, -1.0), (FB, "v_P", 2, -1.0)),
        ((U0, "u_P", 0, 1.0), (V0, "v_P", 0, 1.0), (TX, "v_P", 1, -1.0), (TY, "u_P", 1, -1.0)),
    ),
    "extension-twist": ModelSpec(
        "extension-twist", (("w0", 1), ("phi", 2)), _EXT_TWIST_STRAINS, _EXT_TWIST_VELOCITIES
    ),
    "full": ModelSpec(
        "full",
        (("u0", 1), ("v0", 1), ("w0", 1), ("phi", 2), ("theta_x", 1), ("theta_y", 1)),
        _BENDING_STRAINS + _EXT_TWIST_STRAINS,
        _BENDING_VELOCITIES + _EXT_TWIST_VELOCITIES,
    ),
}


def get_model(model: str | ModelSpec) -> ModelSpec:
    if isinstance(model, ModelSpec):
        return model
    try:
        return MODELS[model]
    except KeyError:
        raise ValueError(f"unknown model {model!r}; choose one of {sorted(MODELS)}") from None


# --- basis ---------------------------------------------------------------------------------------------


@cache
def _basis_series(n: int, order: int) -> tuple[tuple[np.ndarray, ...], ...]:
    """Legendre-series coefficients on [0, 1] of N_k and its first two ξ-derivatives."""
    xi = npleg.Legendre([0.5, 0.5], domain=[0, 1])  # ξ = (1 + t)/2, t = 2ξ − 1
    out = []
    for k in range(n):
        f = npleg.Legendre.basis(k, domain=[0, 1])
        for _ in range(order):
            f = f * xi
        out.append((f, f.deriv(1), f.deriv(2)))
    return tuple(out)


def basis_values(n: int, order: int, xi, derivative: int = 0) -> np.ndarray:
    """N_k^{(p)}(ξ) (ξ-derivatives), shape (n, len(ξ)), float64 numpy (no tracing)."""
    xi = np.atleast_1d(np.asarray(xi, np.float64))
    return np.stack([series[derivative](xi) for series in _basis_series(n, order)])


@cache
def _operators(model: ModelSpec, n: int) -> tuple[np.ndarray, np.ndarray, tuple[int, ...], tuple[int, ...]]:
    """Precomputed integral tensors.

    Returns ``(GK, GM, strain_idx, velocity_idx)`` with GK[c, i, j] (c = p + r ∈ 0…4) the ξ-integral of
    the strain-i and strain-j operators whose derivative orders add to c, shaped (5, ns, ns, N, N) for the
    model's active strains, and GM likewise for velocities. K = Σ_c L^{1−c} Σ_ij a_ij GK[c, i, j].
    """
    nq = n + 4
    xq, wq = np.polynomial.legendre.leggauss(nq)
    xq, wq = 0.5 * (xq + 1.0), 0.5 * wq
    fields = model.fields
    nf = len(fields)
    N = nf * n
    # values[f][p] : (n, nq)
    vals = {name: [basis_values(n, order, xq, p) for p in range(3)] for name, order in fields}
    offset = {name: k * n for k, (name, _) in enumerate(fields)}

    def tensor(entries):
        idx = tuple(sorted({e[0] for e in entries}))
        pos = {i: k for k, i in enumerate(idx)}
        # operator rows: Op[c_power][i] is a list of (field, p, coef)
        big = np.zeros((5, len(idx), len(idx), N, N))
        for i, fi, pi, ci in entries:
            for j, fj, pj, cj in entries:
                block = (vals[fi][pi] * wq) @ vals[fj][pj].T  # ∫ N_fi^(pi) N_fj^(pj)ᵀ dξ
                big[pi + pj, pos[i], pos[j], offset[fi] : offset[fi] + n, offset[fj] : offset[fj] + n] += (
                    ci * cj * block
                )
        return big, idx

    GK, sidx = tensor(model.strains)
    GM, vidx = tensor(model.velocities)
    return GK, GM, sidx, vidx


def assemble(a: jax.Array, mu: jax.Array, length: jax.Array, model: str | ModelSpec, n_terms: int):
    """Galerkin mass and stiffness matrices (eqs 3.36–3.37 for the shearable model).

    Args:
        a: 7×7 stiffness quantities a_ij (SI).
        mu: 7×7 sectional inertia (SI).
        length: beam length L, m.
        model: a name in :data:`MODELS` (static).
        n_terms: basis functions per field (static).

    Returns:
        ``(M, K)``, each (n_fields·n_terms)², blocks ordered as the model's fields. q is dimensionless
        (f = Nᵀq in m or rad), so M is in kg … and K in N/m … consistently.
    """
    require_int_at_least("n_terms", n_terms, 1)
    spec = get_model(model)
    GK, GM, sidx, vidx = _operators(spec, n_terms)
    L = jnp.asarray(length, jnp.float64)
    powers = jnp.stack([L ** (1 - c) for c in range(5)])
    a_s = a[jnp.array(sidx)][:, jnp.array(sidx)]
    mu_s = mu[jnp.array(vidx)][:, jnp.array(vidx)]
    K = jnp.einsum("c,ij,cijab->ab", powers, a_s, jnp.asarray(GK))
    M = jnp.einsum("c,ij,cijab->ab", powers, mu_s, jnp.asarray(GM))
    return 0.5 * (M + M.T), 0.5 * (K + K.T)
