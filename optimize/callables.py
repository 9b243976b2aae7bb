"""Value-hashable callables: what sweeps and problems key their compiled functions on.

A compiled function is cached per (problem | sweep spec), and the cache key must be a *value*: equal to its
own pickled-and-unpickled copy, so a worker process that receives the spec again finds the function it has
already compiled. A bound method is not such a value (since Python 3.8 two bound methods are equal only when
their ``__self__`` is the same object, so ``pickle.loads(pickle.dumps(m)) == m`` is False, and every chunk
sent to a worker would be traced and compiled again). :func:`as_value` turns a bound method of a
value-hashable object (e.g. ``WingModel(...).outputs``) into a :class:`Method` that compares by value.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable


@dataclasses.dataclass(frozen=True)
class Method:
    """``owner.<name>`` as a value: equal and hashed by (owner, name); called like the bound method."""

    owner: object
    name: str

    def __call__(self, *args, **kwargs):
        return getattr(self.owner, self.name)(*args, **kwargs)


def as_value(fn: Callable) -> Callable:
    """``fn`` itself, or a :class:`Method` when ``fn`` is a bound method (see the module docstring)."""
    if inspect.ismethod(fn) and not isinstance(fn.__self__, type):
        return Method(fn.__self__, fn.__func__.__name__)
    return fn


def unwrap(fn: Callable):
    """The object behind a :class:`Method` or bound method (e.g. the ``WingModel``), else ``fn`` itself."""
    if isinstance(fn, Method):
        return fn.owner
    if inspect.ismethod(fn):
        return fn.__self__
    return fn


def round_trips(obj) -> bool:
    """Whether ``obj`` equals its pickled-and-unpickled copy (a compiled function keyed on it is found again
    in another process)."""
    import pickle

    try:
        return pickle.loads(pickle.dumps(obj)) == obj
    except Exception:
        return False
