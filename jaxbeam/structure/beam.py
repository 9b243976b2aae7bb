"""The design: a clamped-free thin-walled beam = mid-line polygon + wall laminate(s) + length.

:class:`Beam` is a frozen pytree: every leaf (polygon points, ply angles and thicknesses, material
constants, length) is differentiable and can carry a batch axis for ``vmap``. Structural choices (the
number of plies, whether walls share one laminate) are fixed by the pytree's structure.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp

from jaxbeam._pytree import pytree_dataclass
from jaxbeam._validation import require_positive
from jaxbeam.structure.laminate import Laminate
from jaxbeam.structure.section import SectionProperties, box_points, check_section, diamond_points, section_properties


@pytree_dataclass
class Beam:
    """A clamped (z = 0) – free (z = L) closed single-cell thin-walled beam.

    Attributes:
        points: (V, 2) counter-clockwise mid-line vertices, m.
        walls: one :class:`~jaxbeam.structure.laminate.Laminate` for all walls (CUS) or a tuple of V laminates,
            wall i from vertex i to i + 1.
        length: span L, m.
    """

    points: jax.Array
    walls: Laminate | tuple[Laminate, ...]
    length: jax.Array


    def __check_init__(self):
        check_beam(self)  # concrete values only: traced leaves skip (jaxbeam._validation)

    def section(self, n_gauss: int = 2) -> SectionProperties:
        """Section constants a_ij, b_i, … of this beam's cross-section."""
        return section_properties(self.points, self.walls, n_gauss=n_gauss)


def beam(points, walls: Laminate | Sequence[Laminate], length) -> Beam:
    """Build and validate a :class:`Beam`."""
    walls = walls if isinstance(walls, Laminate) else tuple(walls)
    return Beam(points=jnp.asarray(points, jnp.float64), walls=walls, length=jnp.asarray(length, jnp.float64))


def box_beam(width, depth, walls, length) -> Beam:
    """A rectangular box beam, mid-line width (x) and depth (y) in m, walls CCW from the right web."""
    require_positive("width", width, "m")
    require_positive("depth", depth, "m")
    return beam(box_points(width, depth), walls, length)


def diamond_beam(width, depth, walls, length) -> Beam:
    """A diamond (rhombus) beam with mid-line corners (±width/2, 0), (0, ±depth/2), m."""
    require_positive("width", width, "m")
    require_positive("depth", depth, "m")
    return beam(diamond_points(width, depth), walls, length)


def check_beam(b: Beam, n_gauss: int = 2) -> None:
    """All input checks on a concrete design (no-op for traced leaves)."""
    require_positive("length", b.length, "m")
    check_section(b.points, b.walls, n_gauss)
