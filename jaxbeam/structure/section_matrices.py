r"""A section's stiffness and mass in the forms other beam codes take: classical 4×4 and Timoshenko 6×6.

Both are taken from the 7×7 section stiffness a (strains E, CB, FB, CTS, FTS, W, T =
w0', θy', θx', u0'+θy, v0'+θx, −φ'', φ'; :mod:`jaxbeam.structure.section`) of either section theory, with the
restrained-warping strain W dropped (warping free: docs/theory.md §10.4), and from the sectional inertia μ.
Signs are jaxbeam's (docs/theory.md §1): θx is the right-handed rotation about x, θy = −(right-handed rotation
about y), so the flap bending curvature θx' is conjugate to M_FB = ∮ y N_zz ds (the right-handed moment about x)
and the chord bending curvature θy' to M_CB = ∮ x N_zz ds (= −the right-handed moment about y).

* **Classical** (Euler–Bernoulli, transverse shear forces zero): the compliance is the (extension, flap bending,
  chord bending, twist) block of the inverse of the 6×6 (W dropped) — what a slender beam feels statically and
  in its low modes, and what VABS's classical model reports (compare compliance, not stiffness diagonals,
  SPEC §10). The stiffness is its inverse. Units: N, N m, N m² (compliance 1/N, 1/(N m), 1/(N m²)).
* **Timoshenko**: the 6×6 stiffness over (extension, shear_x, shear_y, twist, flap_bending, chord_bending) =
  (w0', u0'+θy, v0'+θx, φ', θx', θy') — VABS/GXBeam/BeamDyn's order of axial, two shears, torsion, two bendings —
  and the 6×6 mass per unit length over the conjugate velocities (ẇ0, u̇0, v̇0, φ̇, θ̇x, θ̇y), kg/m … kg m.
"""

from __future__ import annotations

import jax.numpy as jnp

#: rows/columns of the classical 4×4 matrices
CLASSICAL_ORDER = ("extension", "flap_bending", "chord_bending", "twist")
#: rows/columns of the Timoshenko 6×6 matrices
TIMOSHENKO_ORDER = ("extension", "shear_x", "shear_y", "twist", "flap_bending", "chord_bending")
#: the strain each name stands for, in jaxbeam's signs
STRAIN_OF = {"extension": "w0'", "shear_x": "u0' + theta_y", "shear_y": "v0' + theta_x", "twist": "phi'",
             "flap_bending": "theta_x'", "chord_bending": "theta_y'"}

# indices into a (E, CB, FB, CTS, FTS, W, T) and μ (u0, v0, w0, φ, θx, θy, φ')
_NO_WARPING = (0, 1, 2, 3, 4, 6)
_TIMOSHENKO_STRAINS = (0, 3, 4, 6, 2, 1)  # E, CTS, FTS, T, FB, CB
_TIMOSHENKO_VELOCITIES = (2, 0, 1, 3, 4, 5)  # w0, u0, v0, φ, θx, θy


def timoshenko_stiffness(a) -> jnp.ndarray:
    """6×6 Timoshenko stiffness in :data:`TIMOSHENKO_ORDER` (W dropped; N, N m, N m²)."""
    i = jnp.array(_TIMOSHENKO_STRAINS)
    return jnp.asarray(a)[..., i[:, None], i[None, :]]


def timoshenko_mass(mu) -> jnp.ndarray:
    """6×6 mass per unit length over (ẇ0, u̇0, v̇0, φ̇, θ̇x, θ̇y) in :data:`TIMOSHENKO_ORDER` (kg/m, kg, kg m)."""
    i = jnp.array(_TIMOSHENKO_VELOCITIES)
    return jnp.asarray(mu)[..., i[:, None], i[None, :]]


def classical_compliance(a) -> jnp.ndarray:
    """4×4 classical compliance in :data:`CLASSICAL_ORDER`: the (E, FB, CB, T) block of the inverse of a's
    6×6 without the warping strain (1/N, 1/(N m), 1/(N m²))."""
    K6 = timoshenko_stiffness(a)
    S = jnp.linalg.inv(K6)
    i = jnp.array([0, 4, 5, 3])  # extension, flap, chord, twist in TIMOSHENKO_ORDER
    S = S[..., i[:, None], i[None, :]]
    return 0.5 * (S + jnp.swapaxes(S, -1, -2))


def classical_stiffness(a) -> jnp.ndarray:
    """4×4 classical stiffness: the inverse of :func:`classical_compliance` (N, N m, N m²)."""
    return jnp.linalg.inv(classical_compliance(a))


__all__ = ["CLASSICAL_ORDER", "TIMOSHENKO_ORDER", "STRAIN_OF", "classical_compliance", "classical_stiffness",
           "timoshenko_stiffness", "timoshenko_mass"]
