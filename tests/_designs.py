"""Seeded random designs and jitted building blocks shared by the test modules.

The jitted functions live here, not in each module, so that equal pytree structures and static arguments
hit one compilation cache entry across the whole session (compiling the section chain costs ~2 s).
"""

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

import jaxbeam
from jaxbeam.structure.laminate import hoop_free_stiffness, laminate_stiffness
from jaxbeam.structure.section import section_properties


def convex_polygon(rng, n_vertices: int) -> np.ndarray:
    """A random convex, counter-clockwise polygon: vertices on a random ellipse at sorted random angles,
    rotated and translated at random (m). Every vertex is a hull vertex, so the count is exact."""
    while True:
        t = np.sort(rng.uniform(0.0, 2 * np.pi, n_vertices))
        gaps = np.diff(np.concatenate([t, t[:1] + 2 * np.pi]))
        if gaps.min() > 0.25 and gaps.max() < np.pi - 0.2:  # no sliver walls, pole inside
            break
    a, b = rng.uniform(0.05, 0.3), rng.uniform(0.02, 0.1)
    rot = rng.uniform(0, 2 * np.pi)
    R = np.array([[np.cos(rot), -np.sin(rot)], [np.sin(rot), np.cos(rot)]])
    pts = np.stack([a * np.cos(t), b * np.sin(t)], -1) @ R.T
    return pts + rng.uniform(-0.5, 0.5, 2)


def random_laminate(rng, n_plies: int, material=None):
    """Random ply angles (deg, uniform in [-90, 90]) and thicknesses (0.1 … 0.6 mm)."""
    material = jaxbeam.GRAPHITE_EPOXY_TABLE_3_1 if material is None else material
    return jaxbeam.laminate(rng.uniform(-90, 90, n_plies), rng.uniform(0.1e-3, 0.6e-3, n_plies), material)


def random_sections(seed, count):
    """(points, walls, cus) for ``count`` random designs: V = 3 or 6 walls, 1 … 3 random plies, one lay-up
    in every wall's own frame (CUS) or a different random lay-up (same ply count) on every wall."""
    rng = np.random.default_rng(seed)
    for k in range(count):
        V = (3, 6)[k % 2]
        pts = convex_polygon(rng, V)
        cus = k % 4 < 2
        n_plies = int(rng.integers(1, 4))
        lam = random_laminate(rng, n_plies) if cus else tuple(random_laminate(rng, n_plies) for _ in range(V))
        yield pts, lam, cus


#: section constants, jitted (the polygon/laminate checks are skipped under tracing: validate first)
section_jit = jax.jit(section_properties, static_argnames="n_gauss")

#: hoop-free wall stiffness K of a laminate, jitted (eager evaluation compiles op by op: slow)
wall_k_jit = jax.jit(lambda lam: hoop_free_stiffness(laminate_stiffness(lam)))

#: generalized eigensolver K x = λ M x, jitted
geigh_jit = jax.jit(jaxbeam.generalized_eigh)

#: Galerkin assembly, one cache entry per (model, n_terms)
assemble_jit = jax.jit(jaxbeam.assemble, static_argnums=(3, 4))


@partial(jax.jit, static_argnums=(3, 4))
def freqs_jit(a, mu, length, model, n_terms):
    """All natural frequencies (rad/s, ascending) of the Galerkin model built from (a, μ, L)."""
    M, K = jaxbeam.assemble(a, mu, length, model, n_terms)
    return jnp.sqrt(jaxbeam.generalized_eigh(K, M)[0])


#: the Table 3.1 box at 15° with a 0.1 mm flap piezo layer on the flanges: the head of the control tests'
#: DESIGN.toml texts (each appends its own [piezo.chord]/[control]/[analysis] tables)
BOX_FLAP_PIEZO_TOML = """
[section]
shape = "box"
width = 0.0254
depth = 0.00508

[laminate]
material = "graphite-epoxy-table-3.1"
angles_deg = [15, 15, 15, 15, 15, 15]
ply_thickness = 0.000169333

[beam]
length = 0.254

[piezo.flap]
material = "PZT-4"
thickness = 1e-4
walls = [1, 3]
"""
