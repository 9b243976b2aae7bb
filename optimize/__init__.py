"""optimize: gradient-based tailoring of thin-walled composite wings on top of jaxbeam.

Design spaces (:mod:`optimize.space`), wing models (:mod:`optimize.model`), objectives and constraints
(:mod:`optimize.objectives`), drivers (:mod:`optimize.drivers`), batched sweeps (:mod:`optimize.sweep`)
and sensitivities (:mod:`optimize.sensitivity`). Data flows one way: optimize imports jaxbeam, never the
reverse.
"""

import jaxbeam  # noqa: F401  (float64 and the CPU deadlock guard first)

from .drivers import OptimizeResult, Problem, minimize_optax, minimize_scipy
from .model import WingModel
from .objectives import (
    ForbiddenBand,
    FrequencyCeiling,
    FrequencyFloor,
    FrequencyPlacement,
    MassBudget,
    MaximizeMinDamping,
    MaximizeSeparation,
    MinimizeMass,
    Sum,
    smooth_min,
)
from .space import DesignSpace, Variable

__all__ = [
    "DesignSpace", "Variable", "WingModel", "Problem", "OptimizeResult", "minimize_optax", "minimize_scipy",
    "ForbiddenBand", "FrequencyCeiling", "FrequencyFloor", "FrequencyPlacement", "MassBudget",
    "MaximizeMinDamping", "MaximizeSeparation", "MinimizeMass", "Sum", "smooth_min",
]
