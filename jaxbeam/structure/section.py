r"""Closed single-cell thin-walled sections: mid-line polygon + wall laminates → a_ij, b_i.

The mid-line is any simple, counter-clockwise polygon (docs/theory.md §1): the contour coordinate s runs
counter-clockwise, the outward normal is (dy/ds, −dx/ds), and a point off the mid-line is
X = x + n dy/ds, Y = y − n dx/ds (eq 2.53). On each wall

.. math::

    r_n = x\frac{dy}{ds} - y\frac{dx}{ds},\qquad r_t = x\frac{dx}{ds} + y\frac{dy}{ds},\qquad
    F_w(s) = \int_0^s \left[r_n - \psi\right] ds \quad\text{(eq 2.10)},

with the torsion function ψ = ∮r_n ds / ∮ds = 2Ω/β (eq 2.20) for a uniform wall. For walls of
different laminates ψ follows the constant Bredt shear flow, ψ_i = 2Ω / (G_i ∮ds/G), G = K22 the hoop-free
membrane shear stiffness, which reduces to 2Ω/β when all walls are alike.

The pole is placed at the modulus-weighted (K11) centroid of the mid-line, and F_w is shifted to zero
K11-weighted mean, so the results do not depend on the frame the points are given in nor on which vertex
the contour starts at (for a uniform wall: a12 = a13 = a16 = 0).

**Stiffness** (Table A.2). The seven generalized strains of the beam are

.. math::

    e = \left(w_0',\ \theta_y',\ \theta_x',\ u_0'+\theta_y,\ v_0'+\theta_x,\ -\phi'',\ \phi'\right),

indices 1…7 = E, CB, FB, CTS, FTS, W, T. At each contour point they produce the wall strains

.. math::

    \varepsilon^{(0)}_{zz} = e_1 + x e_2 + y e_3 + F_w e_6,\quad
    \gamma^{(0)}_{sz} = \tfrac{dx}{ds}e_4 + \tfrac{dy}{ds}e_5 + \psi e_7,\quad
    \varepsilon^{(1)}_{zz} = \tfrac{dy}{ds}e_2 - \tfrac{dx}{ds}e_3 - r_t e_6,\quad
    \gamma^{(1)}_{sz} = 2e_7,\quad
    \gamma_{nz} = \tfrac{dy}{ds}e_4 - \tfrac{dx}{ds}e_5

(eqs 2.14–2.22, with eq 2.9's dx/ds ↔ dy/ds swap corrected), i.e. w = G(s) e, so the strain energy per
unit length ½eᵀ a e has

.. math::

    a = \oint G(s)^T\, \mathrm{blockdiag}(\mathbf K(s), A_{44}(s))\, G(s)\, ds,

which reproduces every entry of Table A.2 (a_ij = a_ji, 28 independent) including
a25 = K12 Ω = −a34 for a uniform wall.

**Inertia** (Table A.1). The velocity of a point (s, n) is linear in
q̇ = (u̇0, v̇0, ẇ0, φ̇, θ̇x, θ̇y, φ̇'), u̇ = H0(s) q̇ + n H1(s) q̇ (eq 2.53), so the kinetic energy per
unit length ½q̇ᵀ μ q̇ has

.. math::

    \mu = \oint \left[m_0 H_0^T H_0 + m_1 (H_0^T H_1 + H_1^T H_0) + m_2 H_1^T H_1\right] ds,

whose entries are the b_i combinations of eqs 2.57–2.64 (e.g. μ_{θxθx} = b4 + b14) for symmetric walls
(m1 = 0) and stay exact otherwise. The 18 b_i themselves are returned as listed in Table A.1 plus the odd
ones of docs/theory.md §7 (b12 is taken as ∮m1 dy/ds by the pattern of b11; the thesis prints m0, which makes it
vanish identically — both are zero for a uniform wall).

Contour integrals are evaluated by Gauss–Legendre quadrature on each straight wall; every integrand is a
polynomial of degree ≤ 2 in s there, so two points per wall are already exact.
"""

from __future__ import annotations

from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass
from jaxbeam._validation import array_module, concrete, require_int_at_least
from jaxbeam.structure.laminate import (
    Laminate,
    LaminateStiffness,
    check_laminate,
    hoop_free_stiffness,
    laminate_stiffness,
)
from jaxbeam.structure.shear_flow import shear_flow_stiffness

#: the section theories of the stiffness a (docs/theory.md §10): the thesis's, and the shear-flow-consistent one
THEORIES = ("librescu-song", "shear-flow")
DEFAULT_THEORY = "librescu-song"
#: Names of the seven generalized strains (a_ij indices 1…7).
STRAIN_NAMES = ("E", "CB", "FB", "CTS", "FTS", "W", "T")
#: Names of the seven generalized velocities (rows/columns of the sectional inertia μ).
VELOCITY_NAMES = ("u0", "v0", "w0", "phi", "theta_x", "theta_y", "phi_prime")
#: thin-wall theory: a wall's total thickness (host plies, plus piezo layers where present) may be at most this
#: fraction of the wall's mid-line length
MAX_WALL_THICKNESS_TO_LENGTH = 0.5


@pytree_dataclass
class SectionProperties:
    """Cross-section constants of a closed single-cell thin-walled beam (SI).

    Attributes:
        a: 7×7 stiffness quantities a_ij (Table A.2), indices (E, CB, FB, CTS, FTS, W, T): a11 in N,
            a22, a33 in N m², a44, a55 in N, a25, a34 in N m, a66 in N m⁴, a77 in N m², …
        mu: 7×7 sectional inertia over (u0, v0, w0, φ, θx, θy, φ'), kg/m … kg m³.
        b: the 18 reduced mass terms b1 … b18 (Table A.1), SI (b1 kg/m, b4, b5, b14, b15 kg m).
        area: enclosed area Ω of the mid-line, m².
        perimeter: mid-line perimeter β, m.
        psi: torsion function ψ per wall, m (2Ω/β for a uniform wall).
        centroid: the pole (modulus-weighted centroid) in the input frame, m.
        warping: primary warping function F_w at the vertices, m² (piecewise linear in s).
        points: the mid-line vertices relative to the pole, m.
    """

    a: jax.Array
    mu: jax.Array
    b: jax.Array
    area: jax.Array
    perimeter: jax.Array
    psi: jax.Array
    centroid: jax.Array
    warping: jax.Array
    points: jax.Array

    def a_ij(self, i: int, j: int) -> jax.Array:
        """a_ij with the thesis's 1-based indices."""
        return self.a[..., i - 1, j - 1]

    def b_i(self, i: int) -> jax.Array:
        """b_i with the thesis's 1-based index."""
        return self.b[..., i - 1]


# --- polygons ------------------------------------------------------------------------------------------


def box_points(width, depth) -> jax.Array:
    """Counter-clockwise mid-line corners of a rectangular box, width 2b along x, depth 2d along y (m)."""
    xp = array_module(width, depth)
    b, d = 0.5 * xp.asarray(width, np.float64), 0.5 * xp.asarray(depth, np.float64)
    return jnp.asarray(xp.stack([xp.stack([b, -d]), xp.stack([b, d]), xp.stack([-b, d]), xp.stack([-b, -d])]))


def diamond_points(width, depth) -> jax.Array:
    """Counter-clockwise mid-line corners of a diamond: (±width/2, 0), (0, ±depth/2) (m)."""
    xp = array_module(width, depth)
    w, d = 0.5 * xp.asarray(width, np.float64), 0.5 * xp.asarray(depth, np.float64)
    z = xp.zeros_like(w)
    return jnp.asarray(xp.stack([xp.stack([w, z]), xp.stack([z, d]), xp.stack([-w, z]), xp.stack([z, -d])]))


def _segments_intersect(p1, p2, q1, q2) -> bool:
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_segment(a, b, c, tol):
        return (
            min(a[0], b[0]) - tol <= c[0] <= max(a[0], b[0]) + tol
            and min(a[1], b[1]) - tol <= c[1] <= max(a[1], b[1]) + tol
        )

    scale = max(np.max(np.abs([p1, p2, q1, q2])), 1e-300)
    tol = 1e-12 * scale * scale
    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > tol and d2 < -tol) or (d1 < -tol and d2 > tol)) and (
        (d3 > tol and d4 < -tol) or (d3 < -tol and d4 > tol)
    ):
        return True
    lt = 1e-12 * scale
    return (
        (abs(d1) <= tol and on_segment(q1, q2, p1, lt))
        or (abs(d2) <= tol and on_segment(q1, q2, p2, lt))
        or (abs(d3) <= tol and on_segment(p1, p2, q1, lt))
        or (abs(d4) <= tol and on_segment(p1, p2, q2, lt))
    )


def check_polygon(points) -> None:
    """Raise ``ValueError`` unless ``points`` (V, 2) is a finite, simple, counter-clockwise polygon with
    no zero-length wall. Tracers are skipped."""
    P = concrete(points)
    if P is None:
        return
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 3:
        raise ValueError(f"polygon points must have shape (V, 2) with V >= 3, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError(f"polygon points must be finite, got {P.tolist()}")
    V = P.shape[0]
    scale = np.max(np.abs(P - P.mean(0)))
    lengths = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    for i, ell in enumerate(lengths):
        if not ell > 1e-9 * scale:
            raise ValueError(
                f"zero-length wall {i} from vertex {i} {P[i].tolist()} to vertex {(i + 1) % V} "
                f"{P[(i + 1) % V].tolist()} (length {float(ell)!r} m)"
            )
    area = 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
    for i in range(V):
        for j in range(i + 1, V):
            if j == i + 1 or (i == 0 and j == V - 1):
                # adjacent walls share a vertex; they must not fold back onto each other
                a0, a1 = P[i], P[(i + 1) % V]
                b0, b1 = P[j], P[(j + 1) % V]
                u, v = a1 - a0, b1 - b0
                cross = u[0] * v[1] - u[1] * v[0]
                if abs(cross) <= 1e-12 * np.linalg.norm(u) * np.linalg.norm(v) and np.dot(u, v) < 0:
                    raise ValueError(f"polygon is self-intersecting: walls {i} and {j} fold back onto each other")
                continue
            if _segments_intersect(P[i], P[(i + 1) % V], P[j], P[(j + 1) % V]):
                raise ValueError(
                    f"polygon is self-intersecting: wall {i} ({P[i].tolist()} -> {P[(i + 1) % V].tolist()}) "
                    f"crosses wall {j} ({P[j].tolist()} -> {P[(j + 1) % V].tolist()})"
                )
    if not area > 0:
        raise ValueError(
            f"polygon points must run counter-clockwise (signed area {float(area)!r} m^2 <= 0); reverse their order"
        )


def check_walls(points, walls) -> None:
    """Validate the wall laminates against the polygon (one laminate, or one per wall): each laminate
    admissible, and each wall thin (:func:`check_thin_walls`)."""
    V = np.shape(points)[0]
    if isinstance(walls, Laminate):
        check_laminate(walls)
        laminates = (walls,) * V
    else:
        laminates = tuple(walls)
        if len(laminates) != V:
            raise ValueError(f"got {len(laminates)} wall laminates for a polygon of {V} walls; give one or one per "
                             "wall")
        for w in laminates:
            check_laminate(w)
    check_thin_walls(points, laminates)


def check_thin_walls(points, laminates) -> None:
    """``ValueError`` naming the first wall i whose laminate is thicker than
    :data:`MAX_WALL_THICKNESS_TO_LENGTH` times its mid-line length (m), from vertex i to i + 1.
    Concrete values only: tracers are skipped."""
    P = concrete(points)
    if P is None or P.ndim != 2:
        return
    lengths = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    for i, (lam, ell) in enumerate(zip(laminates, lengths)):
        t = concrete(lam.thicknesses)
        if t is None:
            continue
        h = float(np.max(np.sum(t, axis=-1)))
        if h > MAX_WALL_THICKNESS_TO_LENGTH * ell:
            raise ValueError(
                f"wall {i} is {h:.6g} m thick, more than {MAX_WALL_THICKNESS_TO_LENGTH} of its length {ell:.6g} m "
                f"(thin-wall theory: a wall's thickness must stay below MAX_WALL_THICKNESS_TO_LENGTH x its length)"
            )


# --- quadrature ----------------------------------------------------------------------------------------


@cache
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def wall_stiffness(walls, n_walls: int) -> LaminateStiffness:
    """Laminate stiffness of every wall, leaves with a leading axis of length ``n_walls``."""
    if isinstance(walls, Laminate):
        ls = laminate_stiffness(walls)
        return jax.tree.map(lambda v: jnp.broadcast_to(v, (n_walls,) + v.shape), ls)
    walls = tuple(walls)
    if all(jax.tree.structure(w) == jax.tree.structure(walls[0]) for w in walls) and all(
        jnp.shape(w.angles) == jnp.shape(walls[0].angles) for w in walls
    ):
        # same ply count everywhere: one batched evaluation instead of one traced copy per wall
        stacked = jax.tree.map(lambda *v: jnp.stack([jnp.asarray(x) for x in v]), *walls)
        return laminate_stiffness(stacked)
    per_wall = [laminate_stiffness(w) for w in walls]
    return jax.tree.map(lambda *v: jnp.stack(v), *per_wall)


def _strain_map(x, y, cx, cy, Fw, rt, psi):
    """G(s): wall strains (ε0, γ0, ε1, γ1, γ_nz) from generalized strains e1…e7; shape (..., 5, 7)."""
    one, zero = jnp.ones_like(x), jnp.zeros_like(x)
    rows = [
        [one, x, y, zero, zero, Fw, zero],
        [zero, zero, zero, cx, cy, zero, psi],
        [zero, cy, -cx, zero, zero, -rt, zero],
        [zero, zero, zero, zero, zero, zero, 2 * one],
        [zero, zero, zero, cy, -cx, zero, zero],
    ]
    return jnp.stack([jnp.stack(r, -1) for r in rows], -2)


def _velocity_maps(x, y, cx, cy, Fw, rt):
    """H0(s), H1(s): velocity (u, v, w) of a point at (s, n) = (H0 + n H1) q̇; each (..., 3, 7)."""
    one, zero = jnp.ones_like(x), jnp.zeros_like(x)
    H0 = [
        [one, zero, zero, -y, zero, zero, zero],
        [zero, one, zero, x, zero, zero, zero],
        [zero, zero, one, zero, y, x, -Fw],
    ]
    H1 = [
        [zero, zero, zero, cx, zero, zero, zero],
        [zero, zero, zero, cy, zero, zero, zero],
        [zero, zero, zero, zero, -cx, cy, rt],
    ]
    st = lambda rows: jnp.stack([jnp.stack(r, -1) for r in rows], -2)  # noqa: E731
    return st(H0), st(H1)


def section_properties(points, walls, *, n_gauss: int = 2, theory: str = DEFAULT_THEORY) -> SectionProperties:
    """All a_ij (Table A.2), b_i (Table A.1), μ, Ω, β, ψ and F_w of a closed single-cell section.

    Args:
        points: (V, 2) counter-clockwise mid-line vertices, m.
        walls: one :class:`~jaxbeam.structure.laminate.Laminate` for every wall (CUS: the same laminate in each wall's
            own (s, z, n) frame) or a sequence of V laminates, wall i running from vertex i to i + 1.
        n_gauss: Gauss points per wall (static). Every integrand is at most quadratic in s on a straight
            wall, so the default 2 is exact (more points change results only by rounding).
        theory: the section theory of the stiffness a (static): ``"librescu-song"`` (the thesis's, Table A.2) or
            ``"shear-flow"`` (:mod:`jaxbeam.structure.shear_flow`, docs/theory.md §10). μ and b are the same in both.

    Differentiable in the points and every laminate leaf; vmappable over designs.
    """
    require_int_at_least("n_gauss", n_gauss, 1)
    check_theory(theory)
    check_polygon(points)
    P = jnp.asarray(points, jnp.float64)
    V = P.shape[0]
    ls = wall_stiffness(walls, V)
    Kc = hoop_free_stiffness(ls)  # (V, 4, 4)
    Ks = ls.As[:, 0, 0]  # A44 (zn)
    K11, G = Kc[:, 0, 0], Kc[:, 1, 1]

    Pn = jnp.roll(P, -1, axis=0)
    d = Pn - P
    ell = jnp.sqrt(jnp.sum(d * d, axis=1))
    cx, cy = d[:, 0] / ell, d[:, 1] / ell
    mid = 0.5 * (P + Pn)
    centroid = jnp.sum((K11 * ell)[:, None] * mid, 0) / jnp.sum(K11 * ell)
    P0 = P - centroid
    x0, y0 = P0[:, 0], P0[:, 1]
    area = 0.5 * jnp.sum(x0 * jnp.roll(y0, -1) - jnp.roll(x0, -1) * y0)
    perimeter = jnp.sum(ell)
    rn = x0 * cy - y0 * cx  # constant on each wall
    psi = 2.0 * area / (G * jnp.sum(ell / G))
    slope = rn - psi
    F_start = jnp.concatenate([jnp.zeros(1), jnp.cumsum(slope * ell)[:-1]])
    F_mean = jnp.sum(K11 * ell * (F_start + 0.5 * slope * ell)) / jnp.sum(K11 * ell)
    F_start = F_start - F_mean

    xi, wq = _gauss(n_gauss)
    s_loc = ell[:, None] * (1.0 + xi[None, :]) / 2.0  # (V, g)
    ds = ell[:, None] * wq[None, :] / 2.0
    bc = lambda v: jnp.broadcast_to(v[:, None], s_loc.shape)  # noqa: E731
    x = x0[:, None] + cx[:, None] * s_loc
    y = y0[:, None] + cy[:, None] * s_loc
    Fw = F_start[:, None] + slope[:, None] * s_loc
    rt = x * cx[:, None] + y * cy[:, None]
    CX, CY, PSI = bc(cx), bc(cy), bc(psi)

    Gm = _strain_map(x, y, CX, CY, Fw, rt, PSI)  # (V, g, 5, 7)
    Kw = jnp.zeros((V, 5, 5)).at[:, :4, :4].set(Kc).at[:, 4, 4].set(Ks)
    if theory == "shear-flow":
        a, _ = shear_flow_stiffness(Kc, Ks, ell, cx, cy, x0, y0, area, F_start, slope, n_gauss)
    else:
        a = jnp.einsum("wg,wgai,wab,wgbj->ij", ds, Gm, Kw, Gm)
        a = 0.5 * (a + a.T)

    H0, H1 = _velocity_maps(x, y, CX, CY, Fw, rt)
    m0, m1, m2 = ls.m0, ls.m1, ls.m2
    # μ = Σ ds [H0; H1]ᵀ [[m0, m1], [m1, m2]] [H0; H1], as one (12·6 × 7)ᵀ(12·6 × 7) product
    mw = lambda v: v[:, None, None, None]  # noqa: E731
    left = jnp.concatenate([H0, H1], axis=-2) * ds[:, :, None, None]
    right = jnp.concatenate([mw(m0) * H0 + mw(m1) * H1, mw(m1) * H0 + mw(m2) * H1], axis=-2)
    mu = left.reshape(-1, 7).T @ right.reshape(-1, 7)
    mu = 0.5 * (mu + mu.T)

    ones = jnp.ones_like(x)
    integ = lambda m, f: jnp.sum(ds * m[:, None] * f)  # noqa: E731
    b = jnp.stack(
        [
            integ(m0, ones), integ(m0, y), integ(m0, x), integ(m0, y * y), integ(m0, x * x),
            integ(m0, x * y), integ(m0, Fw), integ(m0, y * Fw), integ(m0, x * Fw), integ(m0, Fw * Fw),
            integ(m1, CX), integ(m1, CY), integ(m2, CX * CY), integ(m2, CX * CX), integ(m2, CY * CY),
            integ(m2, CX * rt), integ(m2, CY * rt), integ(m2, rt * rt),
        ]
    )
    return SectionProperties(
        a=a, mu=mu, b=b, area=area, perimeter=perimeter, psi=psi, centroid=centroid, warping=F_start,
        points=P0,
    )


def check_theory(theory) -> None:
    """``ValueError`` unless ``theory`` is one of :data:`THEORIES`."""
    if not isinstance(theory, str) or theory not in THEORIES:
        raise ValueError(f"section theory {theory!r} must be one of {list(THEORIES)}")


def check_section(points, walls, n_gauss: int = 2, theory: str = DEFAULT_THEORY) -> None:
    """All checks :func:`section_properties` needs, on concrete inputs."""
    require_int_at_least("n_gauss", n_gauss, 1)
    check_theory(theory)
    check_polygon(points)
    check_walls(points, walls)


__all__ = [
    "SectionProperties", "section_properties", "box_points", "diamond_points", "check_polygon",
    "check_section", "check_walls", "check_thin_walls", "MAX_WALL_THICKNESS_TO_LENGTH", "STRAIN_NAMES",
    "VELOCITY_NAMES", "THEORIES", "DEFAULT_THEORY", "check_theory",
]
