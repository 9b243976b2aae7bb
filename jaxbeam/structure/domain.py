r"""The physical domain of a design, as a traceable mask: which checks a (possibly traced) design fails.

The constructors and entry points check *concrete* designs and raise a ``ValueError`` naming the value
(:func:`~jaxbeam.structure.beam.check_beam`, :func:`~jaxbeam.structure.piezo.check_layout`,
:func:`~jaxbeam.control.closed_loop.check_gains`, …). Inside ``jit``/``vmap``/``grad`` — every sweep and
optimizer — the values are tracers and those checks cannot run. :func:`violations` evaluates the same
domain with ``jax.numpy`` and returns, per design, a bit set of the checks it fails (0 = inside the
domain), so a batched path can mark a design ``invalid`` (:mod:`jaxbeam.status`) instead of returning
numbers for it. ``tests/test_domain.py`` checks that a concrete design fails :func:`violations` exactly
when the constructors' checks reject it.

The domain (SI units; docs/theory.md §8):

========================  ====================================================================================
bit                       condition
========================  ====================================================================================
``LENGTH``                span L > 0, finite
``LAMINATE``              every ply thickness > 0 and every ply angle finite
``POLYGON``               mid-line vertices finite, no wall shorter than 1e-9 × the section size, the polygon
                          simple (no two walls cross or fold back) and counter-clockwise (signed area > 0)
``THIN_WALL``             every wall (host plies + the piezo layers on it) at most 0.5 × the wall's length
``PIEZO``                 every piezo layer thicker than 0 and the piezo on a wall at most 1 × its host
``GAINS``                 K_p finite, K_v ≥ 0 (s)
``MATERIAL``              host moduli and density > 0, Poisson ratios admissible (positive-definite compliance)
========================  ====================================================================================
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxbeam.structure.laminate import Laminate
from jaxbeam.structure.piezo import MAX_PIEZO_TO_HOST_THICKNESS
from jaxbeam.structure.section import MAX_WALL_THICKNESS_TO_LENGTH

LENGTH, LAMINATE, POLYGON, THIN_WALL, PIEZO, GAINS, MATERIAL = (1 << k for k in range(7))

#: bit → what it means, for messages and sweep summaries
CHECKS = {
    LENGTH: "span length not positive",
    LAMINATE: "ply thickness not positive or ply angle not finite",
    POLYGON: "section polygon not simple and counter-clockwise",
    THIN_WALL: "wall thicker than half its length (thin-wall theory)",
    PIEZO: "piezo layer not positive or thicker than its host wall",
    GAINS: "velocity gain K_v negative or a gain not finite",
    MATERIAL: "host material constants inadmissible",
}


def _bit(bad, bit: int):
    return jnp.where(bad, bit, 0).astype(jnp.int32)


def _walls(beam) -> tuple[Laminate, ...]:
    V = int(np.shape(beam.points)[0])
    return (beam.walls,) * V if isinstance(beam.walls, Laminate) else tuple(beam.walls)


def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _polygon_bad(P):
    """True unless the (V, 2) polygon is finite, without zero-length walls, simple and counter-clockwise
    (the conditions of :func:`~jaxbeam.structure.section.check_polygon`)."""
    V = P.shape[0]
    finite = jnp.all(jnp.isfinite(P))
    P = jnp.where(finite, P, 0.0)
    Q = jnp.roll(P, -1, axis=0)
    E = Q - P
    lengths = jnp.sqrt(jnp.sum(E * E, axis=1))
    scale = jnp.max(jnp.abs(P - P.mean(0)))
    short = jnp.any(~(lengths > 1e-9 * scale))
    area = 0.5 * jnp.sum(_cross(P, Q))
    crossing = jnp.zeros((), bool)
    for i in range(V):
        for j in range(i + 1, V):
            if j == i + 1 or (i == 0 and j == V - 1):  # adjacent walls: must not fold back onto each other
                u, v = E[i], E[j]
                parallel = jnp.abs(_cross(u, v)) <= 1e-12 * lengths[i] * lengths[j]
                crossing = crossing | (parallel & (jnp.dot(u, v) < 0))
                continue
            a, b, c, d = P[i], Q[i], P[j], Q[j]
            d1, d2 = _cross(b - a, c - a), _cross(b - a, d - a)
            d3, d4 = _cross(d - c, a - c), _cross(d - c, b - c)
            proper = (d1 * d2 < 0) & (d3 * d4 < 0)
            crossing = crossing | proper | _touching(a, b, c, d, d1, d2, d3, d4)
    return ~finite | short | crossing | ~(area > 0)


def _on_segment(p, q, r):
    """r (collinear with p–q) lies within the segment's bounding box."""
    return (jnp.minimum(p[0], q[0]) <= r[0]) & (r[0] <= jnp.maximum(p[0], q[0])) & (
        jnp.minimum(p[1], q[1]) <= r[1]) & (r[1] <= jnp.maximum(p[1], q[1]))


def _touching(a, b, c, d, d1, d2, d3, d4):
    """Non-adjacent walls that touch (an endpoint on the other wall: collinear and within it)."""
    return ((d1 == 0) & _on_segment(a, b, c)) | ((d2 == 0) & _on_segment(a, b, d)) | (
        (d3 == 0) & _on_segment(c, d, a)) | ((d4 == 0) & _on_segment(c, d, b))


def _material_bad(mat):
    """True unless the moduli and density are positive and finite and the Poisson ratios admissible (the
    conditions of :func:`~jaxbeam.structure.materials.check_admissible`; leaves may be per-ply arrays)."""
    moduli = (mat.E1, mat.E2, mat.E3, mat.G12, mat.G13, mat.G23, mat.rho)
    pos = jnp.all(jnp.stack([jnp.all((v > 0) & jnp.isfinite(v)) for v in moduli]))
    safe = lambda v: jnp.where(pos, v, 1.0)  # noqa: E731  (double-where: no NaN from a bad modulus)
    e1, e2, e3 = safe(mat.E1), safe(mat.E2), safe(mat.E3)
    n12, n13, n23 = mat.nu12, mat.nu13, mat.nu23
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v)) for v in (n12, n13, n23)]))
    pairs = (jnp.all(jnp.abs(n12) < jnp.sqrt(e1 / e2)) & jnp.all(jnp.abs(n13) < jnp.sqrt(e1 / e3))
             & jnp.all(jnp.abs(n23) < jnp.sqrt(e2 / e3)))
    n21, n31, n32 = n12 * e2 / e1, n13 * e3 / e1, n23 * e3 / e2
    det = 1 - n12 * n21 - n23 * n32 - n13 * n31 - 2 * n21 * n32 * n13
    return ~(pos & finite & pairs & jnp.all(det > 0))


def violations(beam, layout=None, gains=None) -> jnp.ndarray:
    """Bit set (int32 scalar; 0 = inside the domain) of the domain checks a design fails (module table).

    Args:
        beam: the host :class:`~jaxbeam.structure.beam.Beam` (leaves may be tracers).
        layout: its :class:`~jaxbeam.structure.piezo.PiezoLayout`, or ``None``.
        gains: its :class:`~jaxbeam.control.closed_loop.Gains`, or ``None``.

    Traceable and vmappable (``jax.numpy`` only); no gradient flows through the result.
    """
    walls = _walls(beam)
    L = jnp.asarray(beam.length)
    bits = _bit(~(jnp.isfinite(L) & (L > 0)), LENGTH)
    lam_bad = jnp.zeros((), bool)
    for w in walls:
        lam_bad = lam_bad | ~jnp.all((w.thicknesses > 0) & jnp.isfinite(w.thicknesses)) | ~jnp.all(jnp.isfinite(w.angles))
    bits = bits | _bit(lam_bad, LAMINATE)
    P = jnp.asarray(beam.points)
    bits = bits | _bit(_polygon_bad(P), POLYGON)
    wall_len = jnp.sqrt(jnp.sum((jnp.roll(P, -1, axis=0) - P) ** 2, axis=1))
    host = [jnp.sum(w.thicknesses) for w in walls]
    piezo = [jnp.zeros(()) for _ in walls]
    piezo_bad = jnp.zeros((), bool)
    if layout is not None:
        for lay in layout.layers:
            t = jnp.asarray(lay.thickness)
            piezo_bad = piezo_bad | ~(jnp.isfinite(t) & (t > 0))
            for i in range(len(walls)):
                if lay.walls is None or i in lay.walls:
                    piezo[i] = piezo[i] + t
        for i in range(len(walls)):
            piezo_bad = piezo_bad | (piezo[i] > MAX_PIEZO_TO_HOST_THICKNESS * host[i])
    thick = jnp.zeros((), bool)
    for i in range(len(walls)):
        thick = thick | (host[i] + piezo[i] > MAX_WALL_THICKNESS_TO_LENGTH * wall_len[i])
    bits = bits | _bit(thick, THIN_WALL) | _bit(piezo_bad, PIEZO)
    if gains is not None:
        kp, kv = jnp.asarray(gains.kp), jnp.asarray(gains.kv)
        bits = bits | _bit(~(jnp.all(jnp.isfinite(kp)) & jnp.all(jnp.isfinite(kv)) & jnp.all(kv >= 0)), GAINS)
    mat_bad = jnp.zeros((), bool)
    for w in walls:
        mat_bad = mat_bad | _material_bad(w.material)
    bits = bits | _bit(mat_bad, MATERIAL)
    return jnp.asarray(bits, jnp.int32)


def describe(bits: int) -> list[str]:
    """The checks named by a bit set of :func:`violations` (numpy / Python int)."""
    b = int(bits)
    return [text for bit, text in CHECKS.items() if b & bit]


__all__ = ["violations", "describe", "CHECKS", "LENGTH", "LAMINATE", "POLYGON", "THIN_WALL", "PIEZO", "GAINS",
           "MATERIAL"]
