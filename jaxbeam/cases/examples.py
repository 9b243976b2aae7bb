"""The thesis's beams as ready designs, each taking the ply angle (degrees, from s toward z).

* :func:`box_beam_table_3_1`: the validation box of Table 3.1 — graphite-epoxy [θ]6 CUS, mid-line
  2b = 0.0254 m by 2d = 0.00508 m, h = 0.001016 m, L = 0.254 m (docs/theory.md §1, §4).
* :func:`diamond_wing`: the §3.4 diamond — mid-line corners (±0.127, 0), (0, ±0.127) m, h = 0.01 m,
  L = 2.032 m, same material and [θ]6. Its flap and chord frequencies coincide at every angle.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxbeam.structure.beam import Beam, box_beam, diamond_beam
from jaxbeam.structure.laminate import Laminate
from jaxbeam.structure.materials import GRAPHITE_EPOXY_IMPERIAL, GRAPHITE_EPOXY_TABLE_3_1, Orthotropic, get_material

N_PLIES = 6

BOX = dict(width=0.0254, depth=0.00508, thickness=0.001016, length=0.254)
DIAMOND = dict(width=0.254, depth=0.254, thickness=0.01, length=2.032)


def uniform_laminate(ply_angle_deg, thickness, material: Orthotropic, n_plies: int = N_PLIES) -> Laminate:
    """[θ]_n: every ply at the same angle, each thickness/n thick. ``ply_angle_deg`` may be traced."""
    ang = jnp.deg2rad(jnp.asarray(ply_angle_deg, jnp.float64))
    return Laminate(
        angles=jnp.broadcast_to(ang, (n_plies,)),
        thicknesses=jnp.full((n_plies,), thickness / n_plies),
        material=material.stack(n_plies),
    )


def _material(material) -> Orthotropic:
    if material is None:
        return GRAPHITE_EPOXY_TABLE_3_1
    if isinstance(material, str):
        return get_material(material)
    return material


def box_beam_table_3_1(ply_angle_deg=0.0, material: Orthotropic | str | None = None) -> Beam:
    """Table 3.1 box beam, [θ]6 CUS. ``material``: default the printed SI constants; pass
    ``"graphite-epoxy-imperial"`` for the imperial source values."""
    lam = uniform_laminate(ply_angle_deg, BOX["thickness"], _material(material))
    return box_beam(BOX["width"], BOX["depth"], lam, BOX["length"])


def diamond_wing(ply_angle_deg=0.0, material: Orthotropic | str | None = None) -> Beam:
    """Section 3.4 diamond wing, [θ]6 CUS."""
    lam = uniform_laminate(ply_angle_deg, DIAMOND["thickness"], _material(material))
    return diamond_beam(DIAMOND["width"], DIAMOND["depth"], lam, DIAMOND["length"])


EXAMPLES = {"box-beam": box_beam_table_3_1, "diamond-wing": diamond_wing}

__all__ = ["box_beam_table_3_1", "diamond_wing", "uniform_laminate", "EXAMPLES", "GRAPHITE_EPOXY_IMPERIAL"]
