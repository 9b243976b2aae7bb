"""Input checks run on concrete values before any tracing.

Every public constructor and entry point calls these. Inside ``jit``/``vmap``/``grad`` the values are
tracers; the checks then do nothing (the caller validated the concrete design before transforming it).
Errors are ``ValueError`` naming the offending quantity and its value.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def concrete(x) -> np.ndarray | None:
    """``x`` as a float64 numpy array, or ``None`` when it is a tracer (or holds one)."""
    if isinstance(x, jax.core.Tracer):
        return None
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        return None


def array_module(*args):
    """numpy for concrete arguments (a constructor then compiles no eager XLA kernels), ``jax.numpy`` when any
    leaf of ``args`` is a tracer."""
    return jnp if any(isinstance(a, jax.core.Tracer) for a in jax.tree.leaves(args)) else np


def _describe(name: str, arr: np.ndarray) -> str:
    if arr.ndim == 0:
        return f"{name}={arr.item()!r}"
    return f"{name}={np.array2string(arr, precision=6, separator=', ')} (shape {arr.shape})"


def require_finite(name: str, x) -> None:
    arr = concrete(x)
    if arr is not None and not np.all(np.isfinite(arr)):
        raise ValueError(f"{_describe(name, arr)} must be finite (got NaN or inf)")


def require_positive(name: str, x, unit: str = "") -> None:
    arr = concrete(x)
    if arr is None:
        return
    require_finite(name, arr)
    if not np.all(arr > 0):
        u = f" {unit}" if unit else ""
        raise ValueError(f"{_describe(name, arr)}{u} must be positive")


def require_nonnegative(name: str, x, unit: str = "") -> None:
    arr = concrete(x)
    if arr is None:
        return
    require_finite(name, arr)
    if not np.all(arr >= 0):
        u = f" {unit}" if unit else ""
        raise ValueError(f"{_describe(name, arr)}{u} must be non-negative")


def require_int_at_least(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}={value!r} must be an integer >= {minimum}")
    if value < minimum:
        raise ValueError(f"{name}={value!r} must be >= {minimum}")
    return int(value)
