"""Shared test set-up.

``jaxbeam`` is imported first, before anything else touches JAX: the import enables float64 and sets
``PJRT_NPROC=1`` before JAX creates its CPU client (docs/theory.md §8). Every test module relies on it.

The test suite's persistent compilation cache (docs/theory.md §8): a rerun of the suite, and every test that
starts an interpreter, loads compiled programs instead of compiling them again. It goes through jaxbeam's
own mechanism (jaxbeam/_config.py): ``JAXBEAM_CACHE_DIR`` is set here, before ``import jaxbeam``, which puts
it in ``JAX_COMPILATION_CACHE_DIR`` (with a minimum compile time of 0), so interpreters the tests start inherit
the same folder. ``JAXBEAM_TEST_CACHE`` overrides the folder (default ``~/.cache/jaxbeam/jax-test-cache``);
an empty value turns the cache off (``JAXBEAM_NO_CACHE=1``). A ``JAX_COMPILATION_CACHE_DIR`` of your own wins.
"""

import os
from pathlib import Path

_CACHE = os.environ.get("JAXBEAM_TEST_CACHE", str(Path.home() / ".cache" / "jaxbeam" / "jax-test-cache"))
if _CACHE:
    os.environ["JAXBEAM_CACHE_DIR"] = _CACHE
else:
    os.environ["JAXBEAM_NO_CACHE"] = "1"

import jaxbeam  # noqa: E402,I001  (before JAX: x64, the PJRT_NPROC guard, the cache)

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def aluminium():
    """An isotropic material (SI): E = 70 GPa, ν = 0.3, ρ = 2700 kg/m³."""
    return jaxbeam.isotropic(E=70e9, nu=0.3, rho=2700.0)


#: Galerkin terms per field of the shared adaptive (piezo) designs
PIEZO_N_TERMS = 6


@pytest.fixture(scope="session")
def diamond_adaptive():
    """(beam, default piezo layout, adaptive system at ``PIEZO_N_TERMS``) of the diamond wing at 30°."""
    from jaxbeam.control import closed_loop
    from jaxbeam.structure import piezo

    b = jaxbeam.diamond_wing(30.0)
    lay = piezo.default_layout("diamond-wing")
    return b, lay, closed_loop.adaptive_system(b, lay, n_terms=PIEZO_N_TERMS)
