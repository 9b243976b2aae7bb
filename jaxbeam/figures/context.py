"""Shared computations of the figures: compiled once, memoised, public library API only.

* :func:`_angle_sweep` — one jit-compiled, vmapped program over the ply angle: section constants a_ij and the
  modes (frequencies, kinetic-energy shares) of a [θ]6 CUS beam of any 4-vertex polygon (the box and the diamond
  share it); with a piezo layout, a second program gives the adaptive beam's (host + piezo plies) a_ij, modes
  and channel constants C11, C22.
* :meth:`Context.structure` — the assembled adaptive diamond (``assemble_structure``: one compiled program for
  every angle, length and width).
* :meth:`Context.sweep` — a K_p or K_v sweep with mode tracking (``gain_sweep``), its columns labelled
  flapwise/chordwise by the library's ``mode_labels``, and the clamped-tip-rotation limits z_r.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam.cases.examples import BOX, DIAMOND, uniform_laminate
from jaxbeam.control.closed_loop import (
    clamped_tip_rotation_frequencies,
    gain_sweep,
    gains,
    modal_state_matrix,
    mode_labels,
    select_indices,
)
from jaxbeam.dynamics.modes import modes
from jaxbeam.structure.assembled import assemble_structure, structure_of
from jaxbeam.structure.beam import Beam, beam
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS, Discretisation
from jaxbeam.structure.materials import GRAPHITE_EPOXY_TABLE_3_1
from jaxbeam.structure.piezo import adaptive_beam, default_layout
from jaxbeam.structure.section import box_points, diamond_points, section_properties

#: the printed SI constants of Table 3.1 (the thesis's, for both beams)
MATERIAL = GRAPHITE_EPOXY_TABLE_3_1
#: ply angles of the angle sweeps, deg
ANGLES = np.linspace(0.0, 90.0, 91)


def _beam(points, angle, thickness, length) -> Beam:
    return Beam(points=points, walls=uniform_laminate(angle, thickness, MATERIAL), length=length)


@partial(jax.jit, static_argnames=("disc",))
def _angle_sweep(points, angles, thickness, length, layout, disc):
    """a_ij (of the beam with its piezo plies, if any), natural frequencies, energy shares and C over angles."""

    def one(a):
        b = _beam(points, a, thickness, length)
        s = structure_of(b, layout, disc)
        ab = b if layout is None else adaptive_beam(b, layout)
        m = modes(s)
        return section_properties(ab.points, ab.walls, theory=disc.theory).a, m.frequencies, m.shares, s.c

    return jax.vmap(one)(angles)


@dataclasses.dataclass(frozen=True)
class AngleSweep:
    """Results over :data:`ANGLES`: a (G, 7, 7) SI, frequencies (G, N) rad/s, labels per angle, C (G, 2) N m/rad."""

    angles: np.ndarray
    a: np.ndarray
    frequencies: np.ndarray
    labels: list[list[str]]
    c: np.ndarray

    def first(self, label: str, k: int) -> np.ndarray:
        """(G, k): the k lowest frequencies labelled ``label`` at each angle (NaN where fewer)."""
        out = np.full((len(self.angles), k), np.nan)
        for i, labs in enumerate(self.labels):
            idx = [j for j, lab in enumerate(labs) if lab == label][:k]
            out[i, : len(idx)] = self.frequencies[i, idx]
        return out


@dataclasses.dataclass(frozen=True)
class Tracked:
    """A gain sweep (:class:`~jaxbeam.control.closed_loop.SweepResult`), a label per tracked column and the
    clamped-tip-rotation frequencies z_r (rad/s) of the structure (the K → ∞ limits)."""

    sweep: object
    labels: tuple[str, ...]
    z: np.ndarray
    c: np.ndarray
    open_loop: np.ndarray


class Context:
    """Memoised inputs of the figures (one per ``jaxbeam figures`` run)."""

    def __init__(self, n_terms: int = DEFAULT_N_TERMS):
        self.n_terms = int(n_terms)
        self.disc = Discretisation(n_terms=self.n_terms)
        self.layout = default_layout("diamond-wing")
        self._memo: dict = {}
        #: times of the impulse responses, s (one array: one compiled response program per law)
        self.t = np.linspace(0.0, 0.3, 1201)
        #: the same span five times as densely, for undamped responses (evaluated in five chunks of len(t))
        self.t_fine = np.linspace(0.0, 0.3, 5 * len(self.t))

    def _cached(self, key, make):
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    # --- chapter 3 and the zero-gain figures ---------------------------------------------------------

    def angle_sweep(self, kind: str, piezo: bool = False) -> AngleSweep:
        """``kind`` ``"box"`` (Table 3.1) or ``"diamond"`` (sec. 3.4); ``piezo``: with the default layout."""

        def make():
            g = BOX if kind == "box" else DIAMOND
            pts = (box_points if kind == "box" else diamond_points)(g["width"], g["depth"])
            beam(pts, uniform_laminate(0.0, g["thickness"], MATERIAL), g["length"])  # validates the design
            a, f, sh, c = _angle_sweep(jnp.asarray(pts), jnp.asarray(ANGLES), g["thickness"], g["length"],
                                       self.layout if piezo else None, self.disc)
            a, f, sh, c = (np.asarray(v) for v in (a, f, sh, c))
            labels = []
            for i in range(len(ANGLES)):
                labels.append(_modes_like(f[i], sh[i], self.n_terms).labels())
            return AngleSweep(angles=ANGLES, a=a, frequencies=f, labels=labels, c=c)

        return self._cached(("angles", kind, piezo), make)

    # --- chapter 4 -----------------------------------------------------------------------------------

    def structure(self, theta: float = 0.0, length: float = DIAMOND["length"], width: float = DIAMOND["width"],
                  depth: float = DIAMOND["depth"]):
        """The assembled adaptive diamond (default layout) of ply angle θ (deg), length, width and depth (m)."""

        def make():
            b = beam(diamond_points(width, depth), uniform_laminate(float(theta), DIAMOND["thickness"], MATERIAL),
                     length)
            return assemble_structure(b, self.layout, discretisation=self.disc)

        return self._cached(("structure", float(theta), float(length), float(width), float(depth)), make)

    def sweep(self, which: str, values, n_track: int = 2, **design) -> Tracked:
        """A tracked ``which`` (``"kp"``/``"kv"``) sweep of :meth:`structure` ``(**design)``."""
        values = np.asarray(values, np.float64)
        key = ("sweep", which, values.tobytes(), n_track, tuple(sorted(design.items())))

        def make():
            s = self.structure(**design)
            sw = gain_sweep(s, which, values, n_track=n_track)
            return Tracked(sweep=sw, labels=column_labels(s, sw), z=clamped_tip_rotation_frequencies(s),
                           c=np.asarray(s.c), open_loop=np.asarray(modes(s).frequencies))

        return self._cached(key, make)


def _modes_like(frequencies, shares, n_terms):
    """A :class:`~jaxbeam.dynamics.modes.Modes` holding only what ``labels()`` reads."""
    from jaxbeam.dynamics.modes import Modes

    n = len(frequencies)
    return Modes(frequencies=frequencies, eigenvalues=frequencies**2, vectors=np.zeros((n, 0)), shares=shares,
                 length=np.asarray(1.0), model="shearable", n_terms=n_terms)


def column_labels(s, sw) -> tuple[str, ...]:
    """flapwise/chordwise label of each tracked column of a gain sweep: the library's
    :func:`~jaxbeam.control.closed_loop.mode_labels` at the sweep's last gain (where the diamond's double pair
    is split by C11 ≠ C22), matched to the tracked eigenvalues there."""
    n = sw.eigenvalues.shape[1]
    g = gains(**{sw.gain_name: float(sw.gains[-1])})
    extra = n + 4
    labs = mode_labels(s, g, extra)
    w = np.linalg.eig(np.asarray(modal_state_matrix(s, g)))[0]
    lam = w[np.asarray(select_indices(jnp.asarray(w), extra))]
    out = []
    for j in range(n):
        k = int(np.argmin(np.abs(lam - sw.eigenvalues[-1, j])))
        out.append(labs[k])
    if len(set(out)) < len(out):  # a tie the matching could not split: number them instead
        out = [f"{lab} {j + 1}" for j, lab in enumerate(out)]
    return tuple(out)


__all__ = ["Context", "AngleSweep", "Tracked", "ANGLES", "MATERIAL", "column_labels"]
