r"""Static tip-load response (:mod:`jaxbeam.dynamics.static`, ``jaxbeam static``) against exact solutions.

**The exact solution of the uniform clamped-free beam** (used by every comparison below; :func:`exact_cantilever`).
The Galerkin models discretise the strain energy ½∫ εᵀ a ε dz with ε = (E, CB, FB, CTS, FTS, W, T) =
(w0', θy', θx', u0' + θy, v0' + θx, −φ'', φ') and the tip load's virtual work
F_x δu0 + F_y δv0 + F_z δw0 + m_z δφ + m_x δθx + m_y δθy at z = L (m_x, m_y, m_z conjugate to θx, θy, φ). With the
generalized stress resultants F = a ε, the Euler–Lagrange equations and natural tip conditions of the *same*
functional are (δu0: F_CTS' = 0; δθy: F_CB' = F_CTS; δv0, δθx likewise; δw0: F_E' = 0; δφ: (F_T + F_W')' = 0 and
F_W(L) = 0, from ∫ −F_W δφ'' = −[F_W δφ'] + ∫ F_W' δφ'):

.. math::

    F_E = F_z,\quad F_{CTS} = F_x,\quad F_{FTS} = F_y,\quad F_{CB} = m_y + F_x (z - L),\quad
    F_{FB} = m_x + F_y (z - L),\quad F_T + F_W' = m_z,\quad F_W(L) = 0 .

So all resultants but the torque split F_T / F_W' are statically determinate and linear in z. Take a section whose
warping strain W couples with no other strain (a_{6j} = 0, j ≠ 6: true for the doubly symmetric boxes here; the
test asserts it), let s be the model's other strains, A = a_ss, S = A⁻¹ and F_c(z) = g0 + g1 z the resultants
above with F_T = m_z. With F_W = a66 W = −a66 θ', θ = φ' = ε_T and F_T = m_z + a66 θ'':

.. math::

    \varepsilon = S F = S F_c + S_{:T}\, a_{66}\,\theta'',\qquad
    \theta - c^2 \theta'' = \theta_p(z) = S_{T:} F_c(z),\quad c^2 = S_{TT}\, a_{66},\ k = 1/c,

with θ_p linear. Restrained warping at the root (the basis clamps φ and φ': θ(0) = 0) and F_W(L) = 0 (θ'(L) = 0)
give θ = θ_p + C1 e^{−kz} + C2 e^{−k(L−z)} with [[1, e^{−kL}], [−k e^{−kL}, k]] (C1, C2) = (−θ_p(0), −θ_p'),
and ε(z) = S F_c(z) + (S_{:T}/S_TT) h(z), h = C1 e^{−kz} + C2 e^{−k(L−z)} (the decaying exponentials keep it
free of cancellation at any kL). Integrating once from the clamped root (all fields zero there),
θy = ∫CB, θx = ∫FB, w0 = ∫E, φ = ∫T, and twice for u0 = ∫(CTS − θy), v0 = ∫(FTS − θx): polynomials in z
plus ∫h = C1(1 − e^{−kz})/k + C2(e^{−k(L−z)} − e^{−kL})/k and its integral. Special cases: the isotropic
Timoshenko cantilever v(L) = P L³/(3 a33) + P L/a55; uniform torque on an uncoupled section
φ(L) = (T/GJ)(L − tanh(kL)/k), k² = GJ/EΓ = a77/a66.

A model's stiffness is :func:`jaxbeam.structure.shear_flow.model_stiffness` of the section's (the shear-flow
section's shear-condensed classical stiffness for models without transverse shear strains).

**Convergence.** The polynomial basis spans the exact bending solution (cubic) from n_terms = 3 on, so the bending
cases are exact to rounding there (measured 3e-14). The warping boundary layer e^{−kz} is not polynomial: with
kL = 4 the tip twist of the isotropic box is off by 9.9e-5 / 9.6e-8 / 2.8e-11 / 5e-15 at n_terms = 4 / 6 / 8 / 10,
so the warping cases use beams with kL = 4 (L = 4/k, stubby beams: the comparison is of the discretisation with the
exact solution of its own equations) and n_terms = 8 (tip errors ≤ 1e-10 in every case here, span fields ≤ 5e-7
of their largest value). A slender beam converges slowly: the same isotropic box at L = 1.2 m (kL = 103) is still
2.1e-3 off at n_terms = 10 and 8e-5 at 16.
"""

from functools import cache

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxbeam
from jaxbeam.cli.main import main
from jaxbeam.dynamics.static import (
    TIP_COMPONENTS,
    StaticResponse,
    TipLoad,
    static_model,
    static_response,
    static_span,
    tip_twist,
    twist_couplings,
)
from jaxbeam.structure.discretisation import Discretisation, section_stiffness
from jaxbeam.structure.galerkin import basis_values, get_model
from jaxbeam.structure.materials import get_material
from jaxbeam.structure.shear_flow import model_stiffness

THEORIES = ("librescu-song", "shear-flow")
#: the default run checks the new theory; the thesis's (same solver, another 7×7 a) runs in CI's slow phase
THEORY_PARAMS = (pytest.param("librescu-song", marks=pytest.mark.slow), "shear-flow")
_E, _CB, _FB, _CTS, _FTS, _W, _T = range(7)
#: Galerkin terms of the warping cases (kL = 4): errors ≤ 3e-10 against the exact solution
N_WARP = 8


# --- the exact solution (module docstring) -------------------------------------------------------------


def exact_cantilever(a, model: str, load: TipLoad, L: float, z) -> dict[str, np.ndarray]:
    """The fields (u0, v0, w0, φ, θx, θy)(z) of the model's uniform clamped-free beam under a tip load (exact,
    module docstring); ``a`` the 7×7 stiffness the model takes. Only the model's fields are returned."""
    strains = {s for s, *_ in get_model(model).strains}
    z = np.atleast_1d(np.asarray(z, np.float64))
    s = [i for i in sorted(strains) if i != _W]
    S = np.linalg.inv(a[np.ix_(s, s)])
    pos = {i: k for k, i in enumerate(s)}
    fx, fy, fz, mz, mx, my = (float(v) for v in np.asarray(load.vector()))
    g0, g1 = np.zeros(len(s)), np.zeros(len(s))
    for idx, v0, v1 in ((_E, fz, 0.0), (_CTS, fx, 0.0), (_FTS, fy, 0.0), (_CB, my - fx * L, fx),
                        (_FB, mx - fy * L, fy), (_T, mz, 0.0)):
        if idx in pos:
            g0[pos[idx]], g1[pos[idx]] = v0, v1
        else:
            assert v0 == 0 and v1 == 0, "a load on a strain the model lacks"
    H1 = H2 = np.zeros_like(z)
    sT = np.zeros(len(s))
    if _W in strains:
        others = np.array(s)
        assert np.all(np.abs(a[_W, others]) <= 1e-10 * np.sqrt(a[_W, _W] * np.diag(a)[others])), "W couples"
        t = pos[_T]
        k = 1.0 / np.sqrt(S[t, t] * a[_W, _W])
        e = np.exp(-k * L)
        C1, C2 = np.linalg.solve(np.array([[1.0, e], [-k * e, k]]), -np.array([S[t] @ g0, S[t] @ g1]))
        ez, eLz = np.exp(-k * z), np.exp(-k * (L - z))
        H1 = (C1 * (1 - ez) + C2 * (eLz - e)) / k  # ∫0^z h
        H2 = (C1 * (z - (1 - ez) / k) + C2 * ((eLz - e) / k - z * e)) / k  # ∫0^z ∫ h
        sT = S[:, t] / S[t, t]
    one = np.outer(S @ g0, z) + np.outer(S @ g1, z**2 / 2) + np.outer(sT, H1)  # ∫ ε
    two = np.outer(S @ g0, z**2 / 2) + np.outer(S @ g1, z**3 / 6) + np.outer(sT, H2)  # ∫∫ ε
    out = {}
    for name, idx in (("w0", _E), ("phi", _T), ("theta_y", _CB), ("theta_x", _FB)):
        if idx in pos:
            out[name] = one[pos[idx]]
    if _CTS in pos:
        out["u0"] = one[pos[_CTS]] - two[pos[_CB]]
    if _FTS in pos:
        out["v0"] = one[pos[_FTS]] - two[pos[_FB]]
    return out


# --- shared designs (one section, one compilation per discretisation) ----------------------------------


ALU = dict(E=70e9, nu=0.3, rho=2700.0)
GRAPHITE = get_material("graphite-epoxy-table-3.1")
WIDTH, DEPTH, WALL = 0.1, 0.05, 1e-3  # m, mid-line box and wall thickness


def isotropic_box(length):
    return jaxbeam.box_beam(WIDTH, DEPTH, jaxbeam.laminate([0.0], WALL, jaxbeam.isotropic(**ALU)), length)


def cus_box(length, theta=60.0):
    """[θ]6 on every wall (CUS): extension–twist coupling a17."""
    return jaxbeam.box_beam(WIDTH, DEPTH, jaxbeam.laminate([theta] * 6, WALL / 6, GRAPHITE), length)


def wall_box(length, angles=(60.0, 60.0, -60.0, -60.0)):
    """[θ_i]6 on wall i (right web, top, left web, bottom); the default is CAS (top [θ]6, bottom [−θ]6, the same
    fibres in beam axes; webs too): flap bending–twist a37, chord bending–twist a27, extension–shear a14."""
    walls = [jaxbeam.laminate([t] * 6, WALL / 6, GRAPHITE) for t in angles]
    return jaxbeam.box_beam(WIDTH, DEPTH, walls, length)


MAKERS = {"isotropic": isotropic_box, "cus": cus_box, "cas": wall_box}


#: one compilation instead of an eager op-by-op condensation (~1 s)
_model_stiffness = jax.jit(model_stiffness, static_argnames=("model", "theory"))


@cache
def stiffness(kind: str, theory: str, model: str) -> np.ndarray:
    """The 7×7 stiffness ``model`` takes for the section ``kind`` (independent of the length)."""
    b = MAKERS[kind](1.0)
    return np.asarray(_model_stiffness(section_stiffness(b.points, b.walls, theory=theory), model=model, theory=theory))


def warping_length(kind: str, theory: str, model: str, kL: float = 4.0) -> float:
    """The span with kL = ``kL`` (module docstring: k² = 1/(S_TT a66))."""
    a = stiffness(kind, theory, model)
    s = [i for i in sorted({s for s, *_ in get_model(model).strains}) if i != _W]
    STT = np.linalg.inv(a[np.ix_(s, s)])[s.index(_T), s.index(_T)]
    return kL * np.sqrt(STT * a[_W, _W])


@cache
def structure(kind: str, theory: str, model: str, n_terms: int, length: float):
    return jaxbeam.assemble_structure(MAKERS[kind](length), discretisation=Discretisation(model, n_terms, theory=theory))


def assert_matches_exact(s, kind, theory, model, load, L, rtol=1e-8, span_rtol=1e-5):
    """Tip values (to ``rtol``) and the span fields at 9 stations (to ``span_rtol`` of each field's largest value)
    of the Galerkin solution against :func:`exact_cantilever`; returns the worst relative (tip, span) errors.

    Inside the span a Galerkin solution converges more slowly than at the tip (the tip displacement is a
    load-conjugate functional, whose error is of the order of the squared energy-norm error): with the warping
    boundary layer (kL = 4, n_terms = 8) the span fields are within 5e-7 where the tip is within 1e-10; without
    it (polynomial solutions) both are exact to rounding."""
    r = s.static_response(load)
    a = stiffness(kind, theory, model)
    z = np.linspace(0.0, L, 9)
    ex = exact_cantilever(a, model, load, L, z)
    tip = r.tip_dict(absent=None)
    span = r.span(z)
    # a field's scale: its own largest value, at least 1e-6 of its group's (rotations; displacements and
    # rotations × L), so that a field the load leaves at zero is compared absolutely
    rot = max(np.max(np.abs(v)) for k, v in ex.items() if k in ("phi", "theta_x", "theta_y"))
    disp = max([np.max(np.abs(v)) for k, v in ex.items() if k in ("u0", "v0", "w0")] + [rot * L])
    worst = worst_span = 0.0
    for name, values in ex.items():
        group = disp if name in ("u0", "v0", "w0") else rot
        scale = max(np.max(np.abs(values)), 1e-6 * group)
        err = abs(tip[name] - values[-1]) / max(abs(values[-1]), 1e-6 * group)
        worst = max(worst, err)
        assert err < rtol, (name, tip[name], values[-1], err)
        worst_span = max(worst_span, np.max(np.abs(np.asarray(span[name]) - values)) / scale)
        np.testing.assert_allclose(np.asarray(span[name]), values, rtol=0, atol=span_rtol * scale, err_msg=name)
    assert set(ex) == set(r.present)
    return worst, worst_span


# --- 1. isotropic Timoshenko cantilever ----------------------------------------------------------------


@pytest.mark.slow  # ~3.4 s cold; the default run has test_structure's uncoupled shearable cantilever
@pytest.mark.parametrize("theory", THEORY_PARAMS)
def test_isotropic_box_is_a_timoshenko_cantilever(theory):
    """v(L) = P L³/(3 EI) + P L/(k GA) with EI = a33 and kGA = a55 of the section's own theory (the shearable model
    is a Timoshenko beam with the 7×7 a of either theory); u(L) likewise with a22, a44. The basis spans the cubic
    from n_terms = 3 on: exact to rounding (measured ≤ 3e-15)."""
    L, P = 1.2, 100.0
    a = stiffness("isotropic", theory, "shearable")
    s = structure("isotropic", theory, "shearable", 3, L)
    r = s.static_response(TipLoad(fy=P, fx=-0.5 * P))
    tip = r.tip_dict()
    assert tip["v0"] == pytest.approx(P * L**3 / (3 * a[_FB, _FB]) + P * L / a[_FTS, _FTS], rel=1e-8, abs=0)
    assert tip["u0"] == pytest.approx(-0.5 * P * (L**3 / (3 * a[_CB, _CB]) + L / a[_CTS, _CTS]), rel=1e-8, abs=0)
    assert tip["theta_x"] == pytest.approx(-P * L**2 / (2 * a[_FB, _FB]), rel=1e-8, abs=0)  # v0 rises: θx < 0
    tip_err, span_err = assert_matches_exact(s, "isotropic", theory, "shearable",
                                             TipLoad(fy=P, fx=-0.5 * P, mx=3.0, my=-2.0), L, rtol=1e-12, span_rtol=1e-12)
    assert max(tip_err, span_err) < 1e-12
    # absent fields: zeros in the arrays, None in JSON; nothing NaN
    sp = r.span(n_points=5)
    assert sp["w0"] is None and sp["phi"] is None and sp.as_dict()["phi"] is None
    assert np.all(np.isfinite(np.asarray(sp.values))) and np.all(np.asarray(sp.values[2:4]) == 0)
    assert r.tip_dict(absent=None)["w0"] is None


@pytest.mark.slow  # ~1.9 s cold; test_shear_flow checks the closed-form a44, a55 by default
def test_isotropic_box_shear_stiffness_of_the_shear_flow_theory_is_the_thin_walled_one():
    """Independent check of the a55 the Timoshenko test uses: for the isotropic box under a flapwise shear force Q the
    thin-walled shear flow is q = (Q/I) ∫ y t ds (zero at the flanges' middles by symmetry), and the energy
    ½∮ q²/(G t) ds = ½ Q²/(kGA) gives kGA = 1.80223e6 N (hand integration of the linear flange and parabolic web
    flows, wall bending neglected). The shear-flow section's a55 matches to 3e-4; the Librescu–Song a55 =
    ∮ (A66 (dy/ds)² + A44 (dx/ds)²) ds = G t 2d + (5/6) G t 2b = 7.18e6 N also counts the flanges' through-thickness
    shear, four times stiffer."""
    t, b, d = WALL, WIDTH, DEPTH
    G = ALU["E"] / (2 * (1 + ALU["nu"]))
    I = 2 * t * d**3 / 12 + 2 * t * b * (d / 2) ** 2
    qc = t * (d / 2) * (b / 2)  # at the corners, per unit Q/I
    # ∫ q² ds over the four half-flanges (q = t (d/2) s) and the four half-webs (q = qc + t (d s/2 − s²/2))
    flanges = 4 * (t * d / 2) ** 2 * (b / 2) ** 3 / 3
    h = d / 2
    webs = 4 * (qc**2 * h + qc * t * (d * h**2 / 2 - h**3 / 3) + t**2 * (d**2 * h**3 / 12 - d * h**4 / 8 + h**5 / 20))
    kGA = G * t * I**2 / (flanges + webs)
    assert kGA == pytest.approx(1.80223e6, rel=1e-5)
    assert stiffness("isotropic", "shear-flow", "shearable")[_FTS, _FTS] == pytest.approx(kGA, rel=1e-3)
    ls = stiffness("isotropic", "librescu-song", "shearable")[_FTS, _FTS]
    assert ls == pytest.approx(G * t * 2 * d + 5 / 6 * G * t * 2 * b, rel=1e-12)


def test_right_handed_moments_turn_the_tip_the_right_way():
    """Sign check of :meth:`TipLoad.from_right_handed` on the isotropic box (no shear force, so u0' = −θy and
    v0' = −θx): a moment +M_y right-handed about y turns the tip about +y, which moves it toward +x
    (u(L) = M_y L²/(2 EI_y) > 0) and makes θy(L) = −M_y L/EI_y; +M_x about +x moves the tip toward −y; +M_z twists it
    positively about z (full model)."""
    L, M = 1.2, 5.0
    a = stiffness("isotropic", "librescu-song", "shearable")
    s = structure("isotropic", "librescu-song", "shearable", 3, L)
    ty = s.static_response(TipLoad.from_right_handed(my=M)).tip_dict()
    assert ty["u0"] == pytest.approx(M * L**2 / (2 * a[_CB, _CB]), rel=1e-10) and ty["u0"] > 0
    assert ty["theta_y"] == pytest.approx(-M * L / a[_CB, _CB], rel=1e-10)
    tx = s.static_response(TipLoad.from_right_handed(mx=M)).tip_dict()
    assert tx["v0"] == pytest.approx(-M * L**2 / (2 * a[_FB, _FB]), rel=1e-10) and tx["theta_x"] > 0
    load = TipLoad.from_right_handed(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert np.asarray(load.vector()).tolist() == [1.0, 2.0, 3.0, 6.0, 4.0, -5.0]  # (F, m_z, m_x, m_y) conjugate
    assert load.right_handed() == {"fx": 1.0, "fy": 2.0, "fz": 3.0, "mx": 4.0, "my": 5.0, "mz": 6.0}


# --- 2. restrained-warping torsion ----------------------------------------------------------------------


@pytest.mark.parametrize("theory", THEORY_PARAMS)
def test_tip_torque_with_restrained_warping(theory):
    """Uniform torque T at the tip of the uncoupled isotropic box, warping restrained at the root (φ(0) = φ'(0) = 0,
    the W strain is −φ'', EΓ = a66, GJ = a77): φ(L) = (T/GJ)(L − tanh(kL)/k), k = √(GJ/EΓ) (module docstring).
    With kL = 4: error 9.6e-8 at n_terms = 6, 2.8e-11 at 8 (converged to 1e-8 from n = 8); the free-warping TL/GJ
    is 25 % off at this length."""
    model, T = "full", 10.0
    a = stiffness("isotropic", theory, model)
    k = np.sqrt(a[_T, _T] / a[_W, _W])
    L = 4.0 / k
    exact = T / a[_T, _T] * (L - np.tanh(k * L) / k)
    assert exact == pytest.approx(exact_cantilever(a, model, TipLoad(mz=T), L, L)["phi"][0], rel=1e-13)
    errors = {}
    for n in (6, N_WARP):
        phi = float(tip_twist(structure("isotropic", theory, model, n, L), TipLoad(mz=T)))
        errors[n] = abs(phi / exact - 1)
    assert errors[N_WARP] < 1e-8 < errors[6] < 1e-6
    assert assert_matches_exact(structure("isotropic", theory, model, N_WARP, L), "isotropic", theory, model,
                                TipLoad(mz=T), L)[0] < 1e-8
    assert abs(T * L / a[_T, _T] / exact - 1) > 0.2


# --- 3. coupled sections --------------------------------------------------------------------------------


@pytest.mark.slow  # 2-5 s cold each: the default run keeps one case per check (5-minute budget)
@pytest.mark.parametrize("theory", THEORY_PARAMS)
def test_cus_extension_twist_matches_the_exact_solution(theory):
    """CUS [60]6 box (extension–twist a17), extension–twist model, tip F_z and M_z: the 2×2 (E, T) problem with
    restrained warping (module docstring; without the warping terms it is (w(L), φ(L)) = L·S·(F_z, M_z), S the
    inverse of the (E, T) block, which the exact solution approaches as kL grows). kL = 4, n_terms = 8: measured
    errors 3e-11 (w0) and 9e-11 (φ)."""
    model = "extension-twist"
    L = warping_length("cus", theory, model)
    load = TipLoad.from_right_handed(fz=1000.0, mz=10.0)
    a = stiffness("cus", theory, model)
    assert abs(a[_E, _T]) > 0.1 * np.sqrt(a[_E, _E] * a[_T, _T])  # strongly coupled
    s = structure("cus", theory, model, N_WARP, L)
    assert assert_matches_exact(s, "cus", theory, model, load, L)[0] < 1e-8
    # the free-warping limit: S (F_z, M_z) L, approached by a long beam (and the coupling has its sign: w0 from M_z)
    S = np.linalg.inv(a[np.ix_([_E, _T], [_E, _T])])
    ex_long = exact_cantilever(a, model, TipLoad(mz=10.0), 1e3 * L, 1e3 * L)
    assert ex_long["w0"][0] == pytest.approx(1e3 * L * S[0, 1] * 10.0, rel=2e-3)


@pytest.mark.slow  # 2-5 s cold each: the default run keeps one case per check (5-minute budget)
@pytest.mark.parametrize("theory", THEORY_PARAMS)
def test_coupled_box_full_model_matches_the_exact_solution(theory):
    """A box with [θ_i]6 walls (60, 60, −60, −60)° — CAS flanges (flap bending–twist a37), chord bending–twist a27,
    extension–shear a14 — under all six tip loads at once, full model: every field against the exact 6-strain
    Timoshenko solution with linearly varying moments and restrained warping (module docstring). kL = 4,
    n_terms = 8: measured tip errors ≤ 1e-10."""
    model = "full"
    a = stiffness("cas", theory, model)
    assert twist_couplings(a)  # coupled
    L = warping_length("cas", theory, model)
    load = TipLoad.from_right_handed(3.0, 10.0, 1000.0, 2.0, -1.0, 10.0)
    assert assert_matches_exact(structure("cas", theory, model, N_WARP, L), "cas", theory, model, load, L)[0] < 1e-8


# --- 4. gradients ----------------------------------------------------------------------------------------


@cache
def _twist_functions(theory: str):
    """φ(L) and its gradient over the four walls' ply angles in deg (one jitted ``value_and_grad``, also used for the
    differences: one compilation): the per-wall box, full model, n_terms = 4, tip F_y = 10 N and M_x = 1 N m
    (bending–twist) plus M_z = 0.5 N m."""
    disc = Discretisation("full", 4, theory=theory)
    load = TipLoad.from_right_handed(fy=10.0, mx=1.0, mz=0.5)

    def f(angles):
        walls = [jaxbeam.laminate(jnp.full(6, angles[i]), WALL / 6, GRAPHITE) for i in range(4)]
        b = jaxbeam.box_beam(WIDTH, DEPTH, walls, 0.5)
        return tip_twist(jaxbeam.assemble_structure(b, discretisation=disc, check=False), load)

    return jax.jit(jax.value_and_grad(f))


@pytest.mark.slow  # 2-5 s cold each: the default run keeps one case per check (5-minute budget)
@pytest.mark.parametrize("theory", THEORY_PARAMS)
def test_tip_twist_gradient_matches_finite_differences(theory):
    """d φ(L)/d θ_i over the four walls' ply angles (deg) of a coupled box, jax.grad vs central differences
    (h = 1e-3 deg: truncation and rounding both below 1e-9 relative)."""
    vg = _twist_functions(theory)
    f = lambda x: float(vg(x)[0])  # noqa: E731
    x = jnp.array([45.0, 60.0, -30.0, -60.0])
    phi, grad = vg(x)
    grad = np.asarray(grad)
    h = 1e-3
    fd = np.array([(f(x.at[i].add(h)) - f(x.at[i].add(-h))) / (2 * h) for i in range(4)])
    assert np.all(np.abs(grad) > 1e-8 * abs(float(phi)))
    np.testing.assert_allclose(grad, fd, rtol=1e-6)


@pytest.mark.slow  # 2-5 s cold each: the default run keeps one case per check (5-minute budget)
def test_span_is_differentiable_and_the_traced_basis_matches():
    """static_span at traced stations (Legendre recurrence) equals the numpy basis; d/dz of the span fields is
    consistent with finite differences; the tip station reproduces the tip values."""
    L = warping_length("cas", "librescu-song", "full")
    s = structure("cas", "librescu-song", "full", N_WARP, L)
    r = s.static_response(TipLoad.from_right_handed(3.0, 10.0, 1000.0, 2.0, -1.0, 10.0))
    z = np.array([0.0, 0.3 * L, L])
    concrete = np.asarray(static_span(s, r, z).values)
    traced = np.asarray(jax.jit(lambda zz: static_span(s, r.q, zz).values)(jnp.asarray(z)))
    np.testing.assert_allclose(traced, concrete, rtol=1e-12, atol=1e-14 * np.abs(concrete).max())
    np.testing.assert_allclose(concrete[:, -1], np.asarray(r.tip), rtol=1e-12, atol=1e-18)
    dphi = jax.grad(lambda zz: static_span(s, r, zz).values[3, 0])(0.3 * L)
    h = 1e-6 * L
    fd = (concrete_phi(s, r, 0.3 * L + h) - concrete_phi(s, r, 0.3 * L - h)) / (2 * h)
    assert float(dphi) == pytest.approx(fd, rel=1e-6)
    # φ'(0) = 0 (restrained warping) and every field zero at the clamped root
    assert abs(float(jax.grad(lambda zz: static_span(s, r, zz).values[3, 0])(0.0))) < 1e-10 * abs(float(dphi))
    np.testing.assert_allclose(concrete[:, 0], 0.0, atol=1e-15)
    np.testing.assert_allclose(basis_values(5, 2, z / L, 1), np.asarray(jax.jit(
        lambda x: jaxbeam.dynamics.static._basis_traced(5, 2, x, 1))(jnp.asarray(z / L))), rtol=1e-12, atol=1e-13)


def concrete_phi(s, r, z) -> float:
    return float(static_span(s, r, z).values[3, 0])


def test_tip_twist_and_span_reject_what_the_model_lacks():
    s = structure("isotropic", "librescu-song", "shearable", 3, 1.2)
    with pytest.raises(ValueError, match="no twist"):
        tip_twist(s, TipLoad(fy=1.0))
    r = s.static_response(TipLoad(fy=1.0))
    assert isinstance(r, StaticResponse) and r.present == ("u0", "v0", "theta_x", "theta_y")
    with pytest.raises(ValueError, match=r"span stations z must lie in \[0, L"):
        r.span(np.array([0.0, 2.0]))
    with pytest.raises(ValueError, match="q has shape"):
        static_span(s, jnp.zeros(3))
    with pytest.raises(ValueError, match="n_points"):
        r.span(n_points=1)


@pytest.mark.slow  # ~2.2 s cold (5-minute default budget)
def test_default_static_model():
    """The CLI's default model: kept for an uncoupled section under bending loads, ``full`` under F_z or M_z, or for a
    section whose twist couples with bending or extension, or when the model lacks a loaded component."""
    iso = stiffness("isotropic", "librescu-song", "shearable")
    assert static_model("shearable", iso, TipLoad(fy=1.0)) == ("shearable", None)
    m, why = static_model("shearable", iso, TipLoad(mz=1.0))
    assert m == "full" and "torque" in why
    cus = stiffness("cus", "librescu-song", "full")
    assert twist_couplings(cus) == ["a17"]
    m, why = static_model("shearable", cus, TipLoad(fy=1.0))
    assert m == "full" and "extension (a17)" in why
    assert set(twist_couplings(stiffness("cas", "shear-flow", "full"))) >= {"a27", "a37"}
    assert static_model("extension-twist", iso, TipLoad(fy=1.0))[0] == "full"
    assert static_model("full", cus, TipLoad(fz=1.0)) == ("full", None)


# --- 5. the command line --------------------------------------------------------------------------------


def _cli(capsys, argv):
    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_json_negative_loads_and_nulls(capsys):
    import json

    rc, out, err = _cli(capsys, ["static", "--example", "box-beam", "--ply-angle", "0", "--tip-load", "0", "-1e1",
                                 "0", "-.5", "0", "0", "--model", "shearable", "--n-terms", "3", "--json"])
    assert rc == 0, err
    d = json.loads(out)
    assert {"tip", "span", "units", "model", "theory", "load", "n_terms"} <= set(d)
    assert d["model"] == "shearable" and d["theory"] == "librescu-song"
    assert d["load"] == {"fx": 0.0, "fy": -10.0, "fz": 0.0, "mx": -0.5, "my": 0.0, "mz": 0.0}
    assert set(d["tip"]) == set(TIP_COMPONENTS) and set(d["span"]) == {"z", *TIP_COMPONENTS}
    assert d["tip"]["w0"] is None and d["tip"]["phi"] is None and d["span"]["phi"] is None
    assert d["tip"]["v0"] < 0  # F_y < 0 and M_x < 0 (right-handed: moves the tip toward +y, less than F_y down)
    assert len(d["span"]["z"]) == 21 and d["span"]["z"][-1] == pytest.approx(0.254)
    assert d["units"]["phi"] == "rad" and d["units"]["v0"] == "m"
    # the library's numbers
    b = jaxbeam.example_design("box-beam", 0.0)
    s = jaxbeam.assemble_structure(b, discretisation=Discretisation("shearable", 3))
    r = static_response(s, TipLoad.from_right_handed(fy=-10.0, mx=-0.5))
    assert d["tip"]["v0"] == pytest.approx(float(r.tip[1]), rel=1e-12)


@pytest.mark.slow  # 2-5 s cold each: the default run keeps one case per check (5-minute budget)
def test_cli_default_model_is_full_for_a_torque_and_writes_files(capsys, tmp_path):
    import json

    out_dir = tmp_path / "st"
    rc, out, err = _cli(capsys, ["static", "--example", "box-beam", "--ply-angle", "30", "--tip-load", "0", "-1",
                                 "0", "0", "0", "-0.05", "--n-terms", "4", "--theory", "shear-flow", "--out",
                                 str(out_dir)])
    assert rc == 0, err
    assert "model 'full' instead of 'shearable'" in err
    assert "full model" in out and "phi" in out and "z (m)" in out
    d = json.loads((out_dir / "static.json").read_text())
    assert d["model"] == "full" and d["theory"] == "shear-flow" and d["tip"]["phi"] < 0
    assert (out_dir / "static.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, match", [
    (["static", "--example", "box-beam"], "no tip load"),
    (["static", "--example", "box-beam", "--tip-load", "0", "0", "0", "0", "0", "0"], "is zero"),
    (["static", "--example", "box-beam", "--tip-load", "0", "nan", "0", "0", "0", "0"], "not a finite number"),
    (["static", "--example", "box-beam", "--tip-load", "0", "1", "0", "0"], "expected 6 arguments"),
    (["static", "--example", "box-beam", "--tip-load", "0", "0", "0", "0", "0", "1", "--model", "shearable",
      "--n-terms", "3"], r"\['mz'\] act on displacements the 'shearable' model lacks"),
    (["static", "--tip-load", "0", "1", "0", "0", "0", "0"], "either a DESIGN.toml"),
])
def test_cli_bad_input_is_one_line_exit_2(capsys, argv, match):
    import re

    rc, out, err = _cli(capsys, argv)
    lines = err.strip().splitlines()
    assert rc == 2, (rc, err)
    assert len(lines) == 1 and lines[0].startswith("jaxbeam: error: ") and re.search(match, lines[0]), err


def test_cli_help_imports_no_jax():
    import subprocess
    import sys

    code = ("import sys\nfrom jaxbeam.cli.main import main\ntry:\n    main(['static', '--help'])\n"
            "except SystemExit as e:\n    assert e.code == 0\nassert 'jax' not in sys.modules, 'jax imported'\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "--tip-load FX FY FZ MX MY MZ" in p.stdout and "right-handed" in p.stdout
