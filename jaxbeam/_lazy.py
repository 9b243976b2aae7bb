"""Lazy package namespaces (PEP 562), shared by :mod:`jaxbeam` and :mod:`optimize`.

A package lists the names its modules give it; the first access to any of them imports **all** those modules at
once, under ``jax.ensure_compile_time_eval()`` (a module imported for the first time inside a user's ``jit`` trace
would otherwise build its module-level constants as tracers of that trace), and binds every name. Until then the
package imports no JAX, so ``import jaxbeam`` and the command line's ``--help`` answer at once.
"""

from __future__ import annotations

from collections.abc import Callable


class LazyNamespace:
    """The loader of one package's public names.

    Args:
        namespace: the package's ``globals()``.
        package: its name (for the ``AttributeError`` message).
        exports: module → the names it gives the package, in import order.
        modules: package attribute → the module it names (a module's new home).
        before: called before the imports (e.g. configuring JAX, loading another package's names).
    """

    def __init__(self, namespace: dict, package: str, exports: dict[str, tuple[str, ...]],
                 modules: dict[str, str] | None = None, before: Callable[[], None] | None = None):
        self.namespace, self.package, self.exports = namespace, package, exports
        self.modules, self.before, self.loaded = dict(modules or {}), before, False
        self.names = frozenset(self.modules).union(*exports.values())

    def load(self) -> None:
        """Import every module behind the names and bind them (idempotent)."""
        if self.loaded:
            return
        import importlib

        import jax

        if self.before is not None:
            self.before()
        names = {}
        with jax.ensure_compile_time_eval():
            for mod_name in (*self.exports, *self.modules.values()):
                importlib.import_module(mod_name)
            for mod_name, attrs in self.exports.items():
                mod = importlib.import_module(mod_name)
                names.update({a: getattr(mod, a) for a in attrs})
            names.update({a: importlib.import_module(m) for a, m in self.modules.items()})
        self.namespace.update(names)
        self.loaded = True

    def getattr(self, name: str):
        """The package's ``__getattr__``."""
        if name in self.names and not self.loaded:
            self.load()
            return self.namespace[name]
        raise AttributeError(f"module {self.package!r} has no attribute {name!r}")

    def dir(self) -> list[str]:
        """The package's ``__dir__``."""
        return sorted(set(self.namespace) | self.names)
