"""Deprecated import paths: the modules moved into layer subpackages in 0.2.0 (see CHANGELOG.md).

Each old module (``jaxbeam/closed_loop.py`` …) is a stub whose attributes forward to the new module with a
:class:`DeprecationWarning`, so ``from jaxbeam.closed_loop import gains`` keeps working for one release.
"""

from __future__ import annotations

import importlib
import warnings

REMOVED_IN = "0.3.0"


def forward(old: str, new: str):
    """A module ``__getattr__`` for the stub ``old`` that forwards to module ``new``."""

    def __getattr__(name: str):
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        warnings.warn(f"{old} moved to {new}; import from there (the old path goes in {REMOVED_IN})",
                      DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(new), name)

    return __getattr__
