"""Laminates: rotated reduced stiffness, A/B/D, shear, mass terms, hoop-free K (jaxbeam/laminate.py)."""

import csv
from importlib import resources

import jax.numpy as jnp
import numpy as np
import pytest

import jaxbeam
from jaxbeam.structure.laminate import (
    SHEAR_CORRECTION,
    hoop_free_stiffness,
    laminate_stiffness,
    ply_interfaces,
    rotated_reduced_stiffness,
)

RTOL = 1e-12


def _read_ochsner():
    text = resources.files("jaxbeam.cases").joinpath("data/clt_ochsner_4_2.csv").read_text()
    rows = [r for r in csv.DictReader(line for line in text.splitlines() if not line.startswith("#"))]
    return {r["quantity"]: (float(r["value"]), r["unit"]) for r in rows}


@pytest.fixture(scope="module")
def ochsner():
    # only in-plane constants are given; plane-stress Q does not depend on E3, G13, G23, nu13, nu23, so any
    # admissible values do
    mat = jaxbeam.orthotropic(
        E1=129e9, E2=11e9, E3=11e9, G12=6.6e9, G13=6.6e9, G23=4.0e9, nu12=0.28, nu13=0.28, nu23=0.4, rho=1600.0
    )
    lam = jaxbeam.laminate([45, -45, 0, 90, 90, 0, -45, 45], 1e-3, mat)
    return mat, lam, _read_ochsner()


SCALE = {"MPa": 1e6, "1e3 N/m": 1e3, "1e-3 N m": 1e-3}


def test_ochsner_4_2_reduced_stiffness(ochsner):
    mat, _, ref = ochsner
    Qbar = {a: np.asarray(rotated_reduced_stiffness(mat, jnp.deg2rad(a))[0]) for a in (45.0, 0.0)}
    idx = {"11": (0, 0), "12": (0, 1), "16": (0, 2), "22": (1, 1), "26": (1, 2), "66": (2, 2)}
    checked = 0
    for name, (value, unit) in ref.items():
        if not name.startswith("Q"):
            continue
        comp, angle = name.removeprefix("Qbar").removeprefix("Q").split("_")
        got = Qbar[float(angle)][idx[comp]] / SCALE[unit]
        assert got == pytest.approx(value, rel=1e-6), name
        checked += 1
    assert checked == 10


def test_ochsner_4_2_laminate_abd(ochsner):
    _, lam, ref = ochsner
    ls = laminate_stiffness(lam)
    A, B, D = (np.asarray(m) for m in (ls.A, ls.B, ls.D))
    idx = {"11": (0, 0), "12": (0, 1), "16": (0, 2), "22": (1, 1), "26": (1, 2), "66": (2, 2)}
    checked, max_rel = 0, 0.0
    for name, (value, unit) in ref.items():
        if name[0] not in "AD":
            continue
        got = {"A": A, "D": D}[name[0]][idx[name[1:]]] / SCALE[unit]
        if value == 0.0:  # A16 = A26 = 0 exactly (balanced): compare absolutely, against the A11 scale
            assert abs(got) <= 1e-12 * ref["A11"][0], name
        else:
            assert got == pytest.approx(value, rel=1e-6), name
            max_rel = max(max_rel, abs(got / value - 1))
        checked += 1
    assert checked == 12
    # symmetric lay-up: B = 0 exactly up to rounding
    assert np.max(np.abs(B)) <= 1e-12 * np.max(np.abs(A)) * 8e-3
    print(f"Ochsner 4.2 max rel error {max_rel:.2e}")


def test_isotropic_ply_is_rotation_invariant(aluminium):
    Q0, S0 = (np.asarray(v) for v in rotated_reduced_stiffness(aluminium, jnp.asarray(0.0)))
    for ang in (17.0, 45.0, -60.0, 90.0):
        Q, S = (np.asarray(v) for v in rotated_reduced_stiffness(aluminium, jnp.deg2rad(ang)))
        np.testing.assert_allclose(Q, Q0, rtol=0, atol=1e-12 * Q0[0, 0])
        np.testing.assert_allclose(S, S0, rtol=0, atol=1e-12 * Q0[0, 0])


def test_quasi_isotropic_laminate_returns_isotropic_membrane_stiffness(ochsner):
    # [0/45/-45/90]s: A is isotropic — A11 = A22, A16 = A26 = 0, A66 = (A11 - A12)/2 — for any ply material
    mat = ochsner[0]
    lam = jaxbeam.laminate([0, 45, -45, 90, 90, -45, 45, 0], 0.125e-3, mat)
    A = np.asarray(laminate_stiffness(lam).A)
    assert A[1, 1] == pytest.approx(A[0, 0], rel=1e-12)
    assert A[2, 2] == pytest.approx(0.5 * (A[0, 0] - A[0, 1]), rel=1e-12)
    assert abs(A[0, 2]) <= 1e-12 * A[0, 0] and abs(A[1, 2]) <= 1e-12 * A[0, 0]
    # the isotropic invariants U1, U5 of the ply
    Q = np.asarray(rotated_reduced_stiffness(mat, jnp.asarray(0.0))[0])
    U1 = (3 * Q[0, 0] + 3 * Q[1, 1] + 2 * Q[0, 1] + 4 * Q[2, 2]) / 8
    U5 = (Q[0, 0] + Q[1, 1] - 2 * Q[0, 1] + 4 * Q[2, 2]) / 8
    h = 1e-3
    assert A[0, 0] == pytest.approx(U1 * h, rel=1e-12)
    assert A[2, 2] == pytest.approx(U5 * h, rel=1e-12)


def test_abd_of_isotropic_plate(aluminium):
    E, nu, rho, h = 70e9, 0.3, 2700.0, 2e-3
    lam = jaxbeam.laminate([0.0, 33.0, -71.0], [0.5e-3, 1.0e-3, 0.5e-3], aluminium)
    ls = laminate_stiffness(lam)
    Qiso = E / (1 - nu**2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    np.testing.assert_allclose(np.asarray(ls.A), Qiso * h, rtol=RTOL, atol=RTOL * E * h)
    np.testing.assert_allclose(np.asarray(ls.B), 0.0, atol=RTOL * E * h * h)
    np.testing.assert_allclose(np.asarray(ls.D), Qiso * h**3 / 12, rtol=1e-11, atol=1e-11 * E * h**3)
    G = E / (2 * (1 + nu))
    np.testing.assert_allclose(np.asarray(ls.As), SHEAR_CORRECTION * G * h * np.eye(2), rtol=RTOL, atol=1e-3)
    assert float(ls.m0) == pytest.approx(rho * h, rel=RTOL)
    assert abs(float(ls.m1)) <= 1e-15 * rho * h * h
    assert float(ls.m2) == pytest.approx(rho * h**3 / 12, rel=1e-11)


def test_unsymmetric_laminate_coupling_and_parallel_axis(ochsner):
    # a single ply offset: B = Q t ē, D = Q (t³/12 + t ē²) for each ply — the parallel-axis theorem
    mat = ochsner[0]
    t = np.array([0.3e-3, 0.7e-3])
    lam = jaxbeam.laminate([0.0, 90.0], t, mat)
    ls = laminate_stiffness(lam)
    n = np.asarray(ply_interfaces(lam))
    np.testing.assert_allclose(n, [-0.5e-3, -0.2e-3, 0.5e-3], rtol=0, atol=1e-18)
    Q = [np.asarray(rotated_reduced_stiffness(mat, jnp.deg2rad(a))[0]) for a in (0.0, 90.0)]
    cen = 0.5 * (n[:-1] + n[1:])
    B = sum(Qk * tk * ck for Qk, tk, ck in zip(Q, t, cen))
    D = sum(Qk * (tk**3 / 12 + tk * ck**2) for Qk, tk, ck in zip(Q, t, cen))
    np.testing.assert_allclose(np.asarray(ls.B), B, rtol=1e-12, atol=1e-12 * np.abs(B).max())
    np.testing.assert_allclose(np.asarray(ls.D), D, rtol=1e-12, atol=1e-12 * np.abs(D).max())
    assert np.abs(B).max() > 1e3  # really coupled


def test_hoop_free_stiffness_is_schur_complement(ochsner):
    # N_ss = 0 eliminates ε_ss: the condensed compliance is the (zz, sz, κzz, κsz) block of the inverse
    mat = ochsner[0]
    lam = jaxbeam.laminate([25.0, -40.0, 70.0], [0.2e-3, 0.5e-3, 0.3e-3], mat)  # unsymmetric, unbalanced
    ls = laminate_stiffness(lam)
    A, B, D = (np.asarray(m) for m in (ls.A, ls.B, ls.D))
    # order (ε_ss, ε_zz, γ_sz, κ_zz, κ_sz) — the hoop curvature is not a variable of the wall
    full = np.block([[A, B[:, 1:]], [B[1:, :], D[1:, 1:]]])
    K_ref = np.linalg.inv(np.linalg.inv(full)[1:, 1:])
    K = np.asarray(hoop_free_stiffness(ls))
    np.testing.assert_allclose(K, K_ref, rtol=1e-9, atol=1e-9 * np.abs(K_ref).max())
    # axial stiffness K11 = A22 - A12²/A11, K44 = D22 - B12²/A11 (docs/theory.md §2)
    assert K[0, 0] == pytest.approx(A[1, 1] - A[0, 1] ** 2 / A[0, 0], rel=1e-12)
    assert K[2, 2] == pytest.approx(D[1, 1] - B[0, 1] ** 2 / A[0, 0], rel=1e-12)
    assert np.all(np.linalg.eigvalsh(K / np.sqrt(np.outer(np.diag(K), np.diag(K)))) > 0)


def test_angle_convention_hoop_vs_span(ochsner):
    # θ = 0: fibres along s (hoop, index 1); θ = 90°: along z (span, index 2)
    mat = ochsner[0]
    A0 = np.asarray(laminate_stiffness(jaxbeam.laminate([0.0], 1e-3, mat)).A)
    A90 = np.asarray(laminate_stiffness(jaxbeam.laminate([90.0], 1e-3, mat)).A)
    assert A0[0, 0] > 10 * A0[1, 1]
    assert A90[1, 1] > 10 * A90[0, 0]
    assert A90[1, 1] == pytest.approx(A0[0, 0], rel=1e-12)


# --- bad input --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "angles, t, match",
    [
        ([0.0, 45.0], -1e-3, r"ply thicknesses=\[-0\.001, -0\.001\]"),
        ([0.0, 45.0], [1e-3, 0.0], r"ply thicknesses=\[0\.001,\s*0\.\s*\] \(shape \(2,\)\) m must be positive"),
        ([0.0, 45.0], [1e-3, float("nan")], r"ply thicknesses=\[0\.001,\s+nan\]"),
        ([0.0, float("nan")], 1e-3, r"ply angles \(rad\)=\[\s*0\.,\s+nan\]"),
        ([0.0, float("inf")], 1e-3, r"ply angles \(rad\)=\[\s*0\.,\s+inf\]"),
        ([], 1e-3, r"non-empty"),
        ([0.0, 45.0], [1e-3, 1e-3, 1e-3], r"one per ply \(2\), got shape \(3,\)"),
    ],
)
def test_bad_laminate_rejected(angles, t, match, aluminium):
    with pytest.raises(ValueError, match=match):
        jaxbeam.laminate(angles, t, aluminium)


def test_material_count_must_match(aluminium):
    with pytest.raises(ValueError, match=r"one per ply \(3\), got 2"):
        jaxbeam.laminate([0, 1, 2], 1e-3, [aluminium, aluminium])
