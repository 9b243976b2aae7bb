"""``entry_jit``: jit at public entry points, inline when already inside a JAX transformation.

The public functions of jaxbeam are jit-compiled so that a plain call is fast. When a caller traces them
(their own ``jit``, ``vmap``, ``grad``), re-entering a nested ``jax.jit`` adds nothing and, with
jax/jaxlib 0.10.2, can even dispatch the *inner* executable for the outer call ("Execution supplied 2
arguments but compiled program expected 27", reproduced with a jitted lambda around the closed-loop model
called first with Python floats and then with NumPy scalars). So a traced call runs the function body
directly and only concrete calls go through the compiled cache.
"""

from __future__ import annotations

import functools

import jax


def _traced(tree) -> bool:
    return any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree.leaves(tree))


def entry_jit(fun=None, *, static_argnames=()):
    """Decorator: ``jax.jit(fun, static_argnames=...)`` for concrete calls, ``fun`` itself under tracing."""
    if fun is None:
        return functools.partial(entry_jit, static_argnames=static_argnames)
    jitted = jax.jit(fun, static_argnames=static_argnames)

    @functools.wraps(fun)
    def wrapper(*args, **kwargs):
        if _traced((args, kwargs)):
            return fun(*args, **kwargs)
        return jitted(*args, **kwargs)

    wrapper.jitted = jitted
    wrapper._cache_size = jitted._cache_size
    wrapper.lower = jitted.lower
    return wrapper
