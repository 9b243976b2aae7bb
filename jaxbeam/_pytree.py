"""One frozen-pytree dataclass helper: static fields marked on the field, one ``replace``.

.. code-block:: python

    @pytree_dataclass
    class PiezoLayer:
        material: PiezoMaterial          # array leaves: differentiable, may carry a batch axis
        thickness: jax.Array
        channel: str = static_field()    # static: part of the pytree structure (hashable)

Every field is an array leaf unless declared with :func:`static_field`; the class is a frozen dataclass
registered with :func:`jax.tree_util.register_dataclass`, and gets ``replace(**changes)``. This replaces
hand-kept ``data_fields``/``meta_fields`` lists and per-class ``replace`` methods (in the manner of
``jax_md.dataclasses`` and ``equinox.field(static=True)``).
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


def pytree_dataclass(cls=None, /):
    """Decorator: a frozen dataclass registered as a pytree, static fields by :func:`static_field`."""

    def wrap(c):
        c = dataclasses.dataclass(frozen=True)(c)
        fields = dataclasses.fields(c)
        meta = [f.name for f in fields if f.metadata.get(_STATIC, False)]
        data = [f.name for f in fields if not f.metadata.get(_STATIC, False)]
        if "replace" not in c.__dict__:
            c.replace = _replace
        return jax.tree_util.register_dataclass(c, data_fields=data, meta_fields=meta)

    return wrap if cls is None else wrap(cls)


__all__ = ["pytree_dataclass", "static_field"]
