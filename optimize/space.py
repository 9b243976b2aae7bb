r"""Design spaces: which quantities vary, their bounds, smooth bounded transforms, fixed values.

A :class:`DesignSpace` is static (names, bounds, units): a design is a flat float64 vector ``x`` in the
order of :attr:`DesignSpace.names`. Gradient drivers that cannot handle bounds work on an unbounded
vector ``u`` with the smooth bijection

.. math::

    x = \ell + (h - \ell)\,\sigma(u),\qquad \sigma(u) = \frac{1}{1 + e^{-u}},

whose inverse is ``u = logit((x − ℓ)/(h − ℓ))``. Sampling: uniform, Latin hypercube (scipy.stats.qmc)
and full-factorial grids, all seeded. Every sample set is held in memory, so at most :data:`MAX_SAMPLES`
designs are drawn (checked before any is materialised).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np

#: most designs one sample set may hold: they are materialised in memory (10 million designs of d variables take
#: 80·d MB, and their outputs more); streaming larger sets belongs to a future Dask engine
MAX_SAMPLES = 10_000_000


def check_sample_count(n: int, what: str = "sample count") -> int:
    """``n`` if 1 <= ``n`` <= :data:`MAX_SAMPLES`, else ``ValueError`` naming ``what``, the count and the limit."""
    if n < 1:
        raise ValueError(f"{what}: {n} designs; need at least 1")
    if n > MAX_SAMPLES:
        raise ValueError(f"{what}: {n:,} designs exceed MAX_SAMPLES = {MAX_SAMPLES:,} (samples are held in memory; "
                         "streaming larger sets belongs to a future Dask engine)")
    return int(n)


@dataclasses.dataclass(frozen=True)
class Variable:
    """One design variable: ``name`` (see :mod:`optimize.model` for the names a wing model knows),
    bounds ``lower`` < ``upper``, a starting value ``initial`` and the unit it is expressed in."""

    name: str
    lower: float
    upper: float
    initial: float | None = None
    unit: str = ""

    def __post_init__(self):
        for k in ("lower", "upper"):
            v = getattr(self, k)
            if not np.isfinite(v):
                raise ValueError(f"variable {self.name!r}: {k}={v!r} must be finite")
        if not self.lower < self.upper:
            raise ValueError(f"variable {self.name!r}: lower={self.lower!r} must be < upper={self.upper!r}")
        if self.initial is not None and not (self.lower <= self.initial <= self.upper):
            raise ValueError(
                f"variable {self.name!r}: initial={self.initial!r} outside [{self.lower!r}, {self.upper!r}]"
            )

    @property
    def start(self) -> float:
        return 0.5 * (self.lower + self.upper) if self.initial is None else float(self.initial)


@dataclasses.dataclass(frozen=True)
class DesignSpace:
    """An ordered set of :class:`Variable` plus fixed values (name → value) passed to the model as is."""

    variables: tuple[Variable, ...]
    fixed: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        names = [v.name for v in self.variables]
        if not names:
            raise ValueError("a design space needs at least one variable")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate design variable(s) {dup}")
        clash = sorted(set(names) & {k for k, _ in self.fixed})
        if clash:
            raise ValueError(f"variable(s) {clash} are both varied and fixed")

    @classmethod
    def create(cls, variables: Sequence[Variable], fixed: Mapping[str, float] | None = None) -> DesignSpace:
        return cls(tuple(variables), tuple(sorted((fixed or {}).items())))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables)

    @property
    def size(self) -> int:
        return len(self.variables)

    @property
    def lower(self) -> np.ndarray:
        return np.array([v.lower for v in self.variables])

    @property
    def upper(self) -> np.ndarray:
        return np.array([v.upper for v in self.variables])

    @property
    def initial(self) -> np.ndarray:
        return np.array([v.start for v in self.variables])

    def values(self, x) -> dict[str, jax.Array]:
        """Name → value for a design vector ``x`` (traceable), fixed values included."""
        x = jnp.asarray(x, jnp.float64)
        out = {k: jnp.asarray(v, jnp.float64) for k, v in self.fixed}
        out.update({n: x[..., i] for i, n in enumerate(self.names)})
        return out

    def as_dict(self, x) -> dict[str, float]:
        """Name → float for a concrete design vector (for reports)."""
        x = np.asarray(x, np.float64)
        return {n: float(x[i]) for i, n in enumerate(self.names)}

    def check(self, x) -> np.ndarray:
        """Raise ``ValueError`` if a concrete ``x`` has the wrong shape or leaves the bounds."""
        x = np.asarray(x, np.float64)
        if x.shape[-1:] != (self.size,):
            raise ValueError(f"design vector has shape {x.shape}; expected (..., {self.size}) for {self.names}")
        bad = np.flatnonzero(np.any((x < self.lower) | (x > self.upper) | ~np.isfinite(x), axis=tuple(range(x.ndim - 1))))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"design variable {self.names[i]!r} = {np.asarray(x)[..., i].ravel()[:4].tolist()} "
                f"outside its bounds [{self.lower[i]!r}, {self.upper[i]!r}]"
            )
        return x

    # --- bounded <-> unbounded ---
    def decode(self, u) -> jax.Array:
        lo, hi = jnp.asarray(self.lower), jnp.asarray(self.upper)
        return lo + (hi - lo) * jax.nn.sigmoid(u)

    def encode(self, x) -> jax.Array:
        lo, hi = jnp.asarray(self.lower), jnp.asarray(self.upper)
        t = jnp.clip((jnp.asarray(x) - lo) / (hi - lo), 1e-12, 1 - 1e-12)
        return jnp.log(t) - jnp.log1p(-t)

    # --- sampling ---
    def sample_uniform(self, n: int, seed: int = 0) -> np.ndarray:
        check_sample_count(n, f"uniform sample n = {n}")
        rng = np.random.default_rng(seed)
        return self.lower + (self.upper - self.lower) * rng.random((n, self.size))

    def latin_hypercube(self, n: int, seed: int = 0) -> np.ndarray:
        from scipy.stats import qmc

        check_sample_count(n, f"Latin hypercube n = {n}")
        unit = qmc.LatinHypercube(d=self.size, seed=seed).random(n)
        return qmc.scale(unit, self.lower, self.upper)

    def grid(self, levels: int | Sequence[int]) -> tuple[np.ndarray, list[np.ndarray]]:
        """Full-factorial grid: ``(points (N, d), axes)`` with ``levels`` points per variable (inclusive)."""
        lv = [levels] * self.size if isinstance(levels, int) else list(levels)
        if len(lv) != self.size or any(k < 1 for k in lv):
            raise ValueError(f"levels={levels!r}: need one positive count per variable {self.names}")
        check_sample_count(math.prod(lv), f"grid levels = {' x '.join(map(str, lv))}")
        axes = [np.linspace(v.lower, v.upper, k) if k > 1 else np.array([v.start]) for v, k in zip(self.variables, lv)]
        # row-major (the last variable fastest), as itertools.product orders them
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, self.size).astype(np.float64)
        return pts, axes
