"""Any wing through the design layer: CAS couplings, per-wall lay-ups, named parameters, links, gradients and
the command line on DESIGN.toml files (examples/wing.toml, cas_box.toml, wing_problem.toml, wing_sweep.toml).

Tolerances: quantities computed by two routes that do the same floating-point work up to reordering
(per-wall vs CUS section, WingModel vs the direct library call, a linked vs an unlinked variable, the sweep's
batched evaluation vs one design) agree to round-off, 1e-12…1e-10 relative (the looser 1e-10 where an
eigensolve of a different batch or jit cache entry intervenes). Gradients are checked to 1e-6 relative
against fourth-order central differences (relative step 1e-3; why not a second-order 1e-6 step: see
FD_REL_STEP), well inside what any wrong derivative term (a missing chain-rule factor) would give.
"""

import csv
import json
import re
import shutil
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _designs import section_jit

import jaxbeam
from jaxbeam.cli import main
from jaxbeam.design.file import example_design, example_raw, load_design, parse_design
from jaxbeam.design.parameters import parameters
from jaxbeam.structure.discretisation import dropped_couplings
from optimize.model import WingModel

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
WING = EXAMPLES / "wing.toml"

#: few Galerkin terms where the assertion does not need converged frequencies (speed)
FEW_TERMS = 4


def _rel(a, b) -> float:
    """max |a − b| / max |b|."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope="module")
def wing():
    return load_design(WING)


# --- 1. CAS vs CUS box: the bending–twist coupling a37 ---------------------------------------------------


@pytest.fixture(scope="module")
def cas_box():
    d = load_design(EXAMPLES / "cas_box.toml")
    return d, np.asarray(section_jit(d.beam.points, d.beam.walls).a)  # = d.beam.section().a, jitted


@pytest.fixture(scope="module")
def cus_box():
    d = example_design("box-beam", 60.0)
    return d, np.asarray(section_jit(d.beam.points, d.beam.walls).a)


def _a37_ratio(a) -> float:
    return abs(a[2, 6]) / np.sqrt(a[2, 2] * a[6, 6])


def test_cas_box_couples_flap_bending_and_twist(cas_box, cus_box):
    (_, a_cas), (_, a_cus) = cas_box, cus_box
    # CAS: top [θ]6 and bottom [−θ]6 have the same fibre direction in beam axes → a37 ≠ 0 (an O(1) fraction
    # of √(a33 a77)); CUS: a37 = 0 by symmetry, only round-off (~1e-17 relative) survives
    assert _a37_ratio(a_cas) > 1e-3
    assert _a37_ratio(a_cus) < 1e-12
    assert "a37" in dropped_couplings(a_cas, "shearable")
    assert dropped_couplings(a_cus, "shearable") == []


def test_cas_box_first_mode_carries_twist_under_full_model(cas_box, cus_box):
    m_cas = jaxbeam.modes(cas_box[0].beam, n_terms=8, model="full")
    m_cus = jaxbeam.modes(cus_box[0].beam, n_terms=8, model="full")
    twist = m_cas.groups.index("twist")
    assert m_cus.groups.index("twist") == twist
    s_cas = np.asarray(m_cas.shares[0])
    s_cus = np.asarray(m_cus.shares[0])
    np.testing.assert_allclose(s_cas.sum(), 1.0, rtol=1e-10)  # shares of an M-orthonormal mode add to 1
    assert s_cas[twist] > 1e-3  # flap–twist coupled fundamental
    assert abs(s_cus[twist]) < 1e-10  # uncoupled: no twist in the flap mode beyond round-off


# --- 2. per-wall lay-ups that are all equal are the CUS box -----------------------------------------------


def test_per_wall_identical_layups_equal_cus_form():
    cus_raw = example_raw("box-beam", 60.0)
    per_wall_raw = example_raw("box-beam", 60.0)
    per_wall_raw["laminate"]["angles_deg"] = [[60.0] * 6 for _ in range(4)]
    cus, per_wall = parse_design(cus_raw), parse_design(per_wall_raw)
    assert not isinstance(per_wall.beam.walls, jaxbeam.Laminate) and len(per_wall.beam.walls) == 4
    s_cus, s_pw = (section_jit(d.beam.points, d.beam.walls) for d in (cus, per_wall))  # = beam.section()
    assert _rel(s_pw.a, s_cus.a) < 1e-12
    assert _rel(s_pw.mu, s_cus.mu) < 1e-12
    f_cus = jaxbeam.modes(cus.beam, n_terms=8, model="shearable").frequencies
    f_pw = jaxbeam.modes(per_wall.beam, n_terms=8, model="shearable").frequencies
    np.testing.assert_allclose(np.asarray(f_pw), np.asarray(f_cus), rtol=1e-12)


# --- 3. gradients through per-wall angles, vertices and piezo thickness -----------------------------------


def _central_difference(f, x: np.ndarray, i: int, rel_step: float) -> float:
    """Fourth-order central difference of f along x_i, step h = rel_step·|x_i| (error O(h⁴) + O(ε_f/h))."""
    h = rel_step * abs(x[i])
    e = np.zeros_like(x)
    e[i] = h
    v = {k: float(f(jnp.asarray(x + k * e))) for k in (-2, -1, 1, 2)}
    return (8 * (v[1] - v[-1]) - (v[2] - v[-2])) / (12 * h)


#: Relative FD step. The outputs carry eigensolver round-off of ~1e-13 (frequencies) to ~1e-12 (damping)
#: relative (M and K have condition numbers ~1e6), and the normalised sensitivity of ω1 to one ply angle is
#: only ~3e-3, so a second-order difference with a 1e-6 step is noise limited to ~3e-5 relative. The
#: fourth-order stencil at 1e-3 has truncation O((1e-3)⁴) and noise ~1e-12/1e-3/3e-3 ~ 3e-7 at worst (1e-8
#: typically), so the 1e-6 agreement asked below is a real check of every chain-rule factor.
FD_REL_STEP = 1e-3
FD_RTOL = 1e-6


@pytest.fixture(scope="module")
def wing_vg(wing):
    """(names, x0, vg): ONE jitted value-and-gradient of w·(frequencies[0], damping[0]) of the wing at
    FEW_TERMS as a function of the vector x of ``names`` (a per-wall ply, a vertex, a piezo channel's
    thickness and its velocity gain), at the design's own values x0. w picks the output, (1, 0) or (0, 1);
    it is traced, not static, so both outputs share the compilation. The central differences reuse its
    value (~10 ms a call) instead of compiling a second, value-only function (~3 s)."""
    # the full closed loop, as `jaxbeam sensitivity` evaluates a single design (the reduced one's gradients are
    # checked in tests/test_reduced.py and on the optimizer's path)
    model = WingModel.from_design(wing, n_terms=FEW_TERMS, n_frequencies=2, solver="full")
    names = ("wall1_ply_angle_2", "point2_x", "flap_thickness", "kv_flap")
    params = {p.name: p.value for p in parameters(wing)}
    x0 = np.array([params[n] for n in names], np.float64)
    assert np.all(x0 != 0)

    def f(x, w):
        out = model.outputs({n: x[i] for i, n in enumerate(names)})
        return w[0] * out["frequencies"][0] + w[1] * out["damping"][0]

    return names, x0, jax.jit(jax.value_and_grad(f))


_FREQ, _DAMP = jnp.asarray((1.0, 0.0)), jnp.asarray((0.0, 1.0))


@pytest.mark.slow  # > 4 s cold; runs in CI's slow phase
def test_wing_gradients_match_central_differences(wing_vg):
    names, x0, vg = wing_vg
    for w, what in ((_FREQ, "frequencies[0]"), (_DAMP, "damping[0]")):
        g = np.asarray(vg(jnp.asarray(x0), w)[1])
        for i, n in enumerate(names[:3]):
            fd = _central_difference(lambda x, w=w: vg(x, w)[0], x0, i, FD_REL_STEP)
            assert g[i] != 0, (what, n)
            assert abs(g[i] - fd) <= FD_RTOL * abs(g[i]), (what, n, g[i], fd)


# --- 4. links -----------------------------------------------------------------------------------------------


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_link_equals_its_members_set_directly(wing):
    links = (("cas_theta", (("wall1_ply_angle", 1.0), ("wall3_ply_angle", -1.0))),)
    linked = jax.jit(WingModel.from_design(wing, n_terms=FEW_TERMS, n_frequencies=2, links=links).outputs)
    plain = jax.jit(WingModel.from_design(wing, n_terms=FEW_TERMS, n_frequencies=2).outputs)
    a = linked({"cas_theta": 20.0})
    b = plain({"wall1_ply_angle": 20.0, "wall3_ply_angle": -20.0})
    assert set(a) == set(b)
    for k in a:  # ±1 × 20.0 is exact, so the same graph gives the same bits
        np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)
    # and the link really moves the design (not a no-op on both sides)
    c = linked({"cas_theta": 30.0})
    assert _rel(a["frequencies"], c["frequencies"]) > 1e-6


def test_link_mixing_units_rejected(wing):
    with pytest.raises(ValueError, match="mixes units"):
        WingModel.from_design(wing, n_terms=FEW_TERMS, links=(("bad", (("wall1_ply_angle", 1.0), ("length", 1.0))),))


# --- 5. optimize → optimum.toml → closed-loop round trip ----------------------------------------------------


@pytest.mark.slow
def test_optimize_writes_an_optimum_the_closed_loop_command_reproduces(tmp_path, capsys):
    rc = main(["optimize", str(EXAMPLES / "wing_problem.toml"), "--out", str(tmp_path), "--no-plots", "--no-grid",
               "--quiet"])
    assert rc in (0, 1)
    capsys.readouterr()
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["objective"] > 0  # maximised damping factor, reported with the user's sign
    optimum = tmp_path / "optimum.toml"
    d = load_design(optimum)  # a complete, valid DESIGN.toml
    assert d.piezo is not None and d.analysis is not None
    assert (d.analysis.model, d.analysis.n_terms) == ("full", 6)  # the problem's n_terms, the design's model
    # the optimum's variables are written in: the link as its members, the channel's thickness and gain
    x = rep["design"]
    lam = d.raw["laminate"]["angles_deg"]
    assert lam[1] == [x["cas_theta"]] * 4 and lam[3] == [-x["cas_theta"]] * 4
    assert d.raw["piezo"]["flap"]["thickness"] == x["flap_thickness"]
    assert float(np.asarray(d.gains().kv)[0]) == x["kv_flap"]
    rc, out, _ = _run(capsys, "closed-loop", optimum, "--json")
    assert rc == 0
    res = json.loads(out)
    # the objective is the smooth-min of mode 1's damping alone, which is that damping exactly (up to the
    # log-sum-exp round-off, ~1e-16 × tau)
    assert abs(res["damping"][0] - rep["objective"]) < 1e-8


# --- 6. jaxbeam variables -------------------------------------------------------------------------------------


def test_variables_json_lists_the_wing_parameters(capsys):
    rc, out, _ = _run(capsys, "variables", WING, "--json")
    assert rc == 0
    rows = json.loads(out)
    assert isinstance(rows, list) and rows
    assert all(set(r) == {"name", "unit", "value", "description"} for r in rows)
    names = {r["name"] for r in rows}
    assert {"wall3_ply_angle_4", "point0_x", "flap_thickness", "kv_flap"} <= names
    assert "chord_thickness" not in names  # only a flap layer
    assert "width" not in names  # a polygon has vertices, not width/depth
    by = {r["name"]: r for r in rows}
    assert by["wall3_ply_angle_4"]["unit"] == "deg" and by["point0_x"]["unit"] == "m"


# --- 7. sweep through a design file -----------------------------------------------------------------------


@pytest.mark.slow  # > 7 s cold
def test_sweep_over_a_design_file(tmp_path, wing):
    rc = main(["sweep", str(EXAMPLES / "wing_sweep.toml"), "--out", str(tmp_path), "--no-plots", "--quiet"])
    assert rc == 0
    with open(tmp_path / "sweep.csv", newline="") as fh:
        units = fh.readline()  # the first line: "# units: cas_theta=deg, …"
        rows = list(csv.reader(fh))
    assert units.startswith("# units: cas_theta=deg")
    head, body = rows[0], rows[1:]
    assert len(body) == 25
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert meta["model"] == "full" and meta["n_terms"] == 8
    col = {name: i for i, name in enumerate(head)}
    theta = np.array([float(r[col["cas_theta"]]) for r in body])
    k = int(np.argmin(np.abs(theta)))  # 25 levels over [-60, 60]: 0 is the middle level
    assert abs(theta[k]) < 1e-12
    f_csv = np.array([float(body[k][col[f"frequencies_{j}"]]) for j in (1, 2, 3)])
    model = WingModel.from_design(wing, n_frequencies=3)  # the design's [analysis]: full, 8 terms
    ref = jax.jit(model.outputs)({"wall1_ply_angle": theta[k], "wall3_ply_angle": -theta[k]})  # jit: eager ~10 s
    np.testing.assert_allclose(f_csv, np.asarray(ref["frequencies"]), rtol=1e-10)


# --- 8. sensitivity of a design file ----------------------------------------------------------------------


@pytest.mark.slow  # long (> 7 s cold): CI runs it with the slow set
def test_sensitivity_of_damping_matches_finite_differences(capsys, wing_vg):
    rc, out, _ = _run(capsys, "sensitivity", WING, "--json", "--modes", "2", "--n-terms", FEW_TERMS,
                      "--variables", "wall1_ply_angle", "kv_flap")
    assert rc == 0
    res = json.loads(out)
    assert {"frequencies_1", "damping_1", "damped_frequencies_1"} <= set(res["outputs"])
    assert res["output_units"]["damping_1"] == "-" and res["output_units"]["frequencies_1"] == "rad/s"
    assert set(res["variables"]) == {"wall1_ply_angle", "kv_flap"}
    assert res["solver"] == "full" and res["provenance"]["solver"] == "full"  # a single design: the reference
    jac = res["jacobian"]["damping_1"]["kv_flap"]
    # the same design through the shared jitted model (the design's model, full, at FEW_TERMS): wall 1 is
    # [30]4, so its ply 2 at the design value leaves it as the sensitivity command evaluated it
    names, x0, vg = wing_vg
    assert res["variables"]["wall1_ply_angle"] == x0[names.index("wall1_ply_angle_2")]
    k = names.index("kv_flap")
    assert res["variables"]["kv_flap"] == x0[k]
    assert res["outputs"]["damping_1"] == pytest.approx(float(vg(jnp.asarray(x0), _DAMP)[0]), rel=1e-12)
    fd = _central_difference(lambda x: vg(x, _DAMP)[0], x0, k, FD_REL_STEP)
    assert jac != 0
    assert abs(jac - fd) <= FD_RTOL * abs(jac), (jac, fd)


# --- 9. bad input: one clear line, exit code 2 --------------------------------------------------------------


def _one_error_line(err: str, *names: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("jaxbeam: error:"), err
    for n in names:
        assert n in lines[0], (n, err)
    return lines[0]


def _problem(tmp_path, model: str, variables: str = 'cas_theta = { lower = 0.0, upper = 60.0 }',
             links: str = 'cas_theta = { wall1_ply_angle = 1.0, wall3_ply_angle = -1.0 }') -> Path:
    p = tmp_path / "problem.toml"
    p.write_text(f"[model]\n{model}\n\n[links]\n{links}\n\n[variables]\n{variables}\n\n"
                 '[objective]\ntype = "min-mass"\n')
    return p


def _optimize(capsys, tmp_path, problem):
    return _run(capsys, "optimize", problem, "--out", tmp_path / "out", "--no-plots", "--no-grid", "--quiet")


def test_bad_design_polygon_with_wrong_number_of_layups(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[section]\nshape = "polygon"\npoints = [[0.1, -0.01], [0.1, 0.01], [-0.1, 0.02], [-0.1, -0.02]]\n'
        '[laminate]\nmaterial = "graphite-epoxy-table-3.1"\nangles_deg = [[0, 0], [30, 30], [0, 0]]\n'
        "ply_thickness = 0.00025\n[beam]\nlength = 1.0\n"
    )
    rc, _, err = _run(capsys, "modes", bad, "--n-terms", "2")
    assert rc == 2
    line = _one_error_line(err, "angles_deg")
    assert re.search(r"\b3\b.*\b4 walls\b", line), line  # what was given and what the section needs


@pytest.fixture
def wing_copy(tmp_path):
    shutil.copy(WING, tmp_path / "wing.toml")
    return tmp_path / "wing.toml"


def test_bad_problem_unknown_wall(tmp_path, capsys, wing_copy):
    p = _problem(tmp_path, 'design = "wing.toml"', variables="wall7_ply_angle = { lower = 0.0, upper = 60.0 }",
                 links='cas_theta = { wall1_ply_angle = 1.0 }')
    rc, _, err = _optimize(capsys, tmp_path, p)
    assert rc == 2
    _one_error_line(err, "wall7_ply_angle", "4 walls")  # the bad name and why: the wing has walls 0…3


def test_bad_problem_link_mixing_units(tmp_path, capsys, wing_copy):
    p = _problem(tmp_path, 'design = "wing.toml"', links="cas_theta = { wall1_ply_angle = 1.0, length = 1.0 }")
    rc, _, err = _optimize(capsys, tmp_path, p)
    assert rc == 2
    _one_error_line(err, "mixes units", "cas_theta", "wall1_ply_angle", "length")


def test_bad_problem_base_and_design(tmp_path, capsys, wing_copy):
    p = _problem(tmp_path, 'base = "diamond-wing"\ndesign = "wing.toml"')
    rc, _, err = _optimize(capsys, tmp_path, p)
    assert rc == 2
    _one_error_line(err, "base", "design")


def test_bad_problem_piezo_without_piezo_table(tmp_path, capsys):
    shutil.copy(EXAMPLES / "cas_box.toml", tmp_path / "cas_box.toml")
    p = _problem(tmp_path, 'design = "cas_box.toml"\npiezo = true')
    rc, _, err = _optimize(capsys, tmp_path, p)
    assert rc == 2
    _one_error_line(err, "piezo = true", "[piezo]", "cas_box.toml")


# --- 10. the thesis path is unchanged ---------------------------------------------------------------------


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_thesis_wing_model_equals_direct_closed_loop():
    # module paths, not the package attributes (jaxbeam.control.closed_loop may name the function or the module)
    from jaxbeam.control.closed_loop import closed_loop, gains
    from jaxbeam.structure.piezo import default_layout

    model = WingModel(base="diamond-wing", piezo=True, n_frequencies=2, n_terms=8)
    assert WingModel(base="diamond-wing").n_terms == 10  # the one default discretisation (CHANGELOG.md)
    out = jax.jit(model.outputs)({"ply_angle": 30.0, "kv": 0.1})
    ref = closed_loop(jaxbeam.diamond_wing(30.0), default_layout("diamond-wing"), gains(0.0, 0.1), n_terms=8, n_modes=2)
    assert np.all(np.asarray(ref.damping) > 0)  # both modes actuated: a relative comparison is meaningful
    np.testing.assert_allclose(np.asarray(out["damping"]), np.asarray(ref.damping), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(out["damped_frequencies"]), np.asarray(ref.damped_frequencies), rtol=1e-10)


def test_design_table_writes_the_values_apply_sets():
    """optimum.toml's writer and the traced setter agree: the file of a design with values set builds the
    same beam, layout and gains (vertices, a material constant, per-wall and per-ply names, thickness, gain)."""
    from jaxbeam.design.file import parse_design
    from jaxbeam.design.parameters import apply, design_table

    d = load_design("examples/wing.toml")
    values = {"point2_x": -0.12, "E1": 2.1e11, "wall1_ply_angle": 10.0, "wall3_ply_angle_2": -5.0,
              "ply_thickness_1": 3e-4, "flap_thickness": 4e-4, "kv_flap": 0.03}
    want = apply(d, values)
    got = apply(parse_design(design_table(d, values)), {})
    for a, b in zip(jax.tree.leaves(want), jax.tree.leaves(got)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert jax.tree.structure(want) == jax.tree.structure(got)
