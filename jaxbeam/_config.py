"""Process-wide configuration, applied once when :mod:`jaxbeam` is imported — without importing JAX.

Everything here is set through environment variables while JAX (and numpy) are not yet imported, so that
``import jaxbeam`` and the ``jaxbeam`` command line stay fast (importing JAX costs ~1.3 s, most of it in
``ml_dtypes``) and so that worker processes, which inherit the environment and import jaxbeam, get the same
settings. Where JAX is already imported, the same values are applied with ``jax.config.update``. A value the
user has set (in the environment or in ``jax.config``) always wins; see :func:`describe` for what is in force.

Settings and their reasons (docs/theory.md §8):

* **float64** (``JAX_ENABLE_X64=1``; jax 0.10 reads it when ``jax._src.config`` defines ``jax_enable_x64``):
  the model spans natural frequencies of 10² … 10⁵ rad/s and stiffnesses of 1 … 10⁹ (SI); float32 loses the
  higher modes beyond ~8 Galerkin terms. Always on: this one is not left to the user.
* **PJRT_NPROC=1**: with jax/jaxlib 0.10.2 on a 2-core CPU, the CPU client's LAPACK kernels can deadlock
  when two batched calls (``solve``, ``eigh``, ``eig``) run at once. Limiting the PJRT CPU client to one
  process-level worker, *before* the client is created, avoided every hang seen here. A user's value is
  kept. If JAX's backends were already created before jaxbeam was imported, the variable can no longer take
  effect and a warning says so.
* **One BLAS thread** (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS`` = 1, unless the
  user set any of them): numpy and scipy bundle OpenBLAS, and jaxlib's CPU LAPACK kernels call scipy's.
  jaxbeam's matrices are small (n ≤ ~100), where a second thread does not pay: measured here, a batched
  ``eigh`` is no faster with 2 threads than with 1 on a lightly loaded machine and up to 2.5× (jit+vmap)
  to 35× (a numpy loop) slower while the other core is busy (docs/theory.md §8). OpenBLAS reads the
  variables when the library loads, so they are set before numpy loads; where the user imported numpy (or
  scipy) first, ``threadpoolctl`` limits the BLAS libraries already loaded instead.
* **Persistent compilation cache** in :func:`cache_dir` (``$XDG_CACHE_HOME/jaxbeam/jax``, default
  ``~/.cache/jaxbeam/jax``; ``JAXBEAM_CACHE_DIR`` moves it, ``JAXBEAM_NO_CACHE=1`` turns it off): a one-shot
  command compiles up to hundreds of small programs, which dominates its run time; the cache loads them
  instead. ``JAX_COMPILATION_CACHE_DIR`` (or ``jax.config.jax_compilation_cache_dir``) set by the user wins
  and jaxbeam then changes no cache setting. With the cache jaxbeam chose,
  ``jax_persistent_cache_min_compile_time_secs`` is 0 unless the user set it: JAX's default of 1 s skips
  most jaxbeam programs (it cached 1 of the 7 of ``jaxbeam modes --example diamond-wing``: warm run 3.1 s,
  against 2.1 s with 0).
  Concurrent processes (optimizer workers, parallel tests) may share the folder: JAX 0.10.2 writes an entry
  in place (no lock unless ``jax_compilation_cache_max_size`` is set, which needs ``filelock``) and skips
  keys already present; an entry is zlib-compressed, so a reader that meets a half-written entry fails the
  checksum, warns "Error reading persistent compilation cache entry" and compiles instead — never runs a
  torn program. Two writers of one key write the same program.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Mapping, MutableMapping
from pathlib import Path
from typing import NamedTuple

_SAFE_NPROC = "1"
#: BLAS/OpenMP thread variables set to 1 unless the user set any of them (OpenBLAS falls back from its own
#: variable to OMP_NUM_THREADS, so one user value must keep all three untouched)
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: the minimum compile time (s) of a program JAX writes to the persistent cache, when jaxbeam chose the cache
MIN_COMPILE_TIME_SECS = "0"
_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


class CacheChoice(NamedTuple):
    """Where the persistent compilation cache is and who chose it."""

    path: str | None  #: the folder, or None when off (or left to JAX and unset)
    source: str  #: "jaxbeam", "JAXBEAM_CACHE_DIR", "JAXBEAM_NO_CACHE", "user (JAX_COMPILATION_CACHE_DIR)", …

    @property
    def ours(self) -> bool:
        """True when jaxbeam sets this cache (the user left JAX's cache settings alone)."""
        return self.source in ("jaxbeam", "JAXBEAM_CACHE_DIR")


def _flag(environ: Mapping[str, str], name: str) -> bool | None:
    v = environ.get(name)
    if v is None or not v.strip():
        return None
    return v.strip().lower() not in _FALSE


def default_cache_root(environ: Mapping[str, str] = os.environ) -> Path:
    """``$XDG_CACHE_HOME/jaxbeam`` (an absolute XDG_CACHE_HOME only, as the XDG spec says), else
    ``~/.cache/jaxbeam``."""
    xdg = environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path(environ.get("HOME") or Path.home()) / ".cache"
    return base / "jaxbeam"


def cache_dir(environ: Mapping[str, str] = os.environ, jax_dir: str | None = None,
              jax_enabled: bool | None = None) -> CacheChoice:
    """The persistent compilation cache in force, by these rules, first match wins:

    1. the user's JAX setting: ``JAX_COMPILATION_CACHE_DIR`` in the environment, ``jax_dir`` (the value of
       ``jax.config.jax_compilation_cache_dir`` when JAX is already imported), or JAX's cache switched off
       (``JAX_ENABLE_COMPILATION_CACHE=0`` / ``jax_enabled=False``): jaxbeam leaves it as it is;
    2. ``JAXBEAM_NO_CACHE`` set to a true value (1, true, yes, on): no cache;
    3. ``JAXBEAM_CACHE_DIR`` (``~`` expanded);
    4. ``$XDG_CACHE_HOME/jaxbeam/jax``, else ``~/.cache/jaxbeam/jax``.

    A worker process inherits ``JAX_COMPILATION_CACHE_DIR`` from a parent where jaxbeam set it, so rule 1
    gives it the parent's folder.
    """
    env_dir = environ.get("JAX_COMPILATION_CACHE_DIR")
    if env_dir:
        return CacheChoice(env_dir, "user (JAX_COMPILATION_CACHE_DIR)")
    if jax_dir:
        return CacheChoice(jax_dir, "user (jax.config.jax_compilation_cache_dir)")
    if _flag(environ, "JAX_ENABLE_COMPILATION_CACHE") is False or jax_enabled is False:
        return CacheChoice(None, "user (jax_enable_compilation_cache off)")
    if _flag(environ, "JAXBEAM_NO_CACHE"):
        return CacheChoice(None, "JAXBEAM_NO_CACHE")
    mine = environ.get("JAXBEAM_CACHE_DIR")
    if mine:
        return CacheChoice(os.path.expanduser(mine), "JAXBEAM_CACHE_DIR")
    return CacheChoice(str(default_cache_root(environ) / "jax"), "jaxbeam")


def blas_defaults(environ: MutableMapping[str, str]) -> bool:
    """Set every :data:`BLAS_THREAD_VARS` to 1 unless the user set any of them; True if they were set."""
    if any(environ.get(v) for v in BLAS_THREAD_VARS):
        return False
    for v in BLAS_THREAD_VARS:
        environ[v] = "1"
    return True


def _limit_loaded_blas() -> None:
    """One thread for the BLAS libraries already loaded (numpy/scipy imported before jaxbeam)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a declared dependency; without it the env vars still apply later
        return
    threadpool_limits(limits=1, user_api="blas")  # stays in force (no context manager)


#: the cache chosen when jaxbeam was imported (:func:`describe`)
choice: CacheChoice = CacheChoice(None, "not configured")
_USER_NPROC = os.environ.get("PJRT_NPROC")  # before jaxbeam sets it


def _configure_environment(environ: MutableMapping[str, str] = os.environ) -> None:
    """Everything that needs no JAX: PJRT_NPROC, float64, BLAS threads, the cache (as env variables)."""
    global choice
    environ.setdefault("PJRT_NPROC", _SAFE_NPROC)
    if blas_defaults(environ) and ("numpy" in sys.modules or "scipy" in sys.modules):
        _limit_loaded_blas()
    jax = sys.modules.get("jax")
    if jax is None:
        environ["JAX_ENABLE_X64"] = "1"  # read by jax at import (float64 is not optional here)
        choice = cache_dir(environ)
    else:
        choice = cache_dir(environ, jax.config.jax_compilation_cache_dir, jax.config.jax_enable_compilation_cache)
    if choice.ours:
        try:
            os.makedirs(choice.path, exist_ok=True)
        except OSError as err:  # read-only home, …: run without a cache rather than warn at every compile
            choice = CacheChoice(None, f"off: cannot create {choice.path} ({err.strerror})")
        else:
            # the env route: this process's jax (if not yet imported) and every child process read the same
            environ["JAX_COMPILATION_CACHE_DIR"] = choice.path
            environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", MIN_COMPILE_TIME_SECS)
    if jax is not None:
        _warn_if_backend_exists()
        configure_jax()


def _warn_if_backend_exists() -> None:
    """JAX was imported before jaxbeam and has created its CPU client: PJRT_NPROC=1 comes too late."""
    from jax._src import xla_bridge

    if xla_bridge.backends_are_initialized() and _USER_NPROC is None:
        warnings.warn(
            "jaxbeam: JAX's CPU backend was created before jaxbeam was imported, so PJRT_NPROC=1 "
            "(which avoids a batched-LAPACK deadlock on small CPUs, docs/theory.md §8) cannot take effect. "
            "Import jaxbeam before running any JAX computation, or set PJRT_NPROC=1 in the environment.",
            RuntimeWarning,
            stacklevel=5,
        )


def configure_jax() -> None:
    """Apply the settings to an imported JAX (cheap, idempotent): float64 and jaxbeam's cache."""
    import jax

    if not jax.config.jax_enable_x64:
        jax.config.update("jax_enable_x64", True)
    if choice.ours and jax.config.jax_compilation_cache_dir is None:  # JAX was imported before jaxbeam
        jax.config.update("jax_compilation_cache_dir", choice.path)
        t = os.environ.get("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS")
        if t is not None and jax.config.jax_persistent_cache_min_compile_time_secs == 1.0:  # JAX's default
            jax.config.update("jax_persistent_cache_min_compile_time_secs", float(t))


def describe(environ: Mapping[str, str] = os.environ) -> dict[str, str]:
    """The settings in force in this process, as text (``jaxbeam --version``); imports no JAX."""
    return {
        "PJRT_NPROC": environ.get("PJRT_NPROC", "(unset)"),
        "BLAS threads": ", ".join(f"{v}={environ.get(v, '(unset)')}" for v in BLAS_THREAD_VARS),
        "compilation cache": f"{choice.path or 'off'} ({choice.source})",
        "cache min compile time (s)": environ.get("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1 (JAX default)"),
    }


_configure_environment()
