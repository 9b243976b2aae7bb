"""Impulse response (sec. 4.6) by the complex eigensystem vs direct time integration; energy."""

import numpy as np
import pytest

import jaxbeam as jb
from jaxbeam.control import closed_loop as cl
from jaxbeam.control import response as rs
from jaxbeam.structure import piezo as pz

pytestmark = pytest.mark.timeout(300)
NT = 6
T = np.linspace(0.0, 0.1, 401)


@pytest.fixture(scope="module")
def design():
    return jb.diamond_wing(30.0), pz.default_layout("diamond-wing")


CASES = [("none", None), ("proportional", cl.gains(5.0, 0.0)), ("velocity", cl.gains(0.0, 0.2)), ("lqr", None)]


@pytest.mark.parametrize("law,g", CASES, ids=[c[0] for c in CASES])
def test_eigensystem_equals_time_integration(design, law, g):
    b, lay = design
    r = rs.impulse_response(b, lay, T, law=law, g=g, n_terms=NT)
    d = rs.impulse_response_expm(b, lay, T, law=law, g=g, n_terms=NT)
    for a, e in ((r.tip_deflection, d.tip_deflection), (r.tip_rotation, d.tip_rotation)):
        a, e = np.asarray(a), np.asarray(e)
        assert np.max(np.abs(a - e)) < 1e-6 * np.max(np.abs(e))
    E = np.asarray(r.energy)
    assert abs(float(r.tip_deflection[0])) < 1e-15  # starts at rest, q(0) = 0
    if law in ("none", "proportional"):
        assert np.max(np.abs(E - E[0])) < 1e-9 * E[0]  # conserved at K_v = 0
    elif law == "velocity":
        assert np.all(np.diff(E) <= 1e-12 * E[0]) and E[-1] < 0.5 * E[0]  # passive damper: decays monotonically
    else:
        assert E[-1] < 0.01 * E[0]  # LQR is not passive (displacement feedback), but the energy decays


def test_response_validation(design):
    b, lay = design
    with pytest.raises(ValueError, match="unknown control law 'pid'"):
        rs.impulse_response(b, lay, T, law="pid")
    with pytest.raises(ValueError, match="unknown impulse direction 'up'"):
        rs.impulse_response(b, lay, T, direction="up")
    with pytest.raises(ValueError, match=r"min\(t\)=-1\.0"):
        rs.impulse_response(b, lay, [-1.0, 0.0])
