"""Every bad input is refused while its file is parsed (issue 13): exit status 2 and one line on stderr naming
the file, the table, the key and the value; no traceback; no model built (nothing compiled) before the message.

PROBLEM/SWEEP checks live in optimize/config.py (domains from jaxbeam/design/parameters.py, sample counts from
optimize/space.py), DESIGN.toml ones in jaxbeam/design/file.py, jaxbeam/structure/discretisation.py and
jaxbeam/structure/section.py, command-line ones in jaxbeam/cli/main.py and optimize/cli.py.
"""

import copy
import math
import os

import pytest
import tomli_w

import optimize.config
from jaxbeam.cli import main
from jaxbeam.design.file import example_design, example_raw
from jaxbeam.design.parameters import domain_of, parameters
from optimize.config import check_workers, parse_problem, parse_sweep
from optimize.sweep import compilations

CORES = os.cpu_count() or 1
MANY = max(64, CORES + 1)  # more workers than this machine has cores

SWEEP = {
    "model": {"base": "box-beam", "n_terms": 4, "n_frequencies": 2, "piezo": True},
    "variables": {"ply_angle": {"lower": 0.0, "upper": 90.0, "levels": 3}},
    "run": {"chunk": 4, "workers": 1},
}
PROBLEM = {
    "model": {"base": "diamond-wing", "n_terms": 4, "n_frequencies": 2, "piezo": True},
    "variables": {"ply_angle": {"lower": 0.0, "upper": 90.0}, "kv": {"lower": 0.0, "upper": 0.3}},
    "objective": {"type": "max-min-damping", "modes": [1, 2], "tau": 1e-3},
    "driver": {"method": "optax:adam", "n_starts": 1, "steps": 2, "learning_rate": 0.05},
}


def _set(path: str, value):
    """A mutation of a file's tables: ``"variables.length"`` = value (``None`` deletes the key)."""
    def mutate(d):
        *tables, key = path.split(".")
        for t in tables:
            d = d.setdefault(t, {})
        if value is None:
            d.pop(key, None)
        else:
            d[key] = value
    return mutate


def _write(tmp_path, base: dict, *mutations, name: str) -> str:
    d = copy.deepcopy(base)
    for m in mutations:
        m(d)
    path = tmp_path / name
    path.write_text(tomli_w.dumps(d))
    return str(path)


def _refused(capsys, argv) -> str:
    """Run the command line in this process; assert exit 2 and exactly one ``jaxbeam: error:`` line on stderr
    (no traceback), and return that line."""
    try:
        rc = main(argv)
    except SystemExit as e:  # usage errors exit through argparse
        rc = e.code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1 and lines[0].startswith("jaxbeam: error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def no_model(monkeypatch):
    """Fail the test if a PROBLEM/SWEEP builds its model (or anything is compiled) before the message."""
    class Built(AssertionError):
        pass

    def refuse(*a, **k):
        raise Built("the model was built before the input was refused")

    refuse.from_design = refuse
    monkeypatch.setattr(optimize.config, "WingModel", refuse)
    before = compilations()
    yield
    assert compilations() == before, "something was compiled before the input was refused"


# --- SWEEP.toml and PROBLEM.toml: domains, driver numbers, sizes --------------------------------------------

SWEEP_CASES = [  # (mutations of SWEEP, what the line must contain besides the file name)
    ([_set("variables.length", {"lower": -1.0, "upper": 0.3, "levels": 3})],
     ["[variables.length] lower = -1.0 m", "length must be > 0 m"]),
    ([_set("variables.length", {"lower": 0.1, "upper": math.inf, "levels": 3})], ["[variables.length]", "upper=inf"]),
    ([_set("fixed.width", 0.0)], ["[fixed] width = 0.0 m", "width must be > 0 m"]),
    ([_set("fixed.kv_flap", -1e-3)], ["[fixed] kv_flap = -0.001 s", "kv_flap must be >= 0 s"]),
    ([_set("fixed.kp", math.nan)], ["[fixed] kp = nan", "kp must be finite"]),
    ([_set("variables.wall_thickness", {"lower": -1e-3, "upper": 1e-3, "levels": 2})],
     ["[variables.wall_thickness] lower = -0.001 m", "wall_thickness must be > 0 m"]),
    ([_set("fixed.piezo_thickness", 0.0)], ["[fixed] piezo_thickness = 0.0 m", "must be > 0 m"]),
    # a link maps its bounds through each coefficient: -1 x [1e-4, 2e-3] is negative
    ([_set("links.t", {"wall0_thickness": -1.0}), _set("variables.t", {"lower": 1e-4, "upper": 2e-3, "levels": 2})],
     ["[variables.t] lower = 0.0001 sets wall0_thickness = -1 x 0.0001 = -0.0001 m", "wall0_thickness must be > 0 m"]),
    ([_set("links.t", {"wall0_thickness": 1.0}), _set("fixed.t", -2e-3)],
     ["[fixed] t = -0.002 sets wall0_thickness = 1 x -0.002 = -0.002 m"]),
    ([_set("model.n_terms", 1000)], ["[model] n_terms = 1000 exceeds MAX_N_TERMS = 40"]),
    ([_set("variables.ply_angle", {"lower": 0.0, "upper": 90.0, "levels": 1e9})],
     ["[variables.ply_angle] levels = 1000000000.0 must be an integer >= 1"]),
    ([_set("variables.length", {"lower": 0.2, "upper": 0.3, "levels": 10**7}),
      _set("variables.ply_angle", {"lower": 0.0, "upper": 90.0, "levels": 10**6})],
     ["[variables] levels = 1000000 x 10000000", "10,000,000,000,000 designs exceed MAX_SWEEP_DESIGNS"]),
    ([_set("sampling.method", "lhs"), _set("sampling.n", 1e9)],
     ["[sampling] n = 1000000000.0 must be an integer >= 1"]),
    ([_set("sampling.method", "lhs"), _set("sampling.n", 10**13)],
     ["[sampling] n = 10000000000000", "exceed MAX_SWEEP_DESIGNS = 1,000,000,000,000"]),
    ([_set("run.scheduler", "localhost:8786")], ["[run] scheduler = 'localhost:8786' must be a Dask scheduler address"]),
    ([_set("run.chunk_timeout", 0.0)], ["[run] chunk_timeout = 0.0"]),
    ([_set("run.retries", -1)], ["[run] retries = -1 must be an integer >= 0"]),
    ([_set("run.workers", MANY)],
     [f"[run] workers = {MANY} exceeds the {CORES} CPU cores of this machine (each worker is a ~500 MB JAX process); "
      "pass --force to run anyway"]),
    ([_set("run.chunk", 0)], ["[run] chunk = 0 must be an integer >= 1"]),
]


@pytest.mark.parametrize("mutations, parts", SWEEP_CASES)
def test_bad_sweep_file_refused_before_the_model(capsys, tmp_path, no_model, mutations, parts):
    path = _write(tmp_path, SWEEP, *mutations, name="SWEEP.toml")
    line = _refused(capsys, ["sweep", path, "--out", str(tmp_path / "out"), "--quiet", "--no-plots"])
    assert f"{path}: " in line
    for p in parts:
        assert p in line, (p, line)
    assert not (tmp_path / "out").exists()


PROBLEM_CASES = [
    ([_set("variables.kv", {"lower": -0.1, "upper": 0.3})], ["[variables.kv] lower = -0.1 s", "kv must be >= 0 s"]),
    ([_set("variables.length", {"lower": -1.0, "upper": 3.0})], ["[variables.length] lower = -1.0 m"]),
    ([_set("fixed.width", 0.0)], ["[fixed] width = 0.0 m"]),
    ([_set("objective.tau", 0.0)], ["[objective] tau = 0.0 must be > 0 (the smooth-min temperature"]),
    ([_set("driver.learning_rate", -1.0)], ["[driver] learning_rate = -1.0 must be > 0"]),
    ([_set("driver.steps", 0)], ["[driver] steps = 0 must be an integer >= 1"]),
    ([_set("model.n_terms", 1000)], ["[model] n_terms = 1000 exceeds MAX_N_TERMS = 40"]),
    ([_set("model.piezo_thickness", -1e-3)], ["[model] piezo_thickness = -0.001 m", "must be > 0 m"]),
    ([_set("grid.levels", [100_000, 100_000])], ["[grid] levels = 100000 x 100000", "exceed MAX_SAMPLES"]),
    ([_set("constraints", [{"type": "mass-budget", "value": -1.0}])],
     ["[constraints[0]] value = -1.0 kg must be > 0 kg"]),
]


@pytest.mark.parametrize("mutations, parts", PROBLEM_CASES)
def test_bad_problem_file_refused_before_the_model(capsys, tmp_path, no_model, mutations, parts):
    path = _write(tmp_path, PROBLEM, *mutations, name="PROBLEM.toml")
    line = _refused(capsys, ["optimize", path, "--out", str(tmp_path / "out"), "--quiet", "--no-plots", "--no-grid"])
    assert f"{path}: " in line
    for p in parts:
        assert p in line, (p, line)


def test_workers_above_the_cores_need_force(capsys, tmp_path, no_model):
    path = _write(tmp_path, SWEEP, name="SWEEP.toml")
    for argv in (["sweep", path, "--workers", str(MANY)], ["optimize", path, "--workers", str(MANY)]):
        line = _refused(capsys, argv)
        assert f"--workers={MANY} exceeds the {CORES} CPU cores" in line and "--force" in line
    assert check_workers("--workers", MANY, force=True) == MANY


def test_force_accepts_workers_above_the_cores():
    data = copy.deepcopy(SWEEP)
    data["run"]["workers"] = MANY
    with pytest.raises(ValueError, match="pass --force"):
        parse_sweep(data, "SWEEP.toml")
    assert parse_sweep(data, "SWEEP.toml", force=True).workers == MANY  # parsed, not run


def test_messages_name_the_dict_source_when_parsed_directly():
    data = copy.deepcopy(PROBLEM)
    data["objective"]["tau"] = -1.0
    with pytest.raises(ValueError, match=r"^my problem: \[objective\] tau = -1.0 must be > 0 \(the smooth-min"):
        parse_problem(data, "my problem")


def test_link_bounds_in_the_domain_are_accepted():
    data = copy.deepcopy(SWEEP)
    data["links"] = {"t": {"wall0_thickness": -1.0, "wall2_thickness": -1.0}}
    data["variables"] = {"t": {"lower": -2e-3, "upper": -5e-4, "levels": 2}}  # members in [5e-4, 2e-3] m
    cfg = parse_sweep(data, "SWEEP.toml")
    assert cfg.samples.shape == (2, 1) and cfg.space.variables[0].unit == "m"


# --- DESIGN.toml -----------------------------------------------------------------------------------------


DESIGN_CASES = [
    ("modes", [_set("analysis.n_terms", 1000)], ["[analysis] n_terms = 1000 exceeds MAX_N_TERMS = 40"]),
    ("section", [lambda d: d.update(section=3)], ["section = 3 must be a table [section] with shape = one of"]),
    ("section", [_set("section.shape", 3)], ["[section] shape = 3 must be a string, one of"]),
    # the thin-wall limit holds without piezo layers: a 60 mm wall (6 x 10 mm plies) on a 5 mm deep box
    ("section", [_set("section.depth", 0.005), _set("laminate.ply_thickness", 0.01)],
     ["wall 0 is 0.06 m thick, more than 0.5 of its length 0.005 m"]),
]


@pytest.mark.parametrize("command, mutations, parts", DESIGN_CASES)
def test_bad_design_file_refused(capsys, tmp_path, command, mutations, parts):
    path = _write(tmp_path, example_raw("box-beam", 0.0), *mutations, name="DESIGN.toml")
    line = _refused(capsys, [command, path])
    assert f"{path}: " in line
    for p in parts:
        assert p in line, (p, line)


def test_analysis_n_terms_refused_before_the_beam_is_built(monkeypatch):
    import jaxbeam.design.file as file

    monkeypatch.setattr(file, "box_beam", lambda *a, **k: pytest.fail("the beam was built first"))
    data = example_raw("box-beam", 0.0)
    data["analysis"] = {"n_terms": 1000}
    with pytest.raises(ValueError, match=r"^D.toml: \[analysis\] n_terms = 1000 exceeds MAX_N_TERMS = 40"):
        file.parse_design(data, "D.toml")


@pytest.mark.parametrize("argv", [
    ["modes", "--example", "box-beam", "--n-terms", "1000"],
    ["sensitivity", "--example", "box-beam", "--n-terms", "1000"],
    ["closed-loop", "--example", "box-beam", "--n-terms", "1000"],
])
def test_n_terms_option_above_the_maximum(capsys, argv):
    line = _refused(capsys, argv)
    assert "--n-terms=1000 exceeds MAX_N_TERMS = 40" in line


def test_cli_n_terms_limit_is_the_model_limit():
    from jaxbeam.cli.main import MAX_N_TERMS as cli
    from jaxbeam.structure.discretisation import MAX_N_TERMS

    assert cli == MAX_N_TERMS


@pytest.mark.parametrize("argv", [["section"], ["optimize", "--no-grid"], ["sweep"]])
def test_binary_file_named(capsys, tmp_path, argv):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00\x01 not text")
    line = _refused(capsys, argv[:1] + [str(path)] + argv[1:])
    assert line == f"jaxbeam: error: {path}: not a UTF-8 text file (byte 0xff at offset 0)"


# --- the domain table ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["box-beam", "diamond-wing"])
def test_every_parameter_has_a_domain_holding_its_value(name):
    from jaxbeam.design.file import parse_design

    design = parse_design(example_raw(name, 30.0, piezo=True))
    params = parameters(design)
    assert {p.name for p in params} >= {"length", "width", "kv_flap", "kp", "point0_x", "E1", "nu12", "flap_thickness"}
    for p in params:
        if p.value is not None:
            assert p.value in domain_of(p.name), p
    assert 0.0 not in domain_of("length") and -1e-9 not in domain_of("kv") and 0.0 in domain_of("kv")
    assert math.inf not in domain_of("ply_angle") and -1e6 in domain_of("kp_flap")


def test_thin_wall_limit_is_checked_per_wall():
    from jaxbeam.structure.laminate import laminate
    from jaxbeam.structure.materials import get_material
    from jaxbeam.structure.section import check_walls

    mat = get_material("graphite-epoxy-table-3.1")
    lam, thick = laminate([0.0] * 2, 1e-3, mat), laminate([0.0] * 2, 2e-3, mat)  # 2 and 4 mm walls
    pts = example_design("box-beam").beam.points  # walls 0 and 2 are 5.08 mm long
    check_walls(pts, (lam, lam, lam, lam))
    with pytest.raises(ValueError, match=r"wall 2 is 0.004 m thick, more than 0.5 of its length 0.00508 m"):
        check_walls(pts, (lam, thick, thick, lam))  # wall 1, the 25.4 mm top flange, may be 4 mm thick


# --- an infeasible optimum is said out loud -----------------------------------------------------------------


@pytest.mark.slow  # compiles the model
def test_quiet_infeasible_optimize_says_so(capsys, tmp_path):
    data = {
        "model": {"base": "box-beam", "n_terms": 4, "n_frequencies": 2},
        "variables": {"ply_angle": {"lower": 0.0, "upper": 90.0, "initial": 30.0}},
        "objective": {"type": "frequency-placement", "modes": [1, 2], "targets": [400.0, 1200.0]},
        "driver": {"method": "scipy:SLSQP", "n_starts": 1, "steps": 10},
    }
    path = tmp_path / "PROBLEM.toml"
    path.write_text(tomli_w.dumps(data))
    rc = main(["optimize", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-plots", "--no-grid"])
    cap = capsys.readouterr()
    assert rc == 1 and cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("jaxbeam: warning: optimize: the result is infeasible (")
    assert lines[0].endswith("exit status 1")
