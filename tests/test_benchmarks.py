"""The benchmark runner works in --quick mode (the benchmark itself is not a test: no timing asserted)."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KEYS = ("baseline_designs_per_s", "forward_designs_per_s", "bound_designs_per_s", "grad_over_forward",
        "compile_s", "n_terms", "batch")


@pytest.mark.slow  # starts interpreters
def test_quick_run_prints_json_and_writes_a_report(tmp_path):
    report = tmp_path / "RESULTS.md"
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--quick", "--json", "--results", str(report)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=400,  # guards a hang; ~30-60 s normally
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout)
    for k in KEYS:
        assert k in out, k
    assert out["quick"] is True
    for k in ("baseline_designs_per_s", "forward_designs_per_s", "bound_designs_per_s"):
        assert out[k] > 0
    # correctness checks the runner makes on its own designs
    assert out["baseline_vs_jaxbeam_max_abs"] < 1e-8
    assert out["reduced_vs_full_max_abs"] < 1e-6
    assert out["recompiled_for_new_batch"] is False
    assert out["sweep"]["finite"] == out["sweep"]["n"]
    assert "# jaxbeam benchmarks" in report.read_text()
