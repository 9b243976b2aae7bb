"""Piezo materials, layers as plies, channel coefficients C11/C22 and the control matrix K_c."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxbeam as jb
from jaxbeam.control import closed_loop as cl
from jaxbeam.structure import piezo as pz
from jaxbeam.structure.galerkin import basis_values
from jaxbeam.structure.laminate import laminate_stiffness
from jaxbeam.structure.materials import reduced_stiffness

pytestmark = pytest.mark.timeout(120)


def test_pzt4_reduced_constants():
    m = pz.PZT4
    assert float(m.e31) == pytest.approx(-5.202 - 74.30 * 15.101 / 115, rel=1e-12)
    assert float(m.e31) == pytest.approx(-14.96, abs=5e-3)  # docs/theory.md §5
    assert float(m.eps33) == pytest.approx(5.62e-9 + 15.101**2 / 115e9, rel=1e-12)
    Q, Qs = reduced_stiffness(m.elastic)
    assert float(Q[0, 0]) == pytest.approx(139e9 - 74.30e9**2 / 115e9, rel=1e-10)
    assert float(Q[1, 1]) == pytest.approx(float(Q[0, 0]), rel=1e-12)
    assert float(Q[0, 1]) == pytest.approx(77.77e9 - 74.30e9**2 / 115e9, rel=1e-10)
    assert float(Q[2, 2]) == pytest.approx(0.5 * (139e9 - 77.77e9), rel=1e-10)
    assert float(Qs[0]) == pytest.approx(25.59e9, rel=1e-10)


def test_pzt5h_constants():
    m = pz.PZT5H
    Q, _ = reduced_stiffness(m.elastic)
    assert float(Q[0, 0]) == pytest.approx(68.36e9, rel=1e-4)  # Table 4.1 (E = 63 GPa, docs/theory.md §6)
    assert float(m.e31) == pytest.approx(-11.35, abs=5e-3)
    assert float(m.eps33) == pytest.approx(1.593e-8)


def _contour(points):
    P = np.asarray(points)
    Pn = np.roll(P, -1, axis=0)
    ell = np.linalg.norm(Pn - P, axis=1)
    return P, Pn, ell


def test_c11_closed_form_centred_layer():
    """A layer at the wall's mid-surface on every wall: C11 = ē31² h (1 − A12/A11)^k (∮|y|ds)² / (ε̄33 L ∮ds),
    k = 1 (eq 4.23 sensor) or 2 (hoop strain in the sensor too); docs/theory.md §5's formula for A12 → 0."""
    b = jb.diamond_wing(20.0)
    h = 2e-4
    for hoop_sensor, k in ((False, 1), (True, 2)):
        lay = pz.piezo_layout([pz.piezo_layer("flap", h, position=3)], sensor_hoop=hoop_sensor)
        cc = pz.channel_coefficients(b, lay)
        walls, _ = pz.adaptive_walls(b, lay)
        ls = laminate_stiffness(walls[0])
        hoop = float(ls.A[0, 1] / ls.A[0, 0])
        sec = pz.adaptive_beam(b, lay).section()
        P, Pn, ell = _contour(sec.points)
        abs_y = np.sum(ell * (np.abs(P[:, 1]) + np.abs(Pn[:, 1])) / 2)  # |y| is linear on each diamond wall
        e31, eps = float(pz.PZT4.e31), float(pz.PZT4.eps33)
        expected = e31**2 * h * (1 - hoop) ** k * abs_y**2 / (eps * float(b.length) * ell.sum())
        assert float(cc.c[0]) == pytest.approx(expected, rel=1e-10)
        assert float(cc.c[1]) == 0.0 and float(cc.present[1]) == 0.0
        assert float(cc.c[0]) > 0


def test_sign_change_inside_a_wall_is_exact():
    """Flap electrodes on the box webs (sign(y) changes mid-wall): ∮ sign(y) y ds = ∮ |y| ds exactly."""
    v = pz._signed_linear_integral(jnp.asarray(-1.0), jnp.asarray(3.0), jnp.asarray(-1.0), jnp.asarray(3.0), 4.0)
    assert float(v) == pytest.approx((1 * 1 + 3 * 3) / 2, rel=1e-14)


def test_layers_change_mass_and_stiffness():
    b = jb.diamond_wing(30.0)
    lay = pz.default_layout("diamond-wing")
    ab = pz.adaptive_beam(b, lay)
    s0, s1 = b.section(), ab.section()
    rho_h = sum(float(L.material.elastic.rho) * float(L.thickness) for L in lay.layers)
    assert float(s1.b_i(1) - s0.b_i(1)) == pytest.approx(rho_h * float(s0.perimeter), rel=1e-12)
    assert float(s1.a_ij(3, 3)) > float(s0.a_ij(3, 3))
    w0 = np.asarray(jb.modes(b, n_terms=6).frequencies[:2])
    w1 = np.asarray(jb.modes(ab, n_terms=6).frequencies[:2])
    assert np.all(np.abs(w1 / w0 - 1) > 0.01)


def test_partial_coverage_makes_per_wall_laminates():
    b = jb.box_beam_table_3_1(15.0)
    lay = pz.default_layout("box-beam")
    ab = pz.adaptive_beam(b, lay)
    assert isinstance(ab.walls, tuple) and [w.n_plies for w in ab.walls] == [7, 7, 7, 7]
    walls, index = pz.adaptive_walls(b, lay)
    assert index[1] == {"flap": 6} and index[0] == {"chord": 6}
    cc = pz.channel_coefficients(b, lay)
    assert np.all(np.asarray(cc.c) > 0)


def test_tip_rotation_vectors_and_control_matrix():
    b = jb.diamond_wing(0.0)
    n = 6
    F = np.asarray(pz.tip_rotation_vectors("shearable", n, b.length))
    assert F.shape == (4 * n, 2)
    # F_x lives in the θx block, F_y in the θy block, and N_k(1) = 1 for the Legendre basis ξ P_k(2ξ − 1)
    assert np.allclose(F[2 * n : 3 * n, 0], 1.0) and np.allclose(np.delete(F[:, 0], np.s_[2 * n : 3 * n]), 0)
    assert np.allclose(F[3 * n :, 1], 1.0)
    Kc = np.asarray(pz.control_matrix(jnp.array([2.0, 3.0]), jnp.asarray(F)))
    assert np.allclose(Kc, Kc.T) and np.linalg.matrix_rank(Kc) == 2
    # unshearable model: θx = −v_P'
    Fu = np.asarray(pz.tip_rotation_vectors("unshearable", n, 2.0))
    assert np.allclose(Fu[n:, 0], -basis_values(n, 2, 1.0, 1)[:, 0] / 2.0)
    with pytest.raises(ValueError, match="extension-twist"):
        pz.tip_rotation_vectors("extension-twist", n, 2.0)


def test_bad_input_raises():
    b = jb.diamond_wing(0.0)
    with pytest.raises(ValueError, match=r"thickness=-0\.001"):
        pz.piezo_layer("flap", -1e-3)
    with pytest.raises(ValueError, match="unknown piezo channel 'twist'"):
        pz.piezo_layer("twist", 1e-3)
    with pytest.raises(ValueError, match="unknown piezo material 'PZT-9'"):
        pz.piezo_layer("flap", 1e-3, "PZT-9")
    with pytest.raises(ValueError, match="position='middle'"):
        pz.piezo_layer("flap", 1e-3, position="middle")
    with pytest.raises(ValueError, match="more than one layer"):
        pz.piezo_layout([pz.piezo_layer("flap", 1e-3), pz.piezo_layer("flap", 1e-3)])
    with pytest.raises(ValueError, match="piezo thickness 0.02 m on wall 0 exceeds the host wall thickness 0.01"):
        cl.check_design(b, pz.piezo_layout([pz.piezo_layer("flap", 0.02)]))
    with pytest.raises(ValueError, match="wall index 4 is out of range"):
        cl.check_design(b, pz.piezo_layout([pz.piezo_layer("flap", 1e-3, walls=(0, 4))]))
    with pytest.raises(ValueError, match="position=9"):
        cl.check_design(b, pz.piezo_layout([pz.piezo_layer("flap", 1e-3, position=9)]))
    with pytest.raises(ValueError, match="no default piezo layout"):
        pz.default_layout("wing")


@pytest.mark.slow
def test_both_channel_layer_equals_a_single_channel_layer_of_the_same_ply():
    # one ply serving both channels: each channel's coefficients are exactly those of a one-channel layer of the
    # same thickness and position (superposition of the two electrode patterns on one ply)
    b = jb.diamond_wing(30.0)
    both = pz.channel_coefficients(b, pz.piezo_layout([pz.piezo_layer("both", 1e-3)]))
    for k, ch in enumerate(pz.CHANNELS):
        one = pz.channel_coefficients(b, pz.piezo_layout([pz.piezo_layer(ch, 1e-3)]))
        for f in ("c", "moment", "sensor"):
            np.testing.assert_allclose(np.asarray(getattr(both, f))[k], np.asarray(getattr(one, f))[k], rtol=1e-13)
    # the same PZT as two stacked 0.5 mm layers gives about half of each C (the thesis's 0.05 s peak needs the ply)
    stacked = pz.channel_coefficients(b, pz.default_layout("diamond-wing"))
    assert 1.9 < float(both.c[0] / stacked.c[0]) < 2.1
    assert pz.piezo_layout([pz.piezo_layer("both", 1e-3)]).channels == pz.CHANNELS


def test_both_channel_layer_needs_one_sign_per_wall():
    box = jb.box_beam_table_3_1(0.0)  # every flange straddles x = 0, every web y = 0
    with pytest.raises(ValueError, match="wall\\(s\\) .* cross"):
        pz.channel_coefficients(box, pz.piezo_layout([pz.piezo_layer("both", 0.1e-3)]))
    with pytest.raises(ValueError, match="more than one layer"):
        pz.piezo_layout([pz.piezo_layer("both", 1e-3), pz.piezo_layer("flap", 1e-3)])


def test_both_channel_table_parses_and_rejects_a_mix():
    from jaxbeam.design.control_tables import parse_piezo

    lay = parse_piezo({"both": {"thickness": 1e-3}}, {})
    assert lay.channels == pz.CHANNELS and lay.layers[0].channel == "both"
    with pytest.raises(ValueError, match=r"\[piezo.both\] serves both channels"):
        parse_piezo({"both": {"thickness": 1e-3}, "chord": {"thickness": 1e-3}}, {})
