"""The one mode tracker: follow modes along a sweep by eigenvector continuity (not by sorting).

Consecutive eigenvector sets (columns, real or complex) are matched by the Hungarian assignment
(:func:`scipy.optimize.linear_sum_assignment`) on the cost

.. math::

    c_{ij} = 1 - \\frac{|v_i^{\\mathsf H} w_j|}{\\|v_i\\|\\,\\|w_j\\|} + \\mu\\,\\frac{|\\lambda_i - \\lambda'_j|}{|\\lambda_i|},

so a branch keeps its identity through veering and crossing (sorting by frequency swaps the labels there;
docs/theory.md §5). The optional eigenvalue term (weight μ, default 0) breaks ties between vectors of equal
overlap, e.g. the two members of a complex-conjugate pair. Numpy only (a post-processing step).
"""

from __future__ import annotations

import numpy as np


def match_modes(prev_vectors, vectors, prev_values=None, values=None, value_weight: float = 0.0) -> np.ndarray:
    """Indices ``perm`` with column ``perm[i]`` of ``vectors`` continuing column ``i`` of ``prev_vectors``."""
    from scipy.optimize import linear_sum_assignment

    a = np.asarray(prev_vectors)
    b = np.asarray(vectors)
    a = a / np.linalg.norm(a, axis=0, keepdims=True)
    b = b / np.linalg.norm(b, axis=0, keepdims=True)
    cost = 1.0 - np.abs(a.conj().T @ b)
    if value_weight and prev_values is not None and values is not None:
        lp, lc = np.asarray(prev_values), np.asarray(values)
        cost = cost + value_weight * np.abs(lp[:, None] - lc[None, :]) / np.maximum(np.abs(lp)[:, None], 1e-300)
    rows, cols = linear_sum_assignment(cost)
    perm = np.empty(a.shape[1], dtype=int)
    perm[rows] = cols
    return perm


def track(vectors) -> np.ndarray:
    """(S, k) permutations for a sequence of eigenvector sets ``vectors`` (S, n, k): ``values[s, perm[s]]``
    follows each branch of point 0 through the sweep."""
    vectors = np.asarray(vectors)
    S, _, k = vectors.shape
    perm = np.zeros((S, k), dtype=int)
    perm[0] = np.arange(k)
    prev = vectors[0]
    for s in range(1, S):
        cols = match_modes(prev, vectors[s])
        perm[s] = cols
        prev = vectors[s][:, cols]
    return perm


__all__ = ["match_modes", "track"]
