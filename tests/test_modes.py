"""Free vibration results: frequencies, shapes, energy shares and labels (jaxbeam/modes.py)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _designs import assemble_jit, section_jit

import jaxbeam

N = 10  # one n_terms for the whole module: the jit cache is shared


@pytest.fixture(scope="module")
def box_modes():
    return {th: jaxbeam.modes(jaxbeam.box_beam_table_3_1(th), n_terms=N) for th in (0.0, 30.0, 75.0, 90.0)}


def test_frequencies_ascending_positive_and_hz(box_modes):
    for m in box_modes.values():
        w = np.asarray(m.frequencies)
        assert np.all(np.isfinite(w)) and np.all(w > 0) and np.all(np.diff(w) >= 0)
        np.testing.assert_allclose(np.asarray(m.eigenvalues), w**2, rtol=1e-14)
        np.testing.assert_allclose(np.asarray(m.hz), w / (2 * np.pi), rtol=1e-15)
        assert m.vectors.shape == (4 * N, 4 * N) and m.model == "shearable" and m.n_terms == N
    np.testing.assert_allclose(
        np.asarray(jaxbeam.frequencies(jaxbeam.box_beam_table_3_1(30.0), n_terms=N)),
        np.asarray(box_modes[30.0].frequencies), rtol=0,
    )


def test_vectors_are_mass_orthonormal_eigenvectors(box_modes):
    b = jaxbeam.box_beam_table_3_1(30.0)
    s = section_jit(b.points, b.walls)
    M, K = (np.asarray(v) for v in assemble_jit(s.a, s.mu, b.length, "shearable", N))
    m = box_modes[30.0]
    X, lam = np.asarray(m.vectors), np.asarray(m.eigenvalues)
    np.testing.assert_allclose(X.T @ M @ X, np.eye(4 * N), atol=1e-9)
    k = 8  # the low modes to tight relative accuracy
    np.testing.assert_allclose(K @ X[:, :k], (M @ X[:, :k]) * lam[:k], rtol=0, atol=1e-9 * np.abs(K @ X[:, :k]).max())


def test_energy_shares_sum_to_one(box_modes):
    for m in box_modes.values():
        sh = np.asarray(m.shares)
        assert m.groups == ("flapwise", "chordwise")
        np.testing.assert_allclose(sh.sum(axis=1), 1.0, atol=1e-9)
        assert sh.min() > -1e-9


def test_labels_reveal_table_3_2_mislabelled_column(box_modes):
    # the thesis's second "horizontal" value is the 4th-lowest frequency, which is the 3rd flapwise mode
    # for 0–75°; only at 90° is the 4th-lowest the 2nd chordwise mode (docs/theory.md §4)
    for th in (0.0, 30.0, 75.0):
        assert box_modes[th].labels()[:4] == ["flapwise", "chordwise", "flapwise", "flapwise"], th
    assert box_modes[90.0].labels()[:4] == ["flapwise", "chordwise", "flapwise", "chordwise"]
    # at 75° the first chordwise mode is strongly coupled: only ~81 % chordwise (docs/theory.md §3)
    assert float(box_modes[75.0].shares[1, 1]) == pytest.approx(0.81, abs=0.01)
    assert float(box_modes[0.0].shares[1, 1]) > 1 - 1e-9  # uncoupled at 0°


def test_mode_shapes_clamped_at_root_and_derivative(box_modes):
    m = box_modes[30.0]
    root, span = m.shapes([0.0]), m.shapes(np.linspace(0.0, 1.0, 21))
    assert set(root) == {"u0", "v0", "theta_x", "theta_y"}
    for name, v in root.items():
        scale = np.abs(np.asarray(span[name])).max(axis=1, keepdims=True)  # per mode
        assert np.all(np.abs(np.asarray(v)) <= 1e-13 * scale), name
    xi = np.linspace(0.1, 0.9, 9)
    h = 1e-6
    d = m.shapes(xi, derivative=1)
    plus, minus = m.shapes(xi + h), m.shapes(xi - h)
    L = float(m.length)
    for name in d:
        fd = (np.asarray(plus[name]) - np.asarray(minus[name])) / (2 * h * L)
        np.testing.assert_allclose(np.asarray(d[name])[:6], fd[:6], rtol=0, atol=1e-5 * np.abs(fd[:6]).max())
    tip = m.shapes([1.0])
    assert abs(float(tip["v0"][0, 0])) > 0  # the first (flapwise) mode moves the tip


def test_diamond_double_frequencies_labelled_one_flap_one_chord():
    m = jaxbeam.modes(jaxbeam.diamond_wing(30.0), n_terms=N)
    w = np.asarray(m.frequencies)
    np.testing.assert_allclose(w[1::2][:3], w[0::2][:3], rtol=1e-10)
    labels = m.labels()
    for k in range(0, 6, 2):
        assert sorted(labels[k : k + 2]) == ["chordwise", "flapwise"]
    # rotation-invariant cluster shares: exactly half/half by the 90° symmetry
    np.testing.assert_allclose(m.cluster_shares()[:6], 0.5, atol=1e-9)


def test_full_model_modes_and_label_groups():
    # one compile for the other models' API: "full" carries all four label groups
    assert jaxbeam.MODELS["unshearable"].groups == ("flapwise", "chordwise")
    assert jaxbeam.MODELS["extension-twist"].groups == ("extension", "twist")
    m = jaxbeam.modes(jaxbeam.box_beam_table_3_1(30.0), n_terms=6, model="full")
    assert m.groups == ("flapwise", "chordwise", "extension", "twist")
    assert np.all(np.isfinite(np.asarray(m.frequencies)))
    np.testing.assert_allclose(np.asarray(m.shares).sum(1), 1.0, atol=1e-9)
    labels = m.labels()
    assert labels[:4] == ["flapwise", "chordwise", "flapwise", "flapwise"]
    assert "twist" in labels[:8] and "extension" in labels  # the first torsion mode is the 5th (~5480 rad/s)


# --- bad input --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n_terms=0), r"n_terms=0 must be >= 1"),
        (dict(n_terms=-3), r"n_terms=-3 must be >= 1"),
        (dict(n_terms=4.0), r"n_terms=4\.0 must be an integer"),
        (dict(model="timoshenko"), r"unknown model 'timoshenko'"),
        (dict(n_gauss=0), r"n_gauss=0 must be >= 1"),
    ],
)
def test_bad_modes_arguments(kwargs, match):
    b = jaxbeam.box_beam_table_3_1(30.0)
    with pytest.raises(ValueError, match=match):
        jaxbeam.modes(b, **kwargs)


def test_invalid_design_rejected_before_compute():
    b = jaxbeam.box_beam_table_3_1(30.0)
    # the constructors reject a hand-built bad design ...
    with pytest.raises(ValueError, match=r"length=-1\.0 m must be positive"):
        b.replace(length=jnp.asarray(-1.0))
    with pytest.raises(ValueError, match=r"ply angles \(rad\)=\[.*nan"):
        b.replace(walls=b.walls.replace(angles=b.walls.angles.at[2].set(jnp.nan)))
    # ... and so does the analysis, for one rebuilt by unflattening (which skips constructors, as jit does)
    leaves, tree = jax.tree.flatten(b)
    bad = jax.tree.unflatten(tree, [jnp.asarray(-1.0) if x is b.length else x for x in leaves])
    with pytest.raises(ValueError, match=r"length=-1\.0 m must be positive"):
        jaxbeam.modes(bad, n_terms=N)
