"""Closed-loop eigenvalues, damping, the K_p → ∞ / divergence / K_v-peak physics, gradients, tracking."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxbeam as jb
from jaxbeam.control import closed_loop as cl
from jaxbeam.structure import piezo as pz

pytestmark = pytest.mark.timeout(300)
NT = 6  # = conftest.PIEZO_N_TERMS (the shared diamond_adaptive fixture)


@pytest.fixture(scope="module")
def diamond(diamond_adaptive):
    return diamond_adaptive


@pytest.fixture(scope="module")
def box():
    b = jb.box_beam_table_3_1(30.0)
    lay = pz.default_layout("box-beam")
    return b, lay, cl.adaptive_system(b, lay, n_terms=NT)


def test_zero_gain_reproduces_free_vibration(diamond):
    b, lay, _ = diamond
    r = cl.closed_loop(b, lay, cl.gains(0.0, 0.0), n_terms=NT, n_modes=8)
    w = np.asarray(jb.modes(pz.adaptive_beam(b, lay), n_terms=NT).frequencies[:8])
    np.testing.assert_allclose(np.asarray(r.damped_frequencies), w, rtol=1e-11)
    np.testing.assert_allclose(np.asarray(r.damping), 0.0, atol=1e-12)
    assert bool(np.all(r.oscillatory)) and bool(r.stable)


def test_physical_state_matrix_agrees(box):
    _, _, sys = box
    g = cl.gains(3.0, 1e-3)
    lam_p = np.linalg.eigvals(np.asarray(cl.physical_state_matrix(sys, g)))
    lam_z = np.linalg.eigvals(np.asarray(cl.modal_state_matrix(sys, g)))
    key = lambda v: np.sort_complex(v[v.imag > 0])[:6]  # noqa: E731
    a, z = sorted(key(lam_p), key=lambda v: v.imag), sorted(key(lam_z), key=lambda v: v.imag)
    np.testing.assert_allclose(a, z, rtol=1e-7)


@pytest.mark.parametrize("which", ["diamond", "box"])
def test_large_kp_approaches_clamped_tip_rotation(which, request):
    b, lay, sys = request.getfixturevalue(which)
    z = cl.clamped_tip_rotation_frequencies(sys)[:4]
    kp = np.array([0.0, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5])
    s = cl.gain_sweep(sys, "kp", kp, n_track=4)
    w = s.damped_frequencies
    assert np.all(np.diff(w, axis=0) > -1e-9 * w[1:])  # rise monotonically with K_p
    np.testing.assert_allclose(np.sort(w[-1]), z, rtol=5e-3)  # < 0.5 % at K_p = 1e5
    assert np.all(w[0] < z)


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_divergence_at_sherman_morrison_gain(box):
    b, _, _ = box
    lay = pz.piezo_layout([pz.piezo_layer("flap", 1e-4, walls=(1, 3))])
    sys = cl.adaptive_system(b, lay, n_terms=NT)
    flex = float(sys.F[:, 0] @ jnp.linalg.solve(sys.K, sys.F[:, 0]))
    kp_div = cl.divergence_gain(sys)
    assert kp_div * float(sys.c[0]) == pytest.approx(-1.0 / flex, rel=1e-10)
    for f, stable in ((0.99, True), (1.01, False)):
        r = cl.closed_loop(b, lay, cl.gains(f * kp_div, 0.0), n_terms=NT)
        assert bool(r.stable) is stable
        assert np.all(np.isfinite(np.asarray(r.damping))) and np.isfinite(float(r.max_real_part))
    assert float(r.max_real_part) > 0  # reported as unstable, not NaN
    # the first (softened) mode goes to zero frequency at divergence
    w = cl.gain_sweep(sys, "kp", kp_div * np.array([0.0, 0.5, 0.9, 0.99, 0.999]), n_track=1).damped_frequencies
    assert np.all(np.diff(w[:, 0]) < 0) and w[-1, 0] < 0.1 * w[0, 0]


@pytest.mark.parametrize("which", ["diamond", "box"])
def test_kv_damping_peak(which, request):
    _, _, sys = request.getfixturevalue(which)
    z = cl.clamped_tip_rotation_frequencies(sys)
    kv = np.concatenate([[0.0], np.logspace(-5, 2, 150)])
    s = cl.gain_sweep(sys, "kv", kv, n_track=1)
    xi, w = s.damping[:, 0], s.damped_frequencies[:, 0]
    assert abs(xi[0]) < 1e-12
    assert xi[-1] < 0.05 * xi.max()  # vanishes as K_v → ∞
    i = int(np.argmax(xi))
    assert 0 < i < len(kv) - 1
    d = np.diff(xi)
    assert np.all(d[: i - 1] > 0) and np.all(d[i + 1 :] < 0)  # one interior peak
    pred = (z[0] - w[0]) / (2 * w[0])
    assert xi[i] == pytest.approx(pred, rel=0.10)
    assert w[-1] == pytest.approx(z[0], rel=5e-3)  # K_v → ∞ locks the tip rotation


def test_select_modes_is_order_independent():
    lam = jnp.array([3 + 0j, -1 + 5j, -1 - 5j, -2 + 1j, -2 - 1j, -7 + 0j])
    a, osc = cl.select_modes(lam, 4)
    b, _ = cl.select_modes(lam[::-1], 4)
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    np.testing.assert_array_equal(np.asarray(a), [-2 + 1j, -1 + 5j, 3, -7])
    assert list(np.asarray(osc)) == [True, True, False, False]
    np.testing.assert_allclose(np.asarray(cl.damping_factor(a)), [2 / np.sqrt(5), 1 / np.sqrt(26), -1, 1])


def test_overdamped_poles_are_real_and_reported_below_the_modes():
    # the diamond's fundamental pair under LQR alpha = 0, beta = 10: a repeated overdamped pair whose real poles
    # LAPACK returns with ~1e-13 imaginary noise of either sign. Noise must not make one of them "mode 1".
    lam = jnp.array([-80.35 + 2e-13j, -80.35 - 2e-13j, -383.6 + 0j, -383.6 + 1e-12j, -613 + 647j, -613 - 647j])
    select = jax.jit(cl.select_modes, static_argnums=1)  # one compilation, not one per eager op
    for perm in (slice(None), slice(None, None, -1)):
        sel, osc = select(lam[perm], 5)
        np.testing.assert_array_equal(np.asarray(sel), [-613 + 647j, -80.35, -80.35, -383.6, -383.6])
        assert list(np.asarray(osc)) == [True, False, False, False, False]
        np.testing.assert_array_equal(np.asarray(cl.damping_factor(sel))[1:], 1.0)
        # ... and the report names the four real poles that the oscillatory numbering skips
        np.testing.assert_array_equal(cl.real_poles_below(lam[perm], sel), [-80.35, -80.35, -383.6, -383.6])
    assert cl.real_poles_below(lam, jnp.array([-1.0 + 0j])).size == 0  # no oscillatory mode selected
    # a pole just off the axis by more than the tolerance stays oscillatory
    sel, osc = jax.jit(cl.select_modes, static_argnums=1)(jnp.array([-1.0 + 1e-5j, -1.0 - 1e-5j]), 1)
    assert bool(osc[0]) and float(jnp.imag(sel[0])) == 1e-5
    assert float(cl.damping_factor(jnp.array(0j))) == 0.0
    # a heavily damped high mode (small Im λ, large |λ|) ranks by its natural frequency |λ|, not by Im λ
    lam = jnp.array([-70 + 1j, -70 - 1j, -1 + 5j, -1 - 5j, -1 + 9j, -1 - 9j])
    np.testing.assert_array_equal(np.asarray(cl.select_modes(lam, 3)[0]), [-1 + 5j, -1 + 9j, -70 + 1j])
    # cutoff: |λ| ≥ cutoff ranks after everything else
    sel = np.asarray(cl.select_modes(lam, 3, cutoff=9.0)[0])
    np.testing.assert_array_equal(sel[:2], [-1 + 5j, -1 - 5j])  # the only mode below, then its conjugate
    assert abs(sel[2]) >= 9.0


def _design_fn(single: bool):
    def f(x):
        theta, tp, kp, kv = x[0], x[1], x[2], x[3]
        b = jb.diamond_wing(theta)
        layers = [pz.PiezoLayer(pz.PZT4, tp, "flap")] + ([] if single else [pz.PiezoLayer(pz.PZT4, tp, "chord")])
        sys = cl.adaptive_system(b, pz.PiezoLayout(tuple(layers)), n_terms=NT)
        # equal tip spring and damper on both channels (K_p,y C22 = K_p,x C11) keep the 90° symmetry
        ratio = sys.c[0] / jnp.where(sys.c[1] > 0, sys.c[1], 1.0)
        g = cl.Gains(jnp.stack([kp, kp * ratio]), jnp.stack([kv, kv * ratio]))
        r = cl.closed_loop_of_system(sys, g, n_modes=4)
        if single:  # the flap channel splits the pair: mode 1 is the damped flap mode
            return jnp.stack([r.damping[1], r.damped_frequencies[1], r.damping[3], r.damped_frequencies[3]])
        # the diamond's exact double frequencies: symmetric functions of each pair
        return jnp.stack([r.damping[0] + r.damping[1], r.damped_frequencies[0] + r.damped_frequencies[1],
                          r.damping[2] + r.damping[3], r.damped_frequencies[2] + r.damped_frequencies[3]])

    return f


def _check_fd(f, x0, rtol):
    J = np.asarray(jax.jit(jax.jacfwd(f))(x0))
    assert np.all(np.isfinite(J))
    ff = jax.jit(f)
    for i in range(x0.shape[0]):
        h = 1e-4 * abs(float(x0[i]))
        e = jnp.zeros_like(x0).at[i].set(h)
        fd = (np.asarray(ff(x0 + e)) - np.asarray(ff(x0 - e))) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=rtol, atol=1e-12 * np.max(np.abs(fd)))


def test_gradients_match_fd_at_repeated_eigenvalues():
    """d/d(θ, h_p, K_p, K_v) of pair sums of ξ and ω_d at the diamond's double frequencies."""
    x0 = jnp.array([30.0, 5e-4, 2.0, 0.05])
    f = _design_fn(single=False)
    b, lay = jb.diamond_wing(30.0), pz.default_layout("diamond-wing")
    sys = cl.adaptive_system(b, lay, n_terms=NT)
    r = cl.closed_loop_of_system(sys, cl.gains([2.0, 2.0 * sys.c[0] / sys.c[1]], [0.05, 0.05 * sys.c[0] / sys.c[1]]))
    w = np.asarray(r.damped_frequencies)
    assert abs(w[1] - w[0]) < 1e-8 * w[0]  # the closed-loop pair is degenerate
    _check_fd(f, x0, rtol=1e-5)


@pytest.mark.slow
def test_gradients_single_channel_breaks_symmetry():
    _check_fd(_design_fn(single=True), jnp.array([30.0, 5e-4, 2.0, 0.05]), rtol=1e-5)


def test_tracking_follows_continuity(box):
    _, _, sys = box
    s = cl.gain_sweep(sys, "kv", np.logspace(-6, 0, 60), n_track=3)
    w = s.damped_frequencies
    assert np.all(np.abs(np.diff(w, axis=0)) < 0.2 * w[1:])  # no jumps between branches
    assert np.all(np.isfinite(s.damping))


def test_gain_validation(diamond):
    b, lay, sys = diamond
    with pytest.raises(ValueError, match=r"kv=-0\.1 s must be non-negative"):
        cl.gains(0.0, -0.1)
    with pytest.raises(ValueError, match="kp must be one value or one per channel"):
        cl.gains([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="unknown gain 'kd'"):
        cl.gain_sweep(sys, "kd", [0, 1])
    with pytest.raises(ValueError, match="must be non-negative"):
        cl.gain_sweep(sys, "kv", [-1.0, 1.0])
    with pytest.raises(ValueError, match=r"unknown channel\(s\) \['twist'\]"):
        cl.clamped_tip_rotation_frequencies(sys, ["twist"])
    with pytest.raises(ValueError, match="n_terms=0"):
        cl.closed_loop(b, lay, cl.gains(), n_terms=0)
