"""Validation against the thesis: Table 3.2 box-beam frequencies and docs/theory.md §2's debug constants."""

import csv
from importlib import resources

import numpy as np
import pytest
from _designs import section_jit

import jaxbeam


def _table_3_2():
    text = resources.files("jaxbeam.cases").joinpath("data/box_beam_table_3_2.csv").read_text()
    rows = list(csv.DictReader(line for line in text.splitlines() if not line.startswith("#")))
    return {float(r["theta_deg"]): np.array([float(r[f"omega_{k}"]) for k in range(1, 5)]) for r in rows}


TABLE = _table_3_2()


def test_table_has_the_four_published_angles():
    assert sorted(TABLE) == [0.0, 30.0, 60.0, 90.0]


@pytest.fixture(scope="module")
def errors():
    """Max relative error per angle, filled by the tests below and printed at the end."""
    out = {}
    yield out
    for key, v in sorted(out.items()):
        print(f"Table 3.2 {key}: max rel error {v:.3e}")


@pytest.mark.parametrize("theta", sorted(TABLE))
def test_table_3_2_printed_si_constants_converged(theta, errors):
    # the four lowest frequencies of the coupled shearable model, converged (n = 12), within 0.1 %
    w = np.asarray(jaxbeam.frequencies(jaxbeam.box_beam_table_3_1(theta), n_terms=12))[:4]
    rel = np.abs(w / TABLE[theta] - 1)
    errors[f"SI n=12 theta={theta:g}"] = rel.max()
    assert rel.max() < 1e-3, (w, TABLE[theta])


@pytest.mark.parametrize("theta", sorted(TABLE))
def test_table_3_2_imperial_source_constants_n7(theta, errors):
    # the imperial source data with the thesis's n = 7: within 0.01 %
    b = jaxbeam.box_beam_table_3_1(theta, material="graphite-epoxy-imperial")
    w = np.asarray(jaxbeam.frequencies(b, n_terms=7))[:4]
    rel = np.abs(w / TABLE[theta] - 1)
    errors[f"imperial n=7 theta={theta:g}"] = rel.max()
    assert rel.max() < 1e-4, (w, TABLE[theta])


def test_angle_sign_does_not_matter():
    # ±θ give identical frequencies (docs/theory.md §1)
    w_p = np.asarray(jaxbeam.frequencies(jaxbeam.box_beam_table_3_1(30.0), n_terms=12))
    w_m = np.asarray(jaxbeam.frequencies(jaxbeam.box_beam_table_3_1(-30.0), n_terms=12))
    np.testing.assert_allclose(w_m[:12], w_p[:12], rtol=1e-12)  # the resolved low modes
    np.testing.assert_allclose(w_m, w_p, rtol=1e-8)  # all, up to rounding of the highest


# docs/theory.md §2: box of Table 3.1 at θ = 45°, printed SI constants
DEBUG_A = {(2, 2): 52.0998, (3, 3): 4.41618, (4, 4): 4.12717e5, (5, 5): 1.87833e5, (2, 5): 722.145,
           (3, 4): -722.145, (1, 1): 7.2609e5, (1, 7): 1444.3}
DEBUG_B = {1: 9.46465e-2, 4: 5.42775e-7, 5: 6.78468e-6, 14: 6.78468e-9, 15: 1.35694e-9}


def test_spec_debug_section_constants_at_45_degrees():
    b = jaxbeam.box_beam_table_3_1(45.0)
    s = section_jit(b.points, b.walls)
    for (i, j), v in DEBUG_A.items():
        assert float(s.a_ij(i, j)) == pytest.approx(v, rel=1e-5), f"a{i}{j}"
        assert float(s.a_ij(j, i)) == float(s.a_ij(i, j))
    for i, v in DEBUG_B.items():
        assert float(s.b_i(i)) == pytest.approx(v, rel=1e-5), f"b{i}"
