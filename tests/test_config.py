"""Process-wide configuration applied by ``import jaxbeam`` (jaxbeam/_config.py, docs/theory.md §8)."""

import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp


def _fresh_python(code: str, env_updates: dict[str, str | None] | None = None, timeout: float = 120.0):
    """Run ``code`` in a fresh interpreter; ``env_updates`` sets (str) or removes (None) variables."""
    env = dict(os.environ)
    for k, v in (env_updates or {}).items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True, timeout=timeout
    )
    assert proc.returncode == 0, proc.stderr
    return proc


def test_float64_is_on_in_this_session():
    assert jnp.zeros(1).dtype == jnp.float64
    assert jax.config.jax_enable_x64 is True
    assert (jnp.asarray(1.0) + 1e-12).dtype == jnp.float64


def test_import_enables_x64_in_fresh_process():
    proc = _fresh_python(
        """
        import jax
        before = bool(jax.config.jax_enable_x64)
        import jaxbeam, jax.numpy as jnp
        print(before, jax.config.jax_enable_x64 is True, jnp.zeros(1).dtype)
        """,
        {"JAX_ENABLE_X64": None},
    )
    assert proc.stdout.split() == ["False", "True", "float64"]


def test_import_sets_pjrt_nproc_to_one_in_fresh_process():
    proc = _fresh_python(
        """
        import os
        assert "PJRT_NPROC" not in os.environ
        import jaxbeam
        print(os.environ["PJRT_NPROC"])
        """,
        {"PJRT_NPROC": None},
    )
    assert proc.stdout.strip() == "1"


def test_user_pjrt_nproc_is_kept():
    proc = _fresh_python("import os, jaxbeam; print(os.environ['PJRT_NPROC'])", {"PJRT_NPROC": "3"})
    assert proc.stdout.strip() == "3"


def test_warns_when_backend_created_before_import():
    proc = _fresh_python(
        """
        import warnings
        import jax.numpy as jnp
        jnp.zeros(1).block_until_ready()          # creates the CPU client before jaxbeam
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            import jaxbeam
        print(any("PJRT_NPROC" in str(w.message) for w in caught))
        """,
        {"PJRT_NPROC": None},
    )
    assert proc.stdout.strip() == "True"


def test_this_session_runs_with_pjrt_nproc():
    # conftest imports jaxbeam first, so this test process is protected too (unless the user chose a value)
    assert os.environ.get("PJRT_NPROC") is not None
