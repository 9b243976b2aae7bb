"""optimize: gradient-based tailoring of thin-walled composite wings on top of jaxbeam.

Design spaces (:mod:`optimize.space`), wing models (:mod:`optimize.model`), objectives and constraints
(:mod:`optimize.objectives`), drivers (:mod:`optimize.drivers`), batched sweeps (:mod:`optimize.sweep`)
and sensitivities (:mod:`optimize.sensitivity`). Data flows one way: optimize imports jaxbeam, never the
reverse.

The public names are loaded on first use (PEP 562), all together, like jaxbeam's: the command line imports
:mod:`optimize.cli` to register its subcommands and must not pay for JAX there.
"""

import jaxbeam  # noqa: F401  (float64, the CPU deadlock guard, BLAS threads, the cache: no JAX imported)
from jaxbeam._lazy import LazyNamespace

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
# optimize uses jaxbeam's public names (jaxbeam.modes, …): those load first
_LAZY = LazyNamespace(globals(), "optimize", _EXPORTS, before=jaxbeam._load_all)
__getattr__ = _LAZY.getattr
__dir__ = _LAZY.dir
