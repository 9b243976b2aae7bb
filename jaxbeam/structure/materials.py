r"""Orthotropic ply materials: engineering constants → 3-D stiffness → reduced stiffness.

Conventions (thesis Appendix A, docs/theory.md §2). Material axes 1 (fibre), 2 (in-plane transverse),
3 (through the thickness). Poisson ratios are the *major* ones, :math:`\varepsilon_j = -\nu_{ij}\sigma_i/E_i`,
so the compliance in Voigt order (11, 22, 33, 23, 13, 12) is

.. math::

    S = \begin{bmatrix}
        1/E_1 & -\nu_{12}/E_1 & -\nu_{13}/E_1 \\
        -\nu_{12}/E_1 & 1/E_2 & -\nu_{23}/E_2 \\
        -\nu_{13}/E_1 & -\nu_{23}/E_2 & 1/E_3
    \end{bmatrix} \oplus \operatorname{diag}(1/G_{23}, 1/G_{13}, 1/G_{12}),
    \qquad C = S^{-1}.

The reduced (plane-stress, :math:`\sigma_{33}=0`) stiffness is
:math:`Q_{ij} = C_{ij} - C_{i3}C_{j3}/C_{33}` for :math:`i,j\in\{1,2,6\}` and :math:`Q_{44}=C_{44}=G_{23}`,
:math:`Q_{55}=C_{55}=G_{13}` (Appendix A). All moduli in Pa, density in kg/m³.

Every field of :class:`Orthotropic` is an array leaf, so frequencies can be differentiated with respect to
material constants; a field may also hold one value per ply (leading axis), as laminates use it.
"""

from __future__ import annotations

from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass
from jaxbeam._validation import concrete, require_positive

_FIELDS = ("E1", "E2", "E3", "G12", "G13", "G23", "nu12", "nu13", "nu23", "rho")

PSI = 6894.757293168361  # Pa per lbf/in²
LBF_S2_PER_IN4 = 4.4482216152605 / 0.0254**4  # kg/m³ per lbf s²/in⁴


@pytree_dataclass
class Orthotropic:
    """Orthotropic elastic constants (SI) of one ply material, or of a stack of plies (leading axis).

    Attributes:
        E1, E2, E3: Young's moduli along the material axes, Pa.
        G12, G13, G23: shear moduli, Pa.
        nu12, nu13, nu23: major Poisson ratios (ε_j = −ν_ij σ_i / E_i), dimensionless.
        rho: density, kg/m³.
    """

    E1: jax.Array
    E2: jax.Array
    E3: jax.Array
    G12: jax.Array
    G13: jax.Array
    G23: jax.Array
    nu12: jax.Array
    nu13: jax.Array
    nu23: jax.Array
    rho: jax.Array

    field_names: ClassVar[tuple[str, ...]] = _FIELDS

    def stack(self, n: int) -> Orthotropic:
        """The same material repeated for ``n`` plies (leaves of shape ``(n,)``)."""
        return jax.tree.map(lambda v: jnp.broadcast_to(jnp.asarray(v), (n,) + jnp.shape(v)), self)


def as_leaf(v):
    """A float64 leaf: numpy for concrete values (so module-level constants are never tracers, whatever trace
    first imports the module), a JAX array for traced or device values."""
    if isinstance(v, (jax.Array, jax.core.Tracer)):
        return jnp.asarray(v, dtype=jnp.float64)
    return np.asarray(v, dtype=np.float64)


def orthotropic(
    *, E1, E2, E3, G12, G13, G23, nu12, nu13, nu23, rho, check: bool = True
) -> Orthotropic:
    """Build and validate an :class:`Orthotropic` material (all values SI, Poisson ratios major)."""
    values = dict(E1=E1, E2=E2, E3=E3, G12=G12, G13=G13, G23=G23, nu12=nu12, nu13=nu13, nu23=nu23, rho=rho)
    mat = Orthotropic(**{k: as_leaf(v) for k, v in values.items()})
    if check:
        check_admissible(mat)
    return mat


def transversely_isotropic_from_minor(
    *, E1, E2, G12, G23, nu21, nu32, rho, E3=None, G13=None, nu31=None
) -> Orthotropic:
    """A material given, as the thesis's Table 3.1 prints it, by *minor* Poisson ratios ν21, ν31, ν32.

    Reciprocity ν_ij / E_i = ν_ji / E_j gives the major ratios: ν12 = ν21 E1/E2, ν13 = ν31 E1/E3,
    ν23 = ν32 E2/E3. Defaults (transverse isotropy, as in Table 3.1): E3 = E2, G13 = G23, ν31 = ν21.
    """
    E3 = E2 if E3 is None else E3
    G13 = G23 if G13 is None else G13
    nu31 = nu21 if nu31 is None else nu31
    return orthotropic(
        E1=E1, E2=E2, E3=E3, G12=G12, G13=G13, G23=G23,
        nu12=nu21 * E1 / E2, nu13=nu31 * E1 / E3, nu23=nu32 * E2 / E3, rho=rho,
    )


def isotropic(*, E, nu, rho) -> Orthotropic:
    """An isotropic material (G = E / (2(1 + ν)))."""
    G = E / (2.0 * (1.0 + nu))
    return orthotropic(E1=E, E2=E, E3=E, G12=G, G13=G, G23=G, nu12=nu, nu13=nu, nu23=nu, rho=rho)


def compliance(mat: Orthotropic) -> jax.Array:
    """6×6 compliance S (Voigt order 11, 22, 33, 23, 13, 12), 1/Pa. Broadcasts over leading axes."""
    E1, E2, E3 = mat.E1, mat.E2, mat.E3
    z = jnp.zeros_like(E1 * E2 * E3 * mat.G12)
    rows = [
        [1 / E1, -mat.nu12 / E1, -mat.nu13 / E1, z, z, z],
        [-mat.nu12 / E1, 1 / E2, -mat.nu23 / E2, z, z, z],
        [-mat.nu13 / E1, -mat.nu23 / E2, 1 / E3, z, z, z],
        [z, z, z, 1 / mat.G23 + z, z, z],
        [z, z, z, z, 1 / mat.G13 + z, z],
        [z, z, z, z, z, 1 / mat.G12 + z],
    ]
    return jnp.stack([jnp.stack([v + z for v in r], axis=-1) for r in rows], axis=-2)


def stiffness(mat: Orthotropic) -> jax.Array:
    """6×6 three-dimensional stiffness C = S⁻¹ in material axes, Pa."""
    return jnp.linalg.inv(compliance(mat))


def reduced_stiffness(mat: Orthotropic) -> tuple[jax.Array, jax.Array]:
    r"""Reduced stiffness of a ply in its material axes (Appendix A).

    Returns:
        ``(Q, Qs)``: ``Q`` is 3×3 over (1, 2, 6), :math:`Q_{ij} = C_{ij} - C_{i3}C_{j3}/C_{33}`, equal to the
        inverse of the in-plane compliance block; ``Qs = (Q44, Q55) = (G23, G13)``, the transverse-shear
        stiffnesses. Pa.
    """
    S = compliance(mat)
    idx = jnp.array([0, 1, 5])
    S_in = S[..., idx[:, None], idx[None, :]]
    Q = jnp.linalg.inv(S_in)
    Qs = jnp.stack([mat.G23, mat.G13], axis=-1)
    return Q, Qs


def check_admissible(mat: Orthotropic) -> None:
    """Raise ``ValueError`` unless every modulus and the density are positive and S is positive definite.

    A positive-definite compliance needs |ν12| < √(E1/E2), |ν13| < √(E1/E3), |ν23| < √(E2/E3) and
    det > 0 of the normal block; the message names the constants that violate it. Tracers are skipped.
    """
    vals = {k: concrete(getattr(mat, k)) for k in _FIELDS}
    if any(v is None for v in vals.values()):
        return
    for k in ("E1", "E2", "E3", "G12", "G13", "G23"):
        require_positive(k, vals[k], "Pa")
    require_positive("rho", vals["rho"], "kg/m^3")
    for k in ("nu12", "nu13", "nu23"):
        if not np.all(np.isfinite(vals[k])):
            raise ValueError(f"{k}={vals[k]!r} must be finite")
    show = lambda v: repr(v.item()) if v.ndim == 0 else np.array2string(v, separator=", ")  # noqa: E731
    pairs = (("nu12", "E1", "E2"), ("nu13", "E1", "E3"), ("nu23", "E2", "E3"))
    for nu, Ei, Ej in pairs:
        limit = np.sqrt(vals[Ei] / vals[Ej])
        if np.any(np.abs(vals[nu]) >= limit):
            raise ValueError(
                f"inadmissible Poisson ratio {nu}={show(vals[nu])}: the compliance is positive definite only if "
                f"|{nu}| < sqrt({Ei}/{Ej}) = {show(limit)}"
            )
    v = vals  # the normal block of compliance(), in numpy (no eager XLA compilations for a check)
    S3 = np.stack([
        np.stack(np.broadcast_arrays(1 / v["E1"], -v["nu12"] / v["E1"], -v["nu13"] / v["E1"]), axis=-1),
        np.stack(np.broadcast_arrays(-v["nu12"] / v["E1"], 1 / v["E2"], -v["nu23"] / v["E2"]), axis=-1),
        np.stack(np.broadcast_arrays(-v["nu13"] / v["E1"], -v["nu23"] / v["E2"], 1 / v["E3"]), axis=-1),
    ], axis=-2)
    eig = np.linalg.eigvalsh(S3)
    if np.any(eig <= 0):
        raise ValueError(
            f"inadmissible Poisson ratios nu12={show(vals['nu12'])}, nu13={show(vals['nu13'])}, "
            f"nu23={show(vals['nu23'])}: the normal compliance block is not positive definite "
            "(1 - nu12*nu21 - nu23*nu32 - nu13*nu31 - 2*nu21*nu32*nu13 <= 0)"
        )


# --- built-in materials --------------------------------------------------------------------------------

#: Graphite-epoxy of thesis Table 3.1, constants as printed (SI; ν21 = ν31 = 0.00625, ν32 = 0.25).
GRAPHITE_EPOXY_TABLE_3_1 = transversely_isotropic_from_minor(
    E1=206.75e9, E2=5.17e9, G12=3.10e9, G23=2.55e9, nu21=0.00625, nu32=0.25, rho=1528.15
)

#: The imperial source data of the same graphite-epoxy (Librescu & Song), converted exactly to SI:
#: E11 = 30 Msi, E22 = E33 = 0.75 Msi, G12 = 0.45 Msi, G13 = G23 = 0.37 Msi, ν12 = ν13 = ν23 = 0.25,
#: ρ = 1.43e-4 lbf s²/in⁴ (docs/theory.md §4).
GRAPHITE_EPOXY_IMPERIAL = orthotropic(
    E1=30e6 * PSI, E2=0.75e6 * PSI, E3=0.75e6 * PSI,
    G12=0.45e6 * PSI, G13=0.37e6 * PSI, G23=0.37e6 * PSI,
    nu12=0.25, nu13=0.25, nu23=0.25, rho=1.43e-4 * LBF_S2_PER_IN4,
)

MATERIALS: dict[str, Orthotropic] = {
    "graphite-epoxy-table-3.1": GRAPHITE_EPOXY_TABLE_3_1,
    "graphite-epoxy-imperial": GRAPHITE_EPOXY_IMPERIAL,
}


def get_material(name: str) -> Orthotropic:
    """A built-in material by name (see :data:`MATERIALS`)."""
    try:
        return MATERIALS[name]
    except KeyError:
        raise ValueError(f"unknown material {name!r}; built-in materials: {sorted(MATERIALS)}") from None
