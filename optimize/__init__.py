"""optimize: gradient-based tailoring of thin-walled composite wings on top of jaxbeam.

Design spaces (:mod:`optimize.space`), wing models (:mod:`optimize.model`), objectives and constraints
(:mod:`optimize.objectives`), drivers (:mod:`optimize.drivers`), batched sweeps (:mod:`optimize.sweep`)
and sensitivities (:mod:`optimize.sensitivity`). Data flows one way: optimize imports jaxbeam, never the
reverse.

The public names are loaded on first use (PEP 562), all together, like jaxbeam's: the command line imports
:mod:`optimize.cli` to register its subcommands and must not pay for JAX there.
"""

import jaxbeam  # noqa: F401  (float64, the CPU deadlock guard, BLAS threads, the cache: no JAX imported)

__all__ = [
    "DesignSpace", "Variable", "WingModel", "Problem", "OptimizeResult", "minimize_optax", "minimize_scipy",
    "ForbiddenBand", "FrequencyCeiling", "FrequencyFloor", "FrequencyPlacement", "MassBudget",
    "MaximizeMinDamping", "MaximizeSeparation", "MinimizeMass", "Sum", "smooth_min",
]

#: module -> the names it gives the package
_EXPORTS: dict[str, tuple[str, ...]] = {
    "optimize.drivers": ("OptimizeResult", "Problem", "minimize_optax", "minimize_scipy"),
    "optimize.model": ("WingModel",),
    "optimize.objectives": ("ForbiddenBand", "FrequencyCeiling", "FrequencyFloor", "FrequencyPlacement",
                            "MassBudget", "MaximizeMinDamping", "MaximizeSeparation", "MinimizeMass", "Sum",
                            "smooth_min"),
    "optimize.space": ("DesignSpace", "Variable"),
}
_LAZY = frozenset().union(*_EXPORTS.values())
_loaded = False


def _load_all() -> None:
    """Import the modules behind the public names at once (outside any trace: see jaxbeam._load_all)."""
    global _loaded
    import importlib

    import jax

    if not jaxbeam._loaded:  # optimize uses jaxbeam's public names (jaxbeam.modes, …)
        jaxbeam._load_all()
    names = {}
    with jax.ensure_compile_time_eval():
        for mod_name, attrs in _EXPORTS.items():
            mod = importlib.import_module(mod_name)
            names.update({a: getattr(mod, a) for a in attrs})
    globals().update(names)
    _loaded = True


def __getattr__(name: str):
    if name in _LAZY and not _loaded:
        _load_all()
        return globals()[name]
    raise AttributeError(f"module 'optimize' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _LAZY)
