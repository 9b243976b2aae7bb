r"""The benchmark's naive baseline, and the numpy assembly it shares with the competent peer.

This is the physics of jaxbeam written the way a user would without it — one Python call per design —
and it is written **independently** of jaxbeam's code, from the thesis (Yildiz 2015) and docs/theory.md, so it
doubles as a cross-check (the runner asserts agreement with jaxbeam's damping to ~1e-8):

* ply stiffness in closed form, Q11 = E1/(1 − ν12ν21) …, rotated by the textbook Q̄ formulas (θ from s
  toward z); PZT-4 reduced directly from its c_ij (Q11 = c11 − c13²/c33, Q66 = (c11 − c12)/2);
* A, B, D, A44 = k² Σ Q̄44 t (k² = 5/6), hoop-stress-free condensation K = P − v vᵀ/A11 (eq 2.34);
* section constants of the shearable model as contour integrals over the straight walls (two Gauss
  points per wall: every integrand is quadratic in s), eqs 2.14–2.22 and Table A.2, about the
  modulus-weighted (K11) centroid of the mid-line; one laminate for all walls or one per wall;
* Galerkin M, K of eqs 3.36–3.37 in a *different* basis from jaxbeam's — ξ·T_k(2ξ − 1) (Chebyshev),
  spanning the same ξ¹ … ξⁿ, so the eigenvalues agree to rounding — from precomputed basis integrals;
* C11, C22 of eqs 4.1–4.3, 4.26–4.29 (docs/theory.md §5), the electrode sign σ integrated exactly where it
  changes inside a wall, K_c = C11 F_x F_xᵀ + C22 F_y F_yᵀ;
* the closed loop in the physical state x = (q, q̇) of eq 4.38, A = [[0, I], [−M⁻¹K̂, −M⁻¹K_vK_c]],
  ``scipy.linalg.eig``, oscillatory eigenvalues by ascending |λ|, ξ = −Re λ/|λ| (eq 4.45).

:func:`assemble` takes any leading batch axes (every step is vectorised over walls and designs):
:func:`closed_loop_damping` (the naive baseline) calls it once per design, :mod:`benchmarks.peer_numpy` (the
competent peer) once per chunk of designs.

Designs of the naive baseline are the benchmark's six-variable family: a diamond (rhombus) mid-line of
width × depth, [θ]6 graphite-epoxy (Table 3.1 constants) CUS walls of total thickness h, two full-span outer
PZT-4 layers (flap, then chord, channel), span L, velocity feedback K_v on both channels (K_p = 0 unless given).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import scipy.linalg

SHEAR_K2 = 5.0 / 6.0

# graphite-epoxy, thesis Table 3.1 (minor Poisson ratios ν21 = ν31 = 0.00625, ν32 = 0.25)
GE = dict(E1=206.75e9, E2=5.17e9, G12=3.10e9, G13=2.55e9, G23=2.55e9, nu21=0.00625, rho=1528.15)
# PZT-4, thesis Table 4.8 + ε33^S = 5.62e-9 F/m (docs/theory.md §5)
PZT4 = dict(c11=139e9, c12=77.77e9, c13=74.30e9, c33=115e9, c44=25.59e9, e31=-5.202, e33=15.101,
            eps33S=5.62e-9, rho=7498.0)


@cache
def _ply_q_graphite():
    E1, E2, G12, nu21 = GE["E1"], GE["E2"], GE["G12"], GE["nu21"]
    nu12 = nu21 * E1 / E2
    d = 1.0 - nu12 * nu21
    return dict(Q11=E1 / d, Q22=E2 / d, Q12=nu12 * E2 / d, Q66=G12, Q44=GE["G23"], Q55=GE["G13"])


@cache
def _ply_q_pzt():
    p = PZT4
    r = p["c13"] ** 2 / p["c33"]
    return dict(Q11=p["c11"] - r, Q22=p["c11"] - r, Q12=p["c12"] - r, Q66=0.5 * (p["c11"] - p["c12"]),
                Q44=p["c44"], Q55=p["c44"])


def _rotate(q, theta):
    """Q̄ (..., 3, 3) over (1 = ss, 2 = zz, 6 = sz) and Q̄44 (zn) for fibres at θ (rad, any shape) from s toward z."""
    c, s = np.cos(theta), np.sin(theta)
    Q11, Q22, Q12, Q66 = q["Q11"], q["Q22"], q["Q12"], q["Q66"]
    b11 = Q11 * c**4 + 2 * (Q12 + 2 * Q66) * s**2 * c**2 + Q22 * s**4
    b22 = Q11 * s**4 + 2 * (Q12 + 2 * Q66) * s**2 * c**2 + Q22 * c**4
    b12 = (Q11 + Q22 - 4 * Q66) * s**2 * c**2 + Q12 * (s**4 + c**4)
    b66 = (Q11 + Q22 - 2 * Q12 - 2 * Q66) * s**2 * c**2 + Q66 * (s**4 + c**4)
    b16 = (Q11 - Q12 - 2 * Q66) * s * c**3 + (Q12 - Q22 + 2 * Q66) * s**3 * c
    b26 = (Q11 - Q12 - 2 * Q66) * s**3 * c + (Q12 - Q22 + 2 * Q66) * s * c**3
    Qb = np.moveaxis(np.array([[b11, b12, b16], [b12, b22, b26], [b16, b26, b66]]), (0, 1), (-2, -1))
    q44 = q["Q44"] * c**2 + q["Q55"] * s**2  # zn: e_z = s e1 + c e2 → G13 s² + G23 c²
    return Qb, q44


def wall_laminate(theta_deg, h_host, h_pzt):
    """A, B, D (..., 3, 3 over ss, zz, sz), A44, (m0, m1, m2) (..., 3) and each PZT layer's (n₋, n₊)
    (..., 2, 2: flap, chord) of walls with a [θ]6 host of thickness h_host (θ, h_host: scalars or arrays).

    Stack inner → outer: the [θ]6 host, then the flap channel's layer, then the chord channel's layer
    (each channel has its own full-span layer; docs/theory.md §5). n runs from −h/2 to +h/2 over the whole
    wall. The six host plies share one angle, so they add up as one block from −h/2 to −h/2 + h_host.
    """
    th, hh = np.broadcast_arrays(np.deg2rad(np.asarray(theta_deg, dtype=float)), np.asarray(h_host, dtype=float))
    Qg, q44g = _rotate(_ply_q_graphite(), th)
    Qp, q44p = _rotate(_ply_q_pzt(), 0.0)
    z0 = -(hh + 2 * h_pzt) / 2  # interfaces: host z0 … z1, flap layer z1 … z2, chord layer z2 … z3
    z1 = z0 + hh
    z2, z3 = z1 + h_pzt, z1 + 2 * h_pzt
    mom = [[(hi**k - lo**k) / k for k in (1, 2, 3)] for lo, hi in ((z0, z1), (z1, z3))]  # host, both PZT
    ex = lambda v: np.asarray(v)[..., None, None]  # noqa: E731
    A, B, D = (ex(mom[0][k]) * Qg + ex(mom[1][k]) * Qp for k in range(3))
    A44 = SHEAR_K2 * (q44g * mom[0][0] + q44p * mom[1][0])
    m = np.stack([GE["rho"] * mom[0][k] + PZT4["rho"] * mom[1][k] for k in range(3)], axis=-1)
    layers = np.moveaxis(np.array([[z1, z2], [z2, z3]]), (0, 1), (-2, -1))
    return A, B, D, A44, m, layers


#: hoop-free condensation: rows/columns (ε⁰_zz, γ⁰_sz, ε¹_zz, γ¹_sz) of the 6×6 [[A, B], [B, D]], and ε⁰_ss
_KEEP, _SS = np.array([1, 2, 4, 5]), 0


def hoop_free(A, B, D):
    """(..., 4, 4) wall stiffness over (ε⁰_zz, γ⁰_sz, ε¹_zz, γ¹_sz) after eliminating ε_ss with N_ss = 0."""
    ABD = np.concatenate([np.concatenate([A, B], -1), np.concatenate([B, D], -1)], -2)
    P = ABD[..., _KEEP[:, None], _KEEP[None, :]]
    v = ABD[..., _SS, _KEEP]
    return P - v[..., :, None] * v[..., None, :] / ABD[..., _SS, _SS][..., None, None]


def diamond(width, depth):
    """Counter-clockwise mid-line corners (±w/2, 0), (0, ±d/2), (..., 4, 2) for width, depth of any shape."""
    w, d = np.broadcast_arrays(0.5 * np.asarray(width, dtype=float), 0.5 * np.asarray(depth, dtype=float))
    z = np.zeros_like(w)
    return np.stack([np.stack([w, z], -1), np.stack([z, d], -1), np.stack([-w, z], -1), np.stack([z, -d], -1)], -2)


_G2 = (np.array([0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)]), np.array([0.5, 0.5]))


def _walls(P):
    """Direction vectors, lengths and direction cosines (cx, cy) of the walls of the polygons P (..., V, 2)."""
    V = P.shape[-2]
    d = P[..., (np.arange(V) + 1) % V, :] - P
    ell = np.hypot(d[..., 0], d[..., 1])
    return d, ell, d[..., 0] / ell, d[..., 1] / ell


def pole(points, K11):
    """The modulus-weighted centroid Σ K11 ℓ s_mid / Σ K11 ℓ of the walls (each wall's K11 = Kc[0, 0], N/m):
    the origin of every section coordinate below (the vertex mean for a rhombus of equal walls)."""
    d, ell, _, _ = _walls(points)
    w = K11 * ell
    return np.einsum("...v,...vi->...i", w, points + 0.5 * d) / w.sum(-1)[..., None]


def section_shearable(P, Kc, A44, m):
    """a (..., 4×4 over θy', θx', u0'+θy, v0'+θx) and μ (..., 4×4 over u0, v0, θx, θy) of single-cell sections.

    ``P``: (..., V, 2) mid-line corners measured from the pole (:func:`pole`); per wall ``Kc`` (..., V, 4, 4),
    ``A44`` (..., V), ``m`` = (m0, m1, m2) (..., V, 3). ε⁰ = x e2 + y e3, γ⁰ = cx e4 + cy e5,
    ε¹ = cy e2 − cx e3, γ_nz = cy e4 − cx e5 (eqs 2.14–2.22); u = u0, v = v0, w = (y − n cx)θx + (x + n cy)θy.
    Two Gauss points per wall; every wall (and every design of a leading batch axis) at once.
    """
    d, ell, cx, cy = _walls(P)
    t, wt = _G2
    xy = P[..., None, :] + t[:, None] * d[..., None, :]  # (..., V, 2 points, 2)
    x, y = xy[..., 0], xy[..., 1]
    ds = ell[..., None] * wt
    cx_, cy_ = cx[..., None], cy[..., None]
    g = np.zeros(x.shape + (3, 4))  # rows: ε⁰, γ⁰, ε¹ (the Kc indices 0, 1, 2), columns e2 … e5
    g[..., 0, 0], g[..., 0, 1] = x, y
    g[..., 1, 2], g[..., 1, 3] = cx_, cy_
    g[..., 2, 0], g[..., 2, 1] = cy_, -cx_
    gnz = np.zeros(cx.shape + (4,))
    gnz[..., 2], gnz[..., 3] = cy, -cx
    Kg = Kc[..., None, :3, :3] @ g
    a = (np.einsum("...vq,...vqai,...vqaj->...ij", ds, g, Kg)
         + np.einsum("...v,...vi,...vj->...ij", ell * A44, gnz, gnz))
    h0 = np.zeros(x.shape + (3, 4))  # velocity (u, v, w) of the mid-line point over (u0, v0, θx, θy)
    h0[..., 0, 0] = h0[..., 1, 1] = 1.0
    h0[..., 2, 2], h0[..., 2, 3] = y, x
    h1 = np.zeros(cx.shape + (3, 4))  # its n-derivative (constant on a wall)
    h1[..., 2, 2], h1[..., 2, 3] = -cx, cy
    h01 = np.einsum("...vq,...vqai,...vaj->...ij", ds * m[..., 1, None], h0, h1)
    mu = (np.einsum("...vq,...vqai,...vqaj->...ij", ds * m[..., 0, None], h0, h0) + h01 + np.swapaxes(h01, -1, -2)
          + np.einsum("...v,...vai,...vaj->...ij", ell * m[..., 2], h1, h1))
    return a, mu


def _signed(c0, c1, f0, f1, ell):
    """∫₀^ℓ sign(c) f ds for c, f linear along each wall (end values; arrays), split where c changes sign."""
    crosses = c0 * c1 < 0
    t = np.where(crosses, c0 / np.where(crosses, c0 - c1, 1.0), 0.5)
    ft = f0 + t * (f1 - f0)
    split = np.sign(c0) * t * ell * (f0 + ft) / 2 + np.sign(c1) * (1 - t) * ell * (ft + f1) / 2
    return np.where(crosses, split, np.sign(c0 + c1) * ell * (f0 + f1) / 2)


def channel_c(P, A, B, e31, eps33, length, layers):
    """C11 (flap, σ = sign y) and C22 (chord, σ = sign x), N m/rad (..., 2), for full-coverage outer layers.

    ``P`` (..., V, 2) from the pole; per wall ``A``, ``B`` (..., V, 3, 3) and ``layers`` (..., V, 2, 2: each
    channel's (n₋, n₊)). C_M = ∮σ ē31 [h_p c (1 − A12/A11) + (∓) t h_p (n_m − B12/A11)] ds (eqs 4.1–4.3),
    sensor charge kernel ∮σ ē31 [c ∓ t n_m] ds (eq 4.24, span strain only), C = C_M · kernel / (ε̄33 L ∮ds)
    (eqs 4.26–4.29); (c, t) = (y, dx/ds) with − for the flap channel and (x, dy/ds) with + for the chord
    channel. σ changes sign inside a wall that crosses the axis through the pole (integrated exactly).
    """
    d, ell, cx, cy = _walls(P)
    ch = np.array([1, 0])  # the sign coordinate of each channel: y (flap), x (chord)
    c0, c1 = P[..., ch], (P + d)[..., ch]  # (..., V, 2 channels)
    tan = np.stack([-cx, cy], axis=-1)  # −dx/ds (flap), +dy/ds (chord)
    hoop, b12 = (A[..., 0, 1] / A[..., 0, 0])[..., None], (B[..., 0, 1] / A[..., 0, 0])[..., None]
    hp, nm = layers[..., 1] - layers[..., 0], 0.5 * (layers[..., 0] + layers[..., 1])
    L_ = ell[..., None]
    off = tan * (nm - b12)
    CM = e31 * np.sum(hp * _signed(c0, c1, c0 * (1 - hoop) + off, c1 * (1 - hoop) + off, L_), axis=-2)
    off = tan * nm
    CS = e31 * np.sum(_signed(c0, c1, c0 + off, c1 + off, L_), axis=-2)
    return CM * CS / (eps33 * (np.asarray(length) * ell.sum(-1))[..., None])


@cache
def _basis(n_terms: int):
    """Quadrature points/weights on [0, 1] and N_k = ξ T_k(2ξ − 1), N_k' (d/dξ) there, shape (nq, n)."""
    xq, wq = np.polynomial.legendre.leggauss(n_terms + 2)
    xq, wq = 0.5 * (xq + 1), 0.5 * wq
    N, dN = np.zeros((len(xq), n_terms)), np.zeros((len(xq), n_terms))
    for k in range(n_terms):
        T = np.polynomial.chebyshev.Chebyshev.basis(k, domain=[0, 1])
        f = T * np.polynomial.Chebyshev([0.5, 0.5], domain=[0, 1])  # ξ T_k(2ξ − 1)
        N[:, k], dN[:, k] = f(xq), f.deriv()(xq)
    tip = np.ones(n_terms)  # N_k(1) = T_k(1) = 1
    return xq, wq, N, dN, tip


@cache
def _integrals(n_terms: int):
    """The basis integrals of M and K: with B(ξ) = B0 + B1/L (strains (θy', θx', u0'+θy, v0'+θx) over the 4n
    coordinates u0, v0, θx, θy) and C(ξ) (velocities), G_xy[s, t] = ∫₀¹ B_x,sᵀ B_y,t dξ and
    H[s, t] = ∫₀¹ C_sᵀ C_t dξ, flattened to (16, 16n²); and F = [F_x, F_y]."""
    _, wq, N, dN, tip = _basis(n_terms)
    n = n_terms
    nq = len(wq)
    u, v, tx, ty = (slice(i * n, (i + 1) * n) for i in range(4))
    B0, B1 = np.zeros((nq, 4, 4 * n)), np.zeros((nq, 4, 4 * n))
    B1[:, 0, ty] = dN
    B1[:, 1, tx] = dN
    B1[:, 2, u], B0[:, 2, ty] = dN, N
    B1[:, 3, v], B0[:, 3, tx] = dN, N
    C = np.zeros((nq, 4, 4 * n))
    for i, sl in enumerate((u, v, tx, ty)):
        C[:, i, sl] = N
    G = lambda X, Y: np.einsum("q,qsi,qtj->stij", wq, X, Y).reshape(16, -1)  # noqa: E731
    F = np.zeros((4 * n, 2))
    F[tx, 0], F[ty, 1] = tip, tip
    return G(B0, B0), G(B0, B1) + G(B1, B0), G(B1, B1), G(C, C), F


def galerkin(a, mu, length, n_terms):
    """M, K (..., 4n × 4n, fields u0, v0, θx, θy) of the shearable model and F = [F_x, F_y] (eqs 3.36–3.37).

    K = ∫₀ᴸ Bᵀ a B dz = L a:G00 + a:(G01 + G10) + a:G11/L and M = L μ:H with the precomputed
    :func:`_integrals` (one product each, for any number of sections a, μ (..., 4, 4) at once)."""
    G00, G01, G11, H, F = _integrals(n_terms)
    lead, N = a.shape[:-2], 4 * n_terms
    L = np.asarray(length, dtype=float)[..., None]
    af, muf = a.reshape(lead + (16,)), mu.reshape(lead + (16,))
    K = (L * (af @ G00) + af @ G01 + (af @ G11) / L).reshape(lead + (N, N))
    M = (L * (muf @ H)).reshape(lead + (N, N))
    return 0.5 * (M + np.swapaxes(M, -1, -2)), 0.5 * (K + np.swapaxes(K, -1, -2)), F


def assemble(points, theta_deg, h_host, length, *, n_terms: int, h_pzt: float = 1e-3):
    """M, K (..., N, N), F (N, 2) in Galerkin coordinates and (C11, C22) (..., 2) of single-cell adaptive beams.

    ``points``: (..., V, 2) counter-clockwise mid-line corners, m; ``theta_deg``, ``h_host``: the [θ]6 host
    lay-up, broadcastable to (..., V) (wall i from corner i to i + 1; a trailing axis of 1, or scalars for one
    design: the same CUS laminate in every wall, evaluated once); ``length``: span L (...), m; two full-span
    outer PZT-4 layers h_pzt thick (flap, then chord). A leading batch axis assembles many designs at once.
    """
    P = np.asarray(points, dtype=float)
    walls = P.shape[:-1]  # (..., V)
    A, B, D, A44, m, n_pzt = wall_laminate(theta_deg, h_host, h_pzt)
    Kc = hoop_free(A, B, D)
    A, B, Kc, n_pzt = (np.broadcast_to(v, walls + v.shape[-2:]) for v in (A, B, Kc, n_pzt))
    A44, m = np.broadcast_to(A44, walls), np.broadcast_to(m, walls + (3,))
    P = P - pole(P, Kc[..., 0, 0])[..., None, :]
    a, mu = section_shearable(P, Kc, A44, m)
    M, K, F = galerkin(a, mu, length, n_terms)
    p = PZT4
    e31 = p["e31"] - p["c13"] * p["e33"] / p["c33"]
    eps33 = p["eps33S"] + p["e33"] ** 2 / p["c33"]
    return M, K, F, channel_c(P, A, B, e31, eps33, length, n_pzt)


def closed_loop_damping(x, *, n_terms: int, n_keep: int = 3, h_pzt: float = 1e-3, kp: float = 0.0):
    """Damping factors ξ and damped frequencies ω_d (rad/s) of the n_keep lowest oscillatory modes.

    ``x`` = (ply angle [deg], K_v [s], width [m], depth [m], span L [m], host wall thickness h [m]).
    """
    theta, kv, width, depth, length, h = (float(v) for v in x)
    M, K, F, c = assemble(diamond(width, depth), theta, h, length, n_terms=n_terms, h_pzt=h_pzt)
    Kctl = (F * c) @ F.T
    N = M.shape[0]
    Minv = np.linalg.inv(M)
    As = np.block([[np.zeros((N, N)), np.eye(N)], [-Minv @ (K + kp * Kctl), -Minv @ (kv * Kctl)]])
    lam = scipy.linalg.eig(As, right=False)
    osc = lam[lam.imag > 0]
    osc = osc[np.argsort(np.abs(osc))][:n_keep]
    return -osc.real / np.abs(osc), osc.imag


def damping_loop(X, *, n_terms: int, n_keep: int = 3) -> np.ndarray:
    """The baseline: a Python loop over designs (rows of X), damping factors (n_designs, n_keep)."""
    return np.stack([closed_loop_damping(x, n_terms=n_terms, n_keep=n_keep)[0] for x in X])
