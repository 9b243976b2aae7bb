"""Orthotropic materials: compliance, 3-D and reduced stiffness, admissibility (jaxbeam/materials.py)."""

import numpy as np
import pytest

import jaxbeam
from jaxbeam.structure.materials import (
    GRAPHITE_EPOXY_IMPERIAL,
    GRAPHITE_EPOXY_TABLE_3_1,
    LBF_S2_PER_IN4,
    PSI,
    compliance,
    reduced_stiffness,
    stiffness,
    transversely_isotropic_from_minor,
)

RTOL = 1e-12  # exact formulas, float64


def _mat(**over):
    base = dict(E1=129e9, E2=11e9, E3=11e9, G12=6.6e9, G13=6.6e9, G23=4e9, nu12=0.28, nu13=0.28, nu23=0.4, rho=1600.0)
    base.update(over)
    return jaxbeam.orthotropic(**base)


def test_stiffness_inverts_compliance():
    m = _mat()
    C, S = np.asarray(stiffness(m)), np.asarray(compliance(m))
    np.testing.assert_allclose(C @ S, np.eye(6), atol=1e-12)
    np.testing.assert_allclose(S, S.T, rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(S) > 0)


def test_isotropic_stiffness_is_lame():
    E, nu = 70e9, 0.3
    m = jaxbeam.isotropic(E=E, nu=nu, rho=2700.0)
    lam, G = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    C = np.zeros((6, 6))
    C[:3, :3] = lam
    C[np.arange(3), np.arange(3)] = lam + 2 * G
    C[np.arange(3, 6), np.arange(3, 6)] = G
    np.testing.assert_allclose(np.asarray(stiffness(m)), C, rtol=RTOL, atol=RTOL * E)
    assert float(m.G12) == pytest.approx(G, rel=RTOL)


def test_reduced_stiffness_is_plane_stress_q_and_condensed_c():
    m = _mat()
    E1, E2, G12, nu12 = 129e9, 11e9, 6.6e9, 0.28
    nu21 = nu12 * E2 / E1
    den = 1 - nu12 * nu21
    Q_expected = np.array([[E1 / den, nu12 * E2 / den, 0], [nu12 * E2 / den, E2 / den, 0], [0, 0, G12]])
    Q, Qs = (np.asarray(v) for v in reduced_stiffness(m))
    np.testing.assert_allclose(Q, Q_expected, rtol=RTOL, atol=RTOL * E1)
    # Appendix A route: Q_ij = C_ij - C_i3 C_j3 / C33 over (1, 2, 6)
    C = np.asarray(stiffness(m))
    idx = [0, 1, 5]
    Q_app = C[np.ix_(idx, idx)] - np.outer(C[idx, 2], C[idx, 2]) / C[2, 2]
    np.testing.assert_allclose(Q, Q_app, rtol=1e-10, atol=1e-10 * E1)
    np.testing.assert_allclose(Qs, [4e9, 6.6e9], rtol=RTOL)  # (Q44, Q55) = (G23, G13)


def test_table_3_1_minor_ratios_converted_by_reciprocity():
    m = GRAPHITE_EPOXY_TABLE_3_1
    assert float(m.nu12) == pytest.approx(0.00625 * 206.75 / 5.17, rel=RTOL)
    assert float(m.nu13) == pytest.approx(0.00625 * 206.75 / 5.17, rel=RTOL)
    assert float(m.nu23) == pytest.approx(0.25, rel=RTOL)
    assert float(m.E3) == float(m.E2) and float(m.G13) == float(m.G23)
    # ν12/E1 = ν21/E2 holds by construction: the compliance is symmetric
    S = np.asarray(compliance(m))
    np.testing.assert_allclose(S, S.T, rtol=0, atol=0)


def test_imperial_material_is_exact_conversion():
    m = GRAPHITE_EPOXY_IMPERIAL
    assert float(m.E1) == pytest.approx(30e6 * 6894.757293168361, rel=RTOL)
    assert float(m.rho) == pytest.approx(1.43e-4 * 4.4482216152605 / 0.0254**4, rel=RTOL)
    assert PSI == pytest.approx(4.4482216152605 / 0.0254**2, rel=RTOL)
    assert LBF_S2_PER_IN4 == pytest.approx(PSI / 0.0254**2, rel=RTOL)
    # the printed SI constants are rounded conversions of the imperial ones
    si = GRAPHITE_EPOXY_TABLE_3_1
    for k in ("E1", "E2", "G12", "G23", "rho"):
        assert float(getattr(si, k)) == pytest.approx(float(getattr(m, k)), rel=2e-3), k


def test_material_lookup():
    assert jaxbeam.get_material("graphite-epoxy-imperial") is GRAPHITE_EPOXY_IMPERIAL
    with pytest.raises(ValueError, match=r"unknown material 'unobtainium'"):
        jaxbeam.get_material("unobtainium")


# --- bad input --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "over, match",
    [
        (dict(E1=11e9, E2=11e9, nu12=1.2), r"nu12=1\.2"),
        (dict(E2=11e9, E3=1e9, nu23=4.0), r"nu23=4\.0"),
        (dict(nu13=-5.0), r"nu13=-5\.0"),
        (dict(nu12=float("nan")), r"nu12=\S*nan"),
        (dict(E1=-1.0), r"E1=-1\.0"),
        (dict(G12=0.0), r"G12=0\.0"),
        (dict(G23=float("inf")), r"G23=inf"),
        (dict(rho=-1600.0), r"rho=-1600\.0"),
    ],
)
def test_inadmissible_constants_rejected(over, match):
    with pytest.raises(ValueError, match=match):
        _mat(**over)


def test_nu12_0_9_with_equal_moduli_rejected():
    # E1 = E2 (= E3): nu12 = 0.9 passes the pairwise bound |nu12| < sqrt(E1/E2) = 1 but the normal
    # compliance block is indefinite (isotropic: nu < 1/2)
    with pytest.raises(ValueError, match=r"inadmissible Poisson ratios nu12=0\.9"):
        jaxbeam.isotropic(E=70e9, nu=0.9, rho=2700.0)
    with pytest.raises(ValueError, match=r"inadmissible Poisson ratios nu12=0\.9"):
        _mat(E1=11e9, E2=11e9, E3=11e9, nu12=0.9, nu13=0.3, nu23=0.3)


def test_pairwise_admissible_but_not_positive_definite_rejected():
    # |ν| < 1 = sqrt(Ei/Ej) for every pair, but 1 - 3ν² - 2ν³ < 0 at ν = 0.6
    with pytest.raises(ValueError, match=r"nu12=0\.6, nu13=0\.6, nu23=0\.6"):
        jaxbeam.orthotropic(E1=1e9, E2=1e9, E3=1e9, G12=1e9, G13=1e9, G23=1e9, nu12=0.6, nu13=0.6, nu23=0.6, rho=1.0)


def test_minor_ratio_constructor_validates():
    with pytest.raises(ValueError, match=r"nu12="):
        # ν21 = 0.2 with E1/E2 = 40 gives ν12 = 8 > sqrt(40)
        transversely_isotropic_from_minor(E1=40e9, E2=1e9, G12=1e9, G23=1e9, nu21=0.2, nu32=0.2, rho=1.0)
