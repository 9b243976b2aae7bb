"""Static tip twist as an optimizer output: [model] tip_load, the tip-twist objective and bounds, and the example
problem examples/twist_problem.toml (wash-in tailoring of a CAS box under the shear-flow theory)."""

from pathlib import Path

import jax
import numpy as np
import pytest

import jaxbeam
from jaxbeam.design.file import load_design
from jaxbeam.dynamics.static import TipLoad, tip_twist
from optimize import objectives as obj
from optimize.config import load_problem, parse_constraints, parse_model, parse_objective
from optimize.model import WingModel

ROOT = Path(__file__).resolve().parents[1]
LOAD = (0.0, 10.0, 0.0, 0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def cas_model():
    d = load_design(ROOT / "examples" / "cas_box.toml")
    return WingModel.from_design(d, n_terms=6, n_frequencies=1, model="full", theory="shear-flow", tip_load=LOAD)


@pytest.mark.slow  # ~11 s cold: compiles the full-model WingModel and its gradient
def test_tip_twist_output_equals_the_static_solution_and_has_a_gradient(cas_model):
    f = jax.jit(lambda th: cas_model.outputs({"wall1_ply_angle": th, "wall3_ply_angle": -th})["tip_twist"])
    d = load_design(ROOT / "examples" / "cas_box.toml")
    s = jaxbeam.assemble_structure(d, discretisation=d.analysis.replace(n_terms=6, theory="shear-flow"))
    direct = float(tip_twist(s, TipLoad.from_right_handed(*LOAD)))
    assert float(f(60.0)) == pytest.approx(direct, rel=1e-12)
    assert direct > 0.01  # the CAS box washes in under an upward tip force (about 2 deg)
    g = float(jax.jit(jax.grad(f))(60.0))
    h = 1e-3
    fd = (float(f(60.0 + h)) - float(f(60.0 - h))) / (2 * h)
    assert g == pytest.approx(fd, rel=1e-6)


def test_tip_load_is_checked():
    d = load_design(ROOT / "examples" / "cas_box.toml")
    with pytest.raises(ValueError, match="needs a model with twist, not 'shearable'"):
        WingModel.from_design(d, model="shearable", tip_load=LOAD)
    with pytest.raises(ValueError, match="six finite numbers, not all zero"):
        WingModel.from_design(d, model="full", tip_load=(0.0,) * 6)
    with pytest.raises(ValueError, match=r"\[model\] tip_load = \[1, 2\] must be a list of six numbers"):
        parse_model({"base": "box-beam", "model": "full", "tip_load": [1, 2]})


def test_objective_and_bounds_parse_and_evaluate():
    o, _ = parse_objective({"type": "tip-twist", "target": -0.01})
    assert isinstance(o, obj.TipTwistTarget)
    assert float(o({"tip_twist": -0.01}, {})) == 0.0
    assert float(o({"tip_twist": -0.02}, {})) == pytest.approx(1.0)
    lo, hi = parse_constraints([{"type": "tip-twist-min", "value": 0.01}, {"type": "tip-twist-max", "value": 0.02}])
    assert float(lo({"tip_twist": 0.015}, {})) < 0 < float(lo({"tip_twist": 0.005}, {}))
    assert float(hi({"tip_twist": 0.015}, {})) < 0 < float(hi({"tip_twist": 0.025}, {}))
    with pytest.raises(ValueError, match="tip-twist needs target"):
        parse_objective({"type": "tip-twist"})


def test_problem_without_tip_load_is_refused(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text('[model]\nbase = "box-beam"\nmodel = "full"\n[variables]\nply_angle = {lower = 0.0, upper = 90.0}\n'
                 '[objective]\ntype = "tip-twist"\ntarget = 0.01\n')
    with pytest.raises(ValueError, match=r"tip-twist needs \[model\] tip_load"):
        load_problem(p)


@pytest.mark.slow  # ~12 s cold: one SLSQP run of the full model
def test_twist_problem_reaches_its_target():
    from optimize.drivers import minimize_scipy

    cfg = load_problem(ROOT / "examples" / "twist_problem.toml")
    res = minimize_scipy(cfg.problem, "SLSQP", maxiter=40)
    assert res.success
    out = cfg.model.outputs(cfg.model.expand({**dict(cfg.problem.space.fixed), **res.design}))
    assert float(out["tip_twist"]) == pytest.approx(0.0174533, rel=1e-5)
    assert float(out["frequencies"][0]) >= 1000.0 * (1 - 1e-6)
    np.testing.assert_allclose(res.design["cas_theta"], 81.45, atol=0.05)
