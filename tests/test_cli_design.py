"""DESIGN.toml loader and the core command line (modes, section, validate)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import jaxbeam
from jaxbeam.cli import main
from jaxbeam.design.file import example_raw, load_design, parse_design

ROOT = Path(__file__).resolve().parents[1]


def _run(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_example_file_equals_builtin_example():
    d = load_design(ROOT / "examples" / "box_beam_30deg.toml")
    f_file = np.asarray(jaxbeam.modes(d.beam, n_terms=8).frequencies)
    f_ex = np.asarray(jaxbeam.modes(jaxbeam.box_beam_table_3_1(30.0), n_terms=8).frequencies)
    np.testing.assert_allclose(f_file, f_ex, rtol=1e-12)


def test_polygon_design_loads_and_runs():
    d = load_design(ROOT / "examples" / "trapezoid.toml")
    f = np.asarray(jaxbeam.modes(d.beam, n_terms=6).frequencies)
    assert np.all(np.isfinite(f)) and np.all(np.diff(f) >= 0)


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d.update(extra={}), r"unknown top-level key\(s\) \['extra'\]"),
        (lambda d: d["section"].update(colour="red"), r"unknown key\(s\) \['colour'\] in \[section\]"),
        (lambda d: d["laminate"].pop("angles_deg"), r"missing key\(s\) \['angles_deg'\] in \[laminate\]"),
        (lambda d: d.pop("beam"), r"missing table \[beam\]"),
        (lambda d: d["beam"].update(length=-1.0), r"\[beam\] length = -1.0 m must be > 0"),
        (lambda d: d["laminate"].update(material="unobtainium"), r"material = 'unobtainium'"),
        (lambda d: d["laminate"].update(ply_thickness=0.0), r"\[laminate\] ply_thickness = 0.0 m must be > 0"),
        (lambda d: d["section"].update(shape="circle"), r"shape = 'circle' must be one of"),
        (lambda d: d["laminate"].update(angles_deg=[float("nan")] * 6), r"ply angles .* must be finite"),
    ],
)
def test_bad_design_rejected_with_named_value(mutate, match):
    d = example_raw("box-beam", 0.0)
    mutate(d)
    with pytest.raises(ValueError, match=match):
        parse_design(d)


def test_user_material_validated():
    d = example_raw("box-beam", 0.0)
    d["materials"] = {"bad": dict(E1=1e9, E2=1e9, E3=1e9, G12=1e8, G13=1e8, G23=1e8, nu12=1.5, nu13=0.3, nu23=0.3, rho=1e3)}
    d["laminate"]["material"] = "bad"
    with pytest.raises(ValueError, match=r"nu12=1.5"):
        parse_design(d)
    d["materials"] = {"partial": dict(E1=1e9)}
    with pytest.raises(ValueError, match=r"missing key\(s\) \['E2'"):
        parse_design(d)


def test_modes_json(capsys):
    rc, out, _ = _run(capsys, "modes", "--example", "box-beam", "--ply-angle", "90", "--n-terms", "8", "--json")
    assert rc == 0
    res = json.loads(out)
    assert set(res) >= {"frequencies_rad_s", "labels", "n_terms"}
    f = np.array(res["frequencies_rad_s"])
    assert res["n_terms"] == 8 and np.all(np.diff(f) >= 0)
    assert res["labels"][:4] == ["flapwise", "chordwise", "flapwise", "chordwise"]
    assert abs(f[0] / 1499.36 - 1) < 1e-3


def test_modes_table_diamond_pairs(capsys):
    rc, out, _ = _run(capsys, "modes", "--example", "diamond-wing", "--ply-angle", "30", "--n-terms", "8")
    assert rc == 0 and "flapwise" in out and "chordwise" in out


def test_section_json_keys(capsys):
    rc, out, _ = _run(capsys, "section", "--example", "box-beam", "--ply-angle", "45", "--json")
    assert rc == 0
    res = json.loads(out)
    assert len(res["a"]) == 49 and len(res["b"]) == 18
    assert res["a"]["a25"] == pytest.approx(722.145, rel=1e-5)
    assert res["a"]["a52"] == res["a"]["a25"]
    assert res["a"]["a34"] == pytest.approx(-722.145, rel=1e-5)
    assert res["area"] == pytest.approx(0.0254 * 0.00508, rel=1e-12)
    assert res["perimeter"] == pytest.approx(2 * (0.0254 + 0.00508), rel=1e-12)


def test_cli_errors_are_clean(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[section]\nshape = "box"\nwidth = 0.1\ndepth = 0.1\nfoo = 1\n[laminate]\nmaterial = "graphite-epoxy-table-3.1"\nangles_deg=[0]\nply_thickness=0.001\n[beam]\nlength=1.0\n')
    rc, _, err = _run(capsys, "modes", str(bad))
    assert rc == 2 and "unknown key(s) ['foo'] in [section]" in err
    rc, _, err = _run(capsys, "modes")
    assert rc == 2 and "either a DESIGN.toml" in err
    with pytest.raises(SystemExit):
        main(["modes", "--example", "box-beam", "--n-terms", "0"])


@pytest.mark.slow  # > 5 s cold; runs in CI's slow phase
def test_validate_passes_and_reports(capsys):
    rc, out, _ = _run(capsys, "validate", "--json")
    res = json.loads(out)
    assert rc == 0 and res["failed"] == 0
    tables = {r["table"] for r in res["rows"]}
    assert {"Table 3.2", "Oechsner 4.2"} <= tables
    checked = [r for r in res["rows"] if r["tolerance"] is not None]
    assert len(checked) >= 54


@pytest.mark.slow  # starts interpreters
def test_console_entry_point_runs():
    exe = Path(sys.executable).with_name("jaxbeam")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "jaxbeam.cli"]
    res = subprocess.run(cmd + ["modes", "--example", "box-beam", "--n-terms", "4", "--json"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert len(json.loads(res.stdout)["frequencies_rad_s"]) == 8
