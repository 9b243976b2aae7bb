r"""Extended-Galerkin discretisation: admissible basis, precomputed integrals, M and K.

Each unknown field f(z, t) of a model is expanded as f = N_f(ξ)ᵀ q_f, ξ = z/L (eqs 3.29–3.32). The
basis must satisfy only the clamped-root (geometric) conditions; tip conditions are natural
(docs/theory.md §3). We use

.. math::

    N_k(\xi) = \xi^{r}\, P_{k-1}(2\xi - 1),\qquad k = 1 \dots n,

with Legendre P and r = 1 for fields clamped in value (u0, v0, w0, θx, θy) and r = 2 for fields clamped in
value and slope (φ with restrained warping, eq 3.9; u_P, v_P of the unshearable model, eq 3.24). They
span ξ^r … ξ^{n+r-1} like the thesis's polynomials but stay well conditioned (cond M ≤ 1e8 at n = 20).

A model is a static table: its fields with their root order r, the operator S that maps field derivatives
to the seven generalized strains e = (w0', θy', θx', u0'+θy, v0'+θx, −φ'', φ') of
:mod:`jaxbeam.structure.section`, and the operator T that maps them to the seven generalized velocities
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

from jaxbeam._validation import require_int_at_least
from jaxbeam.linalg import cholesky_inverse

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


def _contract(coef: jax.Array, G: np.ndarray, length) -> jax.Array:
    """Σ_c L^{1−c} Σ_ij coef_ij G[c, i, j] as one matrix product: under ``vmap`` a single
    (batch × 5·s²) @ (5·s² × N²) GEMM (an ``einsum`` over c, i, j first forms a (batch, s, s, N, N)
    intermediate, 4× slower at N = 40)."""
    L = jnp.asarray(length, jnp.float64)
    powers = jnp.stack([L ** (1 - c) for c in range(5)])
    return jnp.tensordot(powers[:, None, None] * coef[None], jnp.asarray(G), 3)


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
    si, vi = jnp.array(sidx), jnp.array(vidx)
    K = _contract(a[si][:, si], GK, length)
    M = _contract(mu[vi][:, vi], GM, length)
    return 0.5 * (M + M.T), 0.5 * (K + K.T)


# --- mass-normal form ----------------------------------------------------------------------------------


def has_kronecker_mass(model: str | ModelSpec) -> bool:
    """True if the model's mass matrix is M = L (μ_f ⊗ G₀): every generalized velocity is one field's value
    (no derivatives, unit coefficients, one velocity per field) and all fields share one root order, so one
    Gram matrix G₀ = ∫₀¹ N Nᵀ dξ serves every block. Holds for ``"shearable"`` (u0, v0, θx, θy, eq 3.36)."""
    spec = get_model(model)
    vel = spec.velocities
    fields = [f for _, f, _, _ in vel]
    return (
        all(p == 0 and c == 1.0 for _, _, p, c in vel)
        and sorted(fields) == sorted(spec.field_names)
        and len({v for v, _, _, _ in vel}) == len(vel)
        and len({r for _, r in spec.fields}) == 1
    )


@cache
def _mass_normal_operators(model: ModelSpec, n: int):
    """Precomputed blocks of K in the G₀-orthonormal basis (T = chol(G₀)⁻¹, each block T G Tᵀ).

    Returns ``(terms, blocks, T, strain_idx, field_velocity)``: ``terms`` (R, 5) int rows (c, i, j, a, b)
    — power L^{1−c}, strain pair (i, j) of the model's strain list ``strain_idx``, field blocks (a, b) —
    with a nonzero n×n block, ``blocks`` (R, n·n) those blocks, and the velocity index of each field.
    """
    GK, GM, sidx, vidx = _operators(model, n)
    G0 = GM[0, 0, 0, :n, :n]
    T = np.linalg.inv(np.linalg.cholesky(G0))
    nf, ns = len(model.fields), len(sidx)
    terms, blocks = [], []
    for c, i, j, a, b in np.ndindex(5, ns, ns, nf, nf):
        blk = GK[c, i, j, a * n : (a + 1) * n, b * n : (b + 1) * n]
        if np.any(blk):
            terms.append((c, i, j, a, b))
            blocks.append((T @ blk @ T.T).reshape(-1))
    field_velocity = {f: v for v, f, _, _ in model.velocities}
    return np.array(terms), np.stack(blocks), T, sidx, tuple(field_velocity[f] for f in model.field_names)


def mass_normal_form(a: jax.Array, mu: jax.Array, length, model: str | ModelSpec, n_terms: int, vectors: jax.Array):
    r"""The undamped problem K x = ω² M x as a standard symmetric one, K̃ y = ω² y, without a Cholesky
    factorisation of M or K at run time (models with :func:`has_kronecker_mass`).

    With M = L μ_f ⊗ G₀ (μ_f the nf×nf sectional inertia of the model's fields), G₀ = L_G L_Gᵀ (constant,
    precomputed) and L μ_f = L_μ L_μᵀ (nf×nf), M = S Sᵀ with S = L_μ ⊗ L_G, so

    .. math::

        \tilde K = S^{-1} K S^{-T},\qquad x = S^{-T} y,\qquad \Phi^T V = Y^T (S^{-1} V).

    K = Σ_c L^{1−c} Σ_ij a_ij G_cij is never formed: with the constant blocks B_ρ = L_G⁻¹ G_ρ L_G⁻ᵀ of
    its nonzero terms ρ = (c, i, j, field blocks a, b),

    .. math::

        \tilde K_{fg} = \sum_\rho L^{1-c_\rho} a_{i_\rho j_\rho}\,(L_\mu^{-1})_{f a_\rho}
        (L_\mu^{-1})_{g b_\rho}\, B_\rho,

    one (nf² × R) @ (R × n²) product (under ``vmap`` a single GEMM). Low frequencies come with relative error
    ~ε·ω²_max/ω²₁ (about 3e-10 at n_terms = 10) against ~1e-14 for
    :func:`~jaxbeam.linalg.generalized_eigh`'s K-factor reduction (docs/theory.md §8).

    Args:
        a, mu: 7×7 section stiffness and inertia (SI); length: L, m; model, n_terms: static.
        vectors: (N, k) vectors V in the model's coordinates (e.g. the tip rotations F).

    Returns:
        ``(K̃ (N, N) in 1/s², symmetric to rounding, S⁻¹V (N, k))``.
    """
    spec = get_model(model)
    if not has_kronecker_mass(spec):
        raise ValueError(f"model {spec.name!r} has no Kronecker mass matrix; use generalized_eigh")
    terms, blocks, T, sidx, fv = _mass_normal_operators(spec, n_terms)
    si, vi = np.array(sidx), np.array(fv)
    L = jnp.asarray(length, jnp.float64)
    c, i, j, fa, fb = terms.T
    coef = L ** (1.0 - c) * a[si[i], si[j]]  # (R,)
    Lmi = cholesky_inverse(L * mu[vi][:, vi])  # L_μ⁻¹, nf×nf
    W = coef[None, None, :] * Lmi[:, fa][:, None, :] * Lmi[:, fb][None, :, :]  # (nf, nf, R)
    nf, n = len(fv), n_terms
    Kt = (W @ jnp.asarray(blocks)).reshape(nf, nf, n, n).transpose(0, 2, 1, 3).reshape(nf * n, nf * n)
    Vt = jnp.asarray(T) @ vectors.reshape(nf, n, -1)  # (I ⊗ L_G⁻¹) V, block by block
    Vt = jnp.einsum("fa,anj->fnj", Lmi, Vt).reshape(nf * n, -1)
    return Kt, Vt
