r"""The benchmark's baseline: the closed-loop damping of one design, written with numpy/scipy only.

This is the physics of jaxbeam written the way a user would without it — one Python call per design —
and it is written **independently** of jaxbeam's code, from the thesis (Yildiz 2015) and docs/theory.md, so it
doubles as a cross-check (the runner asserts agreement with jaxbeam's damping to ~1e-8):

* ply stiffness in closed form, Q11 = E1/(1 − ν12ν21) …, rotated by the textbook Q̄ formulas (θ from s
  toward z); PZT-4 reduced directly from its c_ij (Q11 = c11 − c13²/c33, Q66 = (c11 − c12)/2);
* A, B, D, A44 = k² Σ Q̄44 t (k² = 5/6), hoop-stress-free condensation K = P − v vᵀ/A11 (eq 2.34);
* section constants of the shearable model as contour integrals over the straight walls (two Gauss
  points per wall: every integrand is quadratic in s), eqs 2.14–2.22 and Table A.2;
* Galerkin M, K of eqs 3.36–3.37 in a *different* basis from jaxbeam's — ξ·T_k(2ξ − 1) (Chebyshev),
  spanning the same ξ¹ … ξⁿ, so the eigenvalues agree to rounding;
* C11, C22 of eqs 4.1–4.3, 4.26–4.29 (docs/theory.md §5), K_c = C11 F_x F_xᵀ + C22 F_y F_yᵀ;
* the closed loop in the physical state x = (q, q̇) of eq 4.38, A = [[0, I], [−M⁻¹K̂, −M⁻¹K_vK_c]],
  ``scipy.linalg.eig``, oscillatory eigenvalues by ascending |λ|, ξ = −Re λ/|λ| (eq 4.45).

Designs are the benchmark's family: a diamond (rhombus) mid-line of width × depth, [θ]6 graphite-epoxy
(Table 3.1 constants) CUS walls of total thickness h, two full-span outer PZT-4 layers (flap, then
chord, channel), span L, velocity feedback K_v on both channels (K_p = 0 unless given).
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
N_PLIES = 6


def _ply_q_graphite():
    E1, E2, G12, nu21 = GE["E1"], GE["E2"], GE["G12"], GE["nu21"]
    nu12 = nu21 * E1 / E2
    d = 1.0 - nu12 * nu21
    return dict(Q11=E1 / d, Q22=E2 / d, Q12=nu12 * E2 / d, Q66=G12, Q44=GE["G23"], Q55=GE["G13"])


def _ply_q_pzt():
    p = PZT4
    r = p["c13"] ** 2 / p["c33"]
    return dict(Q11=p["c11"] - r, Q22=p["c11"] - r, Q12=p["c12"] - r, Q66=0.5 * (p["c11"] - p["c12"]),
                Q44=p["c44"], Q55=p["c44"])


def _rotate(q, theta):
    """Q̄ over (1 = ss, 2 = zz, 6 = sz) and Q̄44 (zn) for a fibre at θ (rad) from s toward z."""
    c, s = np.cos(theta), np.sin(theta)
    Q11, Q22, Q12, Q66 = q["Q11"], q["Q22"], q["Q12"], q["Q66"]
    b11 = Q11 * c**4 + 2 * (Q12 + 2 * Q66) * s**2 * c**2 + Q22 * s**4
    b22 = Q11 * s**4 + 2 * (Q12 + 2 * Q66) * s**2 * c**2 + Q22 * c**4
    b12 = (Q11 + Q22 - 4 * Q66) * s**2 * c**2 + Q12 * (s**4 + c**4)
    b66 = (Q11 + Q22 - 2 * Q12 - 2 * Q66) * s**2 * c**2 + Q66 * (s**4 + c**4)
    b16 = (Q11 - Q12 - 2 * Q66) * s * c**3 + (Q12 - Q22 + 2 * Q66) * s**3 * c
    b26 = (Q11 - Q12 - 2 * Q66) * s**3 * c + (Q12 - Q22 + 2 * Q66) * s * c**3
    Qb = np.array([[b11, b12, b16], [b12, b22, b26], [b16, b26, b66]])
    q44 = q["Q44"] * c**2 + q["Q55"] * s**2  # zn: e_z = s e1 + c e2 → G13 s² + G23 c²
    return Qb, q44


def wall_laminate(theta_deg, h_host, h_pzt):
    """A, B, D (3×3 over ss, zz, sz), A44, (m0, m1, m2) and each PZT layer's (n₋, n₊) (flap, chord).

    Stack inner → outer: the [θ]6 host, then the flap channel's layer, then the chord channel's layer
    (each channel has its own full-span layer; docs/theory.md §5). n runs from −h/2 to +h/2 over the whole wall.
    """
    th = np.deg2rad(theta_deg)
    qg, qp = _ply_q_graphite(), _ply_q_pzt()
    plies = [(qg, th, h_host / N_PLIES, GE["rho"])] * N_PLIES + [(qp, 0.0, h_pzt, PZT4["rho"])] * 2
    h = h_host + 2 * h_pzt
    A, B, D = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
    A44 = m0 = m1 = m2 = 0.0
    lo = -h / 2
    for q, ang, t, rho in plies:
        hi = lo + t
        Qb, q44 = _rotate(q, ang)
        A += Qb * (hi - lo)
        B += Qb * (hi**2 - lo**2) / 2
        D += Qb * (hi**3 - lo**3) / 3
        A44 += SHEAR_K2 * q44 * (hi - lo)
        m0 += rho * (hi - lo)
        m1 += rho * (hi**2 - lo**2) / 2
        m2 += rho * (hi**3 - lo**3) / 3
        lo = hi
    return A, B, D, A44, (m0, m1, m2), ((h / 2 - 2 * h_pzt, h / 2 - h_pzt), (h / 2 - h_pzt, h / 2))


def hoop_free(A, B, D):
    """4×4 wall stiffness over (ε⁰_zz, γ⁰_sz, ε¹_zz, γ¹_sz) after eliminating ε_ss with N_ss = 0."""
    i1, i2, i6 = 0, 1, 2
    P = np.array([
        [A[i2, i2], A[i2, i6], B[i2, i2], B[i2, i6]],
        [A[i2, i6], A[i6, i6], B[i2, i6], B[i6, i6]],
        [B[i2, i2], B[i2, i6], D[i2, i2], D[i2, i6]],
        [B[i2, i6], B[i6, i6], D[i2, i6], D[i6, i6]],
    ])
    v = np.array([A[i1, i2], A[i1, i6], B[i1, i2], B[i1, i6]])
    return P - np.outer(v, v) / A[i1, i1]


def diamond(width, depth):
    """Counter-clockwise mid-line corners (±w/2, 0), (0, ±d/2)."""
    return np.array([[width / 2, 0.0], [0.0, depth / 2], [-width / 2, 0.0], [0.0, -depth / 2]])


_G2 = (np.array([0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)]), np.array([0.5, 0.5]))


def section_shearable(points, Kc, A44, m):
    """a (4×4 over θy', θx', u0'+θy, v0'+θx) and μ (4×4 over u0, v0, θx, θy) of a uniform-wall section.

    ε⁰ = x e2 + y e3, γ⁰ = cx e4 + cy e5, ε¹ = cy e2 − cx e3, γ_nz = cy e4 − cx e5 (eqs 2.14–2.22);
    u = u0, v = v0, w = (y − n cx)θx + (x + n cy)θy. Coordinates from the centroid.
    """
    P = points - points.mean(axis=0)  # a rhombus with equal walls: centroid = vertex mean
    m0, m1, m2 = m
    a, mu = np.zeros((4, 4)), np.zeros((4, 4))
    t, wt = _G2
    for k in range(len(P)):
        p0, p1 = P[k], P[(k + 1) % len(P)]
        d = p1 - p0
        ell = np.hypot(*d)
        cx, cy = d / ell
        for tq, wq in zip(t, wt):
            x, y = p0 + tq * d
            ds = wq * ell
            g = np.array([  # rows: ε⁰, γ⁰, ε¹ (the Kc indices 0, 1, 2), columns e2 … e5
                [x, y, 0.0, 0.0],
                [0.0, 0.0, cx, cy],
                [cy, -cx, 0.0, 0.0],
            ])
            gnz = np.array([0.0, 0.0, cy, -cx])
            a += ds * (g.T @ Kc[:3, :3] @ g + A44 * np.outer(gnz, gnz))
            h0 = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, y, x]])
            h1 = np.array([[0.0, 0, 0, 0], [0, 0, 0, 0], [0, 0, -cx, cy]])
            mu += ds * (m0 * h0.T @ h0 + m1 * (h0.T @ h1 + h1.T @ h0) + m2 * h1.T @ h1)
    return a, mu


def channel_c(points, A, B, e31, eps33, length, layers):
    """C11 (flap, σ = sign y) and C22 (chord, σ = sign x), N m/rad, for full-coverage outer layers.

    C_M = ∮σ ē31 [h_p c (1 − A12/A11) + (∓) t h_p (n_m − B12/A11)] ds (eqs 4.1–4.3), sensor charge kernel
    ∮σ ē31 [c ∓ t n_m] ds (eq 4.24, span strain only), C = C_M · kernel / (ε̄33 L ∮ds) (eqs 4.26–4.29);
    (c, t) = (y, dx/ds) with − for the flap channel and (x, dy/ds) with + for the chord channel.
    """
    P = points - points.mean(axis=0)
    hp = np.array([hi - lo for lo, hi in layers])
    nm = np.array([0.5 * (lo + hi) for lo, hi in layers])
    hoop, b12 = A[0, 1] / A[0, 0], B[0, 1] / A[0, 0]
    CM, CS = np.zeros(2), np.zeros(2)
    perim = 0.0
    for k in range(len(P)):
        p0, p1 = P[k], P[(k + 1) % len(P)]
        d = p1 - p0
        ell = np.hypot(*d)
        cx, cy = d / ell
        mid = 0.5 * (p0 + p1)
        perim += ell
        for ch, (ci, tan, sgn) in enumerate(((1, cx, -1.0), (0, cy, 1.0))):
            sigma = np.sign(mid[ci])  # a diamond wall lies in one quadrant: no sign change inside
            cint = ell * mid[ci]  # ∫ coordinate ds on the wall
            CM[ch] += sigma * e31 * hp[ch] * ((1 - hoop) * cint + sgn * tan * (nm[ch] - b12) * ell)
            CS[ch] += sigma * e31 * (cint + sgn * tan * nm[ch] * ell)
    return CM * CS / (eps33 * length * perim)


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


def galerkin(a, mu, length, n_terms):
    """M, K (4n × 4n, fields u0, v0, θx, θy) of the shearable model and F = [F_x, F_y] (eqs 3.36–3.37)."""
    _, wq, N, dN, tip = _basis(n_terms)
    n = n_terms
    nq = len(wq)
    Bq = np.zeros((nq, 4, 4 * n))  # strains (θy', θx', u0'+θy, v0'+θx)
    u, v, tx, ty = (slice(i * n, (i + 1) * n) for i in range(4))
    Bq[:, 0, ty] = dN / length
    Bq[:, 1, tx] = dN / length
    Bq[:, 2, u], Bq[:, 2, ty] = dN / length, N
    Bq[:, 3, v], Bq[:, 3, tx] = dN / length, N
    Cq = np.zeros((nq, 4, 4 * n))  # velocities (u0, v0, θx, θy)
    for i, sl in enumerate((u, v, tx, ty)):
        Cq[:, i, sl] = N
    # ∫ Bᵀ a B dz = L Σ_q w_q B_qᵀ a B_q, as two matrix products over the stacked (point, strain) rows
    Bw = (Bq * wq[:, None, None]).reshape(-1, 4 * n)
    Cw = (Cq * wq[:, None, None]).reshape(-1, 4 * n)
    K = length * Bw.T @ (a @ Bq).reshape(-1, 4 * n)
    M = length * Cw.T @ (mu @ Cq).reshape(-1, 4 * n)
    F = np.zeros((4 * n, 2))
    F[tx, 0], F[ty, 1] = tip, tip
    return 0.5 * (M + M.T), 0.5 * (K + K.T), F


def closed_loop_damping(x, *, n_terms: int, n_keep: int = 3, h_pzt: float = 1e-3, kp: float = 0.0):
    """Damping factors ξ and damped frequencies ω_d (rad/s) of the n_keep lowest oscillatory modes.

    ``x`` = (ply angle [deg], K_v [s], width [m], depth [m], span L [m], host wall thickness h [m]).
    """
    theta, kv, width, depth, length, h = (float(v) for v in x)
    A, B, D, A44, m, n_pzt = wall_laminate(theta, h, h_pzt)
    Kc4 = hoop_free(A, B, D)
    pts = diamond(width, depth)
    a, mu = section_shearable(pts, Kc4, A44, m)
    M, K, F = galerkin(a, mu, length, n_terms)
    p = PZT4
    e31 = p["e31"] - p["c13"] * p["e33"] / p["c33"]
    eps33 = p["eps33S"] + p["e33"] ** 2 / p["c33"]
    c = channel_c(pts, A, B, e31, eps33, length, n_pzt)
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
