"""Convergence with the number of Galerkin terms: the change of each reported quantity from n to n + 2 terms.

The extended-Galerkin frequencies converge from above as n grows (Rayleigh–Ritz: each basis contains the
previous one), ω1, ω2 by 5 terms, ω3 by 7, ω4 by 9 for the thesis's box (docs/theory.md §3). For a user's own
wing :func:`convergence` reports, for the lowest modes, the relative change

.. math::

    \\varepsilon_r = \\frac{|y_r(n + 2) - y_r(n)|}{|y_r(n + 2)|}

of the natural frequencies and the closed-loop damped frequencies (with piezo layers), and the absolute
change |ξ_r(n + 2) − ξ_r(n)| of the damping factors (dimensionless, and possibly ~0 for an uncontrolled mode,
so a relative change would mean nothing). A change of 1e-5 or less means the discretisation is converged for
that mode.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxbeam.structure.assembled import assemble_structure
from jaxbeam.structure.beam import Beam
from jaxbeam.structure.discretisation import MAX_N_TERMS, Discretisation


@dataclasses.dataclass(frozen=True)
class Convergence:
    """Per-mode relative changes from ``n_terms`` to ``n_terms + 2`` (numpy arrays, length ``n_modes``).

    Attributes:
        n_terms: the discretisation checked; frequencies: at n_terms (rad/s);
        frequency_change: ε of the natural frequencies; damping_change: |Δξ| (absolute);
        damped_frequency_change: ε of the damped frequencies (both ``None`` without piezo layers);
        converged: every change ≤ ``rtol``.
    """

    n_terms: int
    frequencies: np.ndarray
    frequency_change: np.ndarray
    damping_change: np.ndarray | None
    damped_frequency_change: np.ndarray | None
    rtol: float

    @property
    def converged(self) -> bool:
        parts = [self.frequency_change] + [p for p in (self.damping_change, self.damped_frequency_change) if p is not None]
        return bool(all(np.all(p <= self.rtol) for p in parts))

    def as_dict(self) -> dict:
        out = {"n_terms": self.n_terms, "compared_with_n_terms": self.n_terms + 2, "rtol": self.rtol,
               "frequency_change": self.frequency_change.tolist(), "converged": self.converged}
        if self.damping_change is not None:
            out["damping_change"] = self.damping_change.tolist()
            out["damped_frequency_change"] = self.damped_frequency_change.tolist()
        return out


def _rel(a, b) -> np.ndarray:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    scale = np.where(np.abs(b) > 0, np.abs(b), 1.0)
    return np.abs(b - a) / scale


def convergence(design, layout=None, *, discretisation: Discretisation | None = None, gains=None, n_modes: int = 4,
                rtol: float = 1e-5, piezo: bool = True) -> Convergence:
    """The n → n + 2 change of the ``n_modes`` lowest frequencies (and closed-loop damping, when the design has
    piezo layers) of a :class:`~jaxbeam.design.file.Design` (``piezo=False``: its host beam alone) or a bare beam
    (+ ``layout``)."""
    if isinstance(design, (list, tuple)):
        raise ValueError("convergence(design, layout=...): pass the beam and its layout separately")
    d0 = discretisation or getattr(design, "analysis", None) or Discretisation()
    if d0.n_terms + 2 > MAX_N_TERMS:
        raise ValueError(f"n_terms={d0.n_terms} + 2 exceeds the limit {MAX_N_TERMS}")
    d1 = d0.replace(n_terms=d0.n_terms + 2)
    kw = {"layout": layout} if layout is not None else ({} if isinstance(design, Beam) else {"piezo": piezo})
    s0 = assemble_structure(design, discretisation=d0, **kw)
    s1 = assemble_structure(design, discretisation=d1, **kw)
    f0 = np.asarray(s0.modes().frequencies)[:n_modes]
    f1 = np.asarray(s1.modes().frequencies)[:n_modes]
    has_piezo = bool(np.any(np.asarray(s0.coefficients.present)))
    dc = dfc = None
    if has_piezo:
        g = gains if gains is not None else (design.gains() if hasattr(design, "gains") else None)
        c0, c1 = s0.closed_loop(g, n_modes=n_modes), s1.closed_loop(g, n_modes=n_modes)
        dc = np.abs(np.asarray(c1.damping) - np.asarray(c0.damping))  # absolute: ξ may be ~0 (uncontrolled)
        dfc = _rel(c0.damped_frequencies, c1.damped_frequencies)
    return Convergence(d0.n_terms, f0, _rel(f0, f1), dc, dfc, rtol)


__all__ = ["Convergence", "convergence"]
