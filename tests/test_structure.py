"""The assembled-structure hub: one structure, every analysis a function of it; static tip-load response."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxbeam
from jaxbeam.control.closed_loop import adaptive_system, closed_loop, gains
from jaxbeam.design.file import load_design
from jaxbeam.dynamics.static import TipLoad, static_response, tip_operator
from jaxbeam.structure.discretisation import Discretisation, dropped_couplings
from jaxbeam.structure.piezo import default_layout

D8 = Discretisation(n_terms=8)


@pytest.fixture(scope="module")
def diamond():
    beam = jaxbeam.diamond_wing(30.0)
    lay = default_layout("diamond-wing")
    return beam, lay, jaxbeam.assemble_structure(beam, lay, discretisation=D8)


def test_structure_equals_adaptive_system(diamond):
    beam, lay, s = diamond
    ref = adaptive_system(beam, lay, n_terms=8)
    for f in ("M", "K", "F", "c", "mass"):
        want = np.asarray(getattr(ref, f))  # jit vs eager: entries agree to round-off of the largest one
        np.testing.assert_allclose(np.asarray(getattr(s, f)), want, rtol=1e-12, atol=1e-14 * np.abs(want).max())
    assert s.discretisation == D8 and s.model == "shearable" and s.n_terms == 8


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_analyses_of_the_structure_match_the_design_paths(diamond):
    beam, lay, s = diamond
    g = gains(0.0, 0.1)
    ref = closed_loop(beam, lay, g, n_terms=8, n_modes=4)
    full = s.closed_loop(g, n_modes=4)
    np.testing.assert_allclose(np.asarray(full.damping), np.asarray(ref.damping), rtol=1e-12)
    red = s.closed_loop(g, n_modes=4, solver="reduced")
    # reduced model: the lowest m = 8 modes + 2 orders of static correction (docs/theory.md §8: 1e-5 … 1e-9)
    np.testing.assert_allclose(np.asarray(red.damping), np.asarray(ref.damping), rtol=1e-6)
    m = s.modes()
    ab = jaxbeam.structure.piezo.adaptive_beam(beam, lay)
    np.testing.assert_allclose(np.asarray(m.frequencies), np.asarray(jaxbeam.modes(ab, n_terms=8).frequencies), rtol=1e-12)
    lq = s.lqr()
    assert np.all(np.asarray(lq.damping)[:2] > 0)


def test_design_file_discretisation_is_used():
    d = load_design("examples/wing.toml")
    s = jaxbeam.assemble_structure(d)
    assert s.discretisation == Discretisation("full", 8)
    assert s.M.shape == (6 * 8, 6 * 8)
    bare = jaxbeam.assemble_structure(d, piezo=False)
    assert float(bare.mass) < float(s.mass)
    with pytest.raises(ValueError, match="no piezo layers"):
        bare.closed_loop(gains())
    with pytest.raises(ValueError, match="carries its own"):
        jaxbeam.assemble_structure(d, default_layout("box-beam"))


@pytest.mark.slow  # > 7 s cold
def test_gradient_through_the_hub_matches_finite_differences():
    lay = default_layout("diamond-wing")

    def damping(x):
        beam = jaxbeam.diamond_wing(x[0])
        s = jaxbeam.assemble_structure(beam, lay.with_thickness(x[1]), discretisation=Discretisation(n_terms=4),
                                       check=False)
        return jnp.sum(s.closed_loop(gains(0.0, 0.1), n_modes=2, check=False).damping)

    x = jnp.array([20.0, 4e-4])
    v, g = jax.jit(jax.value_and_grad(damping))(x)
    f = jax.jit(damping)
    for i, h in enumerate((1e-5, 1e-10)):
        e = jnp.zeros(2).at[i].set(h)
        fd = (f(x + e) - f(x - e)) / (2 * h)
        assert float(g[i]) == pytest.approx(float(fd), rel=1e-6)
    assert abs(float(g[0])) > 0 and abs(float(g[1])) > 0


# --- static response -----------------------------------------------------------------------------------


def _isotropic_box(length=1.2):
    mat = jaxbeam.isotropic(E=70e9, nu=0.3, rho=2700.0)
    return jaxbeam.box_beam(0.1, 0.05, jaxbeam.laminate([0.0], 1e-3, mat), length)


@pytest.mark.parametrize("model", ["shearable", "full"])
def test_static_tip_force_is_timoshenko_exact(model):
    """Uncoupled shearable cantilever: v(L) = F L³/(3 a33) + F L / a55 exactly (the basis spans the cubic)."""
    b = _isotropic_box()
    a = np.asarray(b.section().a)
    s = jaxbeam.assemble_structure(b, discretisation=Discretisation(model, 4))
    F, L = 100.0, 1.2
    r = s.static_response(TipLoad(fy=F))
    exact = F * L**3 / (3 * a[2, 2]) + F * L / a[4, 4]
    assert r.tip_dict()["v0"] == pytest.approx(exact, rel=1e-12)
    # the chordwise force likewise, and no coupling between them for a doubly symmetric isotropic box
    r2 = s.static_response(TipLoad(fx=F))
    assert r2.tip_dict()["u0"] == pytest.approx(F * L**3 / (3 * a[1, 1]) + F * L / a[3, 3], rel=1e-12)
    C = np.asarray(r.flexibility)
    np.testing.assert_allclose(C, C.T, atol=1e-15 * np.abs(C).max())  # Maxwell–Betti
    assert abs(r.tip_dict()["u0"]) < 1e-12 * r.tip_dict()["v0"]


def test_static_torsion_is_stiffened_by_restrained_warping():
    """Torque at the tip: φ(L) ≤ T L / a77 (free warping), approaching it as the span grows."""
    ratios = []
    for L in (0.6, 2.4):
        b = _isotropic_box(L)
        a77 = float(b.section().a[6, 6])
        s = jaxbeam.assemble_structure(b, discretisation=Discretisation("full", 10))
        ratios.append(float(s.static_response(TipLoad(mz=10.0)).tip[3]) / (10.0 * L / a77))
    assert ratios[0] < ratios[1] < 1.0
    assert ratios[1] > 0.95


def test_cas_box_twists_under_a_flap_load_and_cus_does_not():
    cas = load_design("examples/cas_box.toml")
    cus = jaxbeam.example_design("box-beam", 60.0)
    assert dropped_couplings(cas.beam.section().a, "shearable")  # a37 and friends: need the full model
    full = Discretisation("full", 8)
    phi_cas = float(jaxbeam.assemble_structure(cas, discretisation=full).static_response(TipLoad(fy=10.0)).tip[3])
    r_cus = jaxbeam.assemble_structure(cus, discretisation=full).static_response(TipLoad(fy=10.0))
    assert abs(phi_cas) > 1e-4 * float(r_cus.tip[1]) / 0.254  # rad, vs a typical bending slope
    assert abs(float(r_cus.tip[3])) < 1e-12 * abs(phi_cas)


def test_static_bad_input():
    s = jaxbeam.assemble_structure(_isotropic_box(), discretisation=Discretisation(n_terms=4))
    with pytest.raises(ValueError, match=r"\['mz'\].*lacks"):
        s.static_response(TipLoad(mz=1.0))
    with pytest.raises(ValueError, match="tip load"):
        static_response(s, TipLoad(fy=float("nan")))
    E = tip_operator("unshearable", 3, 2.0)
    assert E.shape == (6, 6) and np.all(np.asarray(E[2:4]) == 0)  # no w0, φ in the unshearable model


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(n_terms=0), r"n_terms=0 must be an integer in \[1, 40\]"),
        (dict(n_terms=1000), r"n_terms=1000"),
        (dict(model="bogus"), r"unknown model 'bogus'"),
        (dict(n_gauss=True), r"n_gauss=True"),
    ],
)
def test_discretisation_rejects_bad_values(kw, match):
    with pytest.raises(ValueError, match=match):
        Discretisation(**kw)


def test_hand_built_objects_are_validated_by_their_constructors():
    """Checks live in the constructors (concrete values), so a hand-built object cannot skip them; JAX's
    unflattening (jit, vmap, grad) builds instances without them, where leaves are tracers."""
    from jaxbeam.control.closed_loop import Gains
    from jaxbeam.structure.beam import Beam
    from jaxbeam.structure.piezo import PiezoLayer, get_piezo_material

    b = jaxbeam.diamond_wing(10.0)
    with pytest.raises(ValueError, match="counter-clockwise"):
        Beam(points=b.points[::-1], walls=b.walls, length=b.length)
    with pytest.raises(ValueError, match=r"kv=.* s must be non-negative"):
        Gains(kp=jnp.zeros(2), kv=jnp.array([0.1, -0.1]))
    with pytest.raises(ValueError, match="thickness"):
        PiezoLayer(material=get_piezo_material("PZT-4"), thickness=jnp.asarray(-1e-3), channel="flap")
    with pytest.raises(ValueError, match="tip load fx"):
        TipLoad(fx=float("inf"))
    f = jax.jit(jax.grad(lambda L: jaxbeam.modes(b.replace(length=L), n_terms=3).frequencies[0]))
    assert np.isfinite(float(f(2.0)))
