"""The traceable domain mask (jaxbeam.structure.domain.violations) against the constructors' checks.

An independent reference: for random perturbations of several designs (many of them outside the domain:
clockwise or crossing polygons, negative spans and thicknesses, piezo thicker than the host, negative K_v,
inadmissible materials, walls thicker than half their length), ``violations(...) != 0`` exactly when the
concrete checks (:func:`check_structure_inputs` + :func:`check_gains`) raise — eagerly, and under jit/vmap.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxbeam.control.closed_loop import check_gains
from jaxbeam.design.file import load_design
from jaxbeam.structure.assembled import check_structure_inputs
from jaxbeam.structure.discretisation import Discretisation
from jaxbeam.structure.domain import CHECKS, violations
from optimize.model import WingModel

EXAMPLES = ["examples/wing.toml", "examples/cas_box.toml", "examples/trapezoid.toml"]


def _nominal():
    out = [WingModel(base="diamond-wing", piezo=True).nominal_parts, WingModel(base="box-beam", piezo=True).nominal_parts]
    for path in EXAMPLES:
        d = load_design(path)
        out.append((d.beam, d.piezo, d.gains() if d.piezo is not None else None))
    return out


def _perturb(parts, rng):
    """A random, often inadmissible, variant of (beam, layout, gains): every leaf scaled or shifted."""
    beam, layout, g = parts
    kind = rng.integers(0, 8)

    def leaf(path, x):
        x = np.asarray(x, np.float64)
        name = jax.tree_util.keystr(path)
        if "points" in name:
            scale = np.max(np.abs(x))
            jitter = rng.normal(0, [0.02, 0.3, 1.5][rng.integers(0, 3)] * scale, x.shape)
            y = x + jitter if kind in (0, 1) else x
            return y[::-1] if kind == 2 and rng.random() < 0.5 else y
        if "length" in name:
            return x * (rng.choice([-1.0, 1.0]) if kind == 3 else 1.0)
        if "thicknesses" in name:
            return x * (rng.choice([-1.0, 1.0, 300.0]) if kind == 4 else 1.0)
        if "thickness" in name:  # piezo layer
            return x * (rng.choice([-1.0, 1.0, 10.0, 1e3]) if kind == 5 else 1.0)
        if name.endswith(".kv") or name.endswith(".kp"):
            return x + (rng.normal(0, 1.0, x.shape) if kind == 6 else 0.0)
        if any(f".{c}" in name for c in ("E1", "E2", "G12", "nu12", "rho")) and "elastic" not in name:
            return x * (rng.choice([-1.0, 1.0, 50.0]) if kind == 7 else 1.0)
        return x

    return jax.tree_util.tree_map_with_path(leaf, (beam, layout, g))


def _rejected(parts) -> bool:
    beam, layout, g = parts
    try:
        check_structure_inputs(beam, layout, Discretisation())
        if g is not None:
            check_gains(g)
    except ValueError:
        return True
    return False


@pytest.mark.slow  # > 6 s cold: moved to CI's slow phase to keep the default run under 5 minutes
def test_mask_agrees_with_constructor_checks():
    rng = np.random.default_rng(13)
    cases = [(k, _perturb(p, rng)) for k, p in enumerate(_nominal()) for _ in range(24)]
    n_bad = 0
    for k, parts in cases:
        bits = int(violations(*parts))
        bad = _rejected(parts)
        n_bad += bad
        assert (bits != 0) == bad, (k, bits, [CHECKS[b] for b in CHECKS if bits & b], bad)
    assert 0.2 * len(cases) < n_bad < 0.8 * len(cases)  # both sides exercised


def test_mask_is_the_same_under_jit_and_vmap():
    rng = np.random.default_rng(7)
    nominal = _nominal()[0]
    cases = [_perturb(nominal, rng) for _ in range(64)]
    eager = np.array([int(violations(*c)) for c in cases])
    batch = jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *cases)
    traced = np.asarray(jax.jit(jax.vmap(lambda p: violations(*p)))(batch))
    np.testing.assert_array_equal(traced, eager)
    assert np.any(eager != 0) and np.any(eager == 0)


@pytest.mark.parametrize("parts", _nominal()[:1])
def test_nominal_designs_are_inside(parts):
    assert int(violations(*parts)) == 0


@pytest.mark.slow  # > 6 s cold: moved to CI's slow phase to keep the default run under 5 minutes
def test_traced_closed_loop_of_a_design_outside_the_domain_is_invalid():
    """The design-level closed loops under a user's own jit: piezo thicker than the host comes back invalid
    (NaN, never numbers), and the valid design's numbers are untouched."""
    from jaxbeam.control.closed_loop import _closed_loop
    from jaxbeam.control.reduced import reduced_closed_loop_of_design
    from jaxbeam.status import INVALID, OK
    from jaxbeam.structure.domain import PIEZO

    beam, layout, g = WingModel(base="box-beam", piezo=True).nominal_parts
    thick = jax.tree.map(lambda x: x, layout)  # same structure, thicker layers
    thick = jax.tree_util.tree_map_with_path(
        lambda p, x: x * 50.0 if jax.tree_util.keystr(p).endswith(".thickness") else x, thick)
    reduced = jax.jit(lambda b, lay, gg: reduced_closed_loop_of_design(b, lay, gg, n_terms=4, n_modes=4, n_keep=2,
                                                                        n_static=1))
    for f in (reduced, jax.jit(lambda b, lay, gg: _closed_loop(b, lay, gg, 4, "shearable", 2, 2))):
        ok, bad = f(beam, layout, g), f(beam, thick, g)
        assert int(ok.status) == OK and np.all(np.isfinite(np.asarray(ok.damping)))
        assert int(bad.status) == INVALID and int(bad.invalid_reason) & PIEZO
        assert np.all(np.isnan(np.asarray(bad.damping))) and np.isnan(float(bad.max_real_part))
