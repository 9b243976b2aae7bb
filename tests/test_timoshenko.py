"""Piezo-laminated Timoshenko beam of thesis sec. 4.4.1 (Tables 4.2–4.7): jaxbeam.cases.timoshenko."""

import argparse  # noqa: I001  (jaxbeam is imported before jax: it enables float64)
import json
import math

import jaxbeam  # noqa: F401  (first: enables float64)
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxbeam.cases import timoshenko as tb
from jaxbeam.cli.timoshenko import published_rows, register, validation_rows
from jaxbeam.structure.laminate import rotated_reduced_stiffness
from jaxbeam.structure.materials import reduced_stiffness

G_MAX = {"symmetric": 24.3, "nonsymmetric": 21.55}


@pytest.fixture(scope="module")
def beams():
    return {name: tb.timoshenko_beam(name) for name in tb.LAYUPS}


@pytest.fixture(scope="module")
def rows():
    return published_rows()


def hz(beam, G, method="exact", **kw):
    return np.asarray(tb.timoshenko_frequencies_hz(beam, G, 3, method, **kw))


# --- inputs and section constants ------------------------------------------------------------------


def test_table_4_1_reduced_stiffness_and_axis_mapping():
    Q, _ = reduced_stiffness(tb.PZT5H_TABLE_4_1)
    assert float(Q[0, 0]) == pytest.approx(68.36e9, rel=1e-4)  # docs/theory.md §6 check (E = 63 GPa, not 6.3)
    Qh, _ = reduced_stiffness(tb.GRAPHITE_EPOXY_TABLE_4_1)
    assert float(Qh[0, 0]) == pytest.approx(145.7e9, rel=1e-3)
    assert float(Qh[1, 1]) == pytest.approx(9.708e9, rel=1e-3)
    # beam "0°" (fibres along the span) is laminate θ = 90°: the zz (index 2 → [1, 1]) stiffness is Q11
    Qbar0, Qs0 = rotated_reduced_stiffness(tb.GRAPHITE_EPOXY_TABLE_4_1, jnp.deg2rad(90.0))
    Qbar90, Qs90 = rotated_reduced_stiffness(tb.GRAPHITE_EPOXY_TABLE_4_1, jnp.deg2rad(0.0))
    assert float(Qbar0[1, 1]) == pytest.approx(float(Qh[0, 0]), rel=1e-12)
    assert float(Qbar90[1, 1]) == pytest.approx(float(Qh[1, 1]), rel=1e-12)
    # span–thickness shear: G13 for beam-0°, G23 for beam-90° (docs/theory.md §6)
    assert float(Qs0[0, 0]) == pytest.approx(7.1e9, rel=1e-12)
    assert float(Qs90[0, 0]) == pytest.approx(5.92e9, rel=1e-12)


def test_fbar_e31_h0_and_d11_over_fbar(beams):
    for name, beam in beams.items():
        sec = tb.section_constants(beam)
        assert float(tb.e31(beam)) == pytest.approx(-11.35, abs=5e-3)
        assert float(sec.h0) == pytest.approx(0.354e-3, rel=1e-12)
        assert float(tb.fbar(beam)) == pytest.approx(5.146e-3, rel=1e-4)
        # D11/f̄ = 24.30 and 21.55: the largest gains in the tables (docs/theory.md §6)
        assert round(float(tb.d11(beam) / tb.fbar(beam)), 2) == pytest.approx(G_MAX[name], abs=1e-9)
    sym, non = (tb.section_constants(beams[k]) for k in ("symmetric", "nonsymmetric"))
    assert abs(float(sym.B11)) < 1e-9 * float(sym.A11) * 1e-3  # symmetric: B11 = 0
    assert float(non.B11) > 10.0  # non-symmetric: B11 = c (Q11 − Q22) t² ≈ 55.7 N m
    assert float(non.B11) == pytest.approx(0.0254 * (145.67e9 - 9.7085e9) * 0.127e-3**2, rel=1e-3)
    assert float(sym.A55) == pytest.approx(5 / 6 * 0.0254 * (2 * 24.8e9 * 0.2e-3 + 2 * (7.1e9 + 5.92e9) * 0.127e-3))


# --- Must show: thesis Tables 4.2–4.7 --------------------------------------------------------------------


@pytest.fixture(scope="module")
def table_values(beams, rows):
    out = {}
    for r in rows:
        key = (r["layup"], r["G"])
        if key not in out:
            out[key] = hz(beams[r["layup"]], r["G"])
    return out


def test_symmetric_rows_within_0p2_percent_of_analytic(rows, table_values):
    sym = [r for r in rows if r["layup"] == "symmetric"]
    assert len(sym) == 6
    for r in sym:
        ours = table_values[(r["layup"], r["G"])][r["mode"] - 1]
        assert abs(ours / r["analytic"] - 1) < 0.002, (r, ours)


def test_nonsymmetric_g0_within_0p2_percent_of_analytic(rows, table_values):
    non = [r for r in rows if r["layup"] == "nonsymmetric" and r["G"] == 0]
    assert len(non) == 3
    for r in non:
        ours = table_values[(r["layup"], r["G"])][r["mode"] - 1]
        assert abs(ours / r["analytic"] - 1) < 0.002, (r, ours)


def test_shear_rigid_model_reproduces_symmetric_analytic_column_to_rounding(beams, rows):
    """Finding: the thesis's symmetric Analytic values are those of the shear-rigid (A55 → ∞) model."""
    beam = beams["symmetric"]
    for r in (r for r in rows if r["layup"] == "symmetric"):
        ours = hz(beam, r["G"], shear_deformation=False)[r["mode"] - 1]
        assert abs(ours - r["analytic"]) <= 0.005 + 1e-9, (r, ours)


def test_sqrt_law_exact_in_shear_rigid_limit(beams):
    """f_n(G) = f_n(0) √(1 + G f̄/D11) holds exactly when A55 → ∞ (D_g is then the only G-dependence)."""
    beam = beams["symmetric"]
    ratio = float(tb.fbar(beam) / tb.d11(beam))
    f0 = hz(beam, 0.0, shear_deformation=False)
    for G in (3.0, 12.15, 24.3, 50.0):
        fG = hz(beam, G, shear_deformation=False)
        np.testing.assert_allclose(fG / f0, np.sqrt(1 + G * ratio), rtol=1e-10, atol=0)
        if G <= 24.3:  # with the tables' rounded 24.3 for D11/f̄ = 24.3021 the law is off by ≤ 2.1e-5 here
            assert np.max(np.abs(fG / f0 / np.sqrt(1 + G / 24.3) - 1)) < 2.2e-5


def test_sqrt_law_in_timoshenko_model_broken_only_by_shear(beams):
    """With finite A55 raising D_g raises the shear parameter D_g/(A55 L²): the ratio falls below the law,
    more for higher modes (measured 1.6e-5, 1.1e-4, 2.7e-4 at G = 24.3). Documented, not a tolerance."""
    beam = beams["symmetric"]
    law = math.sqrt(1 + 24.3 * float(tb.fbar(beam) / tb.d11(beam)))
    dev = 1 - hz(beam, 24.3) / hz(beam, 0.0) / law
    assert np.all(dev > 0) and np.all(np.diff(dev) > 0)
    assert np.all(dev < 5e-4)


def test_sign_s_irrelevant_for_symmetric_and_at_zero_gain(beams):
    sym = beams["symmetric"]
    np.testing.assert_allclose(hz(sym, 24.3, sign=1), hz(sym, 24.3, sign=-1), rtol=1e-10)
    non = beams["nonsymmetric"]
    np.testing.assert_allclose(hz(non, 0.0, sign=1), hz(non, 0.0, sign=-1), rtol=1e-12)
    # … but it matters for the non-symmetric beam under feedback (B11 ≠ 0 couples u0)
    assert np.all(np.abs(hz(non, 21.55, sign=1) / hz(non, 21.55, sign=-1) - 1) > 0.01)


def test_shear_rigid_symmetric_matches_euler_bernoulli_roots(beams):
    beam = beams["symmetric"]
    sec = tb.section_constants(beam)
    L = float(beam.length)
    roots = np.array([1.8751040687, 4.6940911330, 7.8547574382])
    w_eb = roots**2 / L**2 * math.sqrt(float(sec.D11 / sec.I1))
    w = np.asarray(tb.timoshenko_frequencies(beam, 0.0, 3, shear_deformation=False))
    # the only difference is the rotary inertia I3 (≤ 7e-5 here)
    np.testing.assert_allclose(w, w_eb, rtol=1e-4)
    assert np.all(w < w_eb)


# --- Must show: exact vs Galerkin ------------------------------------------------------------------------


@pytest.mark.parametrize("layup", ["symmetric", "nonsymmetric"])
@pytest.mark.parametrize("sign", [1, -1])
def test_exact_and_galerkin_agree(beams, layup, sign):
    beam = beams[layup]
    worst = 0.0
    for G in np.linspace(0.0, G_MAX[layup], 5):
        we = np.asarray(tb.timoshenko_frequencies(beam, G, 3, "exact", sign=sign))
        wg = np.asarray(tb.timoshenko_frequencies(beam, G, 3, "galerkin", sign=sign))
        worst = max(worst, float(np.max(np.abs(wg / we - 1))))
    assert worst < 1e-8, worst


def test_exact_and_galerkin_agree_shear_rigid_and_more_modes(beams):
    for beam in beams.values():
        for G in (0.0, 10.0):
            we = np.asarray(tb.timoshenko_frequencies(beam, G, 3, shear_deformation=False))
            wg = np.asarray(tb.timoshenko_frequencies(beam, G, 3, "galerkin", shear_deformation=False))
            np.testing.assert_allclose(wg, we, rtol=1e-8)
    we = np.asarray(tb.timoshenko_frequencies(beams["nonsymmetric"], 5.0, 6))
    wg = np.asarray(tb.timoshenko_frequencies(beams["nonsymmetric"], 5.0, 6, "galerkin", n_terms=24))
    np.testing.assert_allclose(wg, we, rtol=1e-8)


def test_galerkin_converges_with_n_terms(beams):
    beam = beams["nonsymmetric"]
    we = np.asarray(tb.timoshenko_frequencies(beam, 10.0, 3))
    err = [np.max(np.abs(np.asarray(tb.timoshenko_frequencies(beam, 10.0, 3, "galerkin", n_terms=n)) / we - 1))
           for n in (6, 9, 12)]
    assert err[0] > err[1] > err[2] and err[2] < 1e-8
    wg = np.asarray(tb.timoshenko_frequencies(beam, 10.0, 3, "galerkin", n_terms=6))
    assert np.all(wg >= we * (1 - 1e-12))  # Ritz bound from above (G = 10, s = +1 here)


# --- Must show: gradients --------------------------------------------------------------------------------


def _design(x, layup):
    G, t_host, t_pzt = x[0], x[1], x[2]
    return tb.timoshenko_beam(layup, host_ply_thickness=t_host, pzt_thickness=t_pzt), G


X0 = np.array([10.0, 0.127e-3, 0.2e-3])
STEPS = np.array([1e-3, 1e-9, 1e-9])


def _fd(f, x0):
    cols = []
    for i, h in enumerate(STEPS):
        e = np.zeros(3)
        e[i] = h
        cols.append((np.asarray(f(x0 + e)) - np.asarray(f(x0 - e))) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
@pytest.mark.parametrize("layup", ["symmetric", "nonsymmetric"])
def test_exact_gradients_match_finite_differences(layup):
    def f(x):
        beam, G = _design(x, layup)
        return tb.timoshenko_frequencies(beam, G, 3, "exact")

    J = np.asarray(jax.jacfwd(f)(jnp.asarray(X0)))
    fd = _fd(f, X0)
    np.testing.assert_allclose(J, fd, rtol=1e-6)
    # reverse mode through the same chain (the implicit-function rule of the root)
    g = np.asarray(jax.grad(lambda x: f(x)[2])(jnp.asarray(X0)))
    np.testing.assert_allclose(g, J[2], rtol=1e-9)


def test_galerkin_gradients_match_exact_and_finite_differences():
    def f(x, method):
        beam, G = _design(x, "nonsymmetric")
        return tb.timoshenko_frequencies(beam, G, 3, method)

    Jg = np.asarray(jax.jacfwd(lambda x: f(x, "galerkin"))(jnp.asarray(X0)))
    Je = np.asarray(jax.jacfwd(lambda x: f(x, "exact"))(jnp.asarray(X0)))
    np.testing.assert_allclose(Jg, Je, rtol=1e-8)  # measured ≤ 2e-11
    fd = _fd(lambda x: f(x, "galerkin"), X0)
    # central differences of the Galerkin values (eigenvalue noise ~1e-11 relative): measured ≤ 1.8e-6
    np.testing.assert_allclose(Jg, fd, rtol=1e-5)


def test_gradient_wrt_material_constant():
    def f(E1):
        host = tb.GRAPHITE_EPOXY_TABLE_4_1.replace(E1=E1)
        return tb.timoshenko_frequencies(tb.timoshenko_beam("symmetric", host=host), 5.0, 3)[0]

    E1 = 144.8e9
    g = float(jax.jit(jax.grad(f))(E1))
    fd = (float(f(E1 * (1 + 1e-6))) - float(f(E1 * (1 - 1e-6)))) / (2e-6 * E1)
    assert g == pytest.approx(fd, rel=1e-6)


def test_jit_and_vmap_over_gain(beams):
    beam = beams["nonsymmetric"]
    gains = jnp.array([0.0, 5.0, 10.0])
    batched = np.asarray(jax.jit(jax.vmap(lambda g: tb.timoshenko_frequencies(beam, g, 3)))(gains))
    for k, g in enumerate(np.asarray(gains)):
        np.testing.assert_allclose(batched[k], np.asarray(tb.timoshenko_frequencies(beam, g, 3)), rtol=1e-12)


# --- bad input ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: tb.timoshenko_beam("antisymmetric"), r"unknown layup 'antisymmetric'"),
        (lambda: tb.timoshenko_beam("symmetric", host_ply_thickness=-1e-4), r"host_ply_thickness=\[-0.0001, .*\] \(shape \(4,\)\) m must be positive"),
        (lambda: tb.timoshenko_beam("symmetric", pzt_thickness=0.0), r"pzt_thickness=0.0 m must be positive"),
        (lambda: tb.timoshenko_beam("symmetric", host_ply_thickness=[1e-4, 1e-4]), r"host_ply_thickness must be one value or 4"),
        (lambda: tb.timoshenko_beam("symmetric", width=-0.02), r"width=-0.02 m must be positive"),
        (lambda: tb.timoshenko_beam("symmetric", length=0.0), r"length=0.0 m must be positive"),
        (lambda: tb.timoshenko_beam("symmetric", eps33=-1.0), r"eps33=-1.0 F/m must be positive"),
    ],
)
def test_bad_beam_rejected(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n_modes=0), r"n_modes=0 must be >= 1"),
        (dict(n_modes=2.5), r"n_modes=2.5 must be an integer"),
        (dict(method="fem"), r"unknown method 'fem'"),
        (dict(sign=2), r"sign=2 must be \+1, -1 or 0"),
        (dict(gain=float("nan")), r"gain=nan must be finite"),
        (dict(gain=-30.0), r"gain=-30.0 makes the bending stiffness .* the gain must exceed -24.30"),
        (dict(gain=[1.0, 2.0]), r"gain must be a scalar"),
        (dict(method="galerkin", n_modes=5, n_terms=4), r"n_terms=4 must be >= n_modes=5"),
        (dict(n_terms=0), r"n_terms=0 must be >= 1"),
        (dict(shear_deformation="no"), r"shear_deformation='no' must be True or False"),
    ],
)
def test_bad_solver_arguments_rejected(beams, kwargs, match):
    kw = dict(gain=0.0, n_modes=3)
    kw.update(kwargs)
    with pytest.raises(ValueError, match=match):
        tb.timoshenko_frequencies(beams["symmetric"], **kw)


def test_not_a_beam_rejected():
    with pytest.raises(ValueError, match=r"beam must be a TimoshenkoBeam, got dict"):
        tb.timoshenko_frequencies({}, 0.0)


# --- CLI and validate rows ---------------------------------------------------------------------------


def _cli(argv):
    parser = argparse.ArgumentParser(prog="jaxbeam")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_json(capsys):
    assert _cli(["timoshenko", "--layup", "symmetric", "--gain", "24.3", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert {"frequencies_hz", "frequencies_rad_s", "fbar", "d11"} <= set(res)
    assert len(res["frequencies_hz"]) == 3
    assert res["frequencies_hz"][0] == pytest.approx(13.90, rel=2e-3)
    np.testing.assert_allclose(np.array(res["frequencies_rad_s"]) / (2 * np.pi), res["frequencies_hz"], rtol=1e-14)
    assert res["d11"] / res["fbar"] == pytest.approx(24.30, abs=5e-3)


def test_cli_text_and_modes(capsys):
    assert _cli(["timoshenko", "--layup", "nonsymmetric", "--gain", "0", "--modes", "2", "--method", "galerkin"]) == 0
    out = capsys.readouterr().out
    assert "nonsymmetric" in out and "D11/fbar = 21.55" in out
    assert len([ln for ln in out.splitlines() if ln.strip()[:1].isdigit()]) == 2


def test_validation_rows():
    out = validation_rows()
    assert len(out) == 9 * 4
    for r in out:
        assert {"table", "case", "ours", "published", "column", "tolerance"} <= set(r)
        assert r["column"] in ("ref21", "analytic", "egm", "dtm")
        if r["tolerance"] is not None:
            assert r["column"] == "analytic"
            assert abs(r["ours"] / r["published"] - 1) <= r["tolerance"], r
    assert sum(r["tolerance"] is not None for r in out) == 9
