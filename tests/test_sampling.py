"""Chunked samplers (optimize.sampling): grid order, chunk independence, the random-access Latin hypercube."""

import pickle
import time

import numpy as np
import pytest

from optimize.sampling import GridSampler, LatinHypercubeSampler, random_access_permutation
from optimize.space import DesignSpace, Variable


@pytest.fixture(scope="module")
def space():
    return DesignSpace.create([Variable("a", 0.5, 2.0), Variable("b", -1.0, 1.0, initial=0.25),
                               Variable("c", 10.0, 30.0)])


def _chunked(sampler, sizes):
    """Rows of ``sampler`` generated in chunks cycling through ``sizes``."""
    parts, start, k = [], 0, 0
    while start < sampler.n:
        stop = min(sampler.n, start + sizes[k % len(sizes)])
        parts.append(sampler.chunk(start, stop))
        start, k = stop, k + 1
    return np.concatenate(parts)


def test_grid_matches_design_space_grid(space):
    levels = (3, 1, 4)  # a 1-level axis takes the variable's start (0.25), not its midpoint
    pts, axes = space.grid(list(levels))
    g = GridSampler.from_space(space, levels)
    assert g.shape == levels and g.n == 12 and g.d == 3
    np.testing.assert_array_equal(g.samples(), pts)
    for a, b in zip(g.axes, axes):
        np.testing.assert_array_equal(np.asarray(a), b)
    np.testing.assert_array_equal(g.chunk(5, 9), pts[5:9])
    assert g.chunk(4, 4).shape == (0, 3)
    np.testing.assert_array_equal(GridSampler.from_space(space, 2).samples(), space.grid(2)[0])


@pytest.mark.parametrize("sizes", [(1,), (7,), (64, 3, 250), (10_000,)])
def test_chunk_independence(sizes):
    g = GridSampler(((0.0, 1.0, 2.0), tuple(np.linspace(-1, 1, 17)), (5.0,), (1.0, 2.0, 3.0, 4.0, 5.0)))
    np.testing.assert_array_equal(_chunked(g, sizes), g.chunk(0, g.n))
    lhs = LatinHypercubeSampler((0.0, -5.0, 1e-3), (1.0, 5.0, 2e-3), 1000, seed=11)
    np.testing.assert_array_equal(_chunked(lhs, sizes), lhs.samples())


@pytest.mark.parametrize("n", [1, 2, 3, 7, 64, 1000, 4097])
def test_permutation_is_a_bijection(n):
    for seed, stream in [(0, 0), (12345, 3)]:
        p = random_access_permutation(np.arange(n), n, seed, stream)
        assert p.dtype == np.int64
        np.testing.assert_array_equal(np.sort(p), np.arange(n))
    if n >= 64:  # and not the identity or a shift
        assert np.mean(p == np.arange(n)) < 0.1


@pytest.mark.parametrize("n", [1000, 4097])
def test_latin_hypercube_stratification(n):
    lo, hi = np.array([0.0, -3.0, 100.0]), np.array([1.0, 7.0, 100.5])
    s = LatinHypercubeSampler(tuple(lo), tuple(hi), n, seed=7)
    x = s.samples()
    assert x.shape == (n, 3) and x.dtype == np.float64
    assert np.all(x >= lo) and np.all(x <= hi)
    stratum = np.floor((x - lo) / (hi - lo) * n).astype(int)
    for j in range(3):  # each of the n strata of every dimension holds exactly one design
        np.testing.assert_array_equal(np.sort(stratum[:, j]), np.arange(n))
    np.testing.assert_array_equal(stratum, s.strata(0, n))
    # the dimensions are permuted independently
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 0.1


def test_seeds():
    a = LatinHypercubeSampler((0.0, 0.0), (1.0, 1.0), 500, seed=1)
    b = LatinHypercubeSampler((0.0, 0.0), (1.0, 1.0), 500, seed=2)
    np.testing.assert_array_equal(a.samples(), LatinHypercubeSampler((0.0, 0.0), (1.0, 1.0), 500, seed=1).samples())
    assert np.mean(a.strata(0, 500) == b.strata(0, 500)) < 0.05
    assert not np.any(a.unit(0, 500) == b.unit(0, 500))
    # a big seed (up to 2**64 - 1) works too
    big = LatinHypercubeSampler((0.0,), (1.0,), 64, seed=2**64 - 1)
    np.testing.assert_array_equal(np.sort(big.strata(0, 64)[:, 0]), np.arange(64))


def test_uniform_within_strata():
    s = LatinHypercubeSampler((0.0, 0.0), (1.0, 1.0), 100_000, seed=3)
    u = s.unit(0, s.n)
    assert np.all((u >= 0) & (u < 1))
    np.testing.assert_allclose(u.mean(axis=0), 0.5, atol=0.005)  # σ of the mean: 0.29/√1e5 ≈ 0.001
    np.testing.assert_allclose(u.var(axis=0), 1 / 12, atol=0.002)
    hist = np.histogram(u[:, 0], bins=10, range=(0, 1))[0]
    assert np.all(np.abs(hist - 10_000) < 500)


def test_fast_and_small():
    s = LatinHypercubeSampler((0.0, 0.0), (1.0, 1.0), 10**9, seed=5)
    s.chunk(0, 10)
    t = time.perf_counter()
    x = s.chunk(500_000_000, 501_000_000)
    assert time.perf_counter() - t < 2.0
    assert x.shape == (1_000_000, 2) and np.all((x >= 0) & (x <= 1))
    # values, not state: tiny when pickled, hashable, equal after a round trip
    assert len(pickle.dumps(s)) < 500 and pickle.loads(pickle.dumps(s)) == s and hash(s) == hash(pickle.loads(
        pickle.dumps(s)))
    g = GridSampler(((0.0, 1.0),) * 3)
    assert pickle.loads(pickle.dumps(g)) == g and hash(g) == hash(GridSampler(([0, 1],) * 3))


def test_describe_is_json():
    import json

    d = json.loads(json.dumps(LatinHypercubeSampler((0.0,), (2.0,), 10, seed=4).describe()))
    assert d["method"] == "latin_hypercube" and d["n"] == 10 and d["seed"] == 4 and d["upper"] == [2.0]
    assert "construction" in d
    g = json.loads(json.dumps(GridSampler(((0.0, 0.5),)).describe()))
    assert g == {"method": "grid", "axes": [[0.0, 0.5]]}


@pytest.mark.parametrize("make, match", [
    (lambda: LatinHypercubeSampler((0.0,), (1.0,), 0), "n=0"),
    (lambda: LatinHypercubeSampler((0.0,), (1.0,), 2.5), "n=2.5"),
    (lambda: LatinHypercubeSampler((0.0,), (1.0,), 5, seed=-1), "seed=-1"),
    (lambda: LatinHypercubeSampler((0.0, np.inf), (1.0, 2.0), 5), "upper=2.0 must be finite|lower=inf"),
    (lambda: LatinHypercubeSampler((1.0,), (1.0,), 5), "lower=1.0 must be < upper=1.0"),
    (lambda: LatinHypercubeSampler((0.0, 0.0), (1.0,), 5), "same, non-zero length"),
    (lambda: GridSampler(((0.0, 1.0), ())), "axis 1 is empty"),
    (lambda: GridSampler(((0.0, np.nan),)), "non-finite"),
    (lambda: GridSampler(()), "at least one axis"),
    (lambda: GridSampler(((0.0, 1.0),)).chunk(1, 3), "stop=3"),
    (lambda: GridSampler(((0.0, 1.0),)).chunk(2, 1), "start=2 must be <= stop=1"),
    (lambda: LatinHypercubeSampler((0.0,), (1.0,), 5).chunk(-1, 2), "start=-1"),
    (lambda: random_access_permutation(np.array([5]), 5, 0), r"outside \[0, n = 5\)"),
])
def test_bad_inputs(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_bad_levels(space):
    with pytest.raises(ValueError, match=r"levels=\(2, 0, 2\)"):
        GridSampler.from_space(space, (2, 0, 2))
    with pytest.raises(ValueError, match=r"levels=\[2, 2\]"):
        GridSampler.from_space(space, [2, 2])
