r"""The shear-flow section theory: a closed single-cell stiffness consistent with the cell's equilibrium.

The thesis's Librescu–Song section (:mod:`jaxbeam.structure.section`) fixes the wall's membrane shear strain by
the beam kinematics, γ⁰_sz = dx/ds (u0'+θy) + dy/ds (v0'+θx) + ψ φ'. For off-axis plies that blocks the walls'
extension–shear coupling and makes the section far stiffer than VABS (docs/theory.md §10). Here instead the
membrane shear strain is free and the membrane **shear flow** q = N_sz is what the cell's equilibrium fixes.

**Wall.** With the hoop-free wall stiffness K (4×4 over w = (ε⁰_zz, γ⁰_sz, ε¹_zz, γ¹_sz),
:func:`~jaxbeam.structure.laminate.hoop_free_stiffness`, eq 2.34) split into the shear strain γ = γ⁰_sz and the
rest r = (ε⁰_zz, ε¹_zz, γ¹_sz),

.. math::

    \gamma = \frac{q}{k_\gamma} - c^T r,\qquad k_\gamma = K_{\gamma\gamma},\quad c = K_{r\gamma}/k_\gamma,
    \qquad (N_{zz}, M_{zz}, M_{sz}) = \hat K r + c\, q,\quad \hat K = K_{rr} - K_{r\gamma}K_{\gamma r}/k_\gamma,

and the wall's strain energy density is ½ rᵀ K̂ r + ½ q²/k_γ (docs/theory.md §10.1, eq 10.1). The bending
terms of unsymmetric walls (B ≠ 0) are inside K̂ and c.

**Classical problem** (constant resultants; docs eq 10.2). The beam strains ε = (w0', θy', θx', −φ'', φ')
(E, CB, FB, W, T) impose r(s) = G_r(s) ε exactly as in Librescu–Song (ε⁰ = E + x CB + y FB + F_w W,
ε¹ = dy/ds CB − dx/ds FB − r_t W, γ¹ = 2T); axial equilibrium makes q constant around the cell and Bredt's
compatibility ∮ γ ds = 2Ω φ' fixes it:

.. math::

    q = h^T\varepsilon,\qquad h = \frac{2\Omega\,\delta_T + \oint G_r^T c\, ds}{\Lambda},\quad
    \Lambda = \oint \frac{ds}{k_\gamma},\qquad
    C_5 = \oint G_r^T \hat K G_r\, ds + \Lambda\, h h^T .

The (E, CB, FB, T) block of C_5 is the classical stiffness; its inverse the classical compliance S_c. The W row
(restrained warping) is the same condensation with the warping strain imposed — an approximation (the axial
gradient of the warping stress is left out of the shear flow), exact for walls without extension–shear
coupling, where it is Librescu–Song's a_66, a_6j.

**Transverse shear** (docs eq 10.3). Under tip shear forces Q = (Q_x, Q_y) the moments vary, F_c' = (0, Q_x,
Q_y, 0), so ε' = S_c F_c' and the axial flow N_zz = n(s)ᵀε changes along z; axial equilibrium
∂q/∂s = −∂N_zz/∂z gives the extra flow Δq(s) = −∫₀ˢ n ds·ε' + const, the constant fixed by ∮Δq/k_γ ds = 0
(Δq adds no twist: φ' stays the strain's). Δq changes the wall resultants (through c, and its torque ∮ r_n Δq ds
about the pole), F_c = C ε + G_Q Q, and carries the energy ½∮(Δq²/k_γ + N_nz²/A44) ds = ½QᵀD Q, N_nz = ∂M_zz/∂z the
wall's through-thickness shear. The energy per unit length ½ FᵀSF, F = (N, M_CB, M_FB, T, Q_x, Q_y), gives the
6×6 compliance

.. math::

    S = \begin{pmatrix} S_c & -S_c G_Q \\ -G_Q^T S_c & D + G_Q^T S_c G_Q \end{pmatrix},

whose classical block is S_c exactly. The 7×7 section stiffness a (same strain order as Librescu–Song's) is S⁻¹
in the rows (E, CB, FB, CTS, FTS, T) and C_5's W row (a_W,CTS = a_W,FTS = 0); it is positive definite whenever
C_5 is, since the classical block of S⁻¹'s inverse is C⁻¹.

Models without the transverse shear strains (``unshearable``, ``extension-twist``) take the shear-condensed
stiffness (:func:`condense_shear`: the classical stiffness C_5, transverse shear forces zero), never S⁻¹'s
fixed-shear block.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxbeam.linalg import cholesky_inverse

# strain indices of the 7×7 a (jaxbeam.structure.section.STRAIN_NAMES)
_E, _CB, _FB, _CTS, _FTS, _W, _T = range(7)
#: the classical strains (E, CB, FB, T) and the transverse shear strains (CTS, FTS) in a's order
CLASSICAL = (_E, _CB, _FB, _T)
SHEAR = (_CTS, _FTS)
# the five imposed modes of C_5, in a's index numbers
_MODES = (_E, _CB, _FB, _W, _T)
#: Gauss points per wall for the shear integrals (Δq is quadratic on a straight wall, Δq² quartic: 3 are exact)
N_GAUSS_SHEAR = 3


def _spd_inverse(K):
    """K⁻¹ = L⁻ᵀ L⁻¹ of a symmetric positive definite K (NaN if it is not)."""
    Li = cholesky_inverse(K)
    return Li.T @ Li


def _imposed(x, y, cx, cy, Fw, rt):
    """G_r(s): (ε⁰_zz, ε¹_zz, γ¹_sz) from the modes (E, CB, FB, W, T); shape (..., 3, 5)."""
    one, zero = jnp.ones_like(x), jnp.zeros_like(x)
    rows = [
        [one, x, y, Fw, zero],
        [zero, cy, -cx, -rt, zero],
        [zero, zero, zero, zero, 2 * one],
    ]
    return jnp.stack([jnp.stack(r, -1) for r in rows], -2)


def _wall_split(Kc):
    """K̂ (V,3,3), c (V,3), k_γ (V,) of the hoop-free wall stiffness Kc (V,4,4) (eq 10.1)."""
    ir = jnp.array([0, 2, 3])
    Krr = Kc[:, ir][:, :, ir]
    Krg = Kc[:, ir, 1]
    kg = Kc[:, 1, 1]
    Khat = Krr - Krg[:, :, None] * Krg[:, None, :] / kg[:, None, None]
    return Khat, Krg / kg[:, None], kg


def shear_flow_stiffness(Kc, Ks, ell, cx, cy, x0, y0, area, F_start, slope, n_gauss: int):
    """The 7×7 section stiffness a of the shear-flow theory (module docstring; docs eqs 10.1–10.4).

    Args:
        Kc: (V, 4, 4) hoop-free wall stiffness (N/m … N m).  Ks: (V,) transverse shear stiffness A44, N/m.
        ell, cx, cy: (V,) wall lengths (m) and direction cosines dx/ds, dy/ds.
        x0, y0: (V,) wall start points relative to the pole, m.  area: enclosed area Ω, m².
        F_start, slope: (V,) warping function at each wall's start (m²) and its slope r_n − ψ (m).
        n_gauss: Gauss points per wall of the classical integrals (2 is exact).

    Returns:
        ``(a, C5)``: a (7×7, strain order E, CB, FB, CTS, FTS, W, T; SI) and the 5×5 classical-with-warping
        stiffness C_5 over (E, CB, FB, W, T).
    """
    Khat, c, kg = _wall_split(Kc)
    rn = x0 * cy - y0 * cx

    def points(ng):
        xi, wq = np.polynomial.legendre.leggauss(ng)
        s = ell[:, None] * (1.0 + xi[None, :]) / 2.0
        ds = ell[:, None] * wq[None, :] / 2.0
        x = x0[:, None] + cx[:, None] * s
        y = y0[:, None] + cy[:, None] * s
        Fw = F_start[:, None] + slope[:, None] * s
        rt = x * cx[:, None] + y * cy[:, None]
        bc = lambda v: jnp.broadcast_to(v[:, None], s.shape)  # noqa: E731
        return s, ds, x, y, Fw, rt, bc(cx), bc(cy)

    # --- classical condensation C_5 (eq 10.2)
    s, ds, x, y, Fw, rt, CX, CY = points(n_gauss)
    G = _imposed(x, y, CX, CY, Fw, rt)  # (V, g, 3, 5)
    Lam = jnp.sum(ell / kg)
    dT = jnp.zeros(5).at[4].set(1.0)
    h = (2.0 * area * dT + jnp.einsum("wg,wgam,wa->m", ds, G, c)) / Lam
    C5 = jnp.einsum("wg,wgam,wab,wgbn->mn", ds, G, Khat, G) + Lam * jnp.outer(h, h)
    C5 = 0.5 * (C5 + C5.T)

    # --- transverse shear (eq 10.3): classical sub-blocks over (E, CB, FB, T) = C5 indices (0, 1, 2, 4)
    ic = jnp.array([0, 1, 2, 4])
    C = C5[ic][:, ic]
    Sc = _spd_inverse(C)
    hc = h[ic]
    Ec = Sc[:, 1:3]  # ε' per unit (Q_x, Q_y): F_c' = (0, Q_x, Q_y, 0)

    def flows(xx, yy, cxx, cyy):
        """(∂N_zz/∂z, ∂M_zz/∂z) per unit Q at points (xx, yy) of each wall: (..., 2) each."""
        one, zero = jnp.ones_like(xx), jnp.zeros_like(xx)
        Gc = jnp.stack([jnp.stack([one, xx, yy, zero], -1), jnp.stack([zero, cyy, -cxx, zero], -1),
                        jnp.stack([zero, zero, zero, 2 * one], -1)], -2)  # (..., 3, 4)
        nm = jnp.einsum("wab,w...bm->w...am", Khat, Gc) + c[:, None, :, None] * hc  # rows N_zz, M_zz, M_sz
        return nm[..., 0, :] @ Ec, nm[..., 1, :] @ Ec

    # n at each wall's two ends (linear in s on a straight wall), its exact running integral Φ
    ends_x = jnp.stack([x0, x0 + cx * ell], 1)
    ends_y = jnp.stack([y0, y0 + cy * ell], 1)
    nA_B, _ = flows(ends_x, ends_y, jnp.stack([cx, cx], 1), jnp.stack([cy, cy], 1))  # (V, 2 ends, 2)
    nA, nB = nA_B[:, 0], nA_B[:, 1]
    wall_int = 0.5 * ell[:, None] * (nA + nB)
    Phi_start = jnp.concatenate([jnp.zeros((1, 2)), jnp.cumsum(wall_int, 0)[:-1]], 0)

    s3, ds3, x3, y3, _, _, CX3, CY3 = points(max(n_gauss, N_GAUSS_SHEAR))
    t = s3[..., None]
    Phi = Phi_start[:, None] + t * nA[:, None] + t * t / (2.0 * ell[:, None, None]) * (nB - nA)[:, None]
    dq_open = -Phi  # (V, g, 2)
    closing = jnp.einsum("wg,wgk->k", ds3 / kg[:, None], dq_open) / Lam
    dq = dq_open - closing
    _, nnz = flows(x3, y3, CX3, CY3)  # N_nz = ∂M_zz/∂z per unit Q, (V, g, 2)
    D = jnp.einsum("wg,wgk,wgl->kl", ds3 / kg[:, None], dq, dq) + jnp.einsum(
        "wg,wgk,wgl->kl", ds3 / Ks[:, None], nnz, nnz)
    # resultants of Δq: ∮ (G_cᵀ c + δ_T r_n) Δq ds
    one3, zero3 = jnp.ones_like(x3), jnp.zeros_like(x3)
    Gc3 = jnp.stack([jnp.stack([one3, x3, y3, zero3], -1), jnp.stack([zero3, CY3, -CX3, zero3], -1),
                     jnp.stack([zero3, zero3, zero3, 2 * one3], -1)], -2)  # (V, g, 3, 4)
    weight = jnp.einsum("wgam,wa->wgm", Gc3, c) + (rn[:, None, None] * jnp.array([0.0, 0.0, 0.0, 1.0]))
    GQ = jnp.einsum("wg,wgm,wgk->mk", ds3, weight, dq)  # (4, 2)

    ScGQ = Sc @ GQ
    S = jnp.block([[Sc, -ScGQ], [-ScGQ.T, D + GQ.T @ ScGQ]])
    S = 0.5 * (S + S.T)
    K6 = _spd_inverse(S)  # over (E, CB, FB, T, CTS, FTS)
    order = jnp.array([_E, _CB, _FB, _T, _CTS, _FTS])
    a = jnp.zeros((7, 7)).at[order[:, None], order[None, :]].set(K6)
    modes = jnp.array(_MODES)
    a = a.at[_W, modes].set(C5[3]).at[modes, _W].set(C5[:, 3])
    return 0.5 * (a + a.T), C5


def condense_shear(a):
    """The stiffness with the transverse shear strains condensed out (shear forces zero): a_cc − a_cs a_ss⁻¹ a_sc
    on the other five strains, zeros in the CTS, FTS rows and columns (7×7, SI). For a shear-flow section it is
    the classical-with-warping stiffness C_5 (docs eq 10.4)."""
    s = jnp.array(SHEAR)
    o = jnp.array([_E, _CB, _FB, _W, _T])
    aoo = a[o][:, o]
    aos = a[o][:, s]
    ass = a[s][:, s]
    cond = aoo - aos @ jnp.linalg.solve(ass, aos.T)
    out = jnp.zeros_like(a).at[o[:, None], o[None, :]].set(0.5 * (cond + cond.T))
    return out




def model_stiffness(a, model: str, theory: str):
    """The section stiffness a Galerkin model takes: ``a`` itself, except that a model without the transverse shear
    strains (``unshearable``, ``extension-twist``) takes the shear-condensed :func:`condense_shear` of a
    ``"shear-flow"`` section (transverse shear forces zero, the classical stiffness, docs eq 10.4). Librescu–Song
    sections keep the thesis's kinematic constraint (shear strains zero), so Table 3.2's unshearable column holds."""
    from jaxbeam.structure.galerkin import get_model

    if theory != "shear-flow":
        return a
    strains = {s for s, *_ in get_model(model).strains}
    return a if set(SHEAR) <= strains else condense_shear(a)


__all__ = ["shear_flow_stiffness", "condense_shear", "model_stiffness", "CLASSICAL", "SHEAR", "N_GAUSS_SHEAR"]
