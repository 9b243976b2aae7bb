"""optimize.openmdao: the design problem as an OpenMDAO component (units, exact JAX partials against finite
differences, the tip-twist output) and examples/openmdao_main_job.py reaching `jaxbeam optimize`'s optimum.

Every test that compiles the model is marked slow (the first evaluation of a component compiles its value and
Jacobian: 6-20 s on 2 cores); the unmarked ones only build and set up components (no JAX compilation)."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

om = pytest.importorskip("openmdao.api")

from optimize import openmdao as oo  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "openmdao_main_job.py"

#: check_partials: central differences with a relative step of 1e-6 (step_calc="rel_avg"); the JAX partials
#: match them to this relative error where the derivative is not zero (measured: < 1e-6)
PARTIALS_RTOL = 1e-5
#: and to this absolute error (per unit input) where it is zero or tiny
PARTIALS_ATOL = 1e-6


def _example():
    spec = importlib.util.spec_from_file_location("openmdao_main_job", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _setup(comp, *, name="wing"):
    prob = om.Problem(reports=False)
    prob.model.add_subsystem(name, comp)
    prob.setup()
    return prob


@pytest.fixture(autouse=True)
def _openmdao_workdir(tmp_path, monkeypatch):
    """OpenMDAO's output folders in a temporary directory, never the checkout."""
    monkeypatch.setenv("OPENMDAO_WORKDIR", str(tmp_path))


def test_missing_openmdao_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "openmdao", None)
    monkeypatch.setitem(sys.modules, "openmdao.api", None)
    oo._component_class.cache_clear()
    try:
        with pytest.raises(ImportError, match=r"pip install 'jaxbeam\[openmdao\]'"):
            oo.wing_component()
        with pytest.raises(ImportError, match=r"jaxbeam\[openmdao\]"):
            oo.WingComponent  # noqa: B018
    finally:
        oo._component_class.cache_clear()


def test_units_strings():
    assert oo.om_units("deg") == "deg"
    assert oo.om_units("s") == "s"
    assert oo.om_units("kg/m^3") == "kg/m**3"
    assert oo.om_units("-") is None and oo.om_units("") is None


def test_main_job_component_inputs_outputs_units():
    comp = oo.wing_component()
    prob = _setup(comp)
    ins = {m["prom_name"]: m for m in comp.get_io_metadata("input", ["units", "shape", "val"]).values()}
    outs = {m["prom_name"]: m for m in comp.get_io_metadata("output", ["units", "shape"]).values()}
    assert ins["ply_angle"]["units"] == "deg" and ins["kv"]["units"] == "s"
    assert float(ins["ply_angle"]["val"][0]) == 0.0 and float(ins["kv"]["val"][0]) == 0.05  # [variables] initial
    assert {k: (v["units"], v["shape"]) for k, v in outs.items()} == {
        "frequencies": ("rad/s", (2,)), "damped_frequencies": ("rad/s", (2,)), "damping": (None, (2,)),
        "max_real_part": ("1/s", (1,)), "mass": ("kg", (1,)), "objective": (None, (1,)), "constraints": (None, (1,)),
    }
    assert isinstance(comp, oo.WingComponent)
    prob.set_val("wing.ply_angle", 0.5, units="rad")  # OpenMDAO converts: the model sees degrees
    assert prob.get_val("wing.ply_angle")[0] == pytest.approx(np.rad2deg(0.5))

    # more of the design's variables as inputs, at the design's nominal values, in their units
    comp = oo.wing_component(inputs=["ply_angle", "kv", "length", "kp_flap"])
    _setup(comp)
    ins = {m["prom_name"]: m for m in comp.get_io_metadata("input", ["units", "val"]).values()}
    assert (ins["length"]["units"], float(ins["length"]["val"][0])) == ("m", 2.032)  # the thesis's diamond wing
    assert (ins["kp_flap"]["units"], float(ins["kp_flap"]["val"][0])) == (None, 0.0)
    with pytest.raises(ValueError, match="unknown design variable"):
        _setup(oo.wing_component(inputs=["ply_angle", "no_such_thing"]))


@pytest.mark.slow  # ~30 s cold, ~7 s with the test compilation cache: the main job's value and Jacobian
def test_main_job_outputs_equal_the_wing_model_and_partials_match_fd():
    from optimize.drivers import evaluator

    cfg = oo.load()
    comp = oo.wing_component(cfg)
    prob = _setup(comp)
    x = {"ply_angle": 30.0, "kv": 0.1}
    for n, v in x.items():
        prob.set_val(f"wing.{n}", v)
    prob.run_model()
    e = evaluator(cfg.problem)(np.array([x[n] for n in cfg.problem.space.names]))  # jaxbeam's drivers' evaluation
    for k in ("frequencies", "damping", "damped_frequencies", "mass", "max_real_part"):
        np.testing.assert_allclose(prob.get_val(f"wing.{k}"), np.ravel(e.outputs[k]), rtol=1e-10)
    assert prob.get_val("wing.objective")[0] == pytest.approx(e.objective, rel=1e-10)  # jaxbeam's -smin_tau(xi)
    np.testing.assert_allclose(prob.get_val("wing.constraints"), e.constraints, rtol=1e-10, atol=1e-14)
    data = prob.check_partials(method="fd", form="central", step=1e-6, step_calc="rel_avg", out_stream=None)
    from openmdao.utils.assert_utils import assert_check_partials

    assert_check_partials(data, atol=PARTIALS_ATOL, rtol=PARTIALS_RTOL)

    sc = oo.recommended_scaling(comp)
    assert (sc["ply_angle"]["ref0"], sc["ply_angle"]["ref"]) == (0.0, 45.0)
    assert (sc["kv"]["ref0"], sc["kv"]["ref"]) == (0.0, 0.2)
    assert sc["frequencies"]["ref"][0] == 175.0  # the floor: scaled, omega_1 >= 175 reads omega_1/175 >= 1
    assert sc["objective"]["ref"] == pytest.approx(abs(evaluator(cfg.problem)(cfg.problem.space.initial).objective))
    assert np.all(np.asarray(sc["constraints"]["ref"]) == 1.0)


@pytest.mark.slow  # ~30 s cold, ~7 s cached: the full model with the static tip-twist solution
def test_tip_twist_output_and_its_partials():
    from optimize.drivers import evaluator

    cfg = oo.load(ROOT / "examples" / "twist_problem.toml")
    comp = oo.wing_component(cfg)
    prob = _setup(comp)
    outs = {m["prom_name"]: m["units"] for m in comp.get_io_metadata("output", ["units"]).values()}
    assert outs["tip_twist"] == "rad" and "damping" not in outs
    prob.set_val("wing.cas_theta", 75.0)
    prob.run_model()
    e = evaluator(cfg.problem)(np.array([75.0]))
    assert prob.get_val("wing.tip_twist")[0] == pytest.approx(float(e.outputs["tip_twist"]), rel=1e-10)
    assert prob.get_val("wing.objective")[0] == pytest.approx(e.objective, rel=1e-10)  # ((phi - phi*)/phi*)^2
    data = prob.check_partials(method="fd", form="central", step=1e-6, step_calc="rel_avg", out_stream=None)
    from openmdao.utils.assert_utils import assert_check_partials

    assert_check_partials(data, atol=PARTIALS_ATOL, rtol=PARTIALS_RTOL)


@pytest.fixture(scope="module")
def jaxbeam_optimum():
    """`jaxbeam optimize`'s optimum of the main job: its winning start is the initial design (trust-constr, the
    [driver]'s steps); the other seven starts end within 1e-4 deg / 6e-5 of it and lower."""
    from optimize.drivers import minimize_scipy

    cfg = oo.load()
    r = minimize_scipy(cfg.problem, "trust-constr", maxiter=cfg.driver.steps)
    assert r.success, r.message
    return r


@pytest.mark.slow  # ~7 s (+ ~13 s cold for jaxbeam's reference run): eight SLSQP starts, four stall at theta = 0
def test_example_with_slsqp_reaches_the_jaxbeam_optimum(jaxbeam_optimum):
    res = _example().solve(optimizer="SLSQP")
    ref = jaxbeam_optimum
    assert res["optimizer"] == "SLSQP" and res["success"], res["message"]
    assert abs(res["design"]["ply_angle"] - ref.design["ply_angle"]) < 0.01  # deg
    assert abs(res["design"]["kv"] - ref.design["kv"]) < 1e-4  # s (SLSQP: on the bound 0.2 s)
    assert abs(res["objective"] - ref.physical(ref.objective)) < 1e-5
    assert res["frequencies_rad_s"][0] >= 175.0 * (1 - 1e-6)


def _printed(stdout: str, key: str) -> str:
    return next(s for s in stdout.splitlines() if s.strip().startswith(key)).split(":", 1)[1].strip()


@pytest.mark.slow  # ~15 s cached: two fresh interpreters (compile or load the cache), eight trust-constr starts
def test_example_script_reaches_the_jaxbeam_optimum_and_writes_nothing(tmp_path, jaxbeam_optimum):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "OPENMDAO_WORKDIR"}
    p = subprocess.run([sys.executable, str(EXAMPLE)], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    assert list(cwd.iterdir()) == []
    assert "(trust-constr)" in p.stdout  # the main job's [driver] method
    design = dict(kv.split(" = ") for kv in _printed(p.stdout, "optimum").split(", "))
    ref = jaxbeam_optimum
    assert abs(float(design["ply_angle"]) - ref.design["ply_angle"]) < 0.01
    assert abs(float(design["kv"]) - ref.design["kv"]) < 1e-4
    assert abs(float(_printed(p.stdout, "objective")) - ref.physical(ref.objective)) < 1e-5

    out = tmp_path / "out"  # --out DIR: optimum.json there, still nothing in the working directory
    p = subprocess.run([sys.executable, str(EXAMPLE), "--out", str(out), "--starts", "1", "--maxiter", "2"], cwd=cwd,
                       env=env, capture_output=True, text=True, timeout=600)
    assert list(cwd.iterdir()) == [] and (out / "optimum.json").is_file(), p.stdout + p.stderr
