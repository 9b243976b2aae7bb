"""The open-loop adaptive plant in state-space form (jaxbeam.control.state_space) and the CLI's --state-space and
--json outputs.

The closed loop A − B K C against closed_loop's eigenvalues, K_lqr against python-control's ``control.lqr`` on the
same A, B, Q, R, ``control.damp`` against jaxbeam's damping factors, the sensor frequency response against a modal
sum, and the npz round-trip. Every test that builds a model is marked slow (compilation); the unmarked ones use a
hand-built two-state system and the command line's checks that run before any model is imported.
"""

import json
import os

import numpy as np
import pytest
import scipy.linalg as sl
from _designs import BOX_FLAP_PIEZO_TOML
from scipy.optimize import linear_sum_assignment

import jaxbeam
from jaxbeam.cli import main
from jaxbeam.control.state_space import INSTALL_HINT, StateSpace, state_space

pytestmark = pytest.mark.timeout(300)

N_TERMS = 4


def _strict_json(text: str):
    """json.loads that refuses NaN / Infinity (strict JSON)."""
    def bad(c):
        raise ValueError(f"non-strict JSON constant {c}")
    return json.loads(text, parse_constant=bad)


def _matched_relative_errors(reference, values) -> np.ndarray:
    """|λ_ref − λ| / |λ_ref| after a one-to-one nearest assignment (LAPACK order differs)."""
    ref, val = np.asarray(reference, complex), np.asarray(values, complex)
    assert ref.shape == val.shape
    dist = np.abs(ref[:, None] - val[None, :])
    r, c = linear_sum_assignment(dist)
    return dist[r, c] / np.abs(ref[r])


# --- a hand-built plant (fast) -------------------------------------------------------------------------


def _tiny(**changes) -> StateSpace:
    """A one-mode, one-channel plant: q̈ + 4 q = u, y = (q, q̇)."""
    kw = dict(A=np.array([[0.0, 1.0], [-4.0, 0.0]]), B=np.array([[0.0], [1.0]]), C=np.eye(2), D=np.zeros((2, 1)),
              K=np.array([[1.0, 0.5]]), K_lqr=np.array([[0.2, 0.3]]), Q=np.eye(2), R=np.array([[2.0]]),
              lqr_weights=jaxbeam.lqr_weights(1.0, 1.0, 1.0), channels=("flap",), input_names=("flap_actuator_voltage",),
              input_units=("V",), output_names=("flap_sensor_voltage", "flap_sensor_voltage_rate"),
              output_units=("V", "V/s"), state_names=("v0_1", "v0_1_dot"), state_units=("m", "m/s"))
    kw.update(changes)
    return StateSpace(**kw)


def test_hand_built_round_trip_and_checks(tmp_path):
    ss = _tiny()
    np.testing.assert_array_equal(ss.closed_loop_matrix(), [[0.0, 1.0], [-5.0, -0.5]])
    path = tmp_path / "plant.npz"
    ss.save_npz(path)
    assert sorted(os.listdir(tmp_path)) == ["plant.npz"]  # the temporary file was renamed, none left behind
    back = StateSpace.load_npz(path)
    for k in ("A", "B", "C", "D", "K", "K_lqr", "Q", "R"):
        np.testing.assert_array_equal(getattr(back, k), getattr(ss, k))
    assert back.state_names == ss.state_names and back.output_units == ss.output_units
    with np.load(path) as z:  # plain numpy, no pickles
        assert list(z["input_names"]) == ["flap_actuator_voltage"]
    with pytest.raises(ValueError, match=r"K has shape \(1, 3\)"):
        _tiny(K=np.zeros((1, 3)))
    with pytest.raises(ValueError, match="state_names=.*2 strings"):
        _tiny(state_names=("q",))
    with pytest.raises(ValueError, match="must be a jaxbeam Structure, Design or Beam"):
        state_space("wing.toml")
    with pytest.raises(OSError):
        ss.save_npz(tmp_path / "missing" / "plant.npz")


def test_to_control_without_python_control(monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "control", None)  # `import control` then raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'jaxbeam\[control\]'"):
        _tiny().to_control()
    assert "jaxbeam[control]" in INSTALL_HINT


def test_cli_checks_before_computing(tmp_path, capsys):
    bad = tmp_path / "no-such-folder" / "plant.npz"
    assert main(["closed-loop", "--example", "diamond-wing", "--n-terms", "4", "--state-space", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--state-space" in err[0] and str(bad) in err[0] and "cannot write" in err[0]
    assert main(["closed-loop", "--example", "diamond-wing", "--state-space", str(tmp_path)]) == 2  # a folder
    assert "is a directory" in capsys.readouterr().err
    assert main(["gain-sweep", "--example", "box-beam", "--gain", "kv", "--range", "0", "1"]) == 2
    assert "--out FILE.png is required (or --json" in capsys.readouterr().err
    assert main(["response", "--example", "box-beam"]) == 2
    assert "--out FILE.png is required" in capsys.readouterr().err


# --- the diamond wing (slow: compiles) -----------------------------------------------------------------


@pytest.fixture(scope="module")
def plant():
    """(structure, gains, state space, closed loop) of the diamond wing at 30° with its default two-channel layout."""
    s = jaxbeam.assemble_structure(jaxbeam.diamond_wing(30.0), jaxbeam.default_layout("diamond-wing"),
                                   discretisation=jaxbeam.Discretisation(n_terms=N_TERMS))
    g = jaxbeam.gains(kp=0.5, kv=0.02)
    return s, g, state_space(s, g), s.closed_loop(g)


@pytest.mark.slow
def test_shapes_names_and_gain(plant):
    s, g, ss, _ = plant
    N = s.M.shape[0]
    assert (ss.n_states, ss.n_inputs, ss.n_outputs) == (2 * N, 2, 4)
    assert ss.channels == ("flap", "chord")
    assert ss.input_units == ("V", "V") and ss.output_units == ("V", "V/s", "V", "V/s")
    assert ss.state_names[0] == "u0_1" and ss.state_names[N] == "u0_1_dot" and ss.state_units[2 * N - 1] == "rad/s"
    np.testing.assert_array_equal(ss.K, [[0.5, 0.02, 0.0, 0.0], [0.0, 0.0, 0.5, 0.02]])
    np.testing.assert_array_equal(ss.D, 0.0)
    # y = C x: the sensor voltage C^S θ(L) and its rate
    x = np.random.default_rng(0).normal(size=2 * N)
    th = np.asarray(s.F).T @ x[:N], np.asarray(s.F).T @ x[N:]
    cs = np.asarray(s.coefficients.sensor)
    np.testing.assert_allclose(np.asarray(ss.C) @ x, [cs[0] * th[0][0], cs[0] * th[1][0], cs[1] * th[0][1],
                                                      cs[1] * th[1][1]], rtol=1e-12)
    # the same closed loop as eq 4.38's physical matrix
    from jaxbeam.control.closed_loop import physical_state_matrix

    A_ref = np.asarray(physical_state_matrix(s, g))
    assert np.abs(np.asarray(ss.closed_loop_matrix()) - A_ref).max() <= 1e-9 * np.abs(A_ref).max()


@pytest.mark.slow
def test_closed_loop_eigenvalues(plant):
    """eig(A − B K C) = closed_loop(...).all_eigenvalues (measured 1.3e-12 at n_terms 4)."""
    _, _, ss, cl = plant
    rel = _matched_relative_errors(cl.all_eigenvalues, np.linalg.eigvals(np.asarray(ss.closed_loop_matrix())))
    assert rel.max() < 1e-9, rel.max()


@pytest.mark.slow
def test_lqr_gain_matches_python_control(plant):
    """K_lqr (jaxbeam's balanced modal Riccati solve) = control.lqr(A, B, Q, R) (measured 5e-9; the difference is
    python-control's: its Riccati residual in the balanced coordinates is ~100× jaxbeam's)."""
    control = pytest.importorskip("control")
    s, _, ss, _ = plant
    A, B, Q, R = (np.asarray(getattr(ss, k)) for k in "ABQR")
    K, _, E = control.lqr(A, B, Q, R)
    K_lqr = np.asarray(ss.K_lqr)
    assert np.abs(K - K_lqr).max() <= 1e-7 * np.abs(K).max()
    # Q, R are eq 4.71–4.72 with the voltage scaling of the inputs
    from jaxbeam.control.lqr import physical_lqr_matrices

    _, W, Z, R_m = (np.asarray(v) for v in physical_lqr_matrices(s, ss.lqr_weights))
    sa = np.asarray(s.coefficients.moment / s.coefficients.thickness)
    np.testing.assert_allclose(Q, Z, rtol=0, atol=0)
    np.testing.assert_allclose(R, sa[:, None] * R_m * sa[None, :], rtol=1e-12)
    assert np.abs(B - W * sa[None, :]).max() <= 1e-9 * np.abs(B).max()
    # the LQR closed loop is stable, its eigenvalues those of jaxbeam's LQR
    lam = np.linalg.eigvals(np.asarray(ss.lqr_closed_loop_matrix()))
    assert lam.real.max() < 0
    rel = _matched_relative_errors(s.lqr(ss.lqr_weights).closed_loop_eigenvalues, lam)
    assert rel.max() < 1e-7, rel.max()


@pytest.mark.slow
def test_damp_matches_damping_factors(plant):
    """control.damp of python-control's own feedback loop (plant, static gain K, u = −K y) gives jaxbeam's damping
    factors ξ = −Re λ/|λ| (eq 4.45) for the listed modes (measured ≤ 2e-13)."""
    control = pytest.importorskip("control")
    _, _, ss, cl = plant
    loop = control.feedback(ss.to_control(), np.asarray(ss.K))  # sign −1: u = r − K y
    np.testing.assert_allclose(loop.A, np.asarray(ss.closed_loop_matrix()), rtol=0, atol=1e-6)
    wn, zeta, poles = control.damp(loop, doprint=False)
    lam, xi = np.asarray(cl.eigenvalues), np.asarray(cl.damping)
    for lk, xk in zip(lam, xi):
        j = int(np.argmin(np.abs(poles - lk)))
        assert abs(poles[j] - lk) < 1e-9 * abs(lk)
        assert abs(zeta[j] - xk) < 1e-9, (lk, zeta[j], xk)


def _modal_sum_response(s, omega):
    """The open-loop sensor response H(jω) (outputs × inputs × frequencies) by the undamped modal sum,
    Σ_r C^S Fᵀφ_r φ_rᵀF (C_M/h_a) / (ω_r² − ω²), and jω times it for the rate rows (scipy's eigh(K, M))."""
    w2, Phi = sl.eigh(np.asarray(s.K), np.asarray(s.M))
    Bm = Phi.T @ np.asarray(s.F)
    sa = np.asarray(s.coefficients.moment / s.coefficients.thickness)
    se = np.asarray(s.coefficients.sensor)
    H = np.zeros((4, 2, len(omega)), complex)
    for k, w in enumerate(omega):
        Hv = (se[:, None] * Bm.T) @ ((Bm * sa[None, :]) / (w2 - w**2)[:, None])
        H[0::2, :, k], H[1::2, :, k] = Hv, 1j * w * Hv
    return H, np.sqrt(w2)


@pytest.mark.slow
def test_frequency_response_against_modal_sum(plant):
    """C (jωI − A)⁻¹ B = the modal sum (measured 1.8e-11 relative), between and beyond the first modes."""
    s, _, ss, _ = plant
    wr = np.sqrt(sl.eigh(np.asarray(s.K), np.asarray(s.M), eigvals_only=True))
    omega = np.array([0.3, 0.8, 2.5, 5.0]) * wr[0]
    H_ref, _ = _modal_sum_response(s, omega)
    A, B, C = (np.asarray(getattr(ss, k)) for k in "ABC")
    n = A.shape[0]
    H = np.stack([C @ np.linalg.solve(1j * w * np.eye(n) - A, B) for w in omega], axis=-1)
    assert np.abs(H - H_ref).max() <= 1e-9 * np.abs(H_ref).max()
    control = pytest.importorskip("control")
    resp = control.frequency_response(ss.to_control(), omega)
    assert np.abs(resp.complex - H_ref).max() <= 1e-9 * np.abs(H_ref).max()


@pytest.mark.slow
def test_npz_round_trip(plant, tmp_path):
    _, _, ss, _ = plant
    path = tmp_path / "diamond.npz"
    ss.save_npz(path)
    back = StateSpace.load_npz(path)
    for k in ("A", "B", "C", "D", "K", "K_lqr", "Q", "R"):
        np.testing.assert_array_equal(getattr(back, k), np.asarray(getattr(ss, k)))
    assert (back.input_names, back.output_names, back.state_names, back.state_units, back.channels) == (
        ss.input_names, ss.output_names, ss.state_names, ss.state_units, ss.channels)
    Acl = np.asarray(ss.closed_loop_matrix())
    assert np.abs(back.closed_loop_matrix() - Acl).max() <= 1e-14 * np.abs(Acl).max()
    np.testing.assert_array_equal(back.lqr_weights.eta, ss.lqr_weights.eta)


DESIGN = BOX_FLAP_PIEZO_TOML + """
[control]
kp = 1.5
kv = 1e-4

[analysis]
n_terms = 4
"""


@pytest.mark.slow
def test_design_with_one_channel():
    """state_space(design): the design's gains and [analysis]; one input (flap); K_lqr from the controllable
    subspace (the LQR closed loop is that of jaxbeam's lqr, uncontrolled modes at their open-loop ±iω)."""
    d = jaxbeam.parse_design(__import__("tomllib").loads(DESIGN), source="DESIGN.toml")
    ss = state_space(d)
    assert ss.channels == ("flap",) and ss.B.shape[1] == 1 and ss.C.shape[0] == 2
    np.testing.assert_array_equal(ss.K, [[1.5, 1e-4]])
    s = jaxbeam.assemble_structure(d)
    cl = s.closed_loop(d.gains())
    rel = _matched_relative_errors(cl.all_eigenvalues, np.linalg.eigvals(np.asarray(ss.closed_loop_matrix())))
    assert rel.max() < 1e-9, rel.max()
    lam = np.linalg.eigvals(np.asarray(ss.lqr_closed_loop_matrix()))
    rel = _matched_relative_errors(s.lqr().closed_loop_eigenvalues, lam)
    assert rel.max() < 1e-7, rel.max()


# --- the command line (slow: runs the model) -------------------------------------------------------------


@pytest.mark.slow
def test_cli_closed_loop_state_space(tmp_path, capsys):
    path = tmp_path / "plant.npz"
    assert main(["closed-loop", "--example", "diamond-wing", "--ply-angle", "30", "--kp", "0.5", "--kv", "0.02",
                 "--n-terms", str(N_TERMS), "--state-space", str(path), "--json"]) == 0
    out = _strict_json(capsys.readouterr().out)
    assert out["state_space"]["file"] == str(path) and out["state_space"]["states"] == 2 * 4 * N_TERMS
    ss = StateSpace.load_npz(path)
    np.testing.assert_array_equal(ss.K, [[0.5, 0.02, 0.0, 0.0], [0.0, 0.0, 0.5, 0.02]])
    listed = np.array([complex(*p) for p in out["eigenvalues"]])
    lam = np.linalg.eigvals(ss.closed_loop_matrix())
    for v in listed:
        assert np.min(np.abs(lam - v)) < 1e-9 * abs(v)
    # where max Re λ comes from: the full spectrum, listed or not
    where = out["max_real_part_mode"]
    assert where["eigenvalue"][0] == out["max_real_part"] == pytest.approx(lam.real.max(), rel=1e-9)
    assert where["spectrum"] == "full" and where["states"] == ss.n_states
    assert where["listed"] == any(np.isclose(listed, complex(*where["eigenvalue"]), rtol=1e-12, atol=0))
    assert where["label"] in ("flapwise", "chordwise")
    # the human-readable output says it too
    assert main(["closed-loop", "--example", "diamond-wing", "--ply-angle", "30", "--kp", "0.5", "--kv", "0.02",
                 "--n-terms", str(N_TERMS)]) == 0
    text = capsys.readouterr().out
    assert f"from mode {where['mode']} of {where['of']} in the full spectrum" in text
    assert ("listed above" if where["listed"] else "NOT among the 6 listed modes") in text


@pytest.mark.slow
def test_cli_gain_sweep_and_response_json(tmp_path, capsys):
    assert main(["gain-sweep", "--example", "box-beam", "--gain", "kv", "--range", "1e-5", "1e-2", "--points", "5",
                 "--ply-angles", "0", "45", "--n-terms", str(N_TERMS), "--json"]) == 0
    out = _strict_json(capsys.readouterr().out)
    assert out["gain"] == "kv" and out["gain_unit"] == "s" and len(out["values"]) == 5 and out["figure"] is None
    assert [sw["ply_angle_deg"] for sw in out["sweeps"]] == [0.0, 45.0]
    for sw in out["sweeps"]:
        assert len(sw["status"]) == 5 and sw["status_counts"]["ok"] + sw["status_counts"]["unstable"] == 5
        assert len(sw["modes"]) == 2
        for m in sw["modes"]:
            lam = np.array([complex(*p) for p in m["eigenvalues"]])
            np.testing.assert_allclose(m["damping"], -lam.real / np.abs(lam), rtol=1e-12)
            np.testing.assert_allclose(m["damped_frequencies_rad_s"], lam.imag)
    csv = tmp_path / "r.csv"
    assert main(["response", "--example", "diamond-wing", "--law", "none", "velocity", "--kv", "0.05",
                 "--n-terms", str(N_TERMS), "--t-end", "0.02", "--points", "20", "--csv", str(csv), "--json"]) == 0
    out = _strict_json(capsys.readouterr().out)
    assert out["laws"] == ["none", "velocity"] and len(out["t_s"]) == 20 and out["csv"] == str(csv)
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    for law in ("none", "velocity"):
        r = out["responses"][law]
        assert r["status"] == "ok"
        np.testing.assert_array_equal(r["tip_deflection_m"], data[:, 1 if law == "none" else 3])
