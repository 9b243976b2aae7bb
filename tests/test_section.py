"""Cross-section constants a_ij, b_i of closed single-cell thin-walled sections (jaxbeam/section.py)."""

import numpy as np
import pytest
from _designs import convex_polygon, freqs_jit, random_laminate, random_sections, section_jit, wall_k_jit

import jaxbeam
from jaxbeam.structure.section import section_properties

RTOL = 1e-12


# --- isotropic box: hand-derived thin-wall constants ----------------------------------------------------

E, NU, RHO = 70e9, 0.3, 2700.0
G = E / (2 * (1 + NU))
W, H, T = 0.3, 0.1, 2e-3  # mid-line width (x), depth (y), wall thickness


@pytest.fixture(scope="module")
def iso_box(aluminium):
    # two isotropic plies at arbitrary angles: the wall is isotropic, B = 0
    lam = jaxbeam.laminate([0.0, 37.0], T / 2, aluminium)
    return section_jit(jaxbeam.box_points(W, H), lam)


def test_isotropic_box_geometry(iso_box):
    s = iso_box
    beta, omega = 2 * (W + H), W * H
    assert float(s.area) == pytest.approx(omega, rel=RTOL)
    assert float(s.perimeter) == pytest.approx(beta, rel=RTOL)
    np.testing.assert_allclose(np.asarray(s.psi), 2 * omega / beta, rtol=RTOL)
    np.testing.assert_allclose(np.asarray(s.centroid), 0.0, atol=1e-16)
    # primary warping of a rectangle: F_w = x y (b - d)/(b + d), at the corners ±b d (b - d)/(b + d)
    b, d = W / 2, H / 2
    P = np.asarray(s.points)
    np.testing.assert_allclose(np.asarray(s.warping), P[:, 0] * P[:, 1] * (b - d) / (b + d), rtol=1e-12, atol=1e-18)


def test_isotropic_box_stiffness_constants(iso_box):
    a = np.asarray(iso_box.a)
    b, d = W / 2, H / 2
    beta, omega = 2 * (W + H), W * H
    D = E * T**3 / (12 * (1 - NU**2))  # D22 = K44 (B = 0)
    k2 = 5.0 / 6.0
    int_y2 = 2 * W * d**2 + 4 * d**3 / 3  # ∮ y² ds
    int_x2 = 2 * H * b**2 + 4 * b**3 / 3  # ∮ x² ds
    kappa = (b - d) / (b + d)
    expected = np.zeros((7, 7))
    expected[0, 0] = E * T * beta  # a11 = E h β (K11 = A22 - A12²/A11 = E h)
    expected[1, 1] = E * T * int_x2 + D * 2 * H  # a22 = E h ∮x² + D22 ∮(dy/ds)²
    expected[2, 2] = E * T * int_y2 + D * 2 * W  # a33 = E h ∮y² + D22 ∮(dx/ds)²
    expected[3, 3] = G * T * 2 * W + k2 * G * T * 2 * H  # a44: flanges membrane, webs transverse shear
    expected[4, 4] = G * T * 2 * H + k2 * G * T * 2 * W  # a55: webs membrane, flanges transverse shear
    expected[5, 5] = E * T * kappa**2 * (4 / 3) * b**2 * d**2 * (b + d) + D * (4 / 3) * (b**3 + d**3)  # a66
    expected[6, 6] = G * T * (2 * omega) ** 2 / beta + 4 * (G * T**3 / 12) * beta  # a77: Bredt + St Venant
    scale = np.sqrt(np.outer(np.diag(expected), np.diag(expected)))
    np.testing.assert_allclose(a / scale, expected / scale, rtol=0, atol=1e-12)


def test_isotropic_box_mass_terms(iso_box):
    s = iso_box
    bb, mu = np.asarray(s.b), np.asarray(s.mu)
    b, d = W / 2, H / 2
    beta = 2 * (W + H)
    m0, m2 = RHO * T, RHO * T**3 / 12
    kappa = (b - d) / (b + d)
    exp = {
        1: m0 * beta,
        4: m0 * (2 * W * d**2 + 4 * d**3 / 3),
        5: m0 * (2 * H * b**2 + 4 * b**3 / 3),
        10: m0 * kappa**2 * (4 / 3) * b**2 * d**2 * (b + d),
        14: m2 * 2 * W,
        15: m2 * 2 * H,
        18: m2 * (4 / 3) * (b**3 + d**3),
    }
    for i in range(1, 19):
        if i in exp:
            assert bb[i - 1] == pytest.approx(exp[i], rel=1e-12), f"b{i}"
        else:
            assert abs(bb[i - 1]) <= 1e-12 * exp[1] * b**2, f"b{i}"
    # μ over (u0, v0, w0, φ, θx, θy, φ'): rotary inertia ρI = b4 + b14 etc. (eqs 2.57–2.64)
    mu_exp = np.diag(
        [exp[1], exp[1], exp[1], exp[4] + exp[5] + exp[14] + exp[15], exp[4] + exp[14], exp[5] + exp[15],
         exp[10] + exp[18]]
    )
    scale = np.sqrt(np.outer(np.diag(mu_exp), np.diag(mu_exp)))
    np.testing.assert_allclose(mu / scale, mu_exp / scale, rtol=0, atol=1e-12)


def test_box_with_unequal_walls_centroid_bredt_torsion(aluminium):
    # one laminate per wall (wall i from vertex i): webs h_w, top flange h_t, bottom flange h_b. The pole moves
    # to the modulus-weighted centroid, ψ follows the constant Bredt shear flow, a77 = 4Ω²/∮ds/(Gh) + Σ G h³ ℓ/3
    hw, ht, hb = 2e-3, 3e-3, 1e-3
    walls = [jaxbeam.laminate([0.0], h, aluminium) for h in (hw, ht, hw, hb)]
    s = section_jit(jaxbeam.box_points(W, H), tuple(walls))
    d = H / 2
    h_i, ell = np.array([hw, ht, hw, hb]), np.array([H, W, H, W])
    yc = (ht * W * d - hb * W * d) / np.sum(h_i * ell)
    np.testing.assert_allclose(np.asarray(s.centroid), [0.0, yc], rtol=1e-12, atol=1e-17)
    D = E * h_i**3 / (12 * (1 - NU**2))
    a33 = E * (2 * hw * (2 * d**3 / 3 + 2 * d * yc**2) + ht * W * (d - yc) ** 2 + hb * W * (d + yc) ** 2)
    a33 += (D[1] + D[3]) * W
    omega = W * H
    bredt = 4 * omega**2 / np.sum(ell / (G * h_i))
    a77 = bredt + np.sum(G * h_i**3 * ell / 3)
    a55 = G * hw * 2 * H + 5 / 6 * G * (ht + hb) * W
    assert float(s.a_ij(1, 1)) == pytest.approx(E * np.sum(h_i * ell), rel=1e-12)
    assert float(s.a_ij(3, 3)) == pytest.approx(a33, rel=1e-12)
    assert float(s.a_ij(5, 5)) == pytest.approx(a55, rel=1e-12)
    assert float(s.a_ij(7, 7)) == pytest.approx(a77, rel=1e-12)
    # Bredt: the shear flow K22 ψ is the same in every wall
    q = G * h_i * np.asarray(s.psi)
    np.testing.assert_allclose(q, q[0], rtol=1e-12)
    # and F_w stays single-valued: ∮ψ ds = ∮r_n ds = 2Ω, although ψ now differs from wall to wall
    assert float(np.sum(np.asarray(s.psi) * ell)) == pytest.approx(2 * omega, rel=1e-12)
    assert np.ptp(np.asarray(s.psi)) > 0.5 * 2 * omega / np.sum(ell)


def test_cus_box_couplings_a25_minus_a34():
    # CUS [θ]6: a25 = ∮K12 x dy/ds = K12 Ω and a34 = -K12 Ω, a17 = K12 ∮ψ ds = 2 K12 Ω (docs/theory.md §2)
    b = jaxbeam.box_beam_table_3_1(30.0)
    lam = b.walls
    s = section_jit(b.points, lam)
    K12 = float(wall_k_jit(lam)[0, 1])
    omega = 0.0254 * 0.00508
    assert s.a_ij(2, 5) == pytest.approx(K12 * omega, rel=1e-12)
    assert s.a_ij(3, 4) == pytest.approx(-K12 * omega, rel=1e-12)
    assert s.a_ij(1, 7) == pytest.approx(2 * K12 * omega, rel=1e-12)
    assert abs(K12) > 1e3  # the coupling is really there at 30°


# --- random sections: symmetry and definiteness ---------------------------------------------------------


@pytest.mark.parametrize("part", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_random_sections_symmetric_positive_definite(part):
    """Eight random sections, four in the default run (one compilation each) and four in CI's slow phase."""
    for pts, lam, cus in list(random_sections(0, 8))[4 * part : 4 * part + 4]:
        jaxbeam.structure.section.check_section(pts, lam)
        s = section_jit(pts, lam)
        for name, m in (("a", np.asarray(s.a)), ("mu", np.asarray(s.mu))):
            np.testing.assert_allclose(m, m.T, rtol=0, atol=0)
            dn = np.sqrt(np.diag(m))
            assert np.all(dn > 0), name
            assert np.linalg.eigvalsh(m / np.outer(dn, dn)).min() > 1e-12, name
        assert float(s.area) > 0 and float(s.perimeter) > 0
        if not cus:
            continue
        # CUS: the pole is the stiffness centroid, so a12 = ∮K11 x + K14 ∮dy/ds = 0, a13 = 0, and
        # a16 = ∮K11 F_w - K14 ∮r_t = 0 (F_w has zero K11-weighted mean; ∮r_t ds = ∮d(r²/2) = 0)
        scale = np.sqrt(np.asarray(s.a)[0, 0] * np.diag(np.asarray(s.a)))
        for j in (1, 2, 5):
            assert abs(float(s.a[0, j])) <= 1e-10 * scale[j]


# --- invariances ----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pentagon_design():
    rng = np.random.default_rng(7)
    pts = convex_polygon(rng, 5)
    lam = random_laminate(rng, 3)  # unsymmetric, unbalanced: B ≠ 0, every K_ij ≠ 0
    return pts, lam


def _compare_sections(s1, s2, rtol=1e-10):
    for field in ("a", "mu", "b"):
        x, y = np.asarray(getattr(s1, field)), np.asarray(getattr(s2, field))
        tol = rtol * np.abs(x).max() if field == "b" else rtol * np.sqrt(np.outer(np.diag(np.abs(x)), np.diag(np.abs(x))))
        np.testing.assert_array_less(np.abs(x - y), tol + 1e-300, err_msg=field)
    for field in ("area", "perimeter"):
        assert float(getattr(s1, field)) == pytest.approx(float(getattr(s2, field)), rel=rtol)


def test_invariant_to_starting_vertex(pentagon_design):
    pts, lam = pentagon_design
    ref = section_jit(pts, lam)
    for k in (1, 2, 4):
        _compare_sections(ref, section_jit(np.roll(pts, k, axis=0), lam))


def test_invariant_to_starting_vertex_with_per_wall_laminates(pentagon_design):
    pts, _ = pentagon_design
    rng = np.random.default_rng(11)
    walls = [random_laminate(rng, 3) for _ in range(5)]
    ref = section_jit(pts, tuple(walls))
    for k in (1, 3):
        rolled = tuple(np.roll(np.arange(5), k))  # wall i runs from vertex i: roll the laminates with the points
        _compare_sections(ref, section_jit(np.roll(pts, k, axis=0), tuple(walls[i] for i in rolled)))


def test_invariant_to_translation(pentagon_design):
    pts, lam = pentagon_design
    ref = section_jit(pts, lam)
    for shift in ((1.5, -0.7), (-20.0, 3.0)):
        s = section_jit(pts + np.array(shift), lam)
        _compare_sections(ref, s, rtol=1e-9)
        np.testing.assert_allclose(np.asarray(s.centroid), np.asarray(ref.centroid) + shift, rtol=1e-12)


@pytest.mark.parametrize("n_gauss", [2, 5])
def test_invariant_to_quadrature_order(pentagon_design, n_gauss):
    # integrands are polynomials of degree ≤ 2 on each wall: 2 Gauss points are exact
    pts, lam = pentagon_design
    ref, s = section_jit(pts, lam, n_gauss=3), section_jit(pts, lam, n_gauss=n_gauss)
    _compare_sections(ref, s, rtol=1e-12)
    w_ref, w = (np.asarray(freqs_jit(x.a, x.mu, 1.5, "full", 6)) for x in (ref, s))
    np.testing.assert_allclose(w[:12], w_ref[:12], rtol=1e-11)


def test_frequencies_invariant_to_starting_vertex_and_translation(pentagon_design):
    pts, lam = pentagon_design
    ref = np.asarray(jaxbeam.modes(jaxbeam.beam(pts, lam, 1.5), n_terms=6, model="full").frequencies)
    for moved in (np.roll(pts, 2, axis=0), pts + np.array([3.0, -1.0]), np.roll(pts, -1, axis=0) - 0.25):
        w = np.asarray(jaxbeam.modes(jaxbeam.beam(moved, lam, 1.5), n_terms=6, model="full").frequencies)
        np.testing.assert_allclose(w[:12], ref[:12], rtol=1e-10)


# --- bad input --------------------------------------------------------------------------------------------

BOX = np.array([[0.1, -0.05], [0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05]])


@pytest.mark.parametrize(
    "points, match",
    [
        (BOX[::-1], r"counter-clockwise \(signed area -0\.02\d* m\^2 <= 0\)"),
        (BOX[[0, 2, 1, 3]], r"self-intersecting: wall 0 \(\[0\.1, -0\.05\] -> \[-0\.1, 0\.05\]\) crosses wall 2"),
        (np.insert(BOX, 2, BOX[1], axis=0), r"zero-length wall 1 from vertex 1 \[0\.1, 0\.05\]"),
        (BOX[:2], r"shape \(V, 2\) with V >= 3, got shape \(2, 2\)"),
        (np.where(BOX == 0.1, np.nan, BOX), r"must be finite, got \[\[nan"),
        (np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.0]]), r"self-intersecting|fold back"),
    ],
    ids=["clockwise", "bow-tie", "repeated-vertex", "too-few", "nan", "degenerate"],
)
def test_bad_polygon_rejected(points, match, aluminium):
    lam = jaxbeam.laminate([0.0], 1e-3, aluminium)
    with pytest.raises(ValueError, match=match):
        jaxbeam.beam(points, lam, 1.0)
    with pytest.raises(ValueError, match=match):
        section_properties(points, lam)


def test_wall_count_must_match_polygon(aluminium):
    lam = jaxbeam.laminate([0.0], 1e-3, aluminium)
    with pytest.raises(ValueError, match=r"got 3 wall laminates for a polygon of 4 walls"):
        jaxbeam.beam(BOX, [lam, lam, lam], 1.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(width=-0.1, depth=0.05), r"width=-0\.1 m must be positive"),
        (dict(width=0.1, depth=0.0), r"depth=0\.0 m must be positive"),
        (dict(width=0.1, depth=0.05, length=-2.0), r"length=-2\.0 m must be positive"),
        (dict(width=0.1, depth=0.05, length=float("nan")), r"length=nan"),
    ],
)
def test_bad_box_dimensions_rejected(kwargs, match, aluminium):
    lam = jaxbeam.laminate([0.0], 1e-3, aluminium)
    kwargs = {"length": 1.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        jaxbeam.box_beam(kwargs["width"], kwargs["depth"], lam, kwargs["length"])


@pytest.mark.parametrize("n_gauss, match", [(0, r"n_gauss=0 must be >= 1"), (2.0, r"n_gauss=2\.0 must be an integer")])
def test_bad_quadrature_order_rejected(n_gauss, match, aluminium):
    lam = jaxbeam.laminate([0.0], 1e-3, aluminium)
    with pytest.raises(ValueError, match=match):
        section_properties(BOX, lam, n_gauss=n_gauss)
