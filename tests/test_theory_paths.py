"""The section theory chosen once and honoured on every path: DESIGN.toml, PROBLEM/SWEEP [model], --theory, the
Python API (modes, assembled structure, full and reduced closed loop, WingModel), and section --json's matrices."""

import copy
import json

import jax
import numpy as np
import pytest

import jaxbeam
from jaxbeam.cli import main
from jaxbeam.cli import main as cli_main_module
from jaxbeam.design.file import example_raw, parse_design
from jaxbeam.structure import section_matrices as sm
from jaxbeam.structure.discretisation import Discretisation
from jaxbeam.structure.section import THEORIES, section_properties
from jaxbeam.structure.shear_flow import condense_shear, model_stiffness

SF = "shear-flow"
_stiffness = jax.jit(lambda p, w: section_properties(p, w, theory=SF).a)


def _run(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def _box(theta=30.0, theory=None):
    raw = example_raw("box-beam", theta)
    if theory is not None:
        raw = copy.deepcopy(raw)
        raw["section"]["theory"] = theory
    return parse_design(raw, source="test box")


def test_cli_theory_names_match_the_model():
    import sys

    assert sys.modules["jaxbeam.cli.main"].THEORIES == THEORIES
    assert cli_main_module is not None


def test_design_file_theory_is_parsed_and_checked():
    d = _box(theory=SF)
    assert d.analysis.theory == SF and d.analysis.model == "shearable"
    assert _box().analysis is None
    with pytest.raises(ValueError, match=r"\[section\] theory = 'vabs' must be one of"):
        _box(theory="vabs")
    with pytest.raises(ValueError, match="section theory 'x'"):
        Discretisation(theory="x")


@pytest.mark.slow  # >10 s cold: new compilations under the shear-flow theory
def test_design_theory_reaches_the_structure_and_modes():
    d = _box(theory=SF)
    s = jaxbeam.assemble_structure(d, discretisation=d.analysis.replace(n_terms=4))
    f_struct = np.asarray(s.modes().frequencies[:4])
    f_sf = np.asarray(jaxbeam.modes(d.beam, theory=SF, n_terms=4).frequencies[:4])
    f_ls = np.asarray(jaxbeam.modes(d.beam, n_terms=4).frequencies[:4])
    np.testing.assert_allclose(f_struct, f_sf, rtol=1e-10)
    assert np.max(np.abs(f_sf / f_ls - 1)) > 1e-2  # the theories differ for this off-axis box


@pytest.mark.slow  # ~2.4 s cold: a shear-flow section compile (5-minute default budget)
def test_models_without_shear_take_the_classical_stiffness():
    """unshearable / extension-twist under shear-flow see C5 (shear forces zero), not the fixed-shear block."""
    d = _box(45.0)
    b = d.beam
    a = np.asarray(_stiffness(b.points, b.walls))
    cond = np.asarray(condense_shear(a))
    np.testing.assert_allclose(np.asarray(model_stiffness(a, "unshearable", SF)), cond)
    np.testing.assert_allclose(np.asarray(model_stiffness(a, "shearable", SF)), a)
    np.testing.assert_allclose(np.asarray(model_stiffness(a, "unshearable", "librescu-song")), a)
    # (that it equals C5 of the construction is tests/test_shear_flow.py's check)
    assert np.all(cond[3:5] == 0) and np.all(cond[:, 3:5] == 0)


@pytest.mark.slow  # >10 s cold: new compilations under the shear-flow theory
def test_closed_loop_full_and_reduced_agree_under_shear_flow():
    from jaxbeam.control.closed_loop import closed_loop, gains
    from jaxbeam.structure.piezo import default_layout

    beam = jaxbeam.diamond_wing(30.0)
    layout = default_layout("diamond-wing")
    g = gains(0.0, 0.05)
    full = closed_loop(beam, layout, g, n_terms=4, theory=SF)
    red = closed_loop(beam, layout, g, n_terms=4, theory=SF, solver="reduced", retained_modes=6, static_orders=2)
    ls = closed_loop(beam, layout, g, n_terms=4)
    np.testing.assert_allclose(np.asarray(red.damping[:2]), np.asarray(full.damping[:2]), rtol=1e-6)
    assert int(full.status) == 0
    assert abs(float(full.damping[0]) / float(ls.damping[0]) - 1) > 1e-3


@pytest.mark.slow  # >10 s cold: new compilations under the shear-flow theory
def test_wing_model_theory_outputs_and_gradient():
    from optimize.model import WingModel

    wm = WingModel(base="box-beam", n_terms=4, n_frequencies=2, theory=SF)
    assert wm.discretisation.theory == SF
    f = jax.jit(lambda v: wm.outputs({"ply_angle": v})["frequencies"])
    f_direct = np.asarray(jaxbeam.modes(jaxbeam.box_beam_table_3_1(30.0), n_terms=4, theory=SF).frequencies[:2])
    np.testing.assert_allclose(np.asarray(f(30.0)), f_direct, rtol=1e-10)
    g = jax.grad(lambda v: wm.outputs({"ply_angle": v})["frequencies"][0])(30.0)
    assert np.isfinite(float(g)) and float(g) != 0.0
    with pytest.raises(ValueError, match="section theory"):
        WingModel(base="box-beam", theory="bad")


def test_problem_model_theory_is_parsed():
    from optimize.config import parse_model

    assert parse_model({"base": "box-beam", "theory": SF, "n_terms": 4}).theory == SF
    with pytest.raises(ValueError, match=r"\[model\] theory = 'vabs'"):
        parse_model({"base": "box-beam", "theory": "vabs"})


def test_section_json_matrices_and_theory_override(tmp_path, capsys):
    import tomli_w

    p = tmp_path / "d.toml"
    p.write_text(tomli_w.dumps(_box(30.0, theory=SF).raw))
    rc, out, _ = _run(capsys, "section", str(p), "--json")
    assert rc == 0
    d_sf = json.loads(out)
    assert d_sf["theory"] == SF and d_sf["provenance"]["theory"] == SF
    rc, out, _ = _run(capsys, "section", str(p), "--theory", "librescu-song", "--json")
    d_ls = json.loads(out)
    assert d_ls["theory"] == "librescu-song"
    for d in (d_sf, d_ls):
        c = d["classical"]
        assert c["order"] == ["extension", "flap_bending", "chord_bending", "twist"]
        C, K = np.asarray(c["compliance"]), np.asarray(c["stiffness"])
        np.testing.assert_allclose(C @ K, np.eye(4), atol=1e-9)
        t = d["timoshenko"]
        assert t["order"] == ["extension", "shear_x", "shear_y", "twist", "flap_bending", "chord_bending"]
        Kt, Mt = np.asarray(t["stiffness"]), np.asarray(t["mass"])
        np.testing.assert_allclose(Kt, Kt.T, rtol=1e-12, atol=1e-12 * np.max(np.abs(Kt)))
        assert np.all(np.linalg.eigvalsh(Kt) > 0) and Mt.shape == (6, 6)
        # the classical compliance is the block of the inverse of the Timoshenko stiffness
        S = np.linalg.inv(Kt)[np.ix_([0, 4, 5, 3], [0, 4, 5, 3])]
        np.testing.assert_allclose(C, S, rtol=1e-9, atol=1e-12 * np.max(np.abs(S)))
        assert Mt[0, 0] == pytest.approx(d["b"]["b1"])  # mass per unit length b1
    # the [30]6 CUS box: the shear-flow chord bending is softer than Librescu-Song's (docs §10.5)
    assert d_sf["classical"]["compliance"][2][2] > 1.05 * d_ls["classical"]["compliance"][2][2]


@pytest.mark.slow  # ~6 s cold: two modes compilations
def test_modes_command_follows_the_file_then_the_override(tmp_path, capsys):
    import tomli_w

    p = tmp_path / "d.toml"
    p.write_text(tomli_w.dumps(_box(30.0, theory=SF).raw))
    rc, out, _ = _run(capsys, "modes", str(p), "--json", "--count", "2", "--n-terms", "4")
    assert rc == 0 and json.loads(out)["theory"] == SF
    rc, out, _ = _run(capsys, "modes", str(p), "--json", "--count", "2", "--n-terms", "4", "--theory", "librescu-song")
    assert json.loads(out)["theory"] == "librescu-song"


def test_bad_theory_option_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as e:
        main(["modes", "--example", "box-beam", "--theory", "vabs"])
    assert e.value.code == 2
    assert "invalid choice: 'vabs'" in capsys.readouterr().err


def test_section_matrices_classical_of_librescu_song_is_its_inverse_block():
    from jaxbeam.structure.discretisation import section_stiffness

    b = jaxbeam.box_beam_table_3_1(30.0)
    a = np.asarray(section_stiffness(b.points, b.walls))
    idx = [0, 1, 2, 3, 4, 6]
    S = np.linalg.inv(a[np.ix_(idx, idx)])[np.ix_([0, 2, 1, 5], [0, 2, 1, 5])]
    np.testing.assert_allclose(np.asarray(sm.classical_compliance(a)), S, rtol=1e-10)


def test_shear_flow_transverse_shear_stiffness_against_vabs():
    """The [0]6 VABS box: shear-flow's Timoshenko shear stiffnesses within 4 % of VABS (the thesis's section: 58 %
    and 249 % too stiff, docs/theory.md §10.2), and the [30/0]3 ones with NABSA's thin-wall values to 2 %."""
    from jaxbeam.cases.section_theories import vabs_timoshenko_table

    rows = {(r["layup"], r["entry"]): r for r in vabs_timoshenko_table()}
    for entry in ("K11", "K22"):
        r = rows[("layup1", entry)]
        assert abs(r["shear-flow"] / r["vabs"] - 1) < 0.04
        assert r["librescu-song"] / r["vabs"] > 1.5
        r2 = rows[("layup2", entry)]
        assert abs(r2["shear-flow"] / r2["nabsa"] - 1) < 0.02
