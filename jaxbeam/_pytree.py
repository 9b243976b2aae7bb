"""One frozen-pytree dataclass helper: static fields marked on the field, one ``replace``, checks in the
constructor that transformations cannot skip or trip over.

.. code-block:: python

    @pytree_dataclass
    class PiezoLayer:
        material: PiezoMaterial          # array leaves: differentiable, may carry a batch axis
        thickness: jax.Array
        channel: str = static_field()    # static: part of the pytree structure (hashable)

        def __check_init__(self):        # runs when a user (or the library) builds one, never on unflatten
            check_layer(self)

Every field is an array leaf unless declared with :func:`static_field` (the ``metadata={"static": True}``
convention of :func:`jax.tree_util.register_dataclass`); the class is a frozen dataclass registered as a pytree
(with key paths), and gets ``replace(**changes)``. Like Equinox's ``__check_init__``: the constructor runs the
class's checks (which skip traced values, :mod:`jaxbeam._validation`), so a hand-built object cannot skip
validation, while JAX's unflattening (jit, vmap, grad, tree maps — where leaves may be tracers, ``None`` or
sentinels) builds instances without calling ``__init__``.
"""

from __future__ import annotations

import dataclasses

import jax

_STATIC = "static"  # the key jax.tree_util.register_dataclass itself reads


def static_field(**kwargs):
    """A dataclass field that is static pytree metadata (not a leaf)."""
    metadata = dict(kwargs.pop("metadata", {}) or {})
    metadata[_STATIC] = True
    return dataclasses.field(metadata=metadata, **kwargs)


def _replace(self, **changes):
    return dataclasses.replace(self, **changes)


def _post_init(self):
    self.__check_init__()


def pytree_dataclass(cls=None, /):
    """Decorator: a frozen dataclass registered as a pytree, static fields by :func:`static_field`, checks in
    ``__check_init__`` (optional) run by the constructor only."""

    def wrap(c):
        if "__check_init__" in c.__dict__ and "__post_init__" not in c.__dict__:
            c.__post_init__ = _post_init
        c = dataclasses.dataclass(frozen=True)(c)
        fields = dataclasses.fields(c)
        meta = tuple(f.name for f in fields if f.metadata.get(_STATIC, False))
        data = tuple(f.name for f in fields if not f.metadata.get(_STATIC, False))
        keys = tuple(jax.tree_util.GetAttrKey(n) for n in data)

        def flatten_with_keys(x):
            return [(k, getattr(x, n)) for k, n in zip(keys, data)], tuple(getattr(x, n) for n in meta)

        def flatten(x):
            return [getattr(x, n) for n in data], tuple(getattr(x, n) for n in meta)

        def unflatten(aux, children):
            obj = object.__new__(c)
            for n, v in zip(meta, aux):
                object.__setattr__(obj, n, v)
            for n, v in zip(data, children):
                object.__setattr__(obj, n, v)
            return obj

        if "replace" not in c.__dict__:
            c.replace = _replace
        jax.tree_util.register_pytree_with_keys(c, flatten_with_keys, unflatten, flatten)
        return c

    return wrap if cls is None else wrap(cls)


__all__ = ["pytree_dataclass", "static_field"]
