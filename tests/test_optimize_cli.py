"""The optimize command line, PROBLEM.toml / SWEEP.toml validation, and the built-in main job."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import jaxbeam  # noqa: F401
from jaxbeam.cli import main
from optimize.cli import default_problem_path
from optimize.config import load_problem, parse_problem, parse_sweep

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # > 6 s cold: moved to CI's slow phase to keep the default run under 5 minutes
def test_placement_problem_file_end_to_end(tmp_path, capsys):
    rc = main(["optimize", str(ROOT / "examples" / "placement_problem.toml"), "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    assert set(rep) >= {"design", "objective", "initial_objective", "success", "iterations", "evaluations"}
    assert rep["success"] is True
    f = np.array(rep["outputs"]["frequencies"])
    np.testing.assert_allclose(f, [550.0, 2300.0], rtol=1e-4)
    assert rep["grid_check"]["agrees"]
    for name in ("report.md", "convergence.png", "objective_map.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_sweep_file_end_to_end(tmp_path, capsys):
    rc = main(["sweep", str(ROOT / "examples" / "ply_angle_sweep.toml"), "--out", str(tmp_path), "--json"])
    assert rc == 0
    meta = json.loads(capsys.readouterr().out)  # --json: stdout is sweep.json's object alone
    assert meta == json.loads((tmp_path / "sweep.json").read_text())
    assert meta["status_counts"] == {"ok": 91, "unstable": 0, "invalid": 0} and meta["designs"] == 91
    import xarray as xr

    z = xr.open_zarr(tmp_path / "sweep.zarr")
    assert z["ply_angle"].shape == (91,) and z["frequencies"].dims == ("design", "mode")
    assert z["frequencies"].shape == (91, 4) and z["frequencies"].attrs["units"] == "rad/s"
    assert z.attrs["spec_hash"] == meta["spec_hash"] and z["chunk_completed"].values.all()
    # the diamond's flap and chord frequencies coincide at every angle
    f = z["frequencies"].values
    np.testing.assert_allclose(f[:, 0], f[:, 1], rtol=1e-9)
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    assert lines[0].startswith("# units: ply_angle=deg, status=-, invalid_reason=-, frequencies_1=rad/s")
    assert lines[1].startswith("ply_angle,status,invalid_reason,frequencies_1")
    assert all(row.split(",")[1] == "ok" for row in lines[2:])  # every design valid (free vibration: no 'unstable')
    assert [float(row.split(",")[3]) for row in lines[2:]] == f[:, 0].tolist()  # round-trip exact
    np.testing.assert_array_equal(z["status"].values, 0)
    assert (tmp_path / "sweep.png").stat().st_size > 0
    assert not (tmp_path / "sweep.npz").exists()  # retired in favour of the Zarr store


@pytest.mark.slow  # > 5 s cold: CI's slow phase keeps the default run under 5 minutes
def test_tracked_1d_sweep(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text(
        '[model]\nbase = "box-beam"\nn_terms = 6\nn_frequencies = 4\n'
        '[variables]\nply_angle = { lower = 50.0, upper = 80.0, levels = 16 }\n'
        '[run]\nchunk = 16\n[output]\nkeys = ["frequencies"]\ntrack = true\n'
    )
    assert main(["sweep", str(toml), "--out", str(tmp_path / "out"), "--quiet", "--no-plots"]) == 0
    import xarray as xr

    z = xr.open_zarr(tmp_path / "out" / "sweep.zarr")
    perm = z["tracked_order"].values
    assert perm.shape == (16, 4) and all(sorted(p) == [0, 1, 2, 3] for p in perm)
    assert "mode_vectors" not in z  # kept only for the tracking
    # tracked branches are a per-row permutation of the sorted frequencies
    tracked = z["frequencies"].values
    np.testing.assert_array_equal(np.take_along_axis(np.sort(tracked, axis=1), perm, axis=1), tracked)
    with pytest.raises(ValueError, match="track = true needs a 1-D grid"):
        parse_sweep({"model": {"base": "box-beam"}, "variables": {"ply_angle": {"lower": 0, "upper": 9}, "length": {"lower": 0.2, "upper": 0.3}},
                     "output": {"track": True}})


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_sensitivity_cli_json(capsys):
    rc = main(["sensitivity", "--example", "box-beam", "--ply-angle", "30", "--n-terms", "6", "--modes", "2", "--json"])
    res = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert res["normalised"]["frequencies_1"]["rho"] == pytest.approx(-0.5, abs=1e-9)
    assert set(res["variables"]) >= {"ply_angle_1", "ply_thickness_6", "width", "depth", "length", "E1", "G12"}


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d.update(colour=1), r"unknown key\(s\) \['colour'\] in \[problem file\]"),
        (lambda d: d["model"].update(base="wing"), r"unknown base design 'wing'"),
        (lambda d: d["variables"].update(ply_angel={"lower": 0, "upper": 1}), r"unknown design variable\(s\) \['ply_angel'\]"),
        (lambda d: d["variables"]["kv"].update(upper=-1.0), r"lower=0.0 must be < upper=-1.0"),
        (lambda d: d["objective"].update(type="max-fun"), r"type = 'max-fun' must be one of"),
        (lambda d: d["constraints"][0].update(mode=9), r"mode 9 exceeds"),
        (lambda d: d["driver"].update(method="scipy:COBYLA"), r"method = 'scipy:COBYLA'"),
        (lambda d: (d["model"].update(piezo=False), d["variables"].pop("kv")), r"max-min-damping needs \[model\] piezo = true"),
        (lambda d: d["model"].update(piezo=False), r"unknown design variable\(s\) \['kv'\]"),
        (lambda d: d["grid"].update(levels=[3]), r"one entry per variable"),
    ],
)
def test_problem_file_errors_name_the_value(mutate, match):
    import tomllib

    data = tomllib.loads(default_problem_path().read_text())
    mutate(data)
    with pytest.raises(ValueError, match=match):
        parse_problem(data)


def test_sweep_file_errors():
    base = {"model": {"base": "box-beam"}, "variables": {"ply_angle": {"lower": 0, "upper": 90, "levels": 3}}}
    with pytest.raises(ValueError, match=r"\[output\] keys = \['damping'\]"):
        parse_sweep({**base, "output": {"keys": ["damping"]}})
    with pytest.raises(ValueError, match=r"method = 'sobol'"):
        parse_sweep({**base, "sampling": {"method": "sobol"}})
    cfg = parse_sweep({**base, "sampling": {"method": "lhs", "n": 7, "seed": 1}})
    assert cfg.samples.shape == (7, 1)


@pytest.mark.slow  # starts interpreters
def test_model_imported_lazily_inside_a_trace_does_not_break_later_calls():
    # Regression: optimize.model once imported jaxbeam.structure.piezo inside the traced function; the module's
    # constants then became tracers of that trace and later compiled functions failed with
    # "Execution supplied 1 arguments but compiled program expected N".
    code = (
        "import numpy as np, jax, optimize as o\n"
        "m = o.WingModel(base='diamond-wing', n_terms=4, n_frequencies=2, piezo=True)\n"
        "f = jax.jit(lambda th, kv: m.outputs({'ply_angle': th, 'kv': kv}))\n"
        "g = jax.jit(jax.grad(lambda th: m.outputs({'ply_angle': th, 'kv': 0.05})['damping'].sum()))\n"
        "f(0.0, 0.0)\n"
        "for kv in np.linspace(0.01, 0.1, 3): f(0.0, kv); g(kv * 100)\n"
        "print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr[-2000:]


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_default_problem_is_valid_and_documented():
    cfg = load_problem(default_problem_path())
    assert cfg.model.base == "diamond-wing" and cfg.model.piezo
    assert cfg.problem.space.names == ("ply_angle", "kv")
    assert cfg.driver.n_starts >= 8
    # the untailored start (hoop fibres) is below the frequency floor: the optimiser must stiffen the wing
    from optimize.drivers import evaluator

    g0 = evaluator(cfg.problem)(cfg.problem.space.initial).constraints
    assert g0[0] > 0


@pytest.mark.slow
def test_main_job_default_run(tmp_path):
    """`jaxbeam optimize` on built-in defaults: 8 starts agree, the grid check agrees, report written."""
    res = subprocess.run([sys.executable, "-m", "jaxbeam.cli", "optimize", "--out", str(tmp_path), "--json"],
                         capture_output=True, text=True, timeout=1200)
    assert res.returncode == 0, res.stderr[-3000:]
    rep = json.loads((tmp_path / "report.json").read_text())
    assert json.loads(res.stdout) == rep  # --json: stdout is the report alone
    assert min(rep["sensor_coefficients_N_m_per_rad"]) > 0 and rep["real_poles_below_modes_1_per_s"] == []
    assert rep["success"] and rep["grid_check"]["agrees"]
    assert rep["objective"] > rep["initial_objective"]
    assert rep["outputs"]["frequencies"][0] >= 175.0 * (1 - 1e-6)
    xs = np.array([s["x"] for s in rep["starts"]])
    objs = np.array([s["objective"] for s in rep["starts"]])
    assert len(xs) >= 8
    assert np.ptp(xs[:, 0]) < 0.01 and np.ptp(xs[:, 1]) < 1e-3  # every start reaches the same optimum
    assert np.ptp(objs) < 1e-4
    for name in ("report.md", "convergence.png", "objective_map.png", "damping_vs_kv.png", "impulse_response.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_sensitivity_table_rows_are_variables_and_filters_work():
    from optimize.sensitivity import SensitivityTable

    J = np.array([[1.0, 2.0, 0.0], [3.0, 4.0, 5.0], [0.5, 0.0, 1.0]])
    x, y = np.array([30.0, 0.1, 0.0]), np.array([150.0, 0.2, 140.0])
    defined = (np.abs(y)[:, None] > 0) & (np.abs(x)[None, :] > 0)
    tab = SensitivityTable(["ply_angle", "kv", "kp"], x, ["frequencies_1", "damping_1", "damped_frequencies_1"], y, J,
                           np.where(defined, J * x / y[:, None], 0.0), defined)
    text = tab.format().splitlines()
    assert text[0].split()[-3:] == ["omega_1", "xi_1", "omega_d_1"]  # outputs are columns, numbered from 1
    assert [line.split()[0] for line in text[2:5]] == ["ply_angle", "kv", "kp"]  # one row per variable
    assert text[4].split()[2:] == ["-", "-", "-"]  # kp = 0: no logarithmic sensitivity
    assert text[-1].split()[1:] == ["rad/s", "-", "rad/s"]
    assert max(len(line) for line in text) < 80
    sub = tab.select(outputs=["damping"], variables=["kv"])
    assert sub.outputs == ["damping_1"] and sub.variables == ["kv"] and sub.jacobian.tolist() == [[4.0]]
    rows = sub.to_csv().splitlines()
    assert rows == ["variable,value,dln_damping_1,d_damping_1", f"kv,0.1,{4.0 * 0.1 / 0.2!r},4.0"]
    with pytest.raises(ValueError, match="unknown sensitivity output 'dampin'"):
        tab.select(outputs=["dampin"])


SMALL_SWEEP = ('[model]\nbase = "box-beam"\nn_terms = 4\nn_frequencies = 2\n'
               '[variables]\nply_angle = { lower = 0.0, upper = 90.0, levels = 40 }\n'
               '[run]\nchunk = 8\n[output]\nkeys = ["frequencies", "mass"]\n')


def test_interrupted_in_process_sweep_resumes_only_the_missing_chunks(tmp_path, monkeypatch, capsys):
    import xarray as xr

    from optimize.store import SweepStore

    toml = tmp_path / "s.toml"
    toml.write_text(SMALL_SWEEP)
    assert main(["sweep", str(toml), "--out", str(tmp_path / "ref"), "--quiet", "--no-plots"]) == 0
    real_write, written = SweepStore.write_chunk, []

    def interrupted(self, i, x, out):  # Ctrl-C while the third chunk is written
        if len(written) == 2:
            raise KeyboardInterrupt
        real_write(self, i, x, out)
        written.append(i)

    monkeypatch.setattr(SweepStore, "write_chunk", interrupted)
    out = tmp_path / "out"
    assert main(["sweep", str(toml), "--out", str(out), "--quiet", "--no-plots"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "2 of 5 chunks are saved" in err[0] and "--resume" in err[0]
    assert not out.exists() and (tmp_path / "out.partial" / "sweep.zarr").is_dir()
    monkeypatch.setattr(SweepStore, "write_chunk", real_write)
    # a plain rerun neither discards nor silently continues the interrupted one
    assert main(["sweep", str(toml), "--out", str(out), "--quiet"]) == 2
    assert "pass --resume to continue it" in capsys.readouterr().err
    # a changed sweep is not continued
    changed = tmp_path / "changed.toml"
    changed.write_text(SMALL_SWEEP.replace("levels = 40", "levels = 41"))
    assert main(["sweep", str(changed), "--out", str(out), "--quiet", "--resume"]) == 2
    assert "different" in capsys.readouterr().err
    assert main(["sweep", str(toml), "--out", str(out), "--quiet", "--no-plots", "--resume"]) == 0
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["chunks"]["resumed"] == 2 and meta["chunks"]["computed_this_run"] == 3
    a, b = xr.open_zarr(out / "sweep.zarr"), xr.open_zarr(tmp_path / "ref" / "sweep.zarr")
    for k in ("ply_angle", "frequencies", "mass", "status"):
        np.testing.assert_array_equal(a[k].values, b[k].values)
    assert (out / "sweep.csv").read_text() == (tmp_path / "ref" / "sweep.csv").read_text()
    # the same sweep again replaces the results and keeps the previous ones
    assert main(["sweep", str(toml), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert (tmp_path / "out.prev" / "sweep.json").is_file()
    capsys.readouterr()
    assert main(["sweep", str(toml), "--out", str(out), "--resume"]) == 0  # complete: nothing to do
    assert "already holds the complete results" in capsys.readouterr().out


def test_a_sweep_larger_than_the_disk_is_refused_before_it_starts(tmp_path, capsys):
    toml = tmp_path / "big.toml"
    toml.write_text(SMALL_SWEEP.replace("[variables]\nply_angle = { lower = 0.0, upper = 90.0, levels = 40 }",
                                        '[variables]\nply_angle = { lower = 0.0, upper = 90.0 }\n'
                                        '[sampling]\nmethod = "lhs"\nn = 100000000000').replace("chunk = 8", "chunk = 4096"))
    assert main(["sweep", str(toml), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    line = capsys.readouterr().err.strip()
    assert "100,000,000,000 designs" in line and "uncompressed but only" in line and "free" in line
    assert not (tmp_path / "out.partial").exists() and not (tmp_path / "out").exists()  # nothing left behind
