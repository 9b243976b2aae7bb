r"""Objectives and constraints over a model's outputs (all minimised; constraints as g(x) ≤ 0).

Smooth minimum (differentiable everywhere, symmetric in its arguments, so it is safe at repeated
eigenvalues):

.. math::

    \operatorname{smin}_\tau(y) = -\tau \log \frac{1}{n}\sum_i e^{-y_i/\tau},\qquad
    \min_i y_i - \tau\log n \le \operatorname{smin}_\tau(y) \le \min_i y_i ,

with the ``1/n`` making it exact for equal entries (the diamond's double modes).

Every objective/constraint is a frozen dataclass called as ``f(outputs, values)`` and carries a
``describe()`` for reports. Frequencies are in rad/s, mass in kg, damping factors dimensionless.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp
from jax.scipy.special import logsumexp


def smooth_min(y: jax.Array, tau: float) -> jax.Array:
    """Smooth minimum of ``y`` (last axis) with temperature ``tau`` (same units as y)."""
    y = jnp.asarray(y)
    n = y.shape[-1]
    return -tau * (logsumexp(-y / tau, axis=-1) - jnp.log(n))


def _pick(outputs, key, modes):
    y = outputs[key]
    return y[jnp.asarray(modes)]


@dataclasses.dataclass(frozen=True)
class MaximizeMinDamping:
    """Maximise the smooth minimum of the damping factors of ``modes`` (0-based); minimises −smin."""

    modes: tuple[int, ...] = (0,)
    tau: float = 1e-3

    #: the driver minimises the negative; reports show the maximised quantity (positive)
    maximize: ClassVar[bool] = True

    def __call__(self, outputs, values):
        return -smooth_min(_pick(outputs, "damping", self.modes), self.tau)

    def describe(self):
        return f"maximise smooth-min damping factor of modes {[m + 1 for m in self.modes]} (tau={self.tau})"


@dataclasses.dataclass(frozen=True)
class FrequencyPlacement:
    """Place frequencies of ``modes`` (0-based) at ``targets`` (rad/s): Σ w (ω/ω* − 1)²."""

    modes: tuple[int, ...]
    targets: tuple[float, ...]
    weights: tuple[float, ...] | None = None

    def __post_init__(self):
        if len(self.modes) != len(self.targets) or not self.modes:
            raise ValueError(f"modes {self.modes} and targets {self.targets} must be non-empty and of equal length")
        if any(not t > 0 for t in self.targets):
            raise ValueError(f"targets {self.targets} must be positive (rad/s)")

    def residuals(self, outputs):
        return _pick(outputs, "frequencies", self.modes) / jnp.asarray(self.targets) - 1.0

    def __call__(self, outputs, values):
        w = jnp.ones(len(self.modes)) if self.weights is None else jnp.asarray(self.weights)
        return jnp.sum(w * self.residuals(outputs) ** 2)

    def describe(self):
        return "place " + ", ".join(f"omega_{m + 1} at {t:g} rad/s" for m, t in zip(self.modes, self.targets))


@dataclasses.dataclass(frozen=True)
class MaximizeSeparation:
    """Maximise the relative gap ln(ω_j/ω_i) between two modes."""

    lower_mode: int = 0
    upper_mode: int = 1

    #: the driver minimises the negative; reports show the maximised quantity (positive)
    maximize: ClassVar[bool] = True

    def __call__(self, outputs, values):
        f = outputs["frequencies"]
        return -jnp.log(f[self.upper_mode] / f[self.lower_mode])

    def describe(self):
        return f"maximise ln(omega_{self.upper_mode + 1}/omega_{self.lower_mode + 1})"


@dataclasses.dataclass(frozen=True)
class MinimizeMass:
    scale: float = 1.0

    def __call__(self, outputs, values):
        return outputs["mass"] / self.scale

    def describe(self):
        return "minimise mass"


#: twist scale (rad) below which a tip-twist target or bound is measured in absolute terms
TWIST_SCALE_FLOOR = 1e-3


@dataclasses.dataclass(frozen=True)
class TipTwistTarget:
    """Place the static tip twist φ(L) (rad, the model's ``tip_load``) at ``target``: ((φ − φ*)/s)², s = max(|φ*|,
    :data:`TWIST_SCALE_FLOOR`) — wash-in (φ > 0) or wash-out (φ < 0) tailoring."""

    target: float

    def __call__(self, outputs, values):
        s = max(abs(self.target), TWIST_SCALE_FLOOR)
        return ((outputs["tip_twist"] - self.target) / s) ** 2

    def describe(self):
        return f"place the tip twist under the tip load at {self.target:g} rad"


@dataclasses.dataclass(frozen=True)
class ForbiddenBand:
    """Penalty that is zero outside (lo, hi) and grows quadratically inside it, for mode ``mode``."""

    mode: int
    lo: float
    hi: float

    def __call__(self, outputs, values):
        f = outputs["frequencies"][self.mode]
        mid, half = 0.5 * (self.lo + self.hi), 0.5 * (self.hi - self.lo)
        return jax.nn.relu(1.0 - jnp.abs(f - mid) / half) ** 2

    def describe(self):
        return f"keep omega_{self.mode + 1} out of ({self.lo:g}, {self.hi:g}) rad/s"


@dataclasses.dataclass(frozen=True)
class Sum:
    """Weighted sum of objectives."""

    terms: tuple
    weights: tuple[float, ...]

    def __call__(self, outputs, values):
        return sum(w * t(outputs, values) for t, w in zip(self.terms, self.weights))

    def describe(self):
        return " + ".join(f"{w:g} x [{t.describe()}]" for t, w in zip(self.terms, self.weights))


# --- constraints: g <= 0 -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class FrequencyFloor:
    """ω_mode ≥ value (rad/s): g = 1 − ω/value ≤ 0."""

    mode: int
    value: float

    def __call__(self, outputs, values):
        return 1.0 - outputs["frequencies"][self.mode] / self.value

    def describe(self):
        return f"omega_{self.mode + 1} >= {self.value:g} rad/s"


@dataclasses.dataclass(frozen=True)
class FrequencyCeiling:
    """ω_mode ≤ value (rad/s): g = ω/value − 1 ≤ 0."""

    mode: int
    value: float

    def __call__(self, outputs, values):
        return outputs["frequencies"][self.mode] / self.value - 1.0

    def describe(self):
        return f"omega_{self.mode + 1} <= {self.value:g} rad/s"


@dataclasses.dataclass(frozen=True)
class TipTwistBound:
    """φ(L) ≥ value (``lower``) or ≤ value (rad, under the model's ``tip_load``): g = ±(value − φ)/s ≤ 0,
    s = max(|value|, :data:`TWIST_SCALE_FLOOR`)."""

    value: float
    lower: bool

    def __call__(self, outputs, values):
        s = max(abs(self.value), TWIST_SCALE_FLOOR)
        g = (self.value - outputs["tip_twist"]) / s
        return g if self.lower else -g

    def describe(self):
        return f"tip twist {'>=' if self.lower else '<='} {self.value:g} rad"


@dataclasses.dataclass(frozen=True)
class MassBudget:
    """mass ≤ value (kg)."""

    value: float

    def __call__(self, outputs, values):
        return outputs["mass"] / self.value - 1.0

    def describe(self):
        return f"mass <= {self.value:g} kg"
