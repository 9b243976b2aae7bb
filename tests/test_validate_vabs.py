"""``jaxbeam validate``'s VABS rows (Popescu & Hodges 2000 boxes, jaxbeam.cases.validation.vabs_rows): the data,
the unit conversion, the angle convention and the rows' shape. The physics is in tests/test_shear_flow.py."""

from pathlib import Path

import numpy as np
import pytest

import jaxbeam  # noqa: F401  (x64 and the PJRT guard before JAX)
from jaxbeam.cases import validation as v
from jaxbeam.structure.laminate import laminate
from jaxbeam.structure.section import box_points
from jaxbeam.structure.section_matrices import classical_compliance

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "validation" / v.VABS_CSV


@pytest.fixture(scope="module")
def table():
    return v.vabs_comparison()


def test_packaged_csv_is_the_shared_copy():
    if not SHARED.exists():
        pytest.skip(f"{SHARED} not present (outside the project's workspace)")
    packaged = Path(v.__file__).parent / "data" / v.VABS_CSV
    assert packaged.read_text() == SHARED.read_text()


def test_vabs_stiffness_units_and_symmetry():
    # lb for force–strain terms, lb in for force–curvature couplings, lb in² for moment–curvature terms
    K = v.vabs_stiffness("layup2")
    assert K[2, 2] == pytest.approx(1.25e6 * v.LBF, rel=1e-15)  # K33, axial, lb → N
    assert K[0, 3] == pytest.approx(-23400 * v.LBF * v.INCH, rel=1e-15)  # K14, lb in → N m
    assert K[2, 5] == pytest.approx(52100 * v.LBF * v.INCH, rel=1e-15)  # K36
    assert K[3, 3] == pytest.approx(60600 * v.LBF * v.INCH**2, rel=1e-15)  # K44, lb in² → N m²
    assert K[4, 4] == pytest.approx(1.5e5 * v.LBF * v.INCH**2, rel=1e-15)  # K55: the header's 1.5e5, not 1.5e6
    for layup in v.VABS_LAYUPS:
        for column in ("vabs", "nabsa"):
            K = v.vabs_stiffness(layup, column)
            assert np.array_equal(K, K.T)
            assert np.linalg.eigvalsh(K / np.sqrt(np.outer(np.diag(K), np.diag(K)))).min() > 0
    with pytest.raises(ValueError, match="no lay-up"):
        v.vabs_stiffness("layup3")


def test_angle_convention():
    assert v.jaxbeam_angles(v.VABS_LAYUPS["layup2"][1]) == (60.0, 90.0) * 3
    assert v.jaxbeam_angles(v.VABS_LAYUPS["layup1"][1]) == (90.0,) * 6


def test_extension_twist_sign_follows_the_angle_mapping(table):
    # θ = 90° − α gives VABS's sign of c_NT; the opposite mapping θ = α − 90° ([−60/−90]3 = [−60/90]3) flips it,
    # so the check is a check of the convention, not of magnitudes only
    r = {(x["layup"], x["entry"]): x for x in table}["layup2", "c_NT"]
    assert r["vabs"] < 0 and r["shear_flow"] < 0
    lam = laminate([-60, 90] * 3, v.VABS_BOX["ply_thickness"], v.vabs_material())
    sec, S = v._section_jit()(box_points(v.VABS_BOX["width"], v.VABS_BOX["depth"]), lam, theory="shear-flow")
    flipped = float(np.asarray(S)[0, 3])
    assert flipped == pytest.approx(float(np.asarray(classical_compliance(sec.a))[0, 3]), rel=1e-12)
    assert flipped == pytest.approx(-r["shear_flow"], rel=1e-10)


def test_rows(table):
    rows = v.vabs_rows(table)
    # 9 compared entries (4 diagonal per lay-up, c_NT of [30/0]3) × 2 theories × (VABS, NABSA)
    assert len(table) == 9 and len(rows) == 36
    checked = [r for r in rows if r["tolerance"] is not None]
    assert len(checked) == 9
    for r in checked:
        assert r["column"] == "VABS" and r["case"].endswith(", shear-flow") and r["ok"]
        assert r["tolerance"] == (v.VABS_COUPLING_TOL if r["quantity"].startswith("c_NT") else v.VABS_DIAGONAL_TOL)
    assert {r["column"] for r in rows} == {"VABS", "NABSA"}
    assert all(r["ok"] for r in rows)  # reported-only rows are ok by definition
    # the rows' numbers are the table's
    for r in table:
        sf = [x for x in checked if x["quantity"].startswith(r["entry"] + " ") and r["layup"] in x["case"]]
        assert len(sf) == 1 and sf[0]["ours"] == r["shear_flow"] and sf[0]["published"] == r["vabs"]
        assert sf[0]["error"] == pytest.approx(abs(r["shear_flow_error"]), rel=1e-12)


def test_markdown_table(table):
    md = v.vabs_comparison_markdown(table).splitlines()
    assert len(md) == 2 + len(table)
    assert md[0].startswith("| lay-up (VABS) |") and "shear-flow error" in md[0]
    lag = next(line for line in md if line.startswith("| layup2 [30/0]3 | c_lag |"))
    assert "-7.5" in lag and "+1.40 %" in lag
