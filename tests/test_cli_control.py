"""The closed-loop, gain-sweep and response subcommands, and the [piezo]/[control] TOML tables."""

import json

import numpy as np
import pytest
from _designs import BOX_FLAP_PIEZO_TOML

from jaxbeam.cli import main
from jaxbeam.design.control_tables import parse_control, parse_piezo
from jaxbeam.structure.materials import MATERIALS

pytestmark = pytest.mark.timeout(300)

DESIGN = BOX_FLAP_PIEZO_TOML + """
[piezo.chord]
thickness = 1e-4
walls = [0, 2]

[control]
kp = 1.5
n_terms = 4
"""


@pytest.mark.slow  # long (> 7 s cold): CI runs it with the slow set
def test_closed_loop_json(capsys):
    assert main(["closed-loop", "--example", "diamond-wing", "--ply-angle", "30", "--kv", "0.1",
                 "--n-terms", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lam = np.array(out["eigenvalues"])
    assert lam.shape[1] == 2 and np.all(lam[:, 1] > 0) and np.all(np.diff(lam[:, 1]) >= 0)
    xi = np.array(out["damping"])
    np.testing.assert_allclose(xi, -lam[:, 0] / np.hypot(lam[:, 0], lam[:, 1]), rtol=1e-12)
    np.testing.assert_allclose(out["damped_frequencies_rad_s"], lam[:, 1])
    assert out["c11"] > 0 and out["c22"] > 0 and out["stable"]
    assert sorted(out["labels"][:2]) == ["chordwise", "flapwise"]


@pytest.mark.slow  # long (> 7 s cold): CI runs it with the slow set
def test_design_file_and_plots(tmp_path, capsys):
    f = tmp_path / "DESIGN.toml"
    f.write_text(DESIGN)
    assert main(["closed-loop", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["kp"] == [1.5, 1.5] and out["eigenvalues"]
    png, csv = tmp_path / "sweep.png", tmp_path / "sweep.csv"
    assert main(["gain-sweep", "--example", "box-beam", "--gain", "kv", "--range", "1e-5", "1e-2",
                 "--points", "8", "--ply-angles", "0", "45", "--n-terms", "4", "--out", str(png),
                 "--csv", str(csv)]) == 0
    assert png.stat().st_size > 1000 and len(csv.read_text().splitlines()) == 1 + 2 * 8 * 2
    png, csv = tmp_path / "resp.png", tmp_path / "resp.csv"
    assert main(["response", str(f), "--law", "none", "proportional", "lqr", "--t-end", "0.02",
                 "--points", "50", "--out", str(png), "--csv", str(csv)]) == 0
    assert png.stat().st_size > 1000 and len(csv.read_text().splitlines()) == 51


def test_cli_errors(tmp_path, capsys):
    assert main(["closed-loop", "--example", "box-beam", "--kv", "-1", "--n-terms", "4"]) == 2
    assert "kv=-1.0 s must be non-negative" in capsys.readouterr().err
    f = tmp_path / "DESIGN.toml"
    f.write_text(DESIGN.replace("thickness = 1e-4\nwalls = [1, 3]", "thickness = -1e-4\nwalls = [1, 3]"))
    assert main(["closed-loop", str(f)]) == 2
    assert "thickness=-0.0001" in capsys.readouterr().err
    assert main(["response", "--example", "box-beam", "--law", "velocity", "--out", str(tmp_path / "x.png")]) == 2
    assert "needs a non-zero --kv" in capsys.readouterr().err


def test_parse_tables_reject_unknown_and_missing_keys():
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['colour'\] in \[piezo.flap\]"):
        parse_piezo({"flap": {"thickness": 1e-3, "colour": "red"}}, MATERIALS)
    with pytest.raises(ValueError, match=r"missing key\(s\) \['thickness'\] in \[piezo.chord\]"):
        parse_piezo({"chord": {}}, MATERIALS)
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['twist'\] in \[piezo\]"):
        parse_piezo({"twist": {"thickness": 1e-3}}, MATERIALS)
    with pytest.raises(ValueError, match="unknown piezo material 'PZT-9'"):
        parse_piezo({"flap": {"thickness": 1e-3, "material": "PZT-9"}}, MATERIALS)
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['kd'\] in \[control\]"):
        parse_control({"kd": 1.0})
    with pytest.raises(ValueError, match=r"kv=-0.5 s must be non-negative"):
        parse_control({"kv": -0.5})
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['gamma'\] in \[control.lqr\]"):
        parse_control({"lqr": {"gamma": 1.0}})
    lay = parse_piezo({"flap": {"thickness": 1e-3, "position": 2, "walls": [1, 3]}, "sensor_hoop": True}, MATERIALS)
    assert lay.channels == ("flap",) and lay.layers[0].walls == (1, 3) and lay.sensor_hoop
    custom = {"materials": {"MYPZT": {"elastic": "graphite-epoxy-table-3.1", "e31_bar": -10.0, "eps33_bar": 1e-8}},
              "chord": {"thickness": 1e-3, "material": "MYPZT"}}
    assert float(parse_piezo(custom, MATERIALS).layers[0].material.e31) == -10.0
    st = parse_control({"kp": [1.0, 2.0], "kv": 0.1, "n_terms": 5, "lqr": {"alpha": 2.0}})
    assert np.asarray(st.gains.kp).tolist() == [1.0, 2.0] and st.n_terms == 5 and float(st.lqr.alpha) == 2.0
