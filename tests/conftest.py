"""Shared test set-up.

``jaxbeam`` is imported first, before anything else touches JAX: the import enables float64 and sets
``PJRT_NPROC=1`` before JAX creates its CPU client (docs/theory.md §8). Every test module relies on it.
"""

import jaxbeam  # noqa: I001  (must come first: x64 and the PJRT_NPROC guard)

import os
from pathlib import Path

import jax
import pytest

# JAX's persistent compilation cache (docs/theory.md §8): a rerun of the suite, and every test that starts
# an interpreter, loads compiled programs instead of compiling them again. JAXBEAM_TEST_CACHE overrides the
# folder; an empty value turns it off.
_CACHE = os.environ.get("JAXBEAM_TEST_CACHE", str(Path.home() / ".cache" / "jaxbeam" / "jax-test-cache"))
if _CACHE:
    jax.config.update("jax_compilation_cache_dir", _CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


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
