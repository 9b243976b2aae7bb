r"""The shear-flow section theory (:mod:`jaxbeam.structure.shear_flow`, docs/theory.md §10): physics checks.

* It reduces to Librescu–Song's classical compliance wherever the walls have no extension–shear coupling
  (isotropic and 0°/90° walls, symmetric or not, on a box, the diamond and a non-convex pentagon).
* Thin-wall hand formulas of an isotropic box (EA, EI, Bredt's GJ) up to the walls' own bending and twisting.
* The VABS boxes of Popescu & Hodges (2000): the reason the theory exists.
* The construction: a symmetric positive definite, its classical compliance the inverse of C_5's classical block,
  the shear-condensed a equal to C_5.
* Derivatives (angles, thicknesses, vertices, E1) against central differences; jit/vmap against a loop.
* Frame invariance (start vertex, translation, rotation); the CAS box's bending–twist coupling and its sign.
* The Timoshenko shear stiffness of an isotropic box against the closed-form thin-walled shear flow.

Everything goes through one jitted function per pytree structure (4 walls × 4 plies or 5 walls × 3 plies as tuples
of per-wall laminates) so the whole module compiles only a handful of programs. Cold (no compilation cache) the
slowest default tests take ~2–4 s (each pays one compilation); reverse-mode gradients and jacfwd, which compile for
6–10 s, are marked slow.
"""

from functools import cache
from unittest import mock

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxbeam
from jaxbeam.cases import validation
from jaxbeam.structure import section as section_mod
from jaxbeam.structure import shear_flow
from jaxbeam.structure.laminate import SHEAR_CORRECTION
from jaxbeam.structure.section import box_points, diamond_points

GE = jaxbeam.GRAPHITE_EPOXY_TABLE_3_1
ALU_E, ALU_NU = 70e9, 0.3
ALU = jaxbeam.isotropic(E=ALU_E, nu=ALU_NU, rho=2700.0)
ALU_G = ALU_E / (2 * (1 + ALU_NU))

#: the thesis's box (mid-line 2b × 2d = 0.0254 × 0.00508 m), the thesis's diamond, and a general non-convex
#: pentagon (counter-clockwise, vertex 2 a re-entrant corner), with a reference wall thickness for each
BOX = np.asarray(box_points(0.0254, 0.00508))
DIAMOND = np.asarray(diamond_points(0.254, 0.254))
PENTAGON = np.array([[0.12, -0.03], [0.10, 0.04], [0.0, 0.01], [-0.09, 0.05], [-0.06, -0.04]])
POLYGONS = {"box": (BOX, 1.016e-3), "diamond": (DIAMOND, 0.01), "pentagon": (PENTAGON, 3e-3)}

# strain indices of a: E, CB, FB, CTS, FTS, W, T
E_, CB, FB, CTS, FTS, W, T = range(7)
#: CLASSICAL_ORDER (extension, flap bending, chord bending, twist) = (E, FB, CB, T)
CLASSICAL = [E_, FB, CB, T]


def classical_compliance(a):
    """The definition (SPEC §10): drop W, invert the 6×6, take the (E, FB, CB, T) block."""
    keep = jnp.array([E_, CB, FB, CTS, FTS, T])
    S = jnp.linalg.inv(a[keep][:, keep])
    pos = jnp.array([0, 2, 1, 5])  # E, FB, CB, T within `keep`
    return S[pos][:, pos]


def _props(points, walls, theory):
    """(a, classical compliance, C_5 or None): C_5 is what section_properties gets from shear_flow_stiffness."""
    store = {}
    original = section_mod.shear_flow_stiffness

    def spy(*args, **kwargs):
        a, C5 = original(*args, **kwargs)
        store["C5"] = C5
        return a, C5

    with mock.patch.object(section_mod, "shear_flow_stiffness", spy):
        a = section_mod.section_properties(points, walls, theory=theory).a
    assert theory != "shear-flow" or "C5" in store, "section_properties no longer calls section.shear_flow_stiffness"
    return a, classical_compliance(a), store.get("C5")


props = jax.jit(_props, static_argnames="theory")


def scaled_diff(S1, S2):
    """max_ij |S1 − S2|_ij / √(S2_ii S2_jj): each entry relative to the diagonal scale."""
    S1, S2 = np.asarray(S1), np.asarray(S2)
    d = np.sqrt(np.abs(np.diag(S2)))
    return float(np.max(np.abs(S1 - S2) / np.outer(d, d)))


def walls_of(angles_deg, thicknesses, material):
    """One laminate per wall: angles (V, P) deg and thicknesses (V, P) m (tracers allowed; concrete values stay
    numpy, so building them compiles nothing)."""
    return tuple(jaxbeam.laminate(a, t, material) for a, t in zip(angles_deg, thicknesses))


def graded_walls(angles, n_walls, h_ref, material):
    """The same stacking on every wall, wall i's thickness h_ref (1 + 0.25 i) (equal plies)."""
    P = len(angles)
    h = h_ref * (1 + 0.25 * np.arange(n_walls))
    return walls_of([angles] * n_walls, np.outer(h, np.ones(P)) / P, material)


# --- 1. reduces to Librescu–Song without extension–shear coupling -----------------------------------------

#: lay-ups whose walls have A16 = A26 = B16 = B26 = D16 = D26 = 0: isotropic, [0/90]s, unsymmetric [0/90]
#: (B11 = −B22 ≠ 0), each graded in thickness wall by wall; and a CUS [90/0/90/90] (unsymmetric) of equal walls
UNCOUPLED = {
    "isotropic": (lambda V, h: graded_walls([0, 0, 0, 0], V, h, ALU)),
    "[0/90]s": (lambda V, h: graded_walls([0, 90, 90, 0], V, h, GE)),
    "[0/90] unsymmetric": (lambda V, h: graded_walls([0, 0, 90, 90], V, h, GE)),
    "CUS [90/0/90/90]": (lambda V, h: walls_of([[90, 0, 90, 90]] * V, [[h / 4] * 4] * V, GE)),
}


@pytest.mark.parametrize("lay_up", list(UNCOUPLED))
@pytest.mark.parametrize("shape", [s if s != "pentagon" else pytest.param(s, marks=pytest.mark.slow) for s in POLYGONS])
def test_equals_librescu_song_without_extension_shear_coupling(shape, lay_up):
    # No extension–shear coupling in any wall: the Bredt shear flow is then exactly Librescu–Song's ψ-weighted
    # membrane shear strain (ψ_i = 2Ω / (G_i ∮ds/G)), c = 0 and K̂ = K, so both theories give the same classical
    # compliance and the same restrained-warping row (the docstring's claim for the W row)
    pts, h = POLYGONS[shape]
    walls = UNCOUPLED[lay_up](len(pts), h)
    a_sf, S_sf, _ = props(pts, walls, "shear-flow")
    a_ls, S_ls, _ = props(pts, walls, "librescu-song")
    assert scaled_diff(S_sf, S_ls) < 1e-10
    a_sf, a_ls = np.asarray(a_sf), np.asarray(a_ls)
    d = np.sqrt(np.diag(a_ls))
    w_rows = [E_, CB, FB, W, T]
    assert np.max(np.abs(a_sf[W, w_rows] - a_ls[W, w_rows]) / (d[W] * d[w_rows])) < 1e-10
    # not vacuous: the graded walls move the pole and couple flap and chord bending (box, pentagon), and the
    # unsymmetric stacks couple extension and bending
    if shape != "diamond" and lay_up != "CUS [90/0/90/90]":
        assert abs(float(S_ls[1, 2])) / np.sqrt(float(S_ls[1, 1] * S_ls[2, 2])) > 1e-4


# --- 2. thin-wall hand formulas ---------------------------------------------------------------------------

#: an isotropic box, width 2b (x), depth 2d (y), uniform wall t: t/d = 0.04
HB, HD, HT = 0.1, 0.05, 2e-3


def _iso_box(b=HB, d=HD, t=HT):
    pts = np.asarray(box_points(2 * b, 2 * d))
    return pts, walls_of([[0, 0, 0, 0]] * 4, [[t / 4] * 4] * 4, ALU)


def test_isotropic_box_thin_wall_formulas():
    # Hoop-free isotropic wall: K11 = E t, K22 = G t exactly (N_ss = 0 removes the Poisson stiffening), wall
    # bending D22 = E t³/(12(1−ν²)) and twisting D66 = G t³/12. With β = 4(b + d), Ω = 4bd:
    #   EA = E t β
    #   EI_flap = E t (2·2b·d² + 2·(2d)³/12) = E t (4 b d² + 4 d³/3)   [+ 4 b D22: the flanges' own bending]
    #   EI_lag  = E t (4 d b² + 4 b³/3)                                  [+ 4 d D22: the webs' own bending]
    #   GJ = 4 Ω² G t / β (Bredt)                                         [+ 4 D66 β = G t³ β / 3: Saint-Venant]
    # The bracketed terms are the walls' own contributions, O((t/d)²): 1.3e-4 (flap), 2.5e-5 (lag), 3.0e-4 (GJ)
    # relative here. The section must agree with the membrane formula to within them, and exactly with both.
    pts, walls = _iso_box()
    _, S, _ = props(pts, walls, "shear-flow")
    S = np.asarray(S)
    E, G, t, b, d = ALU_E, ALU_G, HT, HB, HD
    beta, area = 4 * (b + d), 4 * b * d
    D22, D66 = E * t**3 / (12 * (1 - ALU_NU**2)), G * t**3 / 12
    ours = dict(EA=1 / S[0, 0], EI_flap=1 / S[1, 1], EI_lag=1 / S[2, 2], GJ=1 / S[3, 3])
    membrane = dict(EA=E * t * beta, EI_flap=E * t * (4 * b * d**2 + 4 * d**3 / 3),
                    EI_lag=E * t * (4 * d * b**2 + 4 * b**3 / 3), GJ=4 * area**2 * G * t / beta)
    wall_own = dict(EA=0.0, EI_flap=4 * b * D22, EI_lag=4 * d * D22, GJ=4 * D66 * beta)
    for k in ours:
        size = wall_own[k] / membrane[k]
        rel = ours[k] / membrane[k] - 1
        print(f"{k}: ours/hand - 1 = {rel:.3e}, the walls' own term {size:.3e}")
        assert abs(rel) <= 1.000001 * size + 1e-13, k
        assert abs(ours[k] / (membrane[k] + wall_own[k]) - 1) < 1e-11, k
    # the couplings of a doubly symmetric isotropic box vanish
    assert scaled_diff(S, np.diag(np.diag(S))) < 1e-13


# --- 3. the VABS boxes ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def vabs():
    return {(r["layup"], r["entry"]): r for r in validation.vabs_comparison()}


def test_vabs_boxes_shear_flow_within_4_and_6_percent(vabs):
    # classical compliance against the inverse of VABS's 6×6 (block 3–6): the diagonal to 4 %, the extension–twist
    # coupling of [30/0]3 to 6 %, with its sign (θ = 90° − α, plies inner → outer: ours / VABS = +1.049)
    assert set(vabs) == {(lay, e) for lay in ("layup1", "layup2") for e in ("c_NN", "c_flap", "c_lag", "c_TT")} | {
        ("layup2", "c_NT")}
    for (layup, entry), r in vabs.items():
        tol = 0.06 if entry == "c_NT" else 0.04
        assert r["tolerance"] == tol
        print(f"{layup} {entry}: VABS {r['vabs']:.4e}  LS {100 * r['librescu_song_error']:+.2f} %  "
              f"SF {100 * r['shear_flow_error']:+.2f} %")
        assert abs(r["shear_flow_error"]) < tol, (layup, entry, r)
    assert np.sign(vabs["layup2", "c_NT"]["shear_flow"]) == np.sign(vabs["layup2", "c_NT"]["vabs"]) == -1
    rows = validation.vabs_rows(list(vabs.values()))
    checked = [r for r in rows if r["tolerance"] is not None]
    assert len(checked) == 9 and all(r["ok"] for r in checked)
    assert all(r["column"] == "VABS" and "shear-flow" in r["case"] for r in checked)


def test_librescu_song_misses_the_30_0_box_chord_bending(vabs):
    # why the theory exists: Librescu–Song fixes the membrane shear strain, blocks the [30] plies' extension–shear
    # coupling and makes the [30/0]3 box too stiff in bending (lag −7.5 %, flap −3.5 %); shear-flow: +1.4 %, +0.9 %
    lag, flap = vabs["layup2", "c_lag"], vabs["layup2", "c_flap"]
    assert lag["librescu_song_error"] < -0.04
    assert -0.08 < lag["librescu_song_error"] < -0.07
    assert -0.04 < flap["librescu_song_error"] < -0.03
    for r in (lag, flap):
        assert abs(r["shear_flow_error"]) < 0.5 * abs(r["librescu_song_error"])
    # with spanwise fibres only ([0]6) the walls have no extension–shear coupling: the theories coincide
    for e in ("c_NN", "c_flap", "c_lag", "c_TT"):
        r = vabs["layup1", e]
        assert abs(r["shear_flow"] / r["librescu_song"] - 1) < 1e-10


# --- 4. the construction ----------------------------------------------------------------------------------

N_RANDOM = 8


def _random_box_designs(seed, cas):
    """(angles (N, 4, 4) deg, thicknesses (N, 4, 4) m) on the thesis's box. CUS: one random stacking on every
    wall; CAS: top flange [α], bottom [−α], right web [β], left web [−β] (SPEC §1), random plies each."""
    rng = np.random.default_rng(seed)
    alpha = rng.uniform(-90, 90, (N_RANDOM, 4))
    beta = rng.uniform(-90, 90, (N_RANDOM, 4))
    t = rng.uniform(0.1e-3, 0.4e-3, (N_RANDOM, 4))
    if cas:
        angles = np.stack([beta, alpha, -beta, -alpha], 1)  # walls 0 right web, 1 top, 2 left web, 3 bottom
    else:
        angles = np.stack([alpha] * 4, 1)
    return angles, np.stack([t] * 4, 1)


@jax.jit
@jax.vmap
def _box_batch(angles, thicknesses):
    walls = walls_of(angles, thicknesses, GE)
    a, S, C5 = _props(jnp.asarray(BOX), walls, "shear-flow")
    return a, S, C5, shear_flow.condense_shear(a)


@pytest.mark.slow  # 2-5 s cold each: the default run keeps one case per check (5-minute budget)
@pytest.mark.parametrize("cas", [False, True], ids=["CUS", "CAS"])
def test_random_designs_a_spd_and_exact_construction(cas):
    angles, t = _random_box_designs(3 + cas, cas)
    a, S, C5, cond = (np.asarray(v) for v in _box_batch(jnp.asarray(angles), jnp.asarray(t)))
    for k in range(N_RANDOM):
        ak = a[k]
        d = np.sqrt(np.diag(ak))
        assert np.all(np.isfinite(ak)) and np.all(d > 0)
        assert np.array_equal(ak, ak.T)
        # positive definite, scaled to unit diagonal (the raw entries span 1e-6 … 1e7)
        assert np.linalg.eigvalsh(ak / np.outer(d, d)).min() > 1e-8
        # the classical compliance of a is exactly the inverse of C_5's (E, CB, FB, T) block (order E, FB, CB, T)
        c5 = C5[k][np.ix_([0, 2, 1, 4], [0, 2, 1, 4])]
        assert scaled_diff(S[k], np.linalg.inv(c5)) < 1e-10
        # condensing the transverse shear strains out of a gives C_5 back (docs eq 10.4)
        o = [E_, CB, FB, W, T]
        assert scaled_diff(cond[k][np.ix_(o, o)], C5[k]) < 1e-10
        assert np.all(cond[k][[CTS, FTS]] == 0)
    if cas:  # not vacuous: the CAS designs couple flap bending and twist
        assert np.max(np.abs(S[:, 1, 3]) / np.sqrt(S[:, 1, 1] * S[:, 3, 3])) > 1e-2


# --- 5. derivatives and transformations -------------------------------------------------------------------

PENT_ANGLES = np.array([[30.0, -45.0, 75.0], [10.0, 60.0, -20.0], [-70.0, 15.0, 40.0], [50.0, -5.0, 85.0],
                        [-35.0, 25.0, 65.0]])
PENT_T = np.array([[0.8, 1.1, 0.9], [1.2, 0.7, 1.0], [0.9, 0.9, 1.3], [1.0, 1.2, 0.6], [0.7, 1.0, 1.1]]) * 1e-3
E1_GE = np.asarray(GE.E1, np.float64)  # one type for every call (a Python float would compile again)
X0 = (PENT_ANGLES, PENT_T, PENTAGON, E1_GE)
ARGS = ("angles", "thicknesses", "points", "E1")


def _pentagon_compliance(angles_deg, thicknesses, points, E1):
    """Shear-flow classical compliance of the pentagon, per-wall laminates (5 walls × 3 plies), host E1."""
    walls = walls_of(angles_deg, thicknesses, GE.replace(E1=E1))
    return _props(points, walls, "shear-flow")[1]


pentagon_compliance = jax.jit(_pentagon_compliance)


@cache
def s0():
    """The pentagon's compliance at X0, and the scale √(S_ii S_jj) of each entry."""
    S = np.asarray(pentagon_compliance(*X0))
    return S, np.sqrt(np.outer(np.diag(S), np.diag(S)))


_WEIGHTS = np.random.default_rng(11).normal(size=(4, 4))


def _objective(scale, angles_deg, thicknesses, points, E1):
    """A scalar mixing every entry of the classical compliance, each O(1) (scale = s0()[1])."""
    return jnp.sum(_WEIGHTS * _pentagon_compliance(angles_deg, thicknesses, points, E1) / scale)


def objective(*x) -> float:
    """_objective through the jitted compliance (no extra compilation for the central differences)."""
    return float(np.sum(_WEIGHTS * np.asarray(pentagon_compliance(*x)) / s0()[1]))


@jax.jit
def objective_jvp(scale, x, v):
    """Forward-mode directional derivative of the objective at x along v (tuples over ARGS)."""
    return jax.jvp(lambda *y: _objective(scale, *y), x, v)[1]


objective_grad = jax.jit(jax.grad(_objective, argnums=(1, 2, 3, 4)))

#: argument → central-difference step (in its units): angles 1e-3 deg, thicknesses 1e-8 m (1e-5 of a ply),
#: vertices 1e-6 m (1e-5 of the section), E1 1e-5 of itself. Measured AD vs FD: angles 8e-10, thicknesses 4e-9,
#: points 6e-11, E1 3e-11; the thickness difference falls as h² (4e-5, 4e-7, 4e-9 at 1e-6, 1e-7, 1e-8 m: the
#: random direction's derivative, 35, is a near-cancellation of per-ply terms of 15 … 300, each matching FD to
#: ≤ 1e-9)
FD_STEPS = {"angles": 1e-3, "thicknesses": 1e-8, "points": 1e-6, "E1": 1e-5 * float(GE.E1)}
FD_TOL = 1e-6
#: a characteristic size of each argument (deg, m, m, Pa), to tell a vanishing derivative from a small one
CHARACTERISTIC = {"angles": 1.0, "thicknesses": 1e-3, "points": 0.1, "E1": float(GE.E1)}


def _direction(i):
    return np.random.default_rng(20 + i).normal(size=np.shape(X0[i]))


def _central_difference(i, v):
    h = FD_STEPS[ARGS[i]]
    xp, xm = list(X0), list(X0)
    xp[i] = X0[i] + h * v
    xm[i] = X0[i] - h * v
    return (objective(*xp) - objective(*xm)) / (2 * h)


@pytest.mark.slow  # 2-5 s cold each: the default run keeps one case per check (5-minute budget)
def test_every_coupling_of_the_pentagon_is_present():
    # the derivative checks below see all 16 entries: no coupling vanishes on this design
    S, scale = s0()
    assert np.min(np.abs(S) / scale) > 1e-3


@pytest.mark.slow  # ~2.7 s cold; the default run checks the static tip twist's pipeline instead
def test_forward_mode_derivatives_match_central_differences():
    # jvp of a scalar of the classical compliance along a random direction in the ply angles, the ply thicknesses,
    # the polygon's vertices and the host's E1, each against a central difference
    for i, name in enumerate(ARGS):
        v = _direction(i)
        tangent = tuple(np.asarray(v, np.float64) if k == i else np.zeros_like(np.asarray(X0[k], np.float64))
                        for k in range(4))
        ad = float(objective_jvp(s0()[1], tuple(np.asarray(x, np.float64) for x in X0), tangent))
        fd = _central_difference(i, v)
        print(f"{name}: jvp {ad:.12e}  FD {fd:.12e}  rel {abs(ad / fd - 1):.2e}")
        assert np.isfinite(ad) and abs(ad) * CHARACTERISTIC[name] > 1e-3  # the objective does move
        assert abs(ad / fd - 1) < FD_TOL, name


@pytest.mark.slow  # reverse mode compiles for ~6 s cold
@pytest.mark.parametrize("arg", ARGS)
def test_reverse_mode_gradient_matches_central_differences(arg):
    i = ARGS.index(arg)
    g = objective_grad(s0()[1], *X0)
    assert all(np.all(np.isfinite(np.asarray(gk))) for gk in g)
    v = _direction(i)
    ad = float(np.sum(np.asarray(g[i]) * v))
    fd = _central_difference(i, v)
    print(f"{arg}: grad {ad:.12e}  FD {fd:.12e}  rel {abs(ad / fd - 1):.2e}")
    assert abs(ad) > 1e-6 * np.abs(np.asarray(g[i])).sum()  # not a vanishing direction
    assert abs(ad / fd - 1) < FD_TOL


@pytest.mark.slow  # jacfwd and grad compile for ~10 s cold
def test_jacfwd_equals_grad_and_no_nan_at_symmetric_designs():
    # forward mode of the whole 4×4 compliance against reverse mode of the scalar: the same derivative
    J = jax.jit(jax.jacfwd(pentagon_compliance, argnums=0))(*X0)  # (4, 4, 5, 3)
    g = np.asarray(objective_grad(s0()[1], *X0)[0])
    via_J = np.einsum("ij,ijwp->wp", _WEIGHTS / s0()[1], np.asarray(J))
    np.testing.assert_allclose(via_J, g, rtol=1e-9, atol=1e-12 * np.abs(g).max())
    # a doubly symmetric CUS box ([θ]4 on every wall: flap–lag, flap–twist, … vanish): gradients stay finite
    def f(theta):
        walls = walls_of(jnp.broadcast_to(theta, (4, 4)), np.full((4, 4), 2.54e-4), GE)
        S = _props(jnp.asarray(BOX), walls, "shear-flow")[1]
        d = jnp.sqrt(jnp.diag(S))
        return jnp.sum(jnp.log(jnp.diag(S))) + jnp.sum(_WEIGHTS * S / jnp.outer(d, d))

    grad = jax.jit(jax.grad(f))
    for theta in (0.0, 45.0, 90.0):
        assert np.isfinite(float(grad(jnp.asarray(theta))))


@pytest.mark.slow  # 2-5 s cold each: the default run keeps one case per check (5-minute budget)
def test_jit_vmap_over_angles_equals_a_loop():
    batch = np.random.default_rng(7).uniform(-90, 90, (8,) + PENT_ANGLES.shape)
    vm = jax.jit(jax.vmap(pentagon_compliance, in_axes=(0, None, None, None)))
    batched = np.asarray(vm(batch, PENT_T, PENTAGON, E1_GE))
    for k in range(len(batch)):
        loop = np.asarray(pentagon_compliance(batch[k], PENT_T, PENTAGON, E1_GE))
        assert np.all(np.isfinite(loop))
        assert scaled_diff(batched[k], loop) < 1e-12


@pytest.mark.parametrize("shift", [1, 2, 4])
def test_invariant_under_start_vertex(shift):
    # the same section with the contour starting at vertex `shift`: points and per-wall laminates rolled together
    pts = np.roll(PENTAGON, -shift, axis=0)
    ang = np.roll(PENT_ANGLES, -shift, axis=0)
    t = np.roll(PENT_T, -shift, axis=0)
    S = pentagon_compliance(ang, t, pts, E1_GE)
    assert scaled_diff(S, s0()[0]) < 1e-10


def test_invariant_under_translation_and_covariant_under_rotation():
    S = pentagon_compliance(PENT_ANGLES, PENT_T, PENTAGON + np.array([0.37, -0.21]), E1_GE)
    assert scaled_diff(S, s0()[0]) < 1e-10
    # rotating the section by γ: the axial-strain gradient (CB, FB) = (θy', θx') (ε_zz = E + x θy' + y θx') turns
    # as a vector, g' = R g; extension and twist are scalars. In CLASSICAL_ORDER (E, FB, CB, T) the bending pair is
    # (FB, CB), which turns with Rᵀ: S' = Q S Qᵀ, Q = diag(1, Rᵀ, 1)
    gamma = 0.7
    c, s = np.cos(gamma), np.sin(gamma)
    R = np.array([[c, -s], [s, c]])
    S_rot = pentagon_compliance(PENT_ANGLES, PENT_T, PENTAGON @ R.T, E1_GE)
    Q = np.eye(4)
    Q[1:3, 1:3] = R.T
    assert scaled_diff(S_rot, Q @ s0()[0] @ Q.T) < 1e-10
    assert scaled_diff(S_rot, s0()[0]) > 1e-2  # the rotation does change the bending block


# --- 6. CAS box: bending–twist coupling -------------------------------------------------------------------


def _cas_box(theta):
    """The thesis's box as a CAS lay-up (examples/cas_box.toml with 4 plies): top flange [θ]4, bottom [−θ]4,
    right web [θ/−θ]2, left web [−θ/θ]2, each in its own frame."""
    angles = [[theta, -theta, theta, -theta], [theta] * 4, [-theta, theta, -theta, theta], [-theta] * 4]
    return walls_of(angles, np.full((4, 4), 1.016e-3 / 4), GE)


def _twist_couplings(S):
    S = np.asarray(S)
    return S[1, 3] / np.sqrt(S[1, 1] * S[3, 3]), S[2, 3] / np.sqrt(S[2, 2] * S[3, 3])


def test_cas_box_couples_flap_bending_and_twist_with_the_sign_of_theta():
    _, S_p, _ = props(BOX, _cas_box(60.0), "shear-flow")
    _, S_m, _ = props(BOX, _cas_box(-60.0), "shear-flow")
    flap_p, lag_p = _twist_couplings(S_p)
    flap_m, lag_m = _twist_couplings(S_m)
    print(f"CAS 60°: c_flap,twist / √(c_flap c_TT) = {flap_p:+.4f}, c_lag,twist / √(c_lag c_TT) = {lag_p:+.4f}")
    # the flanges (same fibre direction in beam axes) couple flap bending and twist: O(1) (a37 of SPEC §1); the
    # webs [θ/−θ]2 and [−θ/θ]2 (A16 = 0, B16 ≠ 0 of opposite signs in their own frames) add a smaller chord–twist
    # coupling through their extension–twisting coupling B16
    assert abs(flap_p) > 0.3
    assert 1e-3 < abs(lag_p) < abs(flap_p)
    assert abs(flap_m + flap_p) < 1e-10 and abs(lag_m + lag_p) < 1e-10  # θ → −θ flips both
    np.testing.assert_allclose(np.diag(np.asarray(S_m)), np.diag(np.asarray(S_p)), rtol=1e-10)
    # the CUS box of the same plies ([θ]4 everywhere) has none
    _, S_cus, _ = props(BOX, walls_of([[60.0] * 4] * 4, np.full((4, 4), 1.016e-3 / 4), GE), "shear-flow")
    assert max(abs(v) for v in _twist_couplings(S_cus)) < 1e-10


# --- 7. Timoshenko shear stiffness of an isotropic box ----------------------------------------------------


def box_shear_compliance(b, d, t, E, nu):
    r"""Closed-form 1/a55 of a thin isotropic box, width 2b (x), depth 2d (y), wall t, under Q_y, in the shear-flow
    theory's own terms (so that the comparison is exact, not O((t/d)²)).

    Axial equilibrium ∂q/∂s = −∂N_zz/∂z with N_zz = E t y κ', κ' = Q_y/EI, EI = E t (4bd² + 4d³/3) + 4bD22
    (the section's flap stiffness, D22 = E t³/(12(1−ν²))). Starting at the top flange's middle (x = 0, where q = 0
    by symmetry) q(s) = −(E/EI) Q_y f(s), f = ∫ t y ds: f = t d s on the flanges' halves (0 … ±t d b),
    f = t (d b + d u − u²/2) down the left web (u = 0 … 2d; back to t d b), and antisymmetric in x; ∮ f ds = 0,
    so no closing flow. ∮ f² ds = t² [4/3 b³d² + 4 b²d³ + 8/3 b d⁴ + 8/15 d⁵], and

        1/a55 = ∮ q² /(G t) ds / Q_y² + ∮ N_nz² / (k² G t) ds / Q_y²
              = (E/EI)² ∮ f² ds / (G t) + (D22/EI)² 4b / (k² G t),

    the second term the flanges' own through-thickness shear N_nz = ∂M_zz/∂z = ±D22 κ' (zero in the webs).
    For b = d and without the wall terms this is 1/(k G A) with k = 5/12 (A = 8 d t): Cowper's (1966) thin square
    tube, 20(1 + ν)/(48 + 39ν), at ν = 0.

    Returns (1/a55 with the wall terms, membrane-only 1/a55).
    """
    G = E / (2 * (1 + nu))
    D22 = E * t**3 / (12 * (1 - nu**2))
    f2 = t**2 * (4 / 3 * b**3 * d**2 + 4 * b**2 * d**3 + 8 / 3 * b * d**4 + 8 / 15 * d**5)
    EI = E * t * (4 * b * d**2 + 4 * d**3 / 3) + 4 * b * D22
    EI_m = E * t * (4 * b * d**2 + 4 * d**3 / 3)
    full = (E / EI) ** 2 * f2 / (G * t) + (D22 / EI) ** 2 * 4 * b / (SHEAR_CORRECTION * G * t)
    membrane = (E / EI_m) ** 2 * f2 / (G * t)
    return full, membrane


def test_cowper_square_box_limit_of_the_closed_form():
    full, membrane = box_shear_compliance(1.0, 1.0, 1e-9, 1.0, 0.0)
    k = 1 / (membrane * 0.5 * 8e-9)  # G = 1/2 at E = 1, ν = 0; A = 8 d t
    assert k == pytest.approx(5 / 12, rel=1e-12)
    assert full == pytest.approx(membrane, rel=1e-12)


@pytest.mark.parametrize("b, d", [(HB, HD), (HD, HB), (HD, HD)], ids=["wide", "deep", "square"])
def test_isotropic_box_timoshenko_shear_stiffness(b, d):
    # a55 (FTS = v0' + θx, conjugate to Q_y) against the closed form; a44 (CTS, Q_x) is the same box turned by 90°
    pts, walls = _iso_box(b, d)
    a = np.asarray(props(pts, walls, "shear-flow")[0])
    for idx, (bb, dd) in ((FTS, (b, d)), (CTS, (d, b))):
        full, membrane = box_shear_compliance(bb, dd, HT, ALU_E, ALU_NU)
        print(f"b={bb} d={dd}: a = {a[idx, idx]:.10e}, closed form {1 / full:.10e}, "
              f"rel {a[idx, idx] * full - 1:.2e}; membrane-only {a[idx, idx] * membrane - 1:.2e}")
        assert abs(a[idx, idx] * full - 1) < 1e-8
        # the wall terms are an O((t/d)²) correction to the textbook thin-walled value
        assert abs(a[idx, idx] * membrane - 1) < 3 * (HT / min(b, d)) ** 2
    if b == d:  # Cowper's thin square tube at ν → 0: k = 5/12, up to the O((t/d)²) wall terms
        k = a[FTS, FTS] / (ALU_G * 8 * d * HT)
        assert k == pytest.approx(5 / 12, rel=3 * (HT / d) ** 2)
    # the doubly symmetric box: no shear–shear, shear–bending or shear–twist coupling
    assert scaled_diff(a, np.diag(np.diag(a))) < 1e-12
