"""Process-wide JAX configuration, applied once when :mod:`jaxbeam` is imported.

Two settings, both required for correct and reliable results:

* ``jax_enable_x64``: the model spans natural frequencies of 10² … 10⁵ rad/s and stiffnesses of
  1 … 10⁹ (SI); float32 loses the higher modes beyond ~8 Galerkin terms (docs/theory.md §8).
* ``PJRT_NPROC=1``: with jax/jaxlib 0.10.2 on a 2-core CPU, the CPU client's LAPACK kernels can deadlock
  when two batched calls (``solve``, ``eigh``, ``eig``) run at once. Limiting the PJRT CPU client to one
  process-level worker, *before* the client is created, avoided every hang seen here (docs/theory.md §8).
  A user who has set ``PJRT_NPROC`` keeps their value. If JAX's backends were already created before
  jaxbeam was imported, the variable can no longer take effect and a warning says so.
"""

from __future__ import annotations

import os
import warnings

_SAFE_NPROC = "1"


def _configure() -> None:
    user_value = os.environ.get("PJRT_NPROC")
    if user_value is None:
        os.environ["PJRT_NPROC"] = _SAFE_NPROC

    import jax
    from jax._src import xla_bridge

    if xla_bridge.backends_are_initialized() and user_value is None:
        warnings.warn(
            "jaxbeam: JAX's CPU backend was created before jaxbeam was imported, so PJRT_NPROC=1 "
            "(which avoids a batched-LAPACK deadlock on small CPUs, docs/theory.md §8) cannot take effect. "
            "Import jaxbeam before running any JAX computation, or set PJRT_NPROC=1 in the environment.",
            RuntimeWarning,
            stacklevel=3,
        )
    jax.config.update("jax_enable_x64", True)


_configure()
