r"""Free vibration: natural frequencies, mode shapes, energy shares and labels (thesis eqs 3.33–3.35).

``modes(beam)`` runs the whole chain — laminate → section (a_ij, μ) → Galerkin M, K → K x = ω² M x — and
is jit-compiled, vmappable over designs and differentiable end to end. Frequencies are in rad/s.

Each mode's kinetic-energy share of field group g (flapwise = v0, θx; chordwise = u0, θy; extension = w0;
twist = φ) is s_g = x_gᵀ (M x)_g with xᵀMx = 1, so Σ_g s_g = 1. Inside a degenerate cluster (the diamond
wing's equal flap and chord frequencies) individual modes are an arbitrary rotation of the cluster and only
the cluster's summed shares are meaningful; :meth:`Modes.labels` labels clusters by those sums.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass, static_field
from jaxbeam._validation import require_int_at_least
from jaxbeam.linalg import cluster_ids, generalized_eigh, resolved
from jaxbeam.structure.beam import Beam, check_beam
from jaxbeam.structure.galerkin import FIELD_GROUP, assemble, basis_values, get_model
from jaxbeam.structure.section import DEFAULT_THEORY, check_theory, section_properties
from jaxbeam.structure.shear_flow import model_stiffness


def share_out_labels(ids: np.ndarray, shares: np.ndarray, groups: tuple[str, ...]) -> list[str]:
    """A group label per mode from its energy shares (modes × groups, rows summing to 1) and its cluster id.

    Within a degenerate cluster of size c the summed shares (which add to c) are shared out: the group with
    the largest sum labels round(sum) modes, then the next, so a double frequency is labelled one flapwise
    and one chordwise mode whatever rotation the eigensolver returned. Numpy.
    """
    out: list[str] = [""] * len(ids)
    for c in np.unique(ids):
        members = np.flatnonzero(ids == c)
        totals = shares[members].sum(axis=0)
        rank = np.argsort(-totals)
        names: list[str] = []
        for k in rank:
            names += [groups[k]] * int(round(totals[k]))
        names = (names + [groups[rank[0]]] * len(members))[: len(members)]
        for m, name in zip(members, names):
            out[m] = name
    return out


@pytree_dataclass
class Modes:
    """Result of :func:`modes`.

    Attributes:
        frequencies: natural frequencies ω, rad/s, ascending, shape (N,).
        eigenvalues: ω², rad²/s².
        vectors: M-orthonormal generalized coordinates, columns, shape (N, N); rows ordered by the model's
            fields, ``n_terms`` each.
        shares: kinetic-energy share of each label group per mode, shape (N, n_groups), rows sum to 1.
        length: span L, m.
        model: the Galerkin model's name; n_terms: basis functions per field.
    """

    frequencies: jax.Array
    eigenvalues: jax.Array
    vectors: jax.Array
    shares: jax.Array
    length: jax.Array
    model: str = static_field()
    n_terms: int = static_field()

    @property
    def groups(self) -> tuple[str, ...]:
        return get_model(self.model).groups

    @property
    def resolved(self) -> jax.Array:
        """True when the spectrum is finite, positive and within float64 resolution
        (:func:`jaxbeam.linalg.resolved`); an unresolved design is ``invalid`` (:mod:`jaxbeam.status`)."""
        return resolved(self.eigenvalues)

    @property
    def hz(self) -> jax.Array:
        """Natural frequencies in Hz."""
        return self.frequencies / (2 * jnp.pi)

    def cluster_shares(self, rtol: float = 1e-8) -> np.ndarray:
        """Energy shares averaged over each degenerate cluster (rotation invariant), numpy (N, n_groups)."""
        ids = cluster_ids(np.asarray(self.frequencies), rtol)
        sh = np.asarray(self.shares)
        out = np.empty_like(sh)
        for c in np.unique(ids):
            out[ids == c] = sh[ids == c].mean(axis=0)
        return out

    def labels(self, rtol: float = 1e-8) -> list[str]:
        """A label per mode: the group holding most of its kinetic energy.

        Within a degenerate cluster of size c the summed shares (which add to c) are shared out: the group
        with the largest sum labels round(sum) modes, then the next, so the diamond's double frequency is
        labelled one flapwise and one chordwise mode whatever rotation the eigensolver returned.
        """
        return share_out_labels(cluster_ids(np.asarray(self.frequencies), rtol), np.asarray(self.shares), self.groups)

    def shapes(self, xi, derivative: int = 0) -> dict[str, jax.Array]:
        """Mode shapes along the span: field name → (N, len(xi)) values at ξ = z/L (m or rad).

        ``derivative`` = 1 gives the z-derivative (1/m or rad/m).
        """
        spec = get_model(self.model)
        n = self.n_terms
        out = {}
        for k, (name, order) in enumerate(spec.fields):
            Nb = jnp.asarray(basis_values(n, order, xi, derivative))  # (n, len xi)
            out[name] = (self.vectors[k * n : (k + 1) * n].T @ Nb) / self.length**derivative
        return out


def _field_group_masks(model: str, n_terms: int) -> np.ndarray:
    spec = get_model(model)
    groups = spec.groups
    masks = np.zeros((len(groups), len(spec.fields) * n_terms))
    for k, name in enumerate(spec.field_names):
        masks[groups.index(FIELD_GROUP[name]), k * n_terms : (k + 1) * n_terms] = 1.0
    return masks


def modes_of_matrices(M, K, length, model: str, n_terms: int) -> Modes:
    """:class:`Modes` of assembled Galerkin matrices (traceable)."""
    lam, X = generalized_eigh(K, M)
    masks = jnp.asarray(_field_group_masks(model, n_terms))
    MX = M @ X
    shares = jnp.einsum("gi,ij,ij->jg", masks, X, MX)
    return Modes(
        frequencies=jnp.sqrt(lam), eigenvalues=lam, vectors=X, shares=shares, length=length,
        model=model, n_terms=n_terms,
    )


@partial(jax.jit, static_argnames=("n_terms", "model", "n_gauss", "theory"))
def _modes(beam: Beam, n_terms: int, model: str, n_gauss: int, theory: str = DEFAULT_THEORY) -> Modes:
    M, K = matrices(beam, n_terms=n_terms, model=model, n_gauss=n_gauss, theory=theory)
    return modes_of_matrices(M, K, beam.length, model, n_terms)


@jax.jit
def _modes_of_structure(s) -> Modes:
    return modes_of_matrices(s.M, s.K, s.length, s.discretisation.model, s.discretisation.n_terms)


def matrices(beam: Beam, *, n_terms: int = 10, model: str = "shearable", n_gauss: int = 2,
             theory: str = DEFAULT_THEORY):
    """Galerkin mass and stiffness matrices ``(M, K)`` of a beam (eqs 3.36–3.37) under section ``theory``."""
    sec = section_properties(beam.points, beam.walls, n_gauss=n_gauss, theory=theory)
    return assemble(model_stiffness(sec.a, model, theory), sec.mu, beam.length, model, n_terms)


def modes(beam, *, n_terms: int = 10, model: str = "shearable", n_gauss: int = 2,
          theory: str = DEFAULT_THEORY) -> Modes:
    """Natural frequencies and modes of a clamped-free thin-walled beam.

    Args:
        beam: the design (:class:`~jaxbeam.structure.beam.Beam`), or an assembled
            :class:`~jaxbeam.structure.assembled.Structure` (then its own discretisation is used and the keywords must
            be left at their defaults).
        n_terms: basis functions per field (static). ω1, ω2 converge by 5, ω3 by 7, the 4th needs ≥ 9;
            10 is converged to 1e-5 for the thesis's box beam (docs/theory.md §3).
        model: ``"shearable"`` (default, the thesis's model), ``"unshearable"``, ``"extension-twist"`` or
            ``"full"`` (static).
        n_gauss: Gauss points per wall for the contour integrals (static).
        theory: section theory, ``"librescu-song"`` (the thesis's, default) or ``"shear-flow"``
            (docs/theory.md §10; static).

    Returns:
        :class:`Modes`; ``frequencies`` in rad/s, ascending.

    The design is validated when its values are concrete; inside ``jit``/``vmap``/``grad`` of a caller the
    checks are skipped, so validate a representative design first.
    """
    from jaxbeam.structure.assembled import Structure

    if isinstance(beam, Structure):
        return _modes_of_structure(beam)
    require_int_at_least("n_terms", n_terms, 1)
    require_int_at_least("n_gauss", n_gauss, 1)
    get_model(model)
    check_theory(theory)
    check_beam(beam, n_gauss)
    return _modes(beam, n_terms, model, n_gauss, theory)


def frequencies(beam: Beam, **kwargs) -> jax.Array:
    """Natural frequencies (rad/s, ascending) of :func:`modes`."""
    return modes(beam, **kwargs).frequencies
