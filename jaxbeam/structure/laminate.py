r"""Wall laminates: plies → A, B, D, transverse shear, mass terms, and the hoop-stress-free stiffness.

Indices follow the thesis's wall frame (docs/theory.md §1): **1 = ss (hoop), 2 = zz (span), 6 = sz**, 4 = zn,
5 = sn. The ply angle θ is measured in the wall from the s axis toward +z (fibre direction
cos θ e_s + sin θ e_z): θ = 0 hoop fibres, θ = 90° spanwise fibres. The thickness coordinate n runs from
−h/2 (first ply, inner face) to +h/2 (last ply, outer face).

Equations (thesis eqs 2.30–2.33, 2.54):

.. math::

    (A_{jk}, B_{jk}, D_{jk}) = \sum_i \int_{n_{i-1}}^{n_i} \bar Q^{(i)}_{jk}\,(1, n, n^2)\,dn,\qquad
    A_{44} = k^2 \sum_i \bar Q^{(i)}_{44} t_i,\quad k^2 = 5/6,

    (m_0, m_1, m_2) = \sum_i \int \rho_i (1, n, n^2)\,dn.

The hoop-stress-free condition N_ss = 0 (eq 2.34) eliminates ε_ss and leaves the condensed wall stiffness
over (ε⁰_zz, γ⁰_sz, ε¹_zz, γ¹_sz) used by :mod:`jaxbeam.structure.section` (Appendix A's K_ij, errata fixed):

.. math::

    \mathbf K = P - \frac{v v^T}{A_{11}},\quad
    P = \begin{bmatrix} A_{22}&A_{26}&B_{22}&B_{26}\\ A_{26}&A_{66}&B_{26}&B_{66}\\
                        B_{22}&B_{26}&D_{22}&D_{26}\\ B_{26}&B_{66}&D_{26}&D_{66}\end{bmatrix},\quad
    v = (A_{12}, A_{16}, B_{12}, B_{16}).

Units: A in N/m, B in N, D in N m, m0 in kg/m², m1 in kg/m, m2 in kg.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass
from jaxbeam._validation import array_module, concrete, require_finite, require_positive
from jaxbeam.structure.materials import Orthotropic, check_admissible, reduced_stiffness

#: Reissner's transverse-shear correction factor k² (eq 2.33; docs/theory.md §2).
SHEAR_CORRECTION = 5.0 / 6.0


@pytree_dataclass
class Laminate:
    """A stack of plies, inner (n = −h/2) to outer.

    Attributes:
        angles: ply angles, rad, shape ``(n_plies,)``, measured from s toward +z.
        thicknesses: ply thicknesses, m, shape ``(n_plies,)``.
        material: ply materials, an :class:`~jaxbeam.structure.materials.Orthotropic` whose leaves have shape
            ``(n_plies,)``.
    """

    angles: jax.Array
    thicknesses: jax.Array
    material: Orthotropic

    def __check_init__(self):
        check_laminate(self)  # concrete values only

    @property
    def n_plies(self) -> int:
        return int(jnp.shape(self.angles)[-1])

    @property
    def thickness(self) -> jax.Array:
        """Total wall thickness h, m."""
        return jnp.sum(self.thicknesses, axis=-1)


def laminate(
    angles_deg: Sequence[float] | jax.Array,
    ply_thickness: float | Sequence[float] | jax.Array,
    material: Orthotropic | Sequence[Orthotropic],
) -> Laminate:
    """Build and validate a :class:`Laminate` from angles in **degrees** (inner to outer).

    ``ply_thickness`` is one thickness for all plies or one per ply (m); ``material`` is one material for
    all plies or one per ply.
    """
    # numpy for concrete inputs (a file's lay-up: no eager XLA compilations), jax.numpy inside a trace
    xp = array_module(angles_deg, ply_thickness, material)
    ang = xp.atleast_1d(xp.asarray(angles_deg, dtype=np.float64))
    if ang.ndim != 1 or ang.shape[0] < 1:
        raise ValueError(f"angles_deg must be a non-empty 1-D sequence, got shape {ang.shape}")
    n = ang.shape[0]
    t = xp.asarray(ply_thickness, dtype=np.float64)
    if t.ndim == 0:
        t = xp.full((n,), t)
    if t.shape != (n,):
        raise ValueError(f"ply_thickness must be one value or one per ply ({n}), got shape {t.shape}")
    if isinstance(material, Orthotropic):
        mat = material.stack(n) if jnp.ndim(material.E1) == 0 else material
    else:
        mats = list(material)
        if len(mats) != n:
            raise ValueError(f"material must be one material or one per ply ({n}), got {len(mats)}")
        mat = jax.tree.map(lambda *v: jnp.asarray(xp.stack([xp.asarray(x) for x in v])), *mats)
    return Laminate(angles=jnp.asarray(xp.deg2rad(ang)), thicknesses=jnp.asarray(t), material=mat)


def check_laminate(lam: Laminate) -> None:
    """Raise ``ValueError`` for NaN/inf angles, non-positive thicknesses or inadmissible materials."""
    require_finite("ply angles (rad)", lam.angles)
    require_positive("ply thicknesses", lam.thicknesses, "m")
    a, t = concrete(lam.angles), concrete(lam.thicknesses)
    if a is not None and t is not None and a.shape != t.shape:
        raise ValueError(f"ply angles shape {a.shape} and thicknesses shape {t.shape} differ")
    check_admissible(lam.material)


@pytree_dataclass
class LaminateStiffness:
    """Wall stiffness and mass resultants of a laminate (eqs 2.30–2.33, 2.54), SI.

    ``A``, ``B``, ``D`` are 3×3 over the indices (1, 2, 6) = (ss, zz, sz); ``As`` is 2×2 over (4, 5) =
    (zn, sn) and includes k² = 5/6.
    """

    A: jax.Array
    B: jax.Array
    D: jax.Array
    As: jax.Array
    m0: jax.Array
    m1: jax.Array
    m2: jax.Array


def rotated_reduced_stiffness(mat: Orthotropic, angle: jax.Array) -> tuple[jax.Array, jax.Array]:
    r"""Ply reduced stiffness in the wall frame (s, z, n) for a fibre at ``angle`` from s toward z.

    The usual plane-stress transformation (:math:`c=\cos\theta`, :math:`s=\sin\theta`):
    :math:`\bar Q_{11} = Q_{11}c^4 + 2(Q_{12}+2Q_{66})s^2c^2 + Q_{22}s^4`, … ,
    :math:`\bar Q_{16} = (Q_{11}-Q_{12}-2Q_{66})sc^3 + (Q_{12}-Q_{22}+2Q_{66})s^3c`, and for transverse
    shear :math:`\bar Q_{44} = Q_{44}c^2 + Q_{55}s^2`, :math:`\bar Q_{55} = Q_{44}s^2 + Q_{55}c^2`,
    :math:`\bar Q_{45} = (Q_{55}-Q_{44})cs`.

    Returns ``(Qbar (…,3,3), Qbar_shear (…,2,2))`` in Pa.
    """
    Q, Qs = reduced_stiffness(mat)
    c, s = jnp.cos(angle), jnp.sin(angle)
    # Strain transformation (engineering shear) from material to wall axes: Qbar = T^T Q T with
    # eps_mat = T eps_wall.
    T = jnp.stack(
        [
            jnp.stack([c * c, s * s, c * s], -1),
            jnp.stack([s * s, c * c, -c * s], -1),
            jnp.stack([-2 * c * s, 2 * c * s, c * c - s * s], -1),
        ],
        -2,
    )
    Qbar = jnp.swapaxes(T, -1, -2) @ Q @ T
    Q44, Q55 = Qs[..., 0], Qs[..., 1]
    Qbar_s = jnp.stack(
        [
            jnp.stack([Q44 * c * c + Q55 * s * s, (Q55 - Q44) * c * s], -1),
            jnp.stack([(Q55 - Q44) * c * s, Q44 * s * s + Q55 * c * c], -1),
        ],
        -2,
    )
    return Qbar, Qbar_s


def ply_interfaces(lam: Laminate) -> jax.Array:
    """Thickness coordinates n_0 … n_N of the ply interfaces (m), from −h/2 to +h/2."""
    t = lam.thicknesses
    top = jnp.cumsum(t, axis=-1) - 0.5 * jnp.sum(t, axis=-1, keepdims=True)
    bottom = top - t
    return jnp.concatenate([bottom[..., :1], top], axis=-1)


def laminate_stiffness(lam: Laminate) -> LaminateStiffness:
    """A, B, D, transverse shear and mass terms of a laminate (eqs 2.30–2.33, 2.54)."""
    Qbar, Qbar_s = rotated_reduced_stiffness(lam.material, lam.angles)
    n = ply_interfaces(lam)
    lo, hi = n[..., :-1], n[..., 1:]
    w0, w1, w2 = hi - lo, (hi**2 - lo**2) / 2, (hi**3 - lo**3) / 3
    A = jnp.einsum("...p,...pij->...ij", w0, Qbar)
    B = jnp.einsum("...p,...pij->...ij", w1, Qbar)
    D = jnp.einsum("...p,...pij->...ij", w2, Qbar)
    As = SHEAR_CORRECTION * jnp.einsum("...p,...pij->...ij", w0, Qbar_s)
    rho = lam.material.rho
    return LaminateStiffness(
        A=A, B=B, D=D, As=As,
        m0=jnp.sum(rho * w0, -1), m1=jnp.sum(rho * w1, -1), m2=jnp.sum(rho * w2, -1),
    )


def hoop_free_stiffness(ls: LaminateStiffness) -> jax.Array:
    """Condensed 4×4 wall stiffness over (ε⁰_zz, γ⁰_sz, ε¹_zz, γ¹_sz) with N_ss = 0 (eq 2.34, App. A)."""
    A, B, D = ls.A, ls.B, ls.D
    P = jnp.stack(
        [
            jnp.stack([A[..., 1, 1], A[..., 1, 2], B[..., 1, 1], B[..., 1, 2]], -1),
            jnp.stack([A[..., 1, 2], A[..., 2, 2], B[..., 1, 2], B[..., 2, 2]], -1),
            jnp.stack([B[..., 1, 1], B[..., 1, 2], D[..., 1, 1], D[..., 1, 2]], -1),
            jnp.stack([B[..., 1, 2], B[..., 2, 2], D[..., 1, 2], D[..., 2, 2]], -1),
        ],
        -2,
    )
    v = jnp.stack([A[..., 0, 1], A[..., 0, 2], B[..., 0, 1], B[..., 0, 2]], -1)
    return P - v[..., :, None] * v[..., None, :] / A[..., 0, 0, None, None]


def appendix_a_coefficients(ls: LaminateStiffness, psi) -> dict[str, jax.Array]:
    """The named K_ij of Appendix A (with docs/theory.md §7's errata fixed) for a wall with torsion function ψ.

    Provided for reporting and cross-checks; the section integrals use :func:`hoop_free_stiffness`, of
    which these are the entries (K13, K23, K43, K53 combine the φ' terms γ⁰ = ψφ', γ¹ = 2φ').
    """
    K = hoop_free_stiffness(ls)
    return {
        "K11": K[..., 0, 0], "K12": K[..., 0, 1], "K14": K[..., 0, 2],
        "K13": 2 * K[..., 0, 3] + psi * K[..., 0, 1],
        "K22": K[..., 1, 1], "K24": K[..., 1, 2],
        "K23": 2 * K[..., 1, 3] + psi * K[..., 1, 1],
        "K44": K[..., 2, 2],
        "K43": 2 * K[..., 2, 3] + psi * K[..., 1, 2],
        "K51": K[..., 3, 0], "K52": K[..., 3, 1], "K54": K[..., 3, 2],
        "K53": 2 * K[..., 3, 3] + psi * K[..., 3, 1],
        "Ks": ls.As[..., 0, 0],
    }
