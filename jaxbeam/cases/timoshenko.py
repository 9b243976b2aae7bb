r"""Solid rectangular piezo-laminated Timoshenko beam with proportional feedback (thesis sec. 4.4.1).

A cantilever (clamped at x = 0, free at x = L) of width c made of a laminate with PZT-5H sensor/actuator
layers on its faces; a sensor's voltage drives the opposite actuator, which adds the induced bending
moment :math:`F_{11} = G\bar f(\phi' + s\,u_0'/h_0)` (thesis text after eq 4.49; docs/theory.md §6).

Governing equations (eqs 4.56–4.58, free vibration, :math:`e^{i\omega t}`), x along the span:

.. math::

    A_{11}u_0'' + B_{11}\phi'' = -\omega^2(I_1u_0 + I_2\phi),\qquad
    A_{55}(\phi' + w'') = -\omega^2 I_1 w,

    \Big(B_{11} + \frac{sG\bar f}{h_0}\Big)u_0'' + (D_{11} + G\bar f)\phi'' - A_{55}(\phi + w')
        = -\omega^2(I_3\phi + I_2u_0),

clamped root :math:`u_0 = w = \phi = 0`, free tip (eqs 4.50–4.52 with P = 0, Ē11 = 0)
:math:`N = A_{11}u_0' + B_{11}\phi' = 0`, :math:`Q = A_{55}(\phi + w') = 0`,
:math:`M = B_g u_0' + D_g\phi' = 0`, with :math:`B_g = B_{11} + sG\bar f/h_0`, :math:`D_g = D_{11} + G\bar f`.
For s·G ≠ 0 and B11 ≠ 0 the operator is not self-adjoint (the φ equation gains a u0 coupling that the
u0 equation lacks); both solutions below handle the non-symmetric problem.

Section constants (eqs 2.30–2.33 of the wall laminate times the width c, eq 4.49):

.. math::

    (A_{11}, B_{11}, D_{11}) = c\sum_k \bar Q^{(k)}_{xx}\int (1, n, n^2)\,dn,\quad
    A_{55} = k^2 c\sum_k \bar Q^{(k)}_{xn} t_k,\ k^2 = 5/6,\quad
    (I_1, I_2, I_3) = c\int\rho\,(1, n, n^2)\,dn,

with the plane-stress reduced stiffness (docs/theory.md §6: Q11 of PZT-5H = 68.36 GPa). The feedback constant
(docs/theory.md §6) is :math:`\bar f = c\,e_{31}^2 t_s h_a h_s/\bar\varepsilon_{33}`, :math:`e_{31} = d_{31}Q_{11}`
of the PZT, t_s the sensor thickness and h_a, h_s the distances of the actuator and sensor mid-surfaces
from the laminate mid-plane (both h0 = 0.354 mm for the built-in lay-ups: f̄ = 5.146e-3 N m²).

**Axis mapping to jaxbeam's laminate convention** (:mod:`jaxbeam.structure.laminate`). The laminate's hoop axis s
is the beam's width direction, its span axis z the beam axis x, and n the thickness coordinate, *upward*
(the first ply is the bottom one, n = −h/2). Ply angles are measured from s toward z, so a beam ply with
fibres along the beam axis — "0°" in sec. 4.4.1 — is θ = 90° here, and a "90°" beam ply is θ = 0°.
The beam-axis stiffnesses are the laminate's zz entries ``A[1, 1]``, ``B[1, 1]``, ``D[1, 1]``, and the
transverse shear in the span–thickness plane is ``As[0, 0]`` (zn), i.e. G13 for a beam-0° ply and G23 for
a beam-90° ply.

Two independent solutions of the clamped-free problem:

* ``method="exact"``: the first-order system y' = T(ω) y in the physical state
  y = (u0, N, w, Q, φ, M), non-dimensionalised with the bending wavenumber
  β = (ω² I1/D_g)^{1/4}, propagated exactly by a matrix exponential over K equal segments (multiple
  shooting keeps the determinant well conditioned at high modes); the natural frequencies are the
  roots of the determinant of the boundary/continuity matrix (a transfer-matrix form of eqs 4.56–4.58).
  Roots are bracketed by a sign-change scan (uniform in √ω) and refined by Brent's method in
  numpy/scipy, with ∂F/∂ω at the root by complex step (through ``jax.pure_callback``, so it works under
  ``jit``/``vmap``); then one Newton step is taken in JAX with that slope held fixed, which refines the
  root and gives it the implicit-function derivative dω/dp = −(∂F/∂p)/(∂F/∂ω).
* ``method="galerkin"``: Ritz–Galerkin with the clamped basis ξ·P_k(2ξ − 1) of :mod:`jaxbeam.structure.galerkin`
  (tip conditions natural), eigenvalues of the (possibly non-symmetric) pencil (K, M) via
  ``jnp.linalg.eigvals`` of Lᵀ K⁻¹ L (M = L Lᵀ), which is differentiable.

``shear_deformation=False`` gives the shear-rigid limit A55 → ∞ (φ = −w', rotary inertia kept: a
Rayleigh beam). In that limit every symmetric-lay-up frequency scales exactly as
f_n(G) = f_n(0)√(1 + G f̄/D11); the Timoshenko model departs from the law by up to ~3e-4 (3rd mode),
because raising D_g at fixed A55 raises the shear parameter D_g/(A55 L²). The shear-rigid model
reproduces all six symmetric Analytic values of Tables 4.2–4.4 to their printed rounding; the Timoshenko
model is within 0.06 % of them (docs/theory.md §6: "A55's effect is below 0.06 %").

All quantities SI: m, kg, Pa, N, N m, N m², rad/s (Hz only where the name says so).

References: E. Yildiz, M.Sc. thesis (2015), sec. 4.4.1, eqs 4.46–4.58, Tables 4.1–4.7; docs/theory.md §6.
"""

from __future__ import annotations

import math
from functools import cache, partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass, static_field
from jaxbeam._validation import concrete, require_finite, require_int_at_least, require_positive
from jaxbeam.structure.galerkin import basis_values
from jaxbeam.structure.laminate import Laminate, check_laminate, laminate, laminate_stiffness, ply_interfaces
from jaxbeam.structure.materials import orthotropic, reduced_stiffness

__all__ = [
    "LAYUPS",
    "TimoshenkoBeam",
    "TimoshenkoSection",
    "GRAPHITE_EPOXY_TABLE_4_1",
    "PZT5H_TABLE_4_1",
    "timoshenko_beam",
    "check_timoshenko_beam",
    "section_constants",
    "fbar",
    "d11",
    "e31",
    "feedback_coefficients",
    "galerkin_matrices",
    "frequency_determinant",
    "timoshenko_frequencies",
    "timoshenko_frequencies_hz",
]

# --- materials and lay-ups of Table 4.1 -------------------------------------------------------------------

#: Graphite-epoxy of Table 4.1 (E3, ν13, ν23 are not given and do not enter the plane-stress beam: E3 = E2,
#: ν13 = ν12, ν23 = 0.3 are placeholders that keep the compliance admissible).
GRAPHITE_EPOXY_TABLE_4_1 = orthotropic(
    E1=144.8e9, E2=9.65e9, E3=9.65e9, G12=7.1e9, G13=7.1e9, G23=5.92e9,
    nu12=0.3, nu13=0.3, nu23=0.3, rho=1560.0,
)

#: PZT-5H of Table 4.1 with E = 63 GPa (the printed 6.3 GPa is a typo: Q11 = 68.36 GPa, docs/theory.md §6);
#: G = 24.8 GPa in every plane (docs/theory.md §6 uses it for A55). Treated as in-plane isotropic.
PZT5H_TABLE_4_1 = orthotropic(
    E1=63e9, E2=63e9, E3=63e9, G12=24.8e9, G13=24.8e9, G23=24.8e9,
    nu12=0.28, nu13=0.28, nu23=0.28, rho=7600.0,
)

PZT5H_D31 = -166e-12  # m/V (= C/N), Table 4.1
PZT5H_EPS33 = 1.593e-8  # F/m, Table 4.1 (ε̄33)
HOST_PLY = 0.127e-3  # m
PZT_PLY = 0.2e-3  # m
WIDTH = 0.0254  # m
LENGTH = 0.254  # m

#: Built-in lay-ups, listed **top to bottom** in the thesis's beam angles (Figure 4.2; docs/theory.md §6).
LAYUPS: dict[str, tuple[str, ...]] = {
    "symmetric": ("PZT", "0", "90", "90", "0", "PZT"),
    "nonsymmetric": ("PZT", "0", "90", "0", "90", "PZT"),
}

# beam angle (from the beam axis) -> jaxbeam laminate angle (from the hoop/width axis), degrees
_BEAM_TO_LAMINATE_DEG = {"0": 90.0, "90": 0.0, "PZT": 90.0}


@pytree_dataclass
class TimoshenkoBeam:
    """A solid rectangular piezo-laminated cantilever (sec. 4.4.1).

    Attributes:
        laminate: the ply stack, **bottom (n = −h/2) to top**, angles in jaxbeam's convention (from the
            width axis toward the beam axis: beam-0° plies are θ = 90°). Leaves shape ``(n_plies,)``.
        width: c, m.
        length: L, m.
        d31: piezoelectric strain constant of the sensor/actuator plies, m/V.
        eps33: permittivity ε̄33 of the sensor ply, F/m.
        sensor_ply, actuator_ply: indices (into ``laminate``, bottom = 0) of the sensor and actuator
            plies (static).
    """

    laminate: Laminate
    width: jax.Array
    length: jax.Array
    d31: jax.Array
    eps33: jax.Array
    sensor_ply: int = static_field()
    actuator_ply: int = static_field()


@pytree_dataclass
class TimoshenkoSection:
    """Section constants of the beam (eqs 4.49, 2.30–2.33 × width), SI.

    A11 (N), B11 (N m), D11 (N m²), A55 (N, includes k² = 5/6), I1 (kg/m), I2 (kg), I3 (kg m),
    fbar (N m², feedback constant f̄), h0 (m, actuator mid-surface distance used in s u0'/h0).
    """

    A11: jax.Array
    B11: jax.Array
    D11: jax.Array
    A55: jax.Array
    I1: jax.Array
    I2: jax.Array
    I3: jax.Array
    fbar: jax.Array
    h0: jax.Array


def timoshenko_beam(
    layup: str = "symmetric",
    *,
    host_ply_thickness=HOST_PLY,
    pzt_thickness=PZT_PLY,
    width=WIDTH,
    length=LENGTH,
    d31=PZT5H_D31,
    eps33=PZT5H_EPS33,
    host=GRAPHITE_EPOXY_TABLE_4_1,
    pzt=PZT5H_TABLE_4_1,
) -> TimoshenkoBeam:
    """A built-in lay-up of sec. 4.4.1 (Table 4.1 data): ``"symmetric"`` [PZT/0/90/90/0/PZT] or
    ``"nonsymmetric"`` [PZT/0/90/0/90/PZT] (top to bottom), host plies 0.127 mm, PZT-5H 0.2 mm.

    The top PZT ply is the actuator and the bottom one the sensor; with h_a = h_s = h0 the placement only
    matters through the sign s of :func:`timoshenko_frequencies`. Thicknesses (m), width and length (m),
    d31 (m/V), eps33 (F/m) may be JAX values to differentiate with respect to them; ``host_ply_thickness``
    may be one value or four (bottom to top).
    """
    if layup not in LAYUPS:
        raise ValueError(f"unknown layup {layup!r}; choose one of {sorted(LAYUPS)}")
    top_to_bottom = LAYUPS[layup]
    plies = top_to_bottom[::-1]  # bottom to top
    host_t = jnp.asarray(host_ply_thickness, jnp.float64)
    n_host = sum(p != "PZT" for p in plies)
    if host_t.ndim == 0:
        host_t = jnp.full((n_host,), host_t)
    if host_t.shape != (n_host,):
        raise ValueError(
            f"host_ply_thickness must be one value or {n_host} (bottom to top), got shape {host_t.shape}"
        )
    require_positive("host_ply_thickness", host_t, "m")
    require_positive("pzt_thickness", pzt_thickness, "m")
    t_pzt = jnp.asarray(pzt_thickness, jnp.float64)
    thick, k = [], 0
    for p in plies:
        if p == "PZT":
            thick.append(t_pzt)
        else:
            thick.append(host_t[k])
            k += 1
    mats = [pzt if p == "PZT" else host for p in plies]
    lam = laminate([_BEAM_TO_LAMINATE_DEG[p] for p in plies], jnp.stack(thick), mats)
    return _make_beam(lam, width, length, d31, eps33, sensor_ply=0, actuator_ply=len(plies) - 1)


def _make_beam(lam, width, length, d31, eps33, *, sensor_ply, actuator_ply) -> TimoshenkoBeam:
    beam = TimoshenkoBeam(
        laminate=lam,
        width=jnp.asarray(width, jnp.float64),
        length=jnp.asarray(length, jnp.float64),
        d31=jnp.asarray(d31, jnp.float64),
        eps33=jnp.asarray(eps33, jnp.float64),
        sensor_ply=sensor_ply,
        actuator_ply=actuator_ply,
    )
    check_timoshenko_beam(beam)
    return beam


def check_timoshenko_beam(beam: TimoshenkoBeam) -> None:
    """Raise ``ValueError`` naming the offending value (tracers are skipped)."""
    if not isinstance(beam, TimoshenkoBeam):
        raise ValueError(f"beam must be a TimoshenkoBeam, got {type(beam).__name__}")
    check_laminate(beam.laminate)
    require_positive("width", beam.width, "m")
    require_positive("length", beam.length, "m")
    require_positive("eps33", beam.eps33, "F/m")
    require_finite("d31", beam.d31)
    n = beam.laminate.n_plies
    for name in ("sensor_ply", "actuator_ply"):
        idx = getattr(beam, name)
        if isinstance(idx, bool) or not isinstance(idx, (int, np.integer)) or not 0 <= idx < n:
            raise ValueError(f"{name}={idx!r} must be a ply index in 0..{n - 1}")


# --- section constants ---------------------------------------------------------------------------------


def e31(beam: TimoshenkoBeam) -> jax.Array:
    """Piezoelectric stress constant e31 = d31 Q11 of the actuator ply, C/m² (docs/theory.md §6: −11.35)."""
    mat = jax.tree.map(lambda v: v[beam.actuator_ply], beam.laminate.material)
    Q, _ = reduced_stiffness(mat)
    return beam.d31 * Q[0, 0]


@jax.jit
def section_constants(beam: TimoshenkoBeam) -> TimoshenkoSection:
    """A11, B11, D11, A55, I1, I2, I3 (eqs 2.30–2.33, 4.49, times the width) and f̄, h0 (docs/theory.md §6)."""
    ls = laminate_stiffness(beam.laminate)
    c = beam.width
    n = ply_interfaces(beam.laminate)
    mid = 0.5 * (n[:-1] + n[1:])
    h_s = jnp.abs(mid[beam.sensor_ply])
    h_a = jnp.abs(mid[beam.actuator_ply])
    t_s = beam.laminate.thicknesses[beam.sensor_ply]
    fb = c * e31(beam) ** 2 * t_s * h_a * h_s / beam.eps33
    return TimoshenkoSection(
        A11=c * ls.A[1, 1], B11=c * ls.B[1, 1], D11=c * ls.D[1, 1], A55=c * ls.As[0, 0],
        I1=c * ls.m0, I2=c * ls.m1, I3=c * ls.m2, fbar=fb, h0=h_a,
    )


def fbar(beam: TimoshenkoBeam) -> jax.Array:
    """Feedback constant f̄ = c e31² t_s h_a h_s / ε̄33, N m² (5.146e-3 for the built-in beams)."""
    return section_constants(beam).fbar


def d11(beam: TimoshenkoBeam) -> jax.Array:
    """Bending stiffness D11 = c Σ Q̄_xx ∫ n² dn, N m² (D11/f̄ = 24.30 symmetric, 21.55 non-symmetric)."""
    return section_constants(beam).D11


def feedback_coefficients(sec: TimoshenkoSection, gain, sign: float = 1.0) -> tuple[jax.Array, jax.Array]:
    """(B_g, D_g) = (B11 + s G f̄/h0, D11 + G f̄): the u0'' and φ'' coefficients of eq 4.58 / tip moment."""
    G = jnp.asarray(gain, jnp.float64)
    return sec.B11 + sign * G * sec.fbar / sec.h0, sec.D11 + G * sec.fbar


# --- input checks for the solvers --------------------------------------------------------------------

METHODS = ("exact", "galerkin")


def _check_solver_args(beam, gain, n_modes, method, sign, n_terms, shear_deformation):
    check_timoshenko_beam(beam)
    require_int_at_least("n_modes", n_modes, 1)
    require_int_at_least("n_terms", n_terms, 1)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {list(METHODS)}")
    if isinstance(sign, bool) or sign not in (-1, 0, 1):
        raise ValueError(f"sign={sign!r} must be +1, -1 or 0 (the sign s of F11 = G fbar (phi' + s u0'/h0))")
    if not isinstance(shear_deformation, bool):
        raise ValueError(f"shear_deformation={shear_deformation!r} must be True or False")
    g = concrete(gain)
    leaves_concrete = all(concrete(v) is not None for v in jax.tree.leaves(beam))
    if g is not None and g.shape != ():
        raise ValueError(f"gain must be a scalar, got shape {g.shape}")
    if g is not None and leaves_concrete:
        require_finite("gain", g)
        sec = section_constants(beam)
        Bg, Dg = feedback_coefficients(sec, g, sign)
        det = float(sec.A11 * Dg - sec.B11 * Bg)
        if not (float(Dg) > 0 and det > 0):
            # D_g > 0 needs G > −D11/f̄; A11 D_g − B11 B_g = (A11 D11 − B11²) + G f̄ (A11 − s B11/h0) > 0
            A11, B11, D11, fb, h0 = (float(v) for v in (sec.A11, sec.B11, sec.D11, sec.fbar, sec.h0))
            bounds = [-D11 / fb]
            slope = fb * (A11 - sign * B11 / h0)
            if slope > 0:
                bounds.append(-(A11 * D11 - B11**2) / slope)
            raise ValueError(
                f"gain={g.item()!r} makes the bending stiffness D11 + G fbar = {float(Dg)!r} N m^2 or "
                f"A11 D_g - B11 B_g = {det!r} N^2 m^2 non-positive (the beam loses stability); with "
                f"sign={sign!r} the gain must exceed {max(bounds)!r}"
            )
    if method == "galerkin" and n_terms < n_modes:
        raise ValueError(f"n_terms={n_terms!r} must be >= n_modes={n_modes!r} for the Galerkin solution")


# --- exact solution: transfer matrix / multiple shooting --------------------------------------------


def _state_matrix(xp, omega, p, shear: bool):
    """Non-dimensional system matrix T̂ (…, 6, 6) of dŷ/dx = T̂ ŷ, x = β z, and β (…,).

    State ŷ = (β u0, N/(D_g β²), β w, Q/(D_g β²), φ, M/(D_g β)) of y = (u0, N, w, Q, φ, M), from
    eqs 4.56–4.58 written as u0' = c_uN N + c_uM M, φ' = c_φN N + c_φM M (inverse of
    [[A11, B11], [B_g, D_g]]), w' = Q/A55 − φ, N' = −ω²(I1 u0 + I2 φ), Q' = −ω² I1 w,
    M' = Q − ω²(I3 φ + I2 u0). ``p`` = (A11, B11, Bg, Dg, A55, I1, I2, I3). Works with numpy or jnp.
    """
    A11, B11, Bg, Dg, A55, I1, I2, I3 = p
    w2 = omega * omega
    beta = (w2 * I1 / Dg) ** 0.25
    det = A11 * Dg - B11 * Bg
    c_uN, c_uM, c_pN, c_pM = Dg / det, -B11 / det, -Bg / det, A11 / det
    cs = 1.0 / A55 if shear else 0.0
    b2, b3, b4 = beta**2, beta**3, beta**4
    z = xp.zeros_like(beta)
    one = z + 1.0
    rows = [
        [z, c_uN * Dg * b2, z, z, z, c_uM * Dg * beta],
        [-w2 * I1 / (Dg * b4), z, z, z, -w2 * I2 / (Dg * b3), z],
        [z, z, z, cs * Dg * b2 + z, -one, z],
        [z, z, -w2 * I1 / (Dg * b4), z, z, z],
        [z, c_pN * Dg * beta, z, z, z, c_pM * Dg + z],
        [-w2 * I2 / (Dg * b3), z, z, one, -w2 * I3 / (Dg * b2), z],
    ]
    T = xp.stack([xp.stack([xp.asarray(v) + z for v in r], axis=-1) for r in rows], axis=-2)
    return T, beta


def _shooting_matrix(xp, Phi, n_seg: int):
    """(6K × 6K) matrix of root BCs (u0 = w = φ = 0), continuity ŷ_{i+1} = Φ ŷ_i, tip BCs (N = Q = M = 0)."""
    batch = Phi.shape[:-2]
    eye = xp.broadcast_to(xp.eye(6), batch + (6, 6))
    zero6 = xp.zeros(batch + (6, 6))
    root = xp.broadcast_to(xp.eye(6)[np.array([0, 2, 4])], batch + (3, 6))
    tip = Phi[..., np.array([1, 3, 5]), :]
    z3 = xp.zeros(batch + (3, 6))
    rows = [[root] + [z3] * (n_seg - 1)]
    for i in range(1, n_seg):
        rows.append([zero6] * (i - 1) + [Phi, -eye] + [zero6] * (n_seg - i - 1))
    rows.append([z3] * (n_seg - 1) + [tip])
    return xp.concatenate([xp.concatenate(r, axis=-1) for r in rows], axis=-2)


def _n_segments(n_modes: int) -> int:
    # the bending wavenumber of mode n is β L ≈ (n − 1/2) π: segments of β L / K ≲ 2.5 keep Φ's growth small
    return max(2, math.ceil((n_modes + 1) * math.pi / 2.5))


def _params(sec: TimoshenkoSection, gain, sign):
    Bg, Dg = feedback_coefficients(sec, gain, sign)
    return (sec.A11, sec.B11, Bg, Dg, sec.A55, sec.I1, sec.I2, sec.I3)


def frequency_determinant(omega, sec: TimoshenkoSection, gain, length, *, sign: float = 1.0,
                          shear_deformation: bool = True, n_segments: int = 4) -> jax.Array:
    """The frequency function F(ω) whose roots are the natural frequencies (rad/s), in JAX.

    F is the determinant of the multiple-shooting matrix of :func:`_shooting_matrix` with
    Φ = exp(T̂ βL/K); it is an entire function of ω (its sign is meaningful, its scale is not).
    """
    p = _params(sec, gain, sign)
    T, beta = _state_matrix(jnp, jnp.asarray(omega, jnp.float64), p, shear_deformation)
    Phi = _expm(T * (beta * length / n_segments))
    return jnp.linalg.det(_shooting_matrix(jnp, Phi, n_segments))


_EXPM_TAYLOR_ORDER = 14
_EXPM_MAX_SQUARINGS = 24


def _expm(A: jax.Array) -> jax.Array:
    """Matrix exponential by scaling and squaring with a Taylor polynomial (small dense A), in JAX.

    The number of squarings s (‖A‖/2^s ≤ 1/4, from a stop-gradient norm) is dynamic but the loop is
    fixed-length with ``where`` selection, so the function is plain matmuls: cheap to compile and
    differentiable to any order. The truncation error (1/4)^15/15! is far below float64 rounding.
    """
    norm = jnp.max(jnp.sum(jnp.abs(jax.lax.stop_gradient(A)), axis=-1))
    s = jnp.clip(jnp.ceil(jnp.log2(jnp.maximum(norm, 1e-300) * 4.0)), 0, _EXPM_MAX_SQUARINGS)
    X = A / (2.0**s)
    eye = jnp.eye(A.shape[-1], dtype=A.dtype)

    def horner(i, E):  # I + X/1 (I + X/2 (I + … X/N)), k = N … 1
        return eye + (X @ E) / (_EXPM_TAYLOR_ORDER - i)

    E = jax.lax.fori_loop(0, _EXPM_TAYLOR_ORDER, horner, eye)

    def square(k, E):
        return jnp.where(k < s, E @ E, E)

    return jax.lax.fori_loop(0, _EXPM_MAX_SQUARINGS, square, E)


def _np_expm(A: np.ndarray) -> np.ndarray:
    """Batched numpy version of :func:`_expm` (same Taylor scaling and squaring; real or complex A)."""
    norm = float(np.max(np.sum(np.abs(A), axis=-1))) if A.size else 0.0
    s = int(min(max(math.ceil(math.log2(max(norm, 1e-300) * 4.0)), 0), _EXPM_MAX_SQUARINGS))
    X = A / 2.0**s
    eye = np.eye(A.shape[-1])
    E = np.broadcast_to(eye, A.shape).astype(A.dtype)
    for k in range(_EXPM_TAYLOR_ORDER, 0, -1):
        E = eye + (X @ E) / k
    for _ in range(s):
        E = E @ E
    return E


def _np_determinant(omegas, p, length, shear, n_seg):
    omegas = np.asarray(omegas)
    T, beta = _state_matrix(np, omegas.astype(np.result_type(omegas, np.float64)), p, shear)
    Phi = _np_expm(T * (beta * length / n_seg)[..., None, None])
    return np.linalg.det(_shooting_matrix(np, Phi, n_seg))


def _bracket_roots(p, length, n_modes: int, shear: bool, n_seg: int) -> np.ndarray:
    """The lowest ``n_modes`` roots of F(ω) by a sign-change scan uniform in √ω, refined by Brent (numpy)."""
    from scipy.optimize import brentq

    p = tuple(float(v) for v in p)
    L = float(length)
    A11, B11, Bg, Dg, A55, I1, I2, I3 = p
    # bending roots are spaced by Δ(βL) ≈ π, i.e. Δ√ω ≈ π / (L (I1/D)^{1/4}); scan 48 points per spacing
    reduced = Dg - B11 * Bg / A11  # bending stiffness with the axial force released (> 0, checked)
    d_eff = min(Dg, reduced)
    spacing = math.pi / (L * (I1 / d_eff) ** 0.25)
    du = spacing / 48.0
    f = lambda w: float(_np_determinant(np.array([w]), p, L, shear, n_seg)[0])  # noqa: E731
    roots: list[float] = []
    u_lo = 0.02 * spacing
    chunk = 256
    for _ in range(400):
        u = u_lo + du * np.arange(chunk + 1)
        w = u * u
        d = _np_determinant(w, p, L, shear, n_seg)
        s = np.sign(d)
        for i in np.nonzero(s[:-1] * s[1:] < 0)[0]:
            roots.append(brentq(f, w[i], w[i + 1], xtol=1e-14 * w[i], rtol=4 * np.finfo(float).eps, maxiter=200))
            if len(roots) == n_modes:
                return np.array(roots)
        u_lo = u[-1]
    raise RuntimeError(f"found only {len(roots)} of {n_modes} roots of the frequency equation")


def _exact_frequencies(sec: TimoshenkoSection, gain, length, n_modes: int, sign: float, shear: bool):
    n_seg = _n_segments(n_modes)
    p = _params(sec, gain, sign)
    p_const = jax.lax.stop_gradient(jnp.stack([jnp.asarray(v, jnp.float64) for v in p]))
    L_const = jax.lax.stop_gradient(jnp.asarray(length, jnp.float64))

    def host(pv, Lv):
        pv, Lv = np.asarray(pv), float(np.asarray(Lv))
        roots = _bracket_roots(pv, Lv, n_modes, shear, n_seg)
        # dF/dω at the roots by complex step (F is analytic in ω): exact to rounding, no cancellation
        h = 1e-30 * roots
        slopes = np.imag(_np_determinant(roots + 1j * h, tuple(pv), Lv, shear, n_seg)) / h
        return np.stack([roots, slopes], axis=-1).astype(np.float64)

    out = jax.pure_callback(
        host, jax.ShapeDtypeStruct((n_modes, 2), jnp.float64), p_const, L_const, vmap_method="sequential"
    )
    out = jax.lax.stop_gradient(out)
    w0, slope = out[:, 0], out[:, 1]
    kw = dict(sign=sign, shear_deformation=shear, n_segments=n_seg)

    def newton(w, dF):
        # One Newton step from the bracketed root with the slope ∂F/∂ω held fixed: the value is the
        # root refined in JAX, and the derivative of the returned root is the implicit-function one,
        # dω/dp = −(∂F/∂p)/(∂F/∂ω).
        return w - frequency_determinant(w, sec, gain, length, **kw) / dF

    return jax.vmap(newton)(w0, slope)


# --- Galerkin solution --------------------------------------------------------------------------------


@cache
def _basis_integrals(n: int, order_a: int, order_b: int):
    """∫_0^1 N_a^{(p)} N_b^{(q)ᵀ} dξ for p, q ∈ {0, 1, 2}: array (3, 3, n, n), bases ξ^r P_k(2ξ − 1)."""
    xq, wq = np.polynomial.legendre.leggauss(n + 4)
    xq, wq = 0.5 * (xq + 1.0), 0.5 * wq
    va = [basis_values(n, order_a, xq, d) for d in range(3)]
    vb = [basis_values(n, order_b, xq, d) for d in range(3)]
    return np.array([[(va[p] * wq) @ vb[q].T for q in range(3)] for p in range(3)])


def galerkin_matrices(sec: TimoshenkoSection, gain, length, n_terms: int, *, sign: float = 1.0,
                      shear_deformation: bool = True) -> tuple[jax.Array, jax.Array]:
    """Galerkin (M, K) of eqs 4.56–4.58 (weak form; tip conditions 4.50–4.52 natural).

    Timoshenko: unknowns (u0, w, φ), each n_terms functions ξ·P_k(2ξ − 1);

    .. math::

        K = \\int_0^L \\begin{bmatrix} A_{11}N'N'^T & 0 & B_{11}N'N'^T\\\\
              0 & A_{55}N'N'^T & A_{55}N'N^T\\\\
              B_gN'N'^T & A_{55}NN'^T & D_gN'N'^T + A_{55}NN^T\\end{bmatrix}dx,\\quad
        M = \\int_0^L \\begin{bmatrix} I_1NN^T & 0 & I_2NN^T\\\\ 0 & I_1NN^T & 0\\\\
              I_2NN^T & 0 & I_3NN^T\\end{bmatrix}dx.

    Shear-rigid (φ = −w'): unknowns (u0, w) with w in ξ²·P_k(2ξ − 1). K is non-symmetric when
    s·G ≠ 0 (B_g ≠ B11). Units: q dimensionless (fields = Nᵀq in m or rad).
    """
    require_int_at_least("n_terms", n_terms, 1)
    A11, B11, Bg, Dg, A55, I1, I2, I3 = _params(sec, gain, sign)
    L = jnp.asarray(length, jnp.float64)
    if shear_deformation:
        P = jnp.asarray(_basis_integrals(n_terms, 1, 1))
        N00, N11, N01, N10 = P[0, 0], P[1, 1], P[0, 1], P[1, 0]
        Z = jnp.zeros_like(N00)
        K = jnp.block([
            [A11 * N11 / L, Z, B11 * N11 / L],
            [Z, A55 * N11 / L, A55 * N10],
            [Bg * N11 / L, A55 * N01, Dg * N11 / L + A55 * L * N00],
        ])
        M = L * jnp.block([
            [I1 * N00, Z, I2 * N00],
            [Z, I1 * N00, Z],
            [I2 * N00, Z, I3 * N00],
        ])
        return M, K
    Puu = jnp.asarray(_basis_integrals(n_terms, 1, 1))
    Puw = jnp.asarray(_basis_integrals(n_terms, 1, 2))
    Pww = jnp.asarray(_basis_integrals(n_terms, 2, 2))
    K = jnp.block([
        [A11 * Puu[1, 1] / L, -B11 * Puw[1, 2] / L**2],
        [-Bg * Puw[1, 2].T / L**2, Dg * Pww[2, 2] / L**3],
    ])
    M = jnp.block([
        [I1 * L * Puu[0, 0], -I2 * Puw[0, 1]],
        [-I2 * Puw[0, 1].T, I1 * L * Pww[0, 0] + I3 * Pww[1, 1] / L],
    ])
    return M, K


def _galerkin_frequencies(sec, gain, length, n_modes, sign, shear, n_terms):
    M, K = galerkin_matrices(sec, gain, length, n_terms, sign=sign, shear_deformation=shear)
    d = 1.0 / jnp.sqrt(jnp.diagonal(M))  # Jacobi scaling balances the u0, w, φ blocks
    M = d[:, None] * M * d[None, :]
    K = d[:, None] * K * d[None, :]
    Lm = jnp.linalg.cholesky(0.5 * (M + M.T))
    A = Lm.T @ jnp.linalg.solve(K, Lm)  # similar to K⁻¹M: eigenvalues μ = 1/ω², largest first
    mu = jnp.linalg.eigvals(A)
    mu_r = jnp.sort(jnp.real(mu))[::-1][:n_modes]
    return jnp.sqrt(1.0 / mu_r)


# --- public entry points --------------------------------------------------------------------------------


@partial(jax.jit, static_argnames=("n_modes", "method", "sign", "n_terms", "shear_deformation"))
def _solve(sec, gain, length, n_modes, method, sign, n_terms, shear_deformation):
    if method == "exact":
        return _exact_frequencies(sec, gain, length, n_modes, float(sign), shear_deformation)
    return _galerkin_frequencies(sec, gain, length, n_modes, float(sign), shear_deformation, n_terms)


def timoshenko_frequencies(
    beam: TimoshenkoBeam,
    gain=0.0,
    n_modes: int = 3,
    method: str = "exact",
    *,
    sign: int = 1,
    n_terms: int = 20,
    shear_deformation: bool = True,
) -> jax.Array:
    """Lowest ``n_modes`` natural frequencies ω_n (rad/s, ascending) of the clamped-free beam.

    Args:
        beam: a :class:`TimoshenkoBeam` (e.g. :func:`timoshenko_beam`).
        gain: proportional feedback gain G (dimensionless, scalar; may be traced).
        n_modes: number of frequencies (static, ≥ 1).
        method: ``"exact"`` (transfer-matrix determinant, eqs 4.56–4.58) or ``"galerkin"``.
        sign: s in F11 = G f̄ (φ' + s u0'/h0): +1 reproduces the thesis's Analytic/DTM columns,
            −1 Ref. [21] (docs/theory.md §6); 0 drops the u0 term.
        n_terms: Galerkin functions per field (static; ignored by ``"exact"``).
        shear_deformation: False for the shear-rigid (A55 → ∞) limit.

    Differentiable (``jax.grad``, ``jax.jacfwd``) with respect to ``gain`` and every array leaf of
    ``beam`` (ply thicknesses, material constants, d31, ε̄33, width, length); jit-compiled.
    The modes are the lowest of the coupled system (axial modes included, above ~4 kHz here).
    """
    _check_solver_args(beam, gain, n_modes, method, sign, n_terms, shear_deformation)
    # The section constants have their own jit (shared by every solver variant: compiling the laminate
    # chain into each variant would cost about a second apiece on a small CPU).
    sec = section_constants(beam)
    return _solve(sec, jnp.asarray(gain, jnp.float64), beam.length, n_modes, method, int(sign), int(n_terms),
                  shear_deformation)


def timoshenko_frequencies_hz(beam: TimoshenkoBeam, gain=0.0, n_modes: int = 3, method: str = "exact",
                              **kwargs) -> jax.Array:
    """:func:`timoshenko_frequencies` in Hz (f = ω/2π), the unit of Tables 4.2–4.7 (docs/theory.md §6)."""
    return timoshenko_frequencies(beam, gain, n_modes, method, **kwargs) / (2.0 * jnp.pi)
