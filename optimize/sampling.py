r"""Design samples generated chunk by chunk: full-factorial grids and random-access Latin hypercubes.

A sweep of 10⁹ designs cannot hold its samples: 10⁹ × d float64 values take 8·d GB, and scipy's Latin
hypercube (:func:`scipy.stats.qmc.LatinHypercube`) draws one permutation of ``n`` strata per dimension, an
``n × d`` integer array, before it returns a single row. The samplers here are small frozen values (shipped to
every Dask task) whose :meth:`chunk` ``(start, stop)`` computes rows ``start … stop-1`` from the row index alone,
so any chunk is generated on any worker, in any order, and the rows do not depend on how the range is chunked.

**Grid** (:class:`GridSampler`). Row ``i`` of the full-factorial grid with axes ``a_0 … a_{d-1}`` of lengths
``k_0 … k_{d-1}`` is ``(a_0[m_0], …, a_{d-1}[m_{d-1}])`` with ``(m_0, …, m_{d-1}) = unravel_index(i, k)``:
row-major, the last variable fastest — the order of :meth:`optimize.space.DesignSpace.grid`.

**Latin hypercube** (:class:`LatinHypercubeSampler`). Design ``i`` (0 ≤ ``i`` < ``n``) takes, in dimension ``j``,

.. math::

    x_{ij} = \ell_j + \frac{p_j(i) + u_{ij}}{n}\,(h_j - \ell_j),

where ``p_j`` is a permutation of ``[0, n)`` (so each of the ``n`` strata of every dimension holds exactly one
design: the Latin hypercube property) and ``u_ij ∈ [0, 1)`` places the design inside its stratum. Both come from a
counter-based hash instead of a stored random state — a standard *random-access permutation* (format-preserving
encryption with a small-domain cipher; Black & Rogaway, "Ciphers with arbitrary finite domains", CT-RSA 2002):

* ``p_j`` is a keyed Feistel network on ``b = max(2, ⌈log₂ n⌉)`` bits, split into halves of ``⌊b/2⌋`` and
  ``⌈b/2⌉`` bits; round ``r`` maps ``(L, R) → (R, L ⊕ F_{j,r}(R))`` (the halves swap widths, which keeps every
  round a bijection of ``[0, 2^b)``), :data:`ROUNDS` rounds with the round function
  ``F_{j,r}(R) = splitmix64(R ⊕ k_{j,r})`` and round keys ``k_{j,r}`` hashed from ``(seed, j, r)``. It permutes
  ``[0, 2^b)`` with ``2^b < 2n``; *cycle walking* (apply it again while the image is ≥ ``n``) restricts it to a
  permutation of ``[0, n)`` (on average fewer than two applications).
* ``u_ij`` is output ``i`` of the SplitMix64 stream seeded with a key hashed from ``(seed, j)``, its top 53 bits
  scaled by 2⁻⁵³ (a uniform double in [0, 1)); ``p + u`` is kept below ``p + 1`` after rounding.

Everything runs vectorised on numpy ``uint64`` arrays (wrapping arithmetic), with no Python loop over designs: a
chunk of 10⁶ rows × 2 dimensions takes about 0.2 s. The construction is versioned (:data:`LHS_CONSTRUCTION`, part
of :meth:`LatinHypercubeSampler.describe` and hence of a sweep's spec hash), since changing it changes every design.
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Sequence

import numpy as np

#: Feistel rounds of the random-access permutation (Luby–Rackoff: 4 make a strong pseudorandom permutation from a
#: pseudorandom function; 6 leave a margin for a non-cryptographic round function)
ROUNDS = 6

#: name of the Latin hypercube construction, recorded in :meth:`LatinHypercubeSampler.describe`
LHS_CONSTRUCTION = "feistel-splitmix64/1"

#: largest sample count (and grid size) a sampler accepts: row indices and the Feistel domain stay within int64
MAX_N = 2**62

_M64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_TAG_PERM, _TAG_UNIT = 0x5045524D, 0x554E4954  # "PERM", "UNIT": separate the two key families


def _mix_int(z: int) -> int:
    """The SplitMix64 finaliser on a Python int (mod 2⁶⁴), for the few per-(seed, j, round) keys."""
    z &= _M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
    return z ^ (z >> 31)


def _splitmix_int(x: int) -> int:
    return _mix_int(x + _GOLDEN)


def _mix(z: np.ndarray) -> np.ndarray:
    """The SplitMix64 finaliser on a ``uint64`` array (Steele, Lea & Flood, OOPSLA 2014); wraps mod 2⁶⁴."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def _key(seed: int, tag: int, j: int, r: int = 0) -> int:
    return _splitmix_int(_splitmix_int(_splitmix_int(seed ^ tag) + j) + r)


def _check_int(value, what: str, low: int, high: int) -> int:
    try:
        v = operator.index(value)
    except TypeError:
        raise ValueError(f"{what}={value!r} must be an integer") from None
    if isinstance(value, bool) or not low <= v <= high:
        raise ValueError(f"{what}={value!r} must be an integer in [{low}, {high}]")
    return v


def _check_range(start, stop, n: int) -> tuple[int, int]:
    start = _check_int(start, "start", 0, n)
    stop = _check_int(stop, "stop", 0, n)
    if start > stop:
        raise ValueError(f"start={start} must be <= stop={stop} (rows 0 <= start <= stop <= n = {n})")
    return start, stop


def random_access_permutation(index, n: int, seed: int, stream: int = 0) -> np.ndarray:
    """``p(index)`` for the keyed pseudorandom permutation ``p`` of ``[0, n)`` selected by ``(seed, stream)``
    (the Feistel network with cycle walking of the module docstring); ``index`` any integer array in ``[0, n)``.

    Returns an ``int64`` array of the shape of ``index``."""
    n = _check_int(n, "n", 1, MAX_N)
    seed = _check_int(seed, "seed", 0, _M64)
    x = np.asarray(index)
    if x.size and (x.min() < 0 or x.max() >= n):
        raise ValueError(f"index range [{x.min()}, {x.max()}] outside [0, n = {n})")
    x = x.astype(np.uint64)
    if n == 1:
        return x.astype(np.int64)
    bits = max(2, (n - 1).bit_length())
    keys = [np.uint64(_key(seed, _TAG_PERM, stream, r)) for r in range(ROUNDS)]
    wa, wb = bits // 2, bits - bits // 2

    def feistel(v: np.ndarray) -> np.ndarray:
        a_w, b_w = wa, wb
        a, b = v >> np.uint64(b_w), v & np.uint64((1 << b_w) - 1)
        for k in keys:  # (a, b) widths (a_w, b_w) -> (b, a ^ F(b)) widths (b_w, a_w)
            a, b = b, a ^ (_mix(b ^ k) & np.uint64((1 << a_w) - 1))
            a_w, b_w = b_w, a_w
        return (a << np.uint64(b_w)) | b

    y = feistel(x)
    walk = np.flatnonzero(y >= n)
    while walk.size:  # cycle walking: the orbit of an index < n returns below n
        y[walk] = feistel(y[walk])
        walk = walk[y[walk] >= n]
    return y.astype(np.int64)


@dataclasses.dataclass(frozen=True)
class GridSampler:
    """Full-factorial grid over ``axes`` (one tuple of levels per variable), rows in row-major order (the last
    variable fastest), generated chunk by chunk."""

    axes: tuple[tuple[float, ...], ...]

    def __post_init__(self):
        axes = tuple(tuple(float(v) for v in np.asarray(a, dtype=np.float64).ravel()) for a in self.axes)
        if not axes:
            raise ValueError("a grid needs at least one axis")
        for j, a in enumerate(axes):
            if not a:
                raise ValueError(f"grid axis {j} is empty")
            if not all(math.isfinite(v) for v in a):
                raise ValueError(f"grid axis {j} = {list(a)[:8]} has a non-finite value")
        if math.prod(len(a) for a in axes) > MAX_N:
            raise ValueError(f"grid of shape {tuple(len(a) for a in axes)} exceeds MAX_N = {MAX_N} designs")
        object.__setattr__(self, "axes", axes)

    @classmethod
    def from_space(cls, space, levels: int | Sequence[int]) -> GridSampler:
        """The axes of :meth:`optimize.space.DesignSpace.grid` (``np.linspace(lower, upper, k)``, or the variable's
        start when ``k == 1``) without its points."""
        lv = [levels] * space.size if isinstance(levels, int) else list(levels)
        if len(lv) != space.size or any(not isinstance(k, int) or k < 1 for k in lv):
            raise ValueError(f"levels={levels!r}: need one positive count per variable {space.names}")
        return cls(tuple(tuple(np.linspace(v.lower, v.upper, k)) if k > 1 else (v.start,)
                         for v, k in zip(space.variables, lv)))

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    @property
    def n(self) -> int:
        return math.prod(self.shape)

    @property
    def d(self) -> int:
        return len(self.axes)

    def chunk(self, start: int, stop: int) -> np.ndarray:
        """Rows ``start … stop-1`` of the grid: ``(stop - start, d)`` float64."""
        start, stop = _check_range(start, stop, self.n)
        sub = np.unravel_index(np.arange(start, stop, dtype=np.int64), self.shape)
        out = np.empty((stop - start, self.d), dtype=np.float64)
        for j, (a, m) in enumerate(zip(self.axes, sub)):
            out[:, j] = np.asarray(a, dtype=np.float64)[m]
        return out

    def samples(self) -> np.ndarray:
        """All rows (for small grids): ``chunk(0, n)``."""
        return self.chunk(0, self.n)

    def describe(self) -> dict:
        """JSON-serialisable description (for the sweep's spec hash)."""
        return {"method": "grid", "axes": [list(a) for a in self.axes]}


@dataclasses.dataclass(frozen=True)
class LatinHypercubeSampler:
    """Latin hypercube of ``n`` designs in the box ``[lower, upper]`` (one bound per variable), seeded by ``seed``
    (an integer in [0, 2⁶⁴)); rows generated chunk by chunk from the random-access construction of the module
    docstring, identical whatever the chunking."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    n: int
    seed: int = 0

    def __post_init__(self):
        lo = tuple(float(v) for v in np.asarray(self.lower, dtype=np.float64).ravel())
        hi = tuple(float(v) for v in np.asarray(self.upper, dtype=np.float64).ravel())
        if not lo or len(lo) != len(hi):
            raise ValueError(f"lower={list(lo)} and upper={list(hi)} need the same, non-zero length")
        for j, (a, b) in enumerate(zip(lo, hi)):
            if not (math.isfinite(a) and math.isfinite(b)):
                raise ValueError(f"dimension {j}: bounds lower={a!r}, upper={b!r} must be finite")
            if not a < b:
                raise ValueError(f"dimension {j}: lower={a!r} must be < upper={b!r}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "n", _check_int(self.n, "n", 1, MAX_N))
        object.__setattr__(self, "seed", _check_int(self.seed, "seed", 0, _M64))

    @classmethod
    def from_space(cls, space, n: int, seed: int = 0) -> LatinHypercubeSampler:
        """A Latin hypercube over a :class:`~optimize.space.DesignSpace`'s bounds."""
        return cls(tuple(space.lower), tuple(space.upper), n, seed)

    @property
    def d(self) -> int:
        return len(self.lower)

    @property
    def shape(self) -> tuple[int]:
        return (self.n,)

    def strata(self, start: int, stop: int) -> np.ndarray:
        """Stratum ``p_j(i)`` of rows ``start … stop-1``: ``(stop - start, d)`` int64, each column a slice of a
        permutation of ``[0, n)``."""
        start, stop = _check_range(start, stop, self.n)
        i = np.arange(start, stop, dtype=np.int64)
        return np.stack([random_access_permutation(i, self.n, self.seed, j) for j in range(self.d)], axis=-1)

    def unit(self, start: int, stop: int) -> np.ndarray:
        """Position inside the stratum, ``u_ij ∈ [0, 1)``: ``(stop - start, d)`` float64."""
        start, stop = _check_range(start, stop, self.n)
        i1 = np.arange(start + 1, stop + 1, dtype=np.uint64)
        cols = [_mix(np.uint64(_key(self.seed, _TAG_UNIT, j)) + i1 * np.uint64(_GOLDEN)) for j in range(self.d)]
        return np.stack([(c >> np.uint64(11)).astype(np.float64) * 2.0**-53 for c in cols], axis=-1)

    def chunk(self, start: int, stop: int) -> np.ndarray:
        """Rows ``start … stop-1``: ``(stop - start, d)`` float64, ``lower + (p + u)/n · (upper − lower)``."""
        p = self.strata(start, stop).astype(np.float64)
        x = np.minimum(p + self.unit(start, stop), np.nextafter(p + 1.0, 0.0))  # stay inside stratum p
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        return lo + (x / self.n) * (hi - lo)

    def samples(self) -> np.ndarray:
        """All rows (for small sets): ``chunk(0, n)``."""
        return self.chunk(0, self.n)

    def describe(self) -> dict:
        """JSON-serialisable description (for the sweep's spec hash)."""
        return {"method": "latin_hypercube", "construction": LHS_CONSTRUCTION, "lower": list(self.lower),
                "upper": list(self.upper), "n": self.n, "seed": self.seed}


__all__ = ["GridSampler", "LatinHypercubeSampler", "random_access_permutation", "ROUNDS", "LHS_CONSTRUCTION",
           "MAX_N"]
