"""No deadlock: batched jit + vmap + grad pipelines with only ``import jaxbeam`` (docs/theory.md §8).

jaxlib 0.10.2's CPU LAPACK kernels can hang forever when two run at once on a small CPU; the package sets
``PJRT_NPROC=1`` before JAX creates its client. The pipeline runs in a fresh interpreter *without*
PJRT_NPROC in its environment — so only the package can have configured it — under a timeout, so a hang
fails the test instead of stalling the suite.
"""

import json
import os
import subprocess
import sys

import pytest

PIPELINE = r"""
import os, json
import jaxbeam                                   # the only configuration: no env vars, no jax.config calls
import jax, jax.numpy as jnp, numpy as np

mat = jaxbeam.GRAPHITE_EPOXY_TABLE_3_1
pts = jaxbeam.box_points(0.0254, 0.00508)

def lowest3(angles_deg):
    lam = jaxbeam.Laminate(angles=jnp.deg2rad(angles_deg), thicknesses=jnp.full(6, 0.001016 / 6),
                           material=mat.stack(6))
    b = jaxbeam.Beam(points=pts, walls=lam, length=jnp.asarray(0.254))
    return jnp.sum(jaxbeam.frequencies(b, n_terms=6)[:3])

@jax.jit
def pipeline(angles, A1, b1, A2, b2):
    g = jax.vmap(jax.grad(lowest3))(angles)
    x1 = jnp.linalg.solve(A1, b1)                # two independent batched LAPACK solves: the deadlock case
    x2 = jnp.linalg.solve(A2, b2)
    return g, x1, x2

rng = np.random.default_rng(0)
B = 256
angles = jnp.asarray(rng.uniform(-90, 90, (B, 6)))
A1 = jnp.asarray(rng.normal(size=(B, 48, 48)) + 48 * np.eye(48))
A2 = jnp.asarray(rng.normal(size=(B, 48, 48)) + 48 * np.eye(48))
b1 = jnp.asarray(rng.normal(size=(B, 48, 1)))
b2 = jnp.asarray(rng.normal(size=(B, 48, 1)))
finite = True
for rep in range(3):
    g, x1, x2 = jax.block_until_ready(pipeline(angles + rep, A1, b1, A2, b2))
    finite &= bool(np.all(np.isfinite(g)) and np.all(np.isfinite(x1)) and np.all(np.isfinite(x2)))
res = float(jnp.abs(A1 @ x1 - b1).max())
print(json.dumps({"PJRT_NPROC": os.environ.get("PJRT_NPROC"), "finite": finite, "shape": list(g.shape),
                  "residual": res, "grad_norm": float(jnp.abs(g).max())}))
"""


@pytest.mark.timeout(400)
def test_batched_jit_vmap_grad_pipeline_finishes():
    env = {k: v for k, v in os.environ.items() if k != "PJRT_NPROC"}
    try:
        proc = subprocess.run(
            [sys.executable, "-c", PIPELINE], env=env, capture_output=True, text=True, timeout=300
        )
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"batched pipeline did not finish in {e.timeout} s (LAPACK deadlock?)")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["PJRT_NPROC"] == "1"
    assert out["finite"] and out["shape"] == [256, 6]
    assert out["residual"] < 1e-10 and out["grad_norm"] > 0
